"""The two-phase OCP: every constraint re-checked independently of the solver.

A solved case (B2, gear 1.75, continuation to 0.5 m/s, 101 points per phase so that the
transcription error is below the 1e-6 tolerance) is checked against the paper's equations
directly: dynamics by integrating the ODEs between nodes with scipy at tight tolerance,
transitions and periodicity, mean speed, bounds, joint limits, Eq. 16, and the objective by an
independent quadrature. A re-solve from the solution must converge at once to the same optimum.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from conftest import MUMPS_DEFAULTS, WITHOUT_CORRECTOR
from scipy.integrate import solve_ivp

from exuchair.ema import shipped_surface
from exuchair.kinematics import fourbar
from exuchair.params import CONFIGURATIONS, MIN_NODES, configuration
from ocp.continuation import chain, level_steps, run_chain, slope_steps, to_result
from ocp.problem import POLISH_TOL, STEP_MUMPS, LeverOCP

GEAR = 1.75
TOL = 1e-6


@pytest.fixture(scope="module")
def solved():
    p = configuration("B2").with_gear(GEAR)
    ocp = LeverOCP(p, shipped_surface("B2"), nodes=101)
    *_, (_, sol) = run_chain(ocp, chain(0.5, 0.0), GEAR)
    return ocp, sol, to_result(ocp, sol, "B2")


def _integrate_phase(f, t, X, U, gear, phi):
    """Max |x(t_{k+1}) - X_{k+1}| per state, integrating from each node with linear controls."""
    worst = np.zeros(X.shape[0])
    for k in range(len(t) - 1):
        def rhs(tt, x, k=k):
            s = (tt - t[k]) / (t[k + 1] - t[k])
            return np.asarray(f(x, U[:, k] * (1 - s) + U[:, k + 1] * s, gear, phi)).ravel()

        y = solve_ivp(rhs, (t[k], t[k + 1]), X[:, k], method="DOP853", rtol=1e-12, atol=1e-13).y[:, -1]
        worst = np.maximum(worst, np.abs(y - X[:, k + 1]))
    return worst


def test_dynamics_defects_by_independent_integration(solved):
    ocp, sol, r = solved
    n = ocp.nodes
    t1 = np.linspace(0, sol.T1, n)
    t2 = np.linspace(sol.T1, sol.T1 + sol.T2, n)
    e1 = _integrate_phase(ocp.f1, t1, sol.X1, sol.U1, sol.gear, 0.0)
    e2 = _integrate_phase(ocp.f2, t2, sol.X2, sol.U2, sol.gear, 0.0)
    assert e1.max() < TOL, e1
    assert e2.max() < TOL, e2


def test_transitions_periodicity_and_mean_speed(solved):
    ocp, sol, r = solved
    ir_rw = sol.gear * configuration("B2").chair.wheel_radius
    X1, X2 = sol.X1, sol.X2
    assert abs(X2[2, 0] - (X1[0, -1] - X1[0, 0]) * ir_rw) < TOL  # Eq. 17
    assert abs(X2[3, 0] - X1[1, -1] * ir_rw) < TOL  # Eq. 18
    assert np.abs(X2[:2, 0] - X1[:2, -1]).max() < TOL  # Eqs. 19-20
    assert np.abs(X2[:2, -1] - X1[:2, 0]).max() < TOL  # Eqs. 21-22
    assert np.abs(X2[4:, -1] - X1[2:, 0]).max() < TOL  # activations periodic
    assert abs(X2[3, -1] - X1[1, 0] * ir_rw) < TOL  # impact-free engagement
    assert abs(r.x[-1] - 0.5 * r.t2) < TOL  # Eq. 24
    # the result file's own view: the state after one cycle equals the initial state
    assert abs(r.gamma[-1] - r.gamma[0]) < TOL and abs(r.x_dot[-1] - r.x_dot[0]) < TOL


def test_bounds_joint_limits_and_no_coupling(solved):
    ocp, sol, r = solved
    p = ocp.params
    for key in ("u_ago", "u_ant", "a_ago", "a_ant"):
        v = getattr(r, key)
        assert v.min() >= -TOL and v.max() <= 1 + TOL  # Eq. 15
    assert r.gamma_dot[r.phase == 1].min() >= -TOL  # propulsion: lever moves forward
    rec = r.phase == 2
    assert np.max(sol.gear * p.chair.wheel_radius * r.gamma_dot[rec] - r.x_dot[rec]) < TOL  # Eq. 16
    ang = fourbar(p).angles(r.gamma)  # Eq. 23 along the whole cycle
    (a0, a1), (b0, b1) = p.bounds.alpha_range, p.bounds.beta_range
    assert ang["alpha"].min() >= a0 - TOL and ang["alpha"].max() <= a1 + TOL
    assert ang["beta"].min() >= b0 - TOL and ang["beta"].max() <= b1 + TOL
    b = p.bounds
    assert b.phase_min - TOL <= r.t1 <= b.phase_max + TOL
    assert b.phase_min - TOL <= r.t2 - r.t1 <= b.phase_max + TOL


def test_objective_by_independent_quadrature(solved):
    _, _, r = solved
    total = 0.0
    for ph in (1, 2):  # fine sampling of the piecewise-linear excitations, trapezoid rule
        sel = r.phase == ph
        tf = np.linspace(r.t[sel][0], r.t[sel][-1], 200_001)
        for u in (r.u_ago, r.u_ant):
            total += np.trapezoid(np.interp(tf, r.t[sel], u[sel]) ** 2, tf)
    J = total / (r.t2 * r.speed)  # Eq. 14
    assert J == pytest.approx(r.objective, rel=1e-6)


def test_resolve_from_solution_is_immediate(solved):
    ocp, sol, _ = solved
    again = ocp.solve(sol.speed, sol.slope_deg, GEAR, sol)
    assert again.success
    assert again.iterations <= 3
    assert again.objective == pytest.approx(sol.objective, rel=1e-7)


@pytest.mark.parametrize("config", list(CONFIGURATIONS))
def test_cold_start_converges(config):
    ocp = LeverOCP(configuration(config), shipped_surface(config))
    sol = ocp.solve(0.1, 0.0, 1.0)
    assert sol.success, sol.status
    assert sol.objective > 0 and math.isfinite(sol.objective)


def test_continuation_steps_follow_the_paper():
    level = chain(1.0, 0.0)
    assert [s.speed for s in level] == pytest.approx([0.1 * k for k in range(1, 11)])
    slope = chain(0.5, 4.0)
    assert [s.speed for s in slope[5:]] == pytest.approx([0.1, 0.2, 0.3, 0.4, 0.5, 0.5, 0.5, 0.5])
    assert [s.slope_deg for s in slope[5:]] == pytest.approx([1, 1, 1, 1, 1, 2, 3, 4])
    assert slope_steps(0.3, 1.0)[-1].speed == pytest.approx(0.3)


def _b2_polished_chain(gear: float, speed: float, options: dict):
    """B2's level chain to ``speed`` [m/s] at ``gear`` with IPOPT ``options`` added: the OCP, the
    chain's last step and its polish."""
    ocp = LeverOCP(configuration("B2"), shipped_surface("B2"), ipopt_options=options)
    *_, (_, sol) = run_chain(ocp, chain(speed, 0.0), gear)
    return ocp, sol, ocp.polish(sol, gear)


def _assert_same_optimum(a, b) -> None:
    """J, T1 and T2 of two polished solutions agree to 1e-6 (the study's criterion)."""
    for k in ("objective", "T1", "T2"):
        assert abs(getattr(b, k) / getattr(a, k) - 1) < 1e-6, k


def test_the_direct_slope_path_reaches_the_papers_optimum():
    """``--slope-path direct`` (not the paper's): 1 deg steps at 0.5 m/s after the level chain,
    then 0.1 m/s steps up or down. On B2, gear 1.0, 0.5 m/s on 4 deg it ends, polished, at the
    optimum of the paper's path to 1e-6, in fewer iterations."""
    from ocp.continuation import direct_slope_steps

    direct4 = direct_slope_steps(0.5, 4.0)
    assert [s.speed for s in direct4] == [0.5] * 4 and [s.slope_deg for s in direct4] == [1.0, 2.0, 3.0, 4.0]
    assert [s.speed for s in direct_slope_steps(0.25, 2.0)[2:]] == pytest.approx([0.4, 0.3, 0.25])
    assert [s.speed for s in direct_slope_steps(0.7, 1.0)] == pytest.approx([0.5, 0.6, 0.7])
    gear = 1.0
    ocp = LeverOCP(configuration("B2"), shipped_surface("B2"))
    *_, (_, level) = run_chain(ocp, level_steps(0.5), gear)
    ends, its = [], []
    for steps in (slope_steps(0.5, 4.0), direct_slope_steps(0.5, 4.0)):
        sols = [s for _, s in run_chain(ocp, steps, gear, start=level)]
        ends.append(ocp.polish(sols[-1], gear))
        its.append(sum(s.iterations for s in sols))
    _assert_same_optimum(*ends)
    assert its[1] < its[0] / 2


def test_mesh_below_the_minimum_is_rejected():
    p = configuration("B2")
    with pytest.raises(ValueError, match=f"at least {MIN_NODES} collocation points"):
        LeverOCP(p, shipped_surface("B2"), nodes=MIN_NODES - 1)


def test_optional_bounds_narrow_lever_range_speed_and_durations():
    """The parameter set's optional bounds (off by default): the lever range shrinks by the inset
    from the surface grid's ends, the speed bound caps the grid's speed range, and each phase gets
    its own duration bounds in the decision vector."""
    from dataclasses import replace

    from ocp.problem import lever_range, lever_speed_range

    p, ema = configuration("B2"), shipped_surface("B2")  # its grid spans the Eq. 23 interval
    assert lever_range(p, ema) == pytest.approx(fourbar(p).feasible_interval(), abs=1e-12)
    assert lever_speed_range(p, ema) == ema.gamma_dot_range
    b = replace(p.bounds, lever_inset_deg=3.0, lever_speed_max_deg=200.0, propulsion_max=1.5,
                recovery_min=0.2)
    q = replace(p, bounds=b)
    glo, ghi = ema.gamma_range
    assert lever_range(q, ema) == pytest.approx((glo + math.radians(3), ghi - math.radians(3)), abs=1e-12)
    assert lever_speed_range(q, ema) == pytest.approx((-math.radians(200), math.radians(200)), rel=1e-15)
    wide = replace(p, bounds=replace(b, lever_speed_max_deg=400.0))  # beyond the grid: the grid rules
    assert lever_speed_range(wide, ema) == ema.gamma_dot_range
    ocp = LeverOCP(q, ema, nodes=MIN_NODES)
    lo, hi = ocp.bounds(1.0)
    L = ocp.transcription.layout
    assert (L.get(lo, "T1")[0, 0], L.get(hi, "T1")[0, 0]) == (0.1, 1.5)
    assert (L.get(lo, "T2")[0, 0], L.get(hi, "T2")[0, 0]) == (0.2, 3.0)
    assert L.get(hi, "X1")[1].max() == pytest.approx(math.radians(200), rel=1e-15)
    narrow = replace(p, bounds=replace(b, lever_inset_deg=25.0))
    with pytest.raises(ValueError, match="does not cover"):
        lever_range(narrow, ema)


def test_a_polished_case_is_the_same_whichever_path_reached_it():
    """LeverOCP.polish: B2, gear 1.5, 1.0 m/s by the same chain on two round-off-apart paths
    (MUMPS's default pivot order and METIS). At the steps' tol 1e-6 their objectives differ by
    about 1e-4; polished they agree to 1e-6 (the study's criterion), meet POLISH_TOL, and the
    closure of the cycle holds to 1e-9."""
    gear = 1.5
    steps, polished = [], []
    for options in ({}, {"ipopt.mumps_pivot_order": 5}):
        ocp, sol, done = _b2_polished_chain(gear, 1.0, options)
        assert done.success and done.tol == POLISH_TOL and sol.tol == 1e-6
        assert done.iterations > sol.iterations  # the polish's own iterations are counted
        r = to_result(ocp, done, "B2")
        assert abs(r.x[-1] - 1.0 * r.t2) < 1e-9 and abs(r.x_dot[-1] - r.x_dot[0]) < 1e-9  # Eq. 24, engagement
        assert float(r.extra["ipopt_tol"]) == POLISH_TOL
        steps.append(sol)
        polished.append(done)
    assert abs(steps[1].objective / steps[0].objective - 1) > 1e-5  # the paths do differ
    _assert_same_optimum(*polished)
    with pytest.raises(ValueError, match="starts from a Solution"):
        ocp.solve(1.0, 0.0, gear, polish=True)


def test_the_warm_steps_corrector_reaches_the_same_polished_optimum():
    """ocp.problem.WARM_START: the same chain (B2, gear 1.5, to 1.0 m/s) with and without IPOPT's
    affine corrector in the warm steps ends, polished, in the same optimum to 1e-6."""
    polished = [_b2_polished_chain(1.5, 1.0, options)[2] for options in ({}, WITHOUT_CORRECTOR)]
    assert all(s.tol == POLISH_TOL for s in polished)
    _assert_same_optimum(*polished)


def test_the_steps_mumps_options_reach_the_same_polished_optimum():
    """ocp.problem.STEP_MUMPS: B2, gear 1.5 to 0.5 m/s with the steps' MUMPS options and with
    MUMPS's defaults (IPOPT's 7, 7, 77). The steps differ; both polishes, which keep MUMPS's
    defaults, meet POLISH_TOL and agree to 1e-6. (This is one of the 9 cells of the study whose
    polish stops short of POLISH_TOL when it takes STEP_MUMPS too.)"""
    assert set(STEP_MUMPS) == set(MUMPS_DEFAULTS)
    (_, step_a, a), (_, step_b, b) = (_b2_polished_chain(1.5, 0.5, o) for o in ({}, MUMPS_DEFAULTS))
    assert abs(step_b.objective / step_a.objective - 1) > 1e-7  # the paths do differ
    assert a.tol == b.tol == POLISH_TOL
    _assert_same_optimum(a, b)


def test_a_polish_that_does_not_converge_keeps_the_step(solved):
    """A polish stopped by IPOPT's iteration cap returns the step's own point at TOL, with the
    polish's iteration counted: nothing unconverged is passed off as polished."""
    ocp, sol, _ = solved
    capped = LeverOCP(ocp.params, ocp.ema, nodes=ocp.nodes, ipopt_options={"ipopt.max_iter": 1})
    kept = capped.polish(sol, GEAR)
    assert kept.tol == TOL and kept.success and kept.status == sol.status
    np.testing.assert_array_equal(kept.w, sol.w)
    assert kept.objective == sol.objective and kept.iterations == sol.iterations + 1


def test_a_polish_stopped_at_the_acceptable_level_keeps_the_step(solved):
    """IPOPT reports success for Solved_To_Acceptable_Level (here forced: acceptable_tol 1e-3
    after one iterate), which has not met POLISH_TOL: the step's point is kept at TOL."""
    ocp, sol, _ = solved
    loose = LeverOCP(ocp.params, ocp.ema, nodes=ocp.nodes,
                     ipopt_options={"ipopt.acceptable_iter": 1, "ipopt.acceptable_tol": 1e-3})
    stopped = loose.solve(sol.speed, sol.slope_deg, GEAR, sol, polish=True)
    assert stopped.success and stopped.status == "Solved_To_Acceptable_Level"
    kept = loose.polish(sol, GEAR)
    assert kept.tol == TOL and kept.status == sol.status
    np.testing.assert_array_equal(kept.w, sol.w)
    assert kept.iterations == sol.iterations + stopped.iterations


def test_a_time_scaled_start_keeps_the_cycle_and_meets_the_new_mean_speed(solved):
    """ocp.continuation.time_scaled: the solved 0.5 m/s cycle run twice as fast. Every constraint
    that is not a collocation defect (Eqs. 16-22, 24, the engagement) holds as well at 1.0 m/s as
    the solution does at 0.5 m/s; the defects do not (the accelerations are not scaled); the
    positions and excitations are the solution's; the duration bounds' multipliers are dropped."""
    from ocp.continuation import time_scaled

    ocp, sol, _ = solved
    fast = time_scaled(ocp, sol, 2.0 * sol.speed)
    tr, L = ocp.transcription, ocp.transcription.layout
    assert fast.T1 == pytest.approx(sol.T1 / 2, rel=1e-15) and fast.T2 == pytest.approx(sol.T2 / 2, rel=1e-15)
    assert L.get(fast.w, "T1")[0, 0] == fast.T1 and fast.speed == 2.0 * sol.speed
    for name, moving in (("X1", [1]), ("X2", [1, 3]), ("Xm1", [1]), ("Xm2", [1, 3])):
        a, b = L.get(sol.w, name), L.get(fast.w, name)
        still = [r for r in range(a.shape[0]) if r not in moving]
        np.testing.assert_array_equal(b[still], a[still])
        np.testing.assert_allclose(b[moving], 2.0 * a[moving], rtol=1e-15)
    for name in ("U1", "U2", "gear"):
        np.testing.assert_array_equal(L.get(fast.w, name), L.get(sol.w, name))
    assert fast.lam_x[L.start("T1")] == 0.0 and fast.lam_x[L.start("T2")] == 0.0
    g = ca.Function("g", [tr.nlp["x"], tr.nlp["p"]], [tr.nlp["g"]])
    before = np.asarray(g(sol.w, [sol.speed, 0.0])).ravel()
    after = np.asarray(g(fast.w, [fast.speed, 0.0])).ravel()
    C = tr.constraints
    for name in ("chair_travel_t1", "chair_speed_t1", "lever_t1", "activation_t1", "lever_periodic",
                 "activation_periodic", "engagement", "mean_speed"):
        assert np.abs(C.get(after, name)).max() <= 2.0 * np.abs(C.get(before, name)).max() + 1e-12, name
    behind = C.get(before, "lever_behind_wheel").max()
    assert C.get(after, "lever_behind_wheel").max() <= 2.0 * max(behind, 0.0) + 1e-12  # Eq. 16
    defect = np.abs(C.get(before, "defects_propulsion")).max()
    assert np.abs(C.get(after, "defects_propulsion")).max() > 1e3 * defect


def test_the_time_scaled_start_reaches_the_same_polished_optimum():
    """B2, gear 1.75 (its 0.1 -> 0.2 m/s step, where the start is time-scaled, took 51 iterations
    unscaled on the AMD EPYC, 19 scaled): the chain to 0.5 m/s with and without the scaled start
    ends, polished, in the same optimum to 1e-6."""
    p, ema, gear = configuration("B2"), shipped_surface("B2"), 1.75
    ocp = LeverOCP(p, ema)
    plain, plain_path = None, []
    for step in level_steps(0.5):
        plain = ocp.solve(step.speed, 0.0, gear, plain)
        assert plain.success, step
        plain_path.append(plain)
    scaled_path = [sol for _, sol in run_chain(ocp, level_steps(0.5), gear)]
    scaled = scaled_path[-1]
    assert np.abs(scaled_path[1].w - plain_path[1].w).max() > 1e-6  # the 0.2 m/s steps' paths differ
    a, b = ocp.polish(plain, gear), ocp.polish(scaled, gear)
    assert a.tol == b.tol == POLISH_TOL
    _assert_same_optimum(a, b)


def test_the_heuristics_for_infeasible_problems_keep_the_verdict():
    """ocp.problem.WARM_START's expect_infeasible_problem: from the same converged 0.9 m/s step of
    B2's i_r 0.5 chain, the 1.0 m/s step (the study's NA) is declared infeasible with and without
    the heuristics. (The 0.9 m/s step itself, near that limit, reaches another local optimum
    without them: J 0.06205 against 0.06166, T1 on its 0.1 s bound in both; not a study case.)"""
    p, ema, gear = configuration("B2"), shipped_surface("B2"), 0.5
    ocp = LeverOCP(p, ema)
    *_, (_, at_09) = run_chain(ocp, level_steps(0.9), gear)
    without = LeverOCP(p, ema, ipopt_options={"ipopt.expect_infeasible_problem": "no"})
    for solver in (ocp, without):
        verdict = solver.solve(1.0, 0.0, gear, at_09)
        assert not verdict.success and verdict.status == "Infeasible_Problem_Detected"
