"""Storage of a study directory: one file per case, written atomically, and the index.

``cases/<config>/<case>.npz`` is the SPEC result file of a converged case (with the study key of
its configuration in ``study_key``), ``<case>.failed.json`` the IPOPT status of the step that
broke its chain (or, for a case decided before IPOPT, its status and ``reason``); ``index.json``
/ ``index.csv`` list them (``scan`` reads them back, tested to give the same index). A file counts
only if it validates and carries the key of the same configuration (parameters + EMA surface +
mesh).
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from exuchair.cli import UsageError
from exuchair.fileio import FileFormatError, atomic_write_text
from exuchair.result import Result
from ocp.study.grid import Case, Condition, ConfigSpec, Grid


@dataclass
class Record:
    """Outcome of one case: a Result, or the status of the step that broke its chain."""

    case: Case
    result: Result | None = None
    status: str = ""
    failed_at: tuple[float, float] | None = None  # (speed m/s, slope deg) of the failed step
    iterations: int = 0
    reason: str = ""  # why the case was decided NA before IPOPT (ocp.study.decided), else ""


def _jsonable(o: Any) -> Any:
    return float(o) if isinstance(o, np.floating) else o


def store(out: Path, rec: Record, key: str) -> None:
    """Write one case atomically: the result file, or the failure record (never both)."""
    rec.case.path(out).parent.mkdir(parents=True, exist_ok=True)  # cases/<config>/ of the study folder
    if rec.result is not None:
        rec.result.save(rec.case.path(out))
        rec.case.path(out, failed=True).unlink(missing_ok=True)
    else:
        info = {"config": rec.case.config, "gear": rec.case.gear, "speed": rec.case.cond.speed,
                "slope_deg": rec.case.cond.slope_deg, "status": rec.status, "study_key": key,
                "failed_at_speed": rec.failed_at[0] if rec.failed_at else None,
                "failed_at_slope_deg": rec.failed_at[1] if rec.failed_at else None,
                "iterations": rec.iterations}
        if rec.reason:
            info["reason"] = rec.reason
        text = json.dumps(info, indent=1, default=_jsonable) + "\n"
        atomic_write_text(rec.case.path(out, failed=True), text)


@dataclass
class Entry:
    """One row of the index: what the tables need of a case."""

    case: Case
    ok: bool
    status: str
    objective: float = math.nan
    t1: float = math.nan
    t2: float = math.nan
    iterations: int = 0
    solve_time_s: float = math.nan
    failed_at: str = ""

    @property
    def duty_cycle(self) -> float:
        return self.t1 / self.t2  # Tables 6-9: t1 / t2

    @property
    def cadence(self) -> float:
        return 1.0 / self.t2  # Fig. 8: cycles per second


Entries = dict[Case, Entry]  # the index of a study: what tables and figures read


def _close(a: float, b: float) -> bool:
    return abs(a - b) < 1e-9


def load_case(out: Path, case: Case, key: str) -> Entry | None:
    """The stored outcome of a case if a file validates and belongs to this configuration, else None."""
    path = case.path(out)
    if path.is_file():
        try:
            r = Result.load(path)
            ok = (str(r.extra.get("study_key", "")) == key and r.config == case.config
                  and _close(r.gear, case.gear) and _close(r.speed, case.cond.speed)
                  and _close(r.slope_deg, case.cond.slope_deg))
        except FileFormatError:
            ok = False
        if ok:
            return Entry(case, True, r.status, r.objective, r.t1, r.t2, r.iterations, r.solve_time_s)
    path = case.path(out, failed=True)
    if path.is_file():
        try:
            d = json.loads(path.read_text())
            if d.get("study_key") == key and isinstance(d.get("status"), str):
                at = ""
                if d.get("failed_at_speed") is not None:
                    at = f"{d['failed_at_speed']:g} m/s, {d['failed_at_slope_deg']:g} deg"
                return Entry(case, False, d["status"], iterations=int(d.get("iterations", 0)), failed_at=at)
        except (OSError, ValueError, TypeError, KeyError):
            pass
    return None


def entry_of(rec: Record) -> Entry:
    """The index row of a case just solved (or failed)."""
    if rec.result is not None:
        r = rec.result
        return Entry(rec.case, True, r.status, r.objective, r.t1, r.t2, r.iterations, r.solve_time_s)
    at = f"{rec.failed_at[0]:g} m/s, {rec.failed_at[1]:g} deg" if rec.failed_at else ""
    return Entry(rec.case, False, rec.status, iterations=rec.iterations, failed_at=at)


def write_index(out: Path, grid: Grid, entries: Entries, meta: dict) -> None:
    """index.json (with run metadata) and index.csv, atomically, from the stored cases."""
    rows = []
    for case in grid.cases():
        e = entries.get(case)
        if e is None:
            continue
        rows.append({"config": case.config, "gear": case.gear, "speed": case.cond.speed,
                     "slope_deg": case.cond.slope_deg, "converged": e.ok, "status": e.status,
                     "objective": e.objective if e.ok else None,
                     "duty_cycle": e.duty_cycle if e.ok else None, "cadence": e.cadence if e.ok else None,
                     "t1": e.t1 if e.ok else None, "t2": e.t2 if e.ok else None,
                     "iterations": e.iterations, "failed_at": e.failed_at,
                     "file": str(case.path(out, failed=not e.ok).relative_to(out))})
    doc = {"grid": {"configurations": list(grid.specs), "gears": list(grid.gears),
                    "conditions": [[c.speed, c.slope_deg] for c in grid.conditions],
                    "isometric": grid.isometric,
                    **({"slope_path": grid.slope_path} if grid.slope_path != "paper" else {}),
                    "keys": {n: s.key for n, s in grid.specs.items()}},
           "run": meta, "cases": rows}
    atomic_write_text(out / "index.json", json.dumps(doc, indent=1) + "\n")
    buf = io.StringIO()
    if rows:
        w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    atomic_write_text(out / "index.csv", buf.getvalue())


def load_grid_from_index(out: Path) -> Grid:
    """The grid a stored study was run with (names, gears, conditions, keys), from its index.json."""
    try:
        g = json.loads((Path(out) / "index.json").read_text())["grid"]
        specs = {n: ConfigSpec(n, "", {}, None, g["keys"][n]) for n in g["configurations"]}
        conds = tuple(Condition(float(v), float(s)) for v, s in g["conditions"])
        return Grid(specs, tuple(float(x) for x in g["gears"]), conds, bool(g.get("isometric", False)),
                    str(g.get("slope_path", "paper")))
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise UsageError(f"{out}: no readable study index.json ({exc})") from None


def scan(out: Path, grid: Grid) -> Entries:
    """Every finished case of the grid found in ``out`` (validated; anything else is ignored)."""
    found = {}
    for case in grid.cases():
        e = load_case(out, case, grid.specs[case.config].key)
        if e is not None:
            found[case] = e
    return found


def load_result(out: Path, grid: Grid, config: str, gear: float, speed: float,
                slope: float = 0.0) -> Result | None:
    """The stored Result of one case of the grid, or None (not in the grid, not converged)."""
    if config not in grid.specs or not any(abs(g - gear) < 1e-9 for g in grid.gears):
        return None
    path = Case(config, gear, Condition(speed, slope)).path(out)
    return Result.load(path) if path.is_file() else None
