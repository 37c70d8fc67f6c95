"""Built-in parameter presets (exuchair.presets): the ``paper`` preset holds the values of the
published computation (issue 13; the authors' MATLAB code), differs from our defaults in
exactly those, reproduces numbers of the published equations and EMA grids, and solves."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from conftest import ALL_CONFIGS

from exuchair.dynamics import dynamics
from exuchair.ema import shipped_surface
from exuchair.kinematics import fourbar
from exuchair.params import ParameterError, case_params, configuration, from_dict, preset_params, to_dict
from exuchair.presets import PRESETS
from exuchair.replay import metrics, replay
from exuchair.replay_report import summary_text
from ocp.continuation import level_steps, run_chain, to_result
from ocp.problem import LeverOCP

# Issue 13's table: every value the published tables were computed with that differs from ours.
PAPER_DIFFERENCES: dict[str, Any] = {
    "user.mass": 80.0,
    "user.upper_arm.mass": 4.16, "user.upper_arm.length": 0.3196, "user.upper_arm.com": 0.1393,
    "user.upper_arm.inertia": 0.07068,
    "user.forearm.mass": 3.2456, "user.forearm.length": 0.2465, "user.forearm.com": 0.1060,
    "user.forearm.inertia": 0.0536,
    "chair.wheel_inertia": 0.27908, "chair.wheel_radius_eom": 0.3048,
    "activation.t_deact": 0.030,
    "bounds.lever_inset_deg": 3.0, "bounds.lever_speed_max_deg": 300.0,
    "bounds.propulsion_min": 0.02, "bounds.propulsion_max": 1.5, "bounds.recovery_max": 1.5,
}
LEVER_AT_THE_HAND = {"lever.mass": 0.0, "lever.inertia": 0.0, "lever.com": 0.0, "lever.hand_mass": 1.2,
                     "lever.hand_inertia": 0.064}
# The published EMA grids' lever ranges (configs/config_*.mat, r_OS, degrees from the horizontal).
PUBLISHED_GRID_DEG = {"B1": (44.186, 84.069), "B2": (43.717, 85.271), "B3": (45.118, 79.290),
                      "C1": (69.888, 126.633), "C2": (67.113, 114.043), "C3": (67.013, 104.008)}
PUBLISHED_A0_GRID_DEG = (48.537, 90.533)


def leaves(d: dict, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        out.update(leaves(v, f"{prefix}{k}.") if isinstance(v, dict) else {prefix + k: v})
    return out


def expected_differences(config: str) -> dict[str, Any]:
    diff = dict(PAPER_DIFFERENCES)
    # A0 keeps its massless lever (its CoM, 0 now, is immaterial); its surface is built for 0.30 m
    diff.update({"lever.com": 0.0, "lever.ema_hand": 0.30} if config == "A0" else LEVER_AT_THE_HAND)
    if config.startswith("C"):
        diff["lever.pivot_x"] = 0.25  # 0.30 m forward of the shoulder
    return diff


@pytest.mark.parametrize("config", ALL_CONFIGS)
def test_paper_preset_differs_from_the_defaults_exactly_in_the_listed_values(config):
    preset = preset_params("paper", config)
    ours, paper = leaves(to_dict(configuration(config))), leaves(to_dict(preset))
    assert ours.keys() == paper.keys()
    differing = {k: paper[k] for k in paper if paper[k] != ours[k] and not k.startswith("pitch.")}
    assert differing == expected_differences(config)
    # the pitch model's seated trunk (not an OCP value) follows the 80 kg body, nothing else
    assert preset.pitch == from_dict({"user": {"mass": 80.0}}).pitch != configuration(config).pitch


def test_paper_preset_is_what_params_paper_reads(tmp_path, monkeypatch):
    assert case_params("B2", "paper") == preset_params("paper", "B2")
    assert set(PRESETS) == {"paper"}
    with pytest.raises(ParameterError, match="unknown preset 'papers'"):
        preset_params("papers", "B2")
    # a parameter file that happens to be called "paper" is read as ./paper
    monkeypatch.chdir(tmp_path)
    (tmp_path / "paper").write_text("[activation]\nt_deact = 0.05\n")
    assert case_params("B2", "./paper").activation.t_deact == 0.05


def test_ocp_solve_with_params_paper_takes_the_presets_own_surfaces():
    from ocp.solve import setup

    p, ema, _ = setup("C2", "paper", None, None)
    assert p == preset_params("paper", "C2")
    np.testing.assert_array_equal(ema.tau_ago, shipped_surface("C2", "paper").tau_ago)
    assert setup("C2", None, None, None)[1].gamma[0] != ema.gamma[0]  # not the default geometry's


@pytest.mark.parametrize("config", ["B2", "C2"])
def test_paper_preset_reproduces_the_published_equations_coefficients(config):
    """Numbers of the published equations (propulsion.m, recovery.m), from the preset alone:
    the chair and wheels' share of M1, (m_carried + m_wheels) R^2 + I_w = 8.1382 (per i_r^2),
    and the recovery mass matrix's chair entry M2[1,1] = m_lever + 95.0 (three digits there)."""
    p = preset_params("paper", config)
    c = p.chair
    chair_share = (p.carried_mass + c.wheel_mass) * c.eom_radius**2 + c.wheel_inertia
    assert chair_share == pytest.approx(8.1382, abs=1e-4)
    assert p.carried_mass == pytest.approx(80.0 - 4.16 - 3.2456 + 6.0, rel=1e-15)  # "80 - arms + 6 kg frame"
    lo, hi = fourbar(p).feasible_interval()
    M = np.asarray(dynamics(p).recovery_terms([0.5 * (lo + hi), 0.0], [0.0, 0.0], 0.0)[0])
    assert round(M[1, 1] - p.lever.hand_mass, 1) == 95.0


@pytest.mark.parametrize("config", sorted(PUBLISHED_GRID_DEG))
def test_paper_geometry_closes_over_the_published_ema_grids(config):
    """The preset's four-bar (arm lengths, pivots) has the lever ranges of the published EMA
    grids (their angle is 90 deg - ours) to their three decimals: the geometry is theirs."""
    lo, hi = np.degrees(fourbar(preset_params("paper", config)).feasible_interval())
    r_lo, r_hi = PUBLISHED_GRID_DEG[config]
    assert (lo, hi) == pytest.approx((90.0 - r_hi, 90.0 - r_lo), abs=3e-3)


def test_published_a0_grid_is_that_of_a_hand_at_030_m():
    """A fact the issue does not list: the published A0 grid is the lever range of a hand 0.30 m
    from the pivot, while its OCP puts the hand at R_hr = 0.28 m (main.m, condition.m)."""
    p = preset_params("paper", "A0")
    target = (90.0 - PUBLISHED_A0_GRID_DEG[1], 90.0 - PUBLISHED_A0_GRID_DEG[0])
    assert np.degrees(fourbar(p).feasible_interval())[0] == pytest.approx(target[0] - 3.6, abs=0.1)
    assert (p.lever.hand, p.lever.ema_hand) == (0.28, 0.30)  # the preset builds A0's surface so
    at_030 = replace(p, lever=replace(p.lever, hand=0.30))
    assert tuple(np.degrees(fourbar(at_030).feasible_interval())) == pytest.approx(target, abs=3e-3)


@pytest.fixture(scope="module")
def paper_b2():
    """B2 in the paper's setting (the preset, its own surface made isometric), solved by
    continuation to 0.5 m/s at i_r 1.25."""
    p = preset_params("paper", "B2")
    ocp = LeverOCP(p, shipped_surface("B2", "paper").isometric())
    *_, (_, sol) = run_chain(ocp, level_steps(0.5), 1.25)
    return ocp, sol, to_result(ocp, sol, "B2")


def test_a_solve_with_the_paper_preset_runs_within_its_bounds(paper_b2):
    ocp, sol, _ = paper_b2
    assert sol.success
    glo, ghi = shipped_surface("B2", "paper").gamma_range  # = the preset's Eq. 23 interval
    lo, hi = ocp.limits.gamma
    assert (lo, hi) == pytest.approx((glo + math.radians(3.0), ghi - math.radians(3.0)), abs=1e-12)
    assert (glo, ghi) == pytest.approx(fourbar(ocp.params).feasible_interval(), abs=1e-12)
    assert ocp.limits.gamma_dot == pytest.approx((-math.radians(300.0), math.radians(300.0)), rel=1e-12)
    assert ocp.limits.phase == (0.02, 1.5) and ocp.limits.recovery == (0.1, 1.5)
    assert lo - 1e-9 <= sol.X1[0].min() and max(sol.X1[0].max(), sol.X2[0].max()) <= hi + 1e-9
    assert 0.02 <= sol.T1 <= 1.5 and 0.1 <= sol.T2 <= 1.5
    # the transitions couple with R_w = 0.30 m (Eq. 18), not with the equations' 0.3048 m
    assert sol.X2[3, 0] == pytest.approx(sol.gear * 0.30 * sol.X1[1, -1], rel=1e-7)


def test_replay_of_a_paper_preset_cycle_shows_its_two_wheel_radii(paper_b2):
    """Exudyn models each phase exactly as the preset's equations (lever angle to 1e-4 rad), but
    the published transitions couple the chair with R_w = 0.30 m while its equations move it with
    0.3048 m: the chair runs ahead by (0.3048 - 0.30) i_r gamma_dot, as predicted, node by node."""
    _, _, r = paper_b2
    rp = replay(r)
    m = metrics(r, rp)
    assert m["gamma_max_err_rad"] < 1e-4
    assert "runs ahead" in summary_text(r, m)
    err = np.interp(r.t, rp.t, rp.x_dot) - r.x_dot
    dr = r.params.chair.eom_radius - r.params.chair.wheel_radius
    prop, rec = r.phase == 1, r.phase == 2
    np.testing.assert_allclose(err[prop], dr * r.gear * r.gamma_dot[prop], rtol=2e-3, atol=1e-6)
    at_release = dr * r.gear * r.gamma_dot[np.argmax(rec)]
    np.testing.assert_allclose(err[rec], at_release, rtol=2e-3)
