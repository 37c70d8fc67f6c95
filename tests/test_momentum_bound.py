"""The mean-speed bound from the chair's momentum balance (ocp.momentum_bound): the identity it
rests on holds on solved cycles, the maximization is exact, and on the committed study it never
contradicts IPOPT: every converged case lies below its bound, every case it decides is NA."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from exuchair.ema import shipped_surface
from exuchair.params import configuration
from exuchair.result import Result
from ocp.momentum_bound import (
    MARGIN,
    STATUS,
    _best_recovery,
    exceeds,
    identity_residual,
    mean_speed_bound,
    momentum_terms,
)
from ocp.study.decided import decided_cases
from ocp.study.grid import Case, Condition, spec_grid

ROOT = Path(__file__).resolve().parents[1]
SOLVED = sorted((ROOT / "results" / "validation" / "cases").glob("*.npz")) + [ROOT / "results" / "ocp" /
                                                                             "result_B2_1.75_1.0.npz"]


@pytest.mark.parametrize("path", SOLVED, ids=lambda p: p.stem)
def test_identity_holds_on_solved_cycles(path):
    """v t2 = c (g1 - g0) + T2 (p1 + p2) / (2 M_xx) + dPhi / M_xx on OCP solutions (level, slope,
    three meshes): the collocated dynamics keep the momentum balance (measured: <= 5e-7 with 51
    or more points per phase, 7e-6 with 25)."""
    r = Result.load(path)
    terms = momentum_terms(r.params, r.ema, r.slope_deg, points=801)
    res = identity_residual(r.gamma, r.gamma_dot, r.x_dot, r.phase, r.t1, r.t2, r.speed, r.gear, terms)
    assert res < (1e-4 if "n25" in path.stem else 1e-5), res
    assert r.speed < mean_speed_bound(terms, r.gear)  # a solved cycle lies below the bound


def test_recovery_maximum_is_exact():
    """The candidates (interval ends, stationary points) give the maximum over T2 that a dense
    scan finds, for rising, falling and interior-maximum cases and either sign of F."""
    rng = np.random.default_rng(3)
    B, A, T1 = rng.uniform(-0.05, 0.2, 300), rng.uniform(0.0, 2.0, 300), rng.uniform(0.1, 1.0, 300)
    t = np.linspace(0.1, 3.0, 20001)
    for f in (0.12, 0.0, -0.05):
        exact = _best_recovery(B, A, T1, f, (0.1, 3.0))
        scan = np.max((B[:, None] + A[:, None] * t - f * t * t) / (T1[:, None] + t), axis=1)
        assert np.all(exact >= scan - 1e-12) and np.max(exact - scan) < 1e-7


def test_bound_rises_with_gear_falls_with_slope_and_converges_on_the_grid():
    p, ema = configuration("B2"), shipped_surface("B2")
    level, uphill = momentum_terms(p, ema), momentum_terms(p, ema, 4.0)
    assert uphill.force > level.force > 0  # rolling resistance + the weight's slope component
    gears = (0.5, 0.75, 1.0, 1.5, 2.25)
    b = [mean_speed_bound(level, g) for g in gears]
    assert all(x < y for x, y in zip(b, b[1:], strict=False))
    assert all(mean_speed_bound(uphill, g) < x for g, x in zip(gears, b, strict=True))
    fine = momentum_terms(p, ema, points=801)
    assert abs(mean_speed_bound(fine, 0.75) / b[1] - 1.0) < 1e-4
    # above the coupled lever speed's chair speed: the arms' momentum moves the chair in recovery
    assert b[1] > 0.75 * p.chair.wheel_radius * ema.gamma_dot_range[1]
    # without rolling resistance nothing slows the chair down: a higher bound
    free = momentum_terms(replace(p, chair=replace(p.chair, rolling_resistance=0.0)), ema)
    assert mean_speed_bound(free, 0.75) > b[1]


def test_bound_takes_the_ocps_own_limits():
    """Per-phase durations (Bounds.durations) and the lever-speed bound (lever_speed_range) are the
    OCP's: a shorter allowed stroke can only raise the bound, a lower lever-speed cap or a shorter
    recovery only lower it (the paper preset's propulsion_min 0.02 s once went unseen)."""
    p, ema = configuration("B2"), shipped_surface("B2")
    base = mean_speed_bound(momentum_terms(p, ema), 0.5)

    def bound(**changes) -> float:
        terms = momentum_terms(replace(p, bounds=replace(p.bounds, **changes)), ema)
        return mean_speed_bound(terms, 0.5)

    assert bound(propulsion_min=0.02) > 1.01 * base
    assert bound(recovery_max=0.15) < 0.99 * base
    assert bound(lever_speed_max_deg=200.0) < 0.9 * base
    terms = momentum_terms(replace(p, bounds=replace(p.bounds, propulsion_min=0.02, recovery_max=1.5)), ema)
    assert terms.propulsion == (0.02, p.bounds.phase_max) and terms.recovery == (p.bounds.phase_min, 1.5)


def test_reason_only_beyond_the_margin():
    terms = momentum_terms(configuration("A0"), shipped_surface("A0"))
    bound = mean_speed_bound(terms, 0.5)
    assert exceeds(terms, 0.5, bound * (1 + MARGIN) * 0.999) is None
    reason = exceeds(terms, 0.5, 1.0)
    assert reason is not None and f"{bound:.3f} m/s" in reason and "i_r = 0.5" in reason


def _committed() -> tuple[dict[Case, dict], dict]:
    index = json.loads((ROOT / "results" / "study" / "index.json").read_text())
    rows = {Case(r["config"], float(r["gear"]), Condition(float(r["speed"]), float(r["slope_deg"]))): r
            for r in index["cases"]}
    return rows, index["grid"]["keys"]


def test_committed_study_agrees_with_the_rule_on_every_case():
    """No converged case of results/study is one the rule would decide; every decided case is
    NA there (IPOPT's verdict, or the rule's own status in a study run with it)."""
    rows, keys = _committed()
    grid = spec_grid()
    assert keys == {n: s.key for n, s in grid.specs.items()}, "results/study is stale: regenerate it"
    decided = decided_cases(grid, rows)
    assert decided, "the rule decides nothing on the SPEC grid"
    for case, row in rows.items():
        if case in decided:
            assert not row["converged"], (case, decided[case])
        elif row["status"] == STATUS:
            pytest.fail(f"{case} stored as {STATUS} but the rule does not decide it")
