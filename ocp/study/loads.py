"""``python -m ocp.study.loads``: shoulder loads of every converged case of a design study (issue 14).

Example: ``python -m ocp.study.loads`` reads the committed study ``results/study`` and writes
``results/loads`` (tables in the layout of the paper's Tables 2-9, a Fig. 4-style chart, the
README with the answers; ocp.study.loads_report). Each converged case is replayed in Exudyn (one
cycle) and its loads formed (exuchair.shoulder_loads); the cases of one configuration run in one
worker process, which evaluates DAS3 for that configuration once (exuchair.das3_arm, cached on
disk). A study whose surfaces are not built from DAS3 is refused with one line (status 2).
"""

from __future__ import annotations

import os
import platform
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from exuchair.child_process import close_pool, worker_pool
from exuchair.cli import Parser, UsageError, run
from exuchair.fileio import check_output_dir
from exuchair.replay import replay
from exuchair.result import Result
from exuchair.shoulder_loads import LoadsError, check_source, shoulder_loads, summary
from ocp.study.grid import Case, Grid
from ocp.study.loads_report import CaseLoads, write_loads_report
from ocp.study.store import Entries, load_grid_from_index, scan

PROG = "python -m ocp.study.loads"
DEFAULT_STUDY = Path("results/study")
DEFAULT_OUT = Path("results/loads")
MAX_WORKERS = 64


def _config_loads(cases: list[Case], paths: list[str]) -> list[CaseLoads]:
    """Worker: replay and loads of one configuration's cases (in order)."""
    out = []
    for case, path in zip(cases, paths, strict=True):
        try:
            r = Result.load(path)
            s = summary(shoulder_loads(r, replay(r)))
            s["objective"] = r.objective
            out.append(CaseLoads(case, s))
        except (LoadsError, RuntimeError) as exc:  # a replay or a DAS3 evaluation that failed
            out.append(CaseLoads(case, None, str(exc).splitlines()[0]))
    return out


def _check_surfaces(study: Path, grid: Grid, entries: Entries) -> None:
    """UsageError unless the first converged case of every configuration has a DAS3 surface."""
    for config in grid.specs:
        case = next((c for c, e in entries.items() if c.config == config and e.ok), None)
        if case is None:
            continue
        try:
            check_source(Result.load(case.path(study)).ema)
        except LoadsError as exc:
            raise UsageError(f"study {study}, {config}: {exc}") from None


def run_loads(study: Path, grid: Grid, entries: Entries, workers: int = 1, log=print) -> list[CaseLoads]:
    """Loads of every converged case, one task per configuration on ``workers`` processes."""
    jobs = {c: sorted((case for case, e in entries.items() if case.config == c and e.ok),
                      key=lambda k: (k.gear, k.cond.speed, k.cond.slope_deg)) for c in grid.specs}
    jobs = {c: v for c, v in jobs.items() if v}
    args = {c: (v, [str(case.path(study)) for case in v]) for c, v in jobs.items()}
    results: list[CaseLoads] = []
    if workers == 1:
        for c, (cases, paths) in args.items():
            results += _config_loads(cases, paths)
            log(f"  {c}: {len(cases)} cases")
        return results
    pool = worker_pool(workers)
    try:
        futures = {c: pool.submit(_config_loads, *a) for c, a in args.items()}
        for c, f in futures.items():
            results += f.result()
            log(f"  {c}: {len(args[c][0])} cases")
    except BaseException:  # Ctrl-C or a failed worker: end the running tasks too
        close_pool(pool, terminate=True)
        raise
    close_pool(pool)
    return results


def parser() -> Parser:
    """Command-line interface."""
    ap = Parser(prog=PROG, description="Shoulder loads (DAS3 muscle forces, GH contact force) of every "
                "converged case of a design study: tables, a Fig. 4-style chart and README.md.")
    ap.add_argument("--study", default=str(DEFAULT_STUDY), help=f"study directory (default {DEFAULT_STUDY})")
    ap.add_argument("--out", default=str(DEFAULT_OUT),
                    help=f"output folder (default {DEFAULT_OUT}; created if missing)")
    ap.add_argument("--workers", type=int, default=min(os.cpu_count() or 1, 2),
                    help="worker processes, one configuration each (default: min(CPUs, 2))")
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status (2 on bad input)."""
    args = parser().parse_args(argv)
    if not 1 <= args.workers <= MAX_WORKERS:
        raise UsageError(f"--workers must be 1..{MAX_WORKERS}, got {args.workers}")
    study, out = Path(args.study), check_output_dir(args.out, "--out")
    grid = load_grid_from_index(study)
    entries = scan(study, grid)
    if not any(e.ok for e in entries.values()):
        raise UsageError(f"study {study}: no converged case")
    _check_surfaces(study, grid, entries)
    load0 = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    start = time.perf_counter()
    results = run_loads(study, grid, entries, args.workers, log=lambda m: print(m, file=sys.stderr))
    meta = {"wall_time_s": time.perf_counter() - start, "workers": args.workers, "load_average_start": load0,
            "cpus": os.cpu_count(), "machine": platform.machine(), "study": str(study)}
    for line in write_loads_report(out, study, grid, entries, results, meta):
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(run(main, prog=PROG))
