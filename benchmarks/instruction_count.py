"""Instructions per IPOPT iteration, counted by valgrind's callgrind: a cost the machine's drift
does not move.

    python benchmarks/instruction_count.py [--config B2] [--gear 1.75] [--steps 5] [--top 12]
                                           [--source DIR ...]

For each source tree, runs a child under ``valgrind --tool=callgrind`` twice: both solve the level
chain of ``--config`` at ``--gear`` to 0.5 m/s, the second then ``--steps`` warm steps more (0.6
m/s upward). Start-up and the first chain cancel in the difference, which is divided by the IPOPT
iterations of those steps. Prints the instructions per iteration and the libraries that run
most of them (the compiled per-point blocks by name). Wall time under valgrind is about 50 times
the native one (about 3 minutes per tree); its round-off can differ from a native run's, so the
iterations may differ by one or two from ``ocp.solve``'s.
Not a test: it needs valgrind, and the counts depend on the CasADi build, not on the machine's
speed or load. The README's "Performance" quotes its output.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import tempfile
from collections import Counter
from pathlib import Path

from machine import REPO, describe, table

from exuchair.cli import Parser, UsageError, run
from exuchair.params import CONFIGURATIONS

MAX_STEPS = 10  # 0.6 .. 1.5 m/s: the study's level range above the first chain
CHILD = """
import json, sys
from exuchair.ema import shipped_surface
from exuchair.params import configuration
from ocp.continuation import level_steps, run_chain
from ocp.problem import LeverOCP
config, gear, steps = sys.argv[1], float(sys.argv[2]), int(sys.argv[3])
ocp = LeverOCP(configuration(config).with_gear(gear), shipped_surface(config))
start = list(run_chain(ocp, level_steps(0.5), gear))[-1][1]
more = level_steps(round(0.5 + 0.1 * steps, 10))[5:] if steps else []
print(json.dumps({"iterations": sum(s.iterations for _, s in run_chain(ocp, more, gear, start=start))}))
"""


def _counted(source: Path, args: list[str], out: Path) -> int:
    """IPOPT iterations of the child's timed steps; callgrind's counts go to ``out``."""
    cmd = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", sys.executable, "-c", CHILD, *args]
    done = subprocess.run(cmd, cwd=source, capture_output=True, text=True)
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["no output"])[-1]
        raise UsageError(f"the child under valgrind failed in {source}: {last}")
    return int(json.loads(done.stdout.strip().splitlines()[-1])["iterations"])


def _by_library(path: Path) -> Counter:
    """Instructions per library (compiled per-point blocks by their function name) of a run."""
    text = subprocess.run(["callgrind_annotate", "--inclusive=no", "--threshold=100", str(path)],
                          capture_output=True, text=True, check=True).stdout
    out: Counter = Counter()
    for line in text.splitlines():
        m = re.match(r"\s*([\d,]+) \([ \d.]+%\)\s+(.*)\[([^\]]+)\]\s*$", line)
        if m is None:
            continue
        lib = Path(m.group(3)).name
        if lib.startswith("exuchair_n"):  # exuchair_n51_map101_hf_p1_<hash>.so
            lib = "compiled " + "_".join(lib.split("_")[3:5])
        out[lib] += int(m.group(1).replace(",", ""))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = Parser(prog="python benchmarks/instruction_count.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", default="B2", help=f"configuration: {', '.join(CONFIGURATIONS)}")
    ap.add_argument("--gear", type=float, default=1.75, help="gear ratio i_r (default 1.75)")
    ap.add_argument("--steps", type=int, default=5, help=f"warm steps counted, 1 .. {MAX_STEPS} (default 5)")
    ap.add_argument("--top", type=int, default=12, help="libraries listed (0 .. 50, default 12)")
    ap.add_argument("--source", type=Path, action="append",
                    help="source tree(s) to count (default: this one)")
    args = ap.parse_args(argv)
    if args.config not in CONFIGURATIONS:
        raise UsageError(f"--config must be one of {', '.join(CONFIGURATIONS)}, got {args.config!r}")
    if not 0.25 <= args.gear <= 4.0:
        raise UsageError(f"--gear must lie in [0.25, 4], got {args.gear}")
    if not 1 <= args.steps <= MAX_STEPS:
        raise UsageError(f"--steps must lie in 1 .. {MAX_STEPS}, got {args.steps}")
    if not 0 <= args.top <= 50:
        raise UsageError(f"--top must lie in 0 .. 50, got {args.top}")
    sources = args.source or [REPO]
    for s in sources:
        if not (s / "ocp" / "problem.py").is_file():
            raise UsageError(f"--source {s}: not an exuchair source tree (no ocp/problem.py)")
    if shutil.which("valgrind") is None or shutil.which("callgrind_annotate") is None:
        raise UsageError("valgrind (with callgrind_annotate) is not installed")
    print(f"instruction count: {args.config}, i_r {args.gear:g}, {args.steps} warm steps from 0.5 m/s")
    print(f"machine: {describe()}\n")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for k, source in enumerate(sources):
            base, full = Path(tmp) / f"base{k}.out", Path(tmp) / f"full{k}.out"
            _counted(source, [args.config, str(args.gear), "0"], base)
            its = _counted(source, [args.config, str(args.gear), str(args.steps)], full)
            diff = _by_library(full)
            diff.subtract(_by_library(base))
            total = sum(diff.values())
            rows.append([str(source), str(its), f"{total / its / 1e6:.2f}"])
            print(f"{source}: {its} iterations, {total / its / 1e6:.2f} million instructions each")
            for lib, n in diff.most_common(args.top):
                print(f"  {n / its / 1e6:7.2f} M  {100 * n / total:5.1f} %  {lib}")
            print()
    print(table(["source", "IPOPT iterations", "million instructions per iteration"], rows))
    return 0


if __name__ == "__main__":
    sys.exit(run(main, prog="python benchmarks/instruction_count.py"))
