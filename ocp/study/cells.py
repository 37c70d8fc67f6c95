"""Reading a study's table cells: the tabulated quantities, one cell's value and text (or NA
with the solver status), the gear of a row's lowest objective. Shared by the tables, the
comparison with the paper and the findings.
"""

from __future__ import annotations

from collections.abc import Callable

from ocp.iteration_callback import CYCLE_STATUS
from ocp.momentum_bound import STATUS as MOMENTUM_STATUS
from ocp.study.grid import Case, Condition, Grid
from ocp.study.store import Entries

NA_LEGEND = ("NA: not converged (IPOPT status, step where the continuation chain broke); "
             f"NA ({MOMENTUM_STATUS}): decided before IPOPT, the speed is above the highest mean "
             "speed the chair's momentum balance allows for this gear with the lever inside the EMA "
             "grid's speed range (ocp/momentum_bound.py; bound and reason in the case's failure record); "
             f"NA ({CYCLE_STATUS}): IPOPT stopped because its iterates cycle, a solve that would end "
             "only at its iteration limit (ocp/iteration_callback.py).")
QUANTITIES: dict[str, tuple[str, Callable, str]] = {
    "objective": ("objective J (Eq. 14)", lambda e: e.objective, "{:.5f}"),
    "duty_cycle": ("duty cycle t1/t2", lambda e: e.duty_cycle, "{:.3f}"),
}


def cell(entries: Entries, case: Case, quantity: str) -> tuple[float | None, str]:
    """(value, text) of one table cell: a number, or NA with the solver status."""
    e = entries.get(case)
    if e is None:
        return None, "missing"
    if not e.ok:
        at = f" at {e.failed_at}" if e.failed_at else ""
        return None, f"NA ({e.status}{at})"
    value = QUANTITIES[quantity][1](e)
    return value, QUANTITIES[quantity][2].format(value)


def best_gear(entries: Entries, grid: Grid, config: str,
              cond: Condition) -> tuple[float | None, float | None]:
    """Gear ratio of the lowest objective over the grid's gears, and that objective."""
    vals = [(cell(entries, Case(config, g, cond), "objective")[0], g) for g in grid.gears]
    vals = [(v, g) for v, g in vals if v is not None]
    if not vals:
        return None, None
    v, g = min(vals)
    return g, v


def fmt(v: float | None, f: str = "{:.5f}") -> str:
    """A number in format ``f``, or NA."""
    return "NA" if v is None else f.format(v)
