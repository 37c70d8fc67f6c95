"""Four-bar kinematics: closure, derivatives, feasible interval (Eq. 23), unreachable chains."""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
from conftest import ALL_CONFIGS
from hypothesis import given, settings
from hypothesis import strategies as st

from exuchair.kinematics import FourBar, KinematicsError, _refine, fourbar
from exuchair.params import Params, configuration

# B2 feasible lever interval [deg] with the SPEC defaults (regression; regenerate with
# `python -m exuchair.describe --config B2`).
B2_INTERVAL_DEG = (16.4320, 56.7830)


def grid(fb: FourBar, n: int = 401) -> np.ndarray:
    lo, hi = fb.feasible_interval()
    return np.linspace(lo, hi, n)


@pytest.mark.parametrize("name", ALL_CONFIGS)
def test_chain_closes_over_feasible_interval(name: str) -> None:
    """Hand through shoulder-elbow equals the lever point to 1e-12 m, all seven configurations."""
    fb = fourbar(configuration(name))
    pts = fb.points(grid(fb))
    err = np.linalg.norm(pts["hand"] - pts["hand_lever"], axis=1)
    assert err.max() < 1e-12


@pytest.mark.parametrize("name", ALL_CONFIGS)
def test_link_lengths_and_com_positions(name: str) -> None:
    p = configuration(name)
    fb = fourbar(p)
    g = fb.geometry
    pts = fb.points(grid(fb, 101))
    def dist(a: str, b: str) -> np.ndarray:
        return np.linalg.norm(pts[a] - pts[b], axis=1)
    np.testing.assert_allclose(dist("elbow", "shoulder"), p.user.upper_arm.length, rtol=0, atol=1e-14)
    np.testing.assert_allclose(dist("hand", "elbow"), p.user.forearm.length, rtol=0, atol=1e-14)
    np.testing.assert_allclose(dist("hand_lever", "pivot"), p.lever.hand, rtol=0, atol=1e-14)
    np.testing.assert_allclose(dist("com_upper_arm", "shoulder"), p.user.upper_arm.com, atol=1e-14)
    np.testing.assert_allclose(dist("com_forearm", "elbow"), p.user.forearm.com, atol=1e-14)
    np.testing.assert_allclose(dist("com_lever", "pivot"), p.lever.com, atol=1e-14)
    # the pivot sits L_ax forward of the rear axle, 0.05 m forward / 0.73 m below the shoulder
    assert g.pivot == pytest.approx((0.05 + p.lever.pivot_x, -0.73), abs=1e-15)
    np.testing.assert_array_equal(pts["shoulder"], 0.0)


def test_angle_conventions() -> None:
    """gamma > 0 tilts the lever forward; alpha is flexion from the downward vertical."""
    fb = fourbar(configuration("B2"))
    g = np.radians(30.0)
    pts, ang = fb.points(g), fb.angles(g)
    lever = pts["hand_lever"][0] - pts["pivot"][0]
    assert lever[0] > 0 and lever[1] > 0
    assert np.arctan2(lever[0], lever[1]) == pytest.approx(g, abs=1e-14)
    arm = pts["elbow"][0]
    assert np.arctan2(arm[0], -arm[1]) == pytest.approx(ang["alpha"][0], abs=1e-14)
    fore = pts["hand"][0] - pts["elbow"][0]
    assert np.arctan2(fore[0], -fore[1]) == pytest.approx(ang["alpha"][0] + ang["beta"][0], abs=1e-14)
    # human assembly: the elbow flexes, i.e. the hand lies counter-clockwise of the arm
    assert arm[0] * fore[1] - arm[1] * fore[0] > 0


@pytest.mark.parametrize("name", ALL_CONFIGS)
def test_derivatives_match_finite_differences(name: str) -> None:
    """dalpha, dbeta, ddalpha, ddbeta against 5-point central differences (error O(h^4))."""
    fb = fourbar(configuration(name))
    lo, hi = fb.feasible_interval()
    g = np.linspace(lo + 0.01, hi - 0.01, 25)
    h = 1e-4
    a = [fb.angles(g + k * h) for k in (-2, -1, 0, 1, 2)]

    def fd(key: str) -> np.ndarray:
        return (a[0][key] - 8 * a[1][key] + 8 * a[3][key] - a[4][key]) / (12 * h)

    for y, dy, ddy in (("alpha", "dalpha", "ddalpha"), ("beta", "dbeta", "ddbeta")):
        exact1, exact2 = a[2][dy], a[2][ddy]
        assert np.max(np.abs(fd(y) - exact1) / (1 + np.abs(exact1))) < 2e-9
        assert np.max(np.abs(fd(dy) - exact2) / (1 + np.abs(exact2))) < 2e-8
    # a wrong derivative would be caught: the stencil resolves a 1e-6 relative error
    assert np.max(np.abs(fd("alpha") - 1.000001 * a[2]["dalpha"])) > 1e-6


def test_velocity_of_hand_agrees_along_both_paths() -> None:
    """d(hand)/dgamma through the arm (alpha', beta') equals the lever tip velocity."""
    p = configuration("C2")
    fb = fourbar(p)
    g = grid(fb, 31)
    a = fb.angles(g)
    lu, lf = p.user.upper_arm.length, p.user.forearm.length
    th, w_arm = a["alpha"] + a["beta"], a["dalpha"]
    w_fore = a["dalpha"] + a["dbeta"]
    v_arm = np.stack([lu * np.cos(a["alpha"]) * w_arm + lf * np.cos(th) * w_fore,
                      lu * np.sin(a["alpha"]) * w_arm + lf * np.sin(th) * w_fore], 1)
    v_lever = p.lever.hand * np.stack([np.cos(g), -np.sin(g)], 1)
    np.testing.assert_allclose(v_arm, v_lever, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ALL_CONFIGS)
def test_feasible_endpoints_on_active_limit(name: str) -> None:
    p = configuration(name)
    fb = fourbar(p)
    lo, hi = fb.feasible_interval()
    assert lo < hi
    (a0, a1), (b0, b1) = p.bounds.alpha_range, p.bounds.beta_range
    ends = fb.angles(np.array([lo, hi]))
    for i, gamma in enumerate((lo, hi)):
        al, be = ends["alpha"][i], ends["beta"][i]
        gaps = np.abs([al - a0, al - a1, be - b0, be - b1])
        slope = max(abs(ends["dalpha"][i]), abs(ends["dbeta"][i]))
        assert gaps.min() < 2e-12 * max(slope, 1.0), (name, gamma, gaps)
    inside = fb.within_limits(np.array([lo, hi, lo + 1e-9, hi - 1e-9]))
    outside = fb.within_limits(np.array([lo - 1e-9, hi + 1e-9]))
    assert inside.all() and not outside.any()
    assert fb.within_limits(grid(fb, 501)).all()


def _plain_bisection(fb: FourBar, inside: float, outside: float) -> float:
    """One within_limits call per halving, as the lookahead walk must reproduce."""
    for _ in range(60):
        mid = 0.5 * (inside + outside)
        if fb.within_limits(mid)[0]:
            inside = mid
        else:
            outside = mid
        if abs(outside - inside) < 1e-12:
            break
    return inside


@pytest.mark.parametrize("name", ALL_CONFIGS)
def test_feasible_ends_are_exactly_those_of_plain_bisection(name: str) -> None:
    """The lookahead refinement returns plain bisection's point bit for bit, from the grid's
    brackets of both ends and from brackets 2 rad wide (more halvings than one lookahead)."""
    fb = FourBar(configuration(name))
    lo, hi = fb.feasible_interval()
    g = np.linspace(-np.pi, np.pi, 2001)  # the interval's grid: its ends' brackets
    i_lo, i_hi = np.searchsorted(g, lo), np.searchsorted(g, hi, side="right") - 1
    brackets = [(g[i_lo], g[i_lo - 1]), (g[i_hi], g[i_hi + 1]), (0.5 * (lo + hi), lo - 2.0),
                (0.5 * (lo + hi), hi + 2.0)]
    walked = [_refine(fb, a, b) for a, b in brackets]
    assert walked == [_plain_bisection(fb, a, b) for a, b in brackets]
    assert walked[:2] == [lo, hi]


def test_within_limits_is_the_angle_test_of_eq_23() -> None:
    """True exactly where the chain closes and alpha, beta lie in their ranges, over the whole
    circle (open chains, closed ones outside the limits, and the feasible interval)."""
    p = configuration("B2")
    fb = fourbar(p)
    g = np.linspace(-np.pi, np.pi, 4001)
    closes = fb.closes(g)
    expect = np.zeros(g.size, dtype=bool)
    a = fb.angles(g[closes])
    (a0, a1), (b0, b1) = p.bounds.alpha_range, p.bounds.beta_range
    expect[closes] = (a["alpha"] >= a0) & (a["alpha"] <= a1) & (a["beta"] >= b0) & (a["beta"] <= b1)
    assert 0 < expect.sum() < closes.sum() < g.size  # all three kinds of angle occur
    np.testing.assert_array_equal(fb.within_limits(g), expect)


@pytest.mark.parametrize("name", ALL_CONFIGS)
def test_point_evaluation_agrees_with_casadi(name: str) -> None:
    """FourBar.at (Python's math, derivatives from the closure's velocity equations) against the
    CasADi functions (derivatives by AD) over the feasible interval: two derivations."""
    fb = fourbar(configuration(name))
    g = grid(fb, 41)
    a = fb.angles(g)
    got = np.array([fb.at(float(x)) for x in g])
    for k, key in enumerate(("alpha", "beta", "dalpha", "dbeta")):
        np.testing.assert_allclose(got[:, k], a[key], rtol=0, atol=1e-12 * max(1.0, np.abs(a[key]).max()))


def test_point_evaluation_of_an_open_chain_raises() -> None:
    fb = fourbar(configuration("B2"))
    g = np.linspace(-np.pi, np.pi, 721)
    gamma = float(g[~fb.closes(g)][0])
    with pytest.raises(KinematicsError, match="cannot close"):
        fb.at(gamma)


def test_feasible_interval_regression_b2() -> None:
    lo, hi = fourbar(configuration("B2")).feasible_interval()
    assert np.degrees([lo, hi]) == pytest.approx(B2_INTERVAL_DEG, abs=1e-3)


def test_tighter_limits_shrink_interval() -> None:
    p = configuration("B2")
    tight = replace(p, bounds=replace(p.bounds, elbow_min_deg=30.0, shoulder_min_deg=-10.0))
    lo, hi = fourbar(p).feasible_interval()
    tlo, thi = fourbar(tight).feasible_interval()
    assert lo < tlo < thi < hi
    ang = fourbar(tight).angles(np.array([tlo, thi]))
    assert min(abs(ang["beta"][1] - np.radians(30)), abs(ang["alpha"][1] - np.radians(80))) < 1e-10


def test_unreachable_four_bar_raises_clear_error() -> None:
    p = Params()
    far = replace(p, lever=replace(p.lever, hand=3.0, inertia=3.0))
    fb = FourBar(far)
    with pytest.raises(KinematicsError, match=r"closes nowhere.*L = 3\.0 m"):
        fb.feasible_interval()
    with pytest.raises(KinematicsError, match=r"cannot close at gamma = 0\.00 deg.*L = 3\.0 m"):
        fb.angles(0.0)
    with pytest.raises(KinematicsError, match="cannot close"):
        fb.points([0.1, 0.2])
    assert not fb.closes(np.linspace(-np.pi, np.pi, 50)).any()


def test_partly_unreachable_angle_raises() -> None:
    fb = fourbar(configuration("B2"))
    lo, hi = fb.feasible_interval()
    assert fb.closes(hi) and not fb.closes(np.pi)
    with pytest.raises(KinematicsError, match="cannot close at gamma = 180.00 deg"):
        fb.angles(np.array([lo, np.pi]))


def test_empty_and_scalar_input() -> None:
    fb = fourbar(configuration("B2"))
    empty = fb.angles(np.array([]))
    assert all(v.shape == (0,) for v in empty.values())
    assert all(v.shape == (0, 2) for v in fb.points([]).values())
    assert fb.closes([]).shape == (0,)
    assert fb.angles(0.5)["alpha"].shape == (1,)


def test_symbolic_equals_numeric() -> None:
    fb = fourbar(configuration("C3"))
    gs = ca.SX.sym("g")
    f = ca.Function("f", [gs], list(fb.symbolic(gs)))
    g = grid(fb, 11)
    num = fb.angles(g)
    for k, out in zip(("alpha", "beta", "dalpha", "dbeta"), f(ca.DM(g).T), strict=True):
        np.testing.assert_array_equal(np.asarray(out).ravel(), num[k])


def test_fourbar_is_cached() -> None:
    assert fourbar(configuration("B1")) is fourbar(configuration("B1"))


@settings(max_examples=60, deadline=None)
@given(px=st.floats(-0.3, 0.6), py=st.floats(-0.9, -0.5), hand=st.floats(0.2, 0.7), u=st.floats(0.02, 0.98))
def test_closure_random_geometry(px: float, py: float, hand: float, u: float) -> None:
    """For any pivot/lever that reaches the arm somewhere, the chain closes wherever it claims to."""
    p = Params()
    p = replace(p, chair=replace(p.chair, axle_x=px, axle_y=py),
                lever=replace(p.lever, hand=hand, com=hand / 2, inertia=max(0.14, 0.8 * hand**2)))
    fb = FourBar(p)
    g = np.linspace(-np.pi, np.pi, 721)
    ok = g[fb.closes(g)]
    if ok.size < 2:
        return
    g_test = ok[int(u * (ok.size - 1))]
    pts = fb.points(g_test)
    assert np.linalg.norm(pts["hand"] - pts["hand_lever"]) < 1e-12
    beta = fb.angles(g_test)["beta"][0]
    assert 0.0 <= beta <= np.pi
