"""Benchmark of whole commands, start-up included: median wall and CPU time of several runs.

    python benchmarks/startup_benchmark.py [--runs 5] [--source DIR ...]

Times, as whole processes: ``python -c "import exuchair"``; ``python -m exuchair.replay
results/ocp/result_B2_1.75_1.0.npz``; ``python -m ocp.solve --config B2 --gear 1.75 --speed 1.0
-o TMP``. Each command runs once untimed first (compile and NLP caches, file cache), then
``--runs`` times, the commands and source trees in turns within each round so that all see the
same load. ``--source``: source trees to time (default this one), e.g. this checkout and an
export of an older commit (``git archive COMMIT | tar -x -C DIR``). The caches include Python's
own bytecode cache, as an installation has it: a PYTHONDONTWRITEBYTECODE in the environment is
dropped for the timed commands, so the warm-up writes the .pyc files (with it, every module
changed since its last .pyc would be compiled from source on every run: 0.03 s more for the
replay, measured).
Not a test: the numbers depend on the machine and its load, which the output states.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from machine import REPO, describe, median, run, table

MAX_RUNS = 50
RESULT = "results/ocp/result_B2_1.75_1.0.npz"


def commands(out: Path) -> dict[str, list[str]]:
    """The timed commands by label."""
    return {
        "python -c 'import exuchair'": ["python", "-c", "import exuchair"],
        f"python -m exuchair.replay {RESULT}": ["python", "-m", "exuchair.replay", RESULT],
        "python -m ocp.solve --config B2 --gear 1.75 --speed 1.0": [
            "python", "-m", "ocp.solve", "--config", "B2", "--gear", "1.75", "--speed", "1.0", "--quiet",
            "-o", str(out)],
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5, help=f"timed runs per command (1..{MAX_RUNS}, default 5)")
    ap.add_argument("--source", type=Path, action="append", help="source tree(s) to time (default: this one)")
    args = ap.parse_args()
    if not 1 <= args.runs <= MAX_RUNS:
        print(f"error: --runs must lie in 1..{MAX_RUNS}", file=sys.stderr)
        return 2
    sources = [s.resolve() for s in (args.source or [REPO])]
    for s in sources:
        if not (s / RESULT).is_file():
            print(f"error: {s} is not an exuchair source tree with {RESULT}", file=sys.stderr)
            return 2
    os.environ.pop("PYTHONDONTWRITEBYTECODE", None)  # the timed commands read fresh .pyc files
    print(f"start-up benchmark: median of {args.runs} runs per command, caches filled (bytecode too)")
    print(f"machine: {describe()}\n")
    with tempfile.TemporaryDirectory(prefix="startup_bench_") as tmp:
        cmds = commands(Path(tmp) / "result.npz")
        timings: dict[tuple[str, str], list] = {}
        for s in sources:  # untimed warm-up
            for cmd in cmds.values():
                run(cmd, s)
        for _ in range(args.runs):
            for label, cmd in cmds.items():
                for s in sources:
                    timings.setdefault((label, s.name), []).append(run(cmd, s))
    rows = []
    for (label, name), ts in timings.items():
        ok = [t for t in ts if t.returncode == 0]
        load = f"{min(t.load_before for t in ts):.2f}..{max(t.load_after for t in ts):.2f}"
        rows.append([f"`{label}`", name, f"{median([t.wall for t in ok]):.3f}",
                     f"{median([t.cpu for t in ok]):.3f}", load, f"{len(ok)}/{len(ts)}"])
    print(table(["command", "source", "median wall [s]", "median CPU [s]", "load 1-min", "ok"], rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
