"""Cases of a study whose NA the physics decides before any solve (``ocp.momentum_bound``).

A case is decided when its mean speed exceeds the highest one the chair's momentum balance
allows for its gear (by more than the bound's margin); it is stored as NA with status
``Exceeds_Momentum_Bound`` and the bound in its failure record, and its continuation chain is
not solved up to it. Every other case goes to IPOPT as before, with the same warm starts, so
no converged number changes. ``benchmarks/momentum_bound_check.py`` compares the decision with
IPOPT's verdict on every case of a stored study.
"""

from __future__ import annotations

from collections.abc import Iterable

from ocp.momentum_bound import MomentumTerms, exceeds, mean_speed_bound, momentum_terms
from ocp.study.grid import Case, Grid


def decided_cases(grid: Grid, cases: Iterable[Case]) -> dict[Case, str]:
    """The cases among ``cases`` that no cycle can reach, each with its one-line reason."""
    terms: dict[tuple[str, float], MomentumTerms] = {}
    bounds: dict[tuple[str, float, float], float] = {}
    out = {}
    for case in cases:
        key = (case.config, case.cond.slope_deg)
        if key not in terms:
            spec = grid.specs[case.config]
            terms[key] = momentum_terms(spec.params(), spec.surface(), case.cond.slope_deg)
        if key + (case.gear,) not in bounds:
            bounds[key + (case.gear,)] = mean_speed_bound(terms[key], case.gear)
        reason = exceeds(terms[key], case.gear, case.cond.speed, bounds[key + (case.gear,)])
        if reason is not None:
            out[case] = reason
    return out
