"""Benchmark of the design study: whole ``python -m ocp.study`` commands, median of several runs.

    python benchmarks/study_benchmark.py [--runs 3] [--quick] [--empty-cache] [--workers 2]
                                         [--source DIR ...] [--check] [--slope-path direct]

Each run solves the study into a fresh temporary directory (tables and figures included) and
records the command's wall time, the CPU time of it and its workers, the study's own solve-phase
time, solves and IPOPT iterations (from its index.json) and the load average before and after.
``--quick``: one configuration (B2, 32 cases). ``--empty-cache``: every run with a new, empty
compile cache (a machine that has never built an OCP). ``--source``: source trees to time, in
turns within each round, e.g. this checkout and an export of an older commit
(``git archive COMMIT | tar -x -C DIR``), so both see the same load. ``--check``: every run's
cells against results/study (converged cells to 1e-6 relative, the same NA cases).
Not a test: the numbers depend on the machine and its load, which the output states.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

from machine import REPO, describe, median, run, table

from ocp.continuation import SLOPE_PATHS

RTOL = 1e-6
MAX_RUNS = 20
CONFIGS = ("A0", "B1", "B2", "B3", "C1", "C2", "C3")


def compare(got: Path, ref: Path) -> str:
    """'same' or what differs between two study indexes (ref may hold more cases)."""
    def cases(p: Path) -> dict:
        rows = json.loads((p / "index.json").read_text())["cases"]
        return {(r["config"], r["gear"], r["speed"], r["slope_deg"]): r for r in rows}

    a, b = cases(got), cases(ref)
    bad = []
    for k, x in a.items():
        y = b.get(k)
        if y is None or x["converged"] != y["converged"]:
            bad.append(f"{k}: {'missing' if y is None else 'NA differs'}")
        elif x["converged"]:
            worst = max(abs(x[f] / y[f] - 1.0) for f in ("objective", "t1", "t2"))
            if worst > RTOL:
                bad.append(f"{k}: {worst:.1e}")
    return "same" if not bad else f"{len(bad)} differ, e.g. {bad[0]}"


def one_run(source: Path, args, reference: Path) -> list[str]:
    with tempfile.TemporaryDirectory(prefix="study_bench_") as tmp:
        out = Path(tmp) / "study"
        env = {"EXUCHAIR_JIT_CACHE": str(Path(tmp) / "jit")} if args.empty_cache else {}
        cmd = ["python", "-m", "ocp.study", "--workers", str(args.workers), "--out", str(out),
               "--no-progress"]
        if args.quick:
            cmd += ["--configs", "B2"]
        if args.slope_path != "paper":
            cmd += ["--slope-path", args.slope_path]
        t = run(cmd, source, env)
        if t.returncode != 0:
            return [source.name, "failed", "", "", "", "", "", ""]
        meta = json.loads((out / "index.json").read_text())["run"]
        check = compare(out, reference) if args.check else ""
        load = f"{t.load_before:.2f} / {t.load_after:.2f}"
        return [source.name, f"{t.wall:.1f}", f"{meta['wall_time_s']:.1f}", f"{t.cpu:.1f}",
                str(meta["solves"]), str(meta["ipopt_iterations"]), load, check]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3, help=f"runs per source tree (1..{MAX_RUNS}, default 3)")
    ap.add_argument("--quick", action="store_true", help="one configuration (B2) instead of seven")
    ap.add_argument("--empty-cache", action="store_true", help="a new, empty compile cache for every run")
    ap.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--source", type=Path, action="append", help="source tree(s) to time (default: this one)")
    ap.add_argument("--check", action="store_true", help="compare every run with results/study")
    ap.add_argument("--slope-path", default="paper", choices=sorted(SLOPE_PATHS),
                    help="passed to ocp.study (default paper, the SPEC's)")
    args = ap.parse_args()
    if not 1 <= args.runs <= MAX_RUNS or args.workers < 1:
        print(f"error: --runs must lie in 1..{MAX_RUNS} and --workers be >= 1", file=sys.stderr)
        return 2
    sources = [s.resolve() for s in (args.source or [REPO])]
    for s in sources:
        if not (s / "ocp" / "study" / "__main__.py").is_file():
            print(f"error: {s} is not an exuchair source tree", file=sys.stderr)
            return 2
    what = "1 configuration (B2, 32 cases)" if args.quick else "SPEC grid (224 cases)"
    cache = "empty compile cache per run" if args.empty_cache else "compile cache filled (first run warms it)"
    print(f"study benchmark: {what}, --workers {args.workers}, {cache}\nmachine: {describe()}\n")
    if not args.empty_cache:  # build every configuration once per tree (not timed): caches filled
        for s in sources:
            with tempfile.TemporaryDirectory(prefix="study_warm_") as tmp:
                run(["python", "-m", "ocp.study", "--configs", "B2" if args.quick else ",".join(CONFIGS),
                     "--workers", "1", "--out", tmp, "--no-progress", "--no-report", "--max-iter", "1"], s)
    rows = []
    for k in range(args.runs):
        for s in sources:
            rows.append(one_run(s, args, REPO / "results" / "study"))
            print(f"run {k + 1}/{args.runs} {s.name}: {rows[-1][1]} s", file=sys.stderr)
    header = ["source", "command wall [s]", "solve phase [s]", "CPU [s]", "solves", "IPOPT iterations",
              "load 1-min before / after", "vs results/study"]
    print(table(header, rows))
    print()
    summary = []
    for s in sources:
        mine = [r for r in rows if r[0] == s.name and r[1] != "failed"]
        summary.append([s.name] + [f"{median([float(r[i]) for r in mine]):.1f}" for i in (1, 2, 3)]
                       + [str(len(mine))])
    print(table(["source", "median command wall [s]", "median solve phase [s]", "median CPU [s]", "runs"],
                summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
