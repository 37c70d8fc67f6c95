"""``python -m ocp.study``: run the paper's design study and write its tables and figures.

Example: ``python -m ocp.study --workers 2`` (the SPEC grid into ``results/study``), or
``python -m ocp.study --grid my_grid.toml --out my_study`` (grid keys: ``ocp.study.grid.load_grid``).
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from exuchair import size_limits
from exuchair.cli import Parser, UsageError, run
from exuchair.fileio import check_output_dir, folder_lock
from exuchair.presets import PRESETS
from exuchair.size_limits import OCP_NODES, WORKER_PROCESSES
from ocp.continuation import SLOPE_PATHS
from ocp.study.grid import load_grid, spec_grid
from ocp.study.run import CACHE_SIZE, DaskBackend, LocalBackend, run_study

DEFAULT_OUT = Path("results/study")
MAX_ITER = 100_000  # IPOPT iterations per step: a cap, not memory (IPOPT keeps no history)


def parser() -> Parser:
    """Command-line interface of ``ocp.study``."""
    ap = Parser(prog="python -m ocp.study",
                description="Run the paper's design study (Sec. 2.4; Tables 2-9, Figs. 3-8) by continuation "
                "chains in parallel, resumably, and write its tables and figures.",
                epilog="Grid file keys: see ocp.study.grid.load_grid. Reruns skip finished cases.")
    ap.add_argument("--out", help=f"study folder, created if missing (default {DEFAULT_OUT}, "
                    f"{DEFAULT_OUT}/isometric, or with --preset P {DEFAULT_OUT}/P when isometric, else "
                    f"{DEFAULT_OUT}/P_force_velocity); one study at a time may use a folder")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                    help=f"local worker processes (default: number of CPUs; at most {WORKER_PROCESSES}, "
                    "fewer where memory is short)")
    ap.add_argument("--scheduler", metavar="ADDRESS", help="run on a Dask cluster (e.g. tcp://host:8786)")
    ap.add_argument("--grid", metavar="FILE", help="TOML grid file (default: the SPEC 224-case grid)")
    ap.add_argument("--isometric", action="store_true",
                    help="replace every EMA surface by its isometric variant (no force-velocity dependence)")
    ap.add_argument("--preset", choices=sorted(PRESETS),
                    help="built-in parameter preset and its shipped EMA surfaces (exuchair.presets); "
                    "'--preset paper --isometric' is the published computation's setting")
    ap.add_argument("--max-iter", type=int, metavar="N",
                    help="IPOPT iteration cap per continuation step (default: the OCP's 3000); a "
                    "capped study never reuses the cases of an uncapped one, nor the reverse")
    ap.add_argument("--slope-path", choices=sorted(SLOPE_PATHS), default="paper",
                    help="how slope cases are reached: 'paper' (Sec. 2.4, SPEC: from the level 0.5 m/s "
                    "solution 1 deg at 0.1 m/s, up to 0.5 m/s, then 1 deg steps) or 'direct' (not the "
                    "paper's: 1 deg steps at 0.5 m/s; measured to reach the same optima with a third "
                    "of the iterations; needs --out)")
    ap.add_argument("--configs", help="comma-separated subset of the SPEC configurations (default grid only)")
    ap.add_argument("--versus", metavar="DIR", help="also compare with the study in DIR (e.g. the other "
                    "EMA variant): writes versus.md")
    ap.add_argument("--no-report", action="store_true", help="solve and index only, no tables/figures")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    return ap


def default_out(isometric: bool, preset: str | None) -> Path:
    """The study directory of a setting when --out is not given."""
    if preset:
        return DEFAULT_OUT / (preset if isometric else f"{preset}_force_velocity")
    return DEFAULT_OUT / "isometric" if isometric else DEFAULT_OUT


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    args = parser().parse_args(argv)
    if args.workers < 1:
        raise UsageError(f"--workers must be >= 1, got {args.workers}")
    if args.max_iter is not None and not 1 <= args.max_iter <= MAX_ITER:
        raise UsageError(f"--max-iter must lie in [1, {MAX_ITER}], got {args.max_iter}")
    if args.grid and args.configs:
        raise UsageError("--configs applies to the default grid; list configurations in the grid file")
    if args.slope_path != "paper" and not args.out:
        raise UsageError(f"--slope-path {args.slope_path} needs --out (default folders: the paper's path)")
    configs = [c.strip() for c in args.configs.split(",")] if args.configs else None
    grid = load_grid(args.grid, args.isometric, args.max_iter, args.preset, args.slope_path) if args.grid \
        else spec_grid(args.isometric, configs, args.max_iter, args.preset, args.slope_path)
    out = Path(args.out) if args.out else default_out(grid.isometric, args.preset)
    check_output_dir(out, "--out")
    if args.versus and not (Path(args.versus) / "index.json").is_file():
        raise UsageError(f"--versus {args.versus}: no study index.json there")
    check_sizes(grid, args.workers if not args.scheduler else 1)
    with folder_lock(out, "--out"):  # a second study on the same folder refuses at once
        backend = DaskBackend(args.scheduler) if args.scheduler \
            else LocalBackend(args.workers, _prepare(args))
        try:  # after Ctrl-C or an error no worker is left running
            _solve_and_report(grid, out, args, backend)
        except BaseException:
            backend.close(terminate=True)
            raise
        backend.close()
    return 0


def _prepare(args):
    """What a local worker does first when it waits at the study's tail: the figures' imports."""
    if args.no_report:
        return None
    from ocp.study.report import prepare_figures  # not at the top: the workers import this module

    return prepare_figures


def _solve_and_report(grid, out: Path, args, backend) -> None:
    """Run the study on ``backend``, then write its report (the figures drawn by its idle local
    workers: about 1 s less than drawing all six here)."""
    meta, entries = run_study(grid, out, backend, progress=not args.no_progress)
    nfail = sum(not e.ok for e in entries.values())
    if "rerun_wall_time_s" in meta:  # nothing was left to solve: the metadata is the earlier run's
        print(f"study: nothing to solve, all {len(entries)}/{len(grid.cases())} cases were already "
              f"stored ({nfail} not converged) in {out}; {meta['rerun_wall_time_s']:.1f} s")
    else:
        print(f"study: {len(entries)}/{len(grid.cases())} cases stored ({nfail} not converged) in {out}; "
              f"wall time {meta.get('wall_time_s', math.nan):.1f} s ({meta.get('builds', 0)} OCP builds, "
              f"{meta.get('solves', 0)} solves)")
    if not args.no_report:
        from ocp.study.report import write_report  # matplotlib only here: workers import this module

        versus = Path(args.versus) if args.versus else None
        for line in write_report(out, grid, entries, versus, backend.executors):
            print(line)


def check_sizes(grid, workers: int) -> None:
    """Workers and mesh within this machine's memory: every worker may hold CACHE_SIZE OCPs."""
    nodes = max(spec.nodes or spec.params().bounds.nodes for spec in grid.specs.values())
    if workers > WORKER_PROCESSES:
        raise UsageError(f"--workers {workers} is too large: at most {WORKER_PROCESSES}")
    size_limits.check(OCP_NODES, nodes, "nodes", copies=workers * CACHE_SIZE,
                      what=f"nodes = {nodes} with --workers {workers}")


if __name__ == "__main__":
    sys.exit(run(main, prog="python -m ocp.study"))
