"""The committed study's numbers are reproduced: chains of results/study solved again here give
every converged cell to 1e-6 relative and the same NA cases.

Each stored case is its chain's last step polished to tol 1e-11 (``LeverOCP.polish``): at the
steps' tol 1e-6 a change of the arithmetic anywhere on the path, even one of round-off size,
moves cells by up to 1e-3, polished by at most 1.5e-7 (measured over the study); a chain can
still fall into another local optimum, which this test would see. The default run solves two
chains of B2; ``-m slow`` B2 and C2 at every gear.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from exuchair.result import Result
from ocp.continuation import ContinuationError, level_steps, run_chain
from ocp.problem import LeverOCP
from ocp.study.decided import decided_cases
from ocp.study.grid import Case, Condition, spec_grid
from ocp.study.paper import PAPER_GEARS

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "results" / "study"
SPEED = 1.0
RTOL = 1e-6


@pytest.fixture(scope="module")
def reproduce():
    """check(config, gear): solve the level chain to 1.0 m/s and compare with results/study."""
    grid, ocps = spec_grid(configs=["B2", "C2"]), {}

    def check(config: str, gear: float) -> None:
        spec = grid.specs[config]
        case = Case(config, gear, Condition(SPEED, 0.0))
        stored = case.path(STUDY)
        assert stored.is_file() or case.path(STUDY, failed=True).is_file(), f"{case} is not in results/study"
        if case in decided_cases(grid, [case]):
            assert not stored.is_file(), f"{case}: converged in results/study, decided NA by the rule"
            return
        if config not in ocps:
            ocps[config] = LeverOCP(spec.params(), spec.surface(), spec.nodes)
        try:
            *_, (_, last) = run_chain(ocps[config], level_steps(SPEED), gear)
            sol = ocps[config].polish(last, gear)
        except ContinuationError as exc:
            assert not stored.is_file(), f"{case}: converged in results/study, here {exc}"
            return
        assert stored.is_file(), f"{case}: NA in results/study, converged here"
        ref = Result.load(stored)
        assert str(ref.extra["study_key"]) == spec.key, "results/study is stale: regenerate it"
        for name, got, want in (("objective", sol.objective, ref.objective), ("t1", sol.T1, ref.t1),
                                ("t2", sol.T1 + sol.T2, ref.t2)):
            assert abs(got / want - 1.0) <= RTOL, f"{case} {name}: {got!r} vs committed {want!r}"

    return check


@pytest.mark.parametrize("gear", [1.0, 1.75])
def test_b2_reproduces_the_committed_cells(reproduce, gear):
    reproduce("B2", gear)


@pytest.mark.slow
@pytest.mark.parametrize("config", ["B2", "C2"])
@pytest.mark.parametrize("gear", PAPER_GEARS)
def test_b2_c2_at_every_gear_reproduce_the_committed_cells(reproduce, config, gear):
    reproduce(config, gear)
