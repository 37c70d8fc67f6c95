"""The iteration callback's cycle rule (ocp.iteration_callback): what it stops and what it leaves.

On synthetic iterates the rule counts exactly; on the real OCP it stops the one solve of the
default study that cycled (C3, i_r 0.5, 1.0 m/s) long before IPOPT's limit, and, with the rule
off, IPOPT makes no progress in the iterations the rule saves (``-m slow``).

Whether that solve cycles depends on round-off and on the warm starts. The tests solve it as the
study did before its warm steps took IPOPT's affine corrector and its heuristics for infeasible
problems (ocp.problem.WARM_START) and its steps MUMPS's non-default options (STEP_MUMPS), every
step started from the previous solution itself (no time-scaled start,
ocp.continuation.warm_start): then on the Intel Xeon it cycles (stopped after 367
iterations); on an AMD EPYC IPOPT declares it locally infeasible itself, after 270 (with the
corrector there: after 253; with the EMA spline by cell polynomials, a round-off change, after
690). Either way the case fails well before IPOPT's limit of 3000 iterations.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from conftest import BEFORE_THE_CORRECTOR

import ocp.iteration_callback as ic
from exuchair import interrupt
from ocp.continuation import level_steps
from ocp.iteration_callback import CYCLE_REPEATS, CYCLE_STATUS, CYCLE_TOL, CYCLE_WINDOW, IterationWatch
from ocp.problem import LeverOCP, Solution
from ocp.study.grid import spec_grid

N = 7


def _feed(watch: IterationWatch, iterates) -> list[int]:
    """The callback's answers to a sequence of iterates x with f = |x|^2 (the other inputs empty,
    as CasADi passes them)."""
    empty = [ca.DM(0, 0)] * (ca.nlpsol_n_out() - 2)
    return [int(watch.eval([ca.DM(x), ca.DM(float(x @ x))] + empty)[0]) for x in iterates]


def test_a_cycle_stops_after_the_set_number_of_repeats_and_a_reset_forgets_it():
    rng = np.random.default_rng(0)
    period = rng.normal(size=(3, N))
    noise = 0.1 * CYCLE_TOL
    iterates = [period[k % 3] + noise * rng.uniform(-1, 1, N) for k in range(3 + CYCLE_REPEATS + 5)]
    watch = IterationWatch(N)
    answers = _feed(watch, iterates)
    first = answers.index(1)
    # 3 new iterates; the next 3 repeat f and are kept; then CYCLE_REPEATS repeats of x and f
    assert first == 6 + CYCLE_REPEATS - 1 and watch.cycled
    watch.reset()
    assert not watch.cycled and _feed(watch, iterates[:first]) == [0] * first
    assert _feed(watch, iterates[first:first + 1]) == [1]


def test_progress_or_a_period_longer_than_the_window_never_stops():
    rng = np.random.default_rng(1)
    x = rng.normal(size=N)
    slow = [x + 10 * CYCLE_TOL * k for k in range(200)]  # moves by more than the tolerance each step
    assert _feed(IterationWatch(N), slow) == [0] * 200
    long_period = rng.normal(size=(CYCLE_WINDOW + 1, N))
    assert _feed(IterationWatch(N), [long_period[k % (CYCLE_WINDOW + 1)] for k in range(200)]) == [0] * 200
    stalls = [x if k % 20 else x + 1.0 for k in range(200)]  # 19 repeats in a row, then a move
    assert CYCLE_REPEATS > 19 and _feed(IterationWatch(N), stalls) == [0] * 200
    turn = [np.concatenate([[np.cos(1e-3 * k), np.sin(1e-3 * k)], x[2:]]) for k in range(200)]
    assert _feed(IterationWatch(N), turn) == [0] * 200  # f stays (|x| fixed) but x moves


def test_ctrl_c_stops_at_once(monkeypatch):
    monkeypatch.setattr(interrupt, "requested", lambda: True)
    assert _feed(IterationWatch(N), [np.zeros(N)]) == [1]


def _c3_at_gear_half() -> tuple[LeverOCP, Solution]:
    """C3's OCP with the warm steps as before the corrector and its converged i_r 0.5 chain up to
    0.9 m/s (the step before the cycling one)."""
    spec = spec_grid(configs=["C3"]).specs["C3"]
    ocp = LeverOCP(spec.params(), spec.surface(), spec.nodes, ipopt_options=BEFORE_THE_CORRECTOR)
    sol = None
    for step in level_steps(0.9):
        sol = ocp.solve(step.speed, 0.0, 0.5, sol)
        assert sol.success, step
    return ocp, sol


def test_the_cycling_solve_of_the_study_stops_early():
    ocp, before = _c3_at_gear_half()
    sol = ocp.solve(1.0, 0.0, 0.5, before)
    assert not sol.success and sol.status in (CYCLE_STATUS, "Infeasible_Problem_Detected")  # module doc
    assert sol.iterations < 1000  # cycling, IPOPT alone runs to its limit of 3000 (module doc)
    assert sol.status != CYCLE_STATUS or sol.iterations > CYCLE_REPEATS


@pytest.mark.slow
def test_without_the_rule_ipopt_makes_no_progress_in_the_saved_iterations(monkeypatch):
    ocp, before = _c3_at_gear_half()
    stopped = ocp.solve(1.0, 0.0, 0.5, before)
    if stopped.status != CYCLE_STATUS:
        pytest.skip(f"this machine's round-off: the solve does not cycle ({stopped.status}; module doc)")
    monkeypatch.setattr(ic, "CYCLE_REPEATS", 10**9)
    limit = {"ipopt.max_iter": stopped.iterations + 500}
    free = LeverOCP(ocp.params, ocp.ema, ocp.nodes, ipopt_options={**BEFORE_THE_CORRECTOR, **limit})
    go_on = free.solve(1.0, 0.0, 0.5, before)
    assert go_on.status == "Maximum_Iterations_Exceeded"
    assert abs(go_on.objective - stopped.objective) < 1e-9 * abs(stopped.objective)
    assert np.max(np.abs(go_on.w - stopped.w)) < 1e-5  # still on the cycle (amplitude 5e-7 measured)
