"""IPOPT options of the warm-started steps, measured: iterations of a configuration's level chains.

    python benchmarks/warm_options.py [--config B2] [--speed 1.0] [--options JSON ...] [--rounds 1]

For each options set (a JSON object of IPOPT options, e.g. '{"ipopt.corrector_type": "none"}' for
the warm steps without the affine corrector; '{}' is the warm steps as the study takes them,
ocp.problem.WARM_START and STEP_MUMPS), solves the paper's level chain to ``--speed`` at each of
the study's eight gears: the cold start at 0.1 m/s with the default solver, every later step
(``ocp.continuation.run_chain``, started as the study starts it) and the polish with the options
added to the warm solver. Prints each gear's iterations per step, the total and the wall time,
and each polished objective's largest relative difference from the first options set's (a chain
that fails counts its iterations up to the failure). ``--rounds N`` solves every set N times, the
sets in turn within each round, and prints each set's least and median wall time (the machine's
speed drifts within minutes, so sets are compared in turn). The README's "Performance" quotes its output.
Not a test: iterations depend on the CPU's round-off, times on the machine and its load.
"""

from __future__ import annotations

import json
import statistics
import sys
import time

from exuchair.cli import Parser, UsageError, run
from exuchair.ema import shipped_surface
from exuchair.params import CONFIGURATIONS, configuration
from exuchair.size_limits import REPEATS
from ocp.continuation import ContinuationError, level_steps, run_chain
from ocp.problem import LeverOCP
from ocp.study.paper import PAPER_GEARS

MAX_SPEED = 1.5  # m/s, the study's fastest level case


def _options(text: str) -> dict:
    try:
        opts = json.loads(text)
    except json.JSONDecodeError as exc:
        raise UsageError(f"--options must be a JSON object, got {text!r} ({exc.msg})") from None
    if not isinstance(opts, dict) or not all(isinstance(k, str) and k.startswith("ipopt.") for k in opts):
        raise UsageError(f"--options must be a JSON object of 'ipopt.*' options, got {text!r}")
    if not all(isinstance(v, (str, int, float)) and not isinstance(v, bool) for v in opts.values()):
        raise UsageError(f"--options values must be strings or numbers, got {text!r}")
    return opts


def chains(config: str, speed: float, options: dict) -> tuple[dict[float, list], dict[float, float], float]:
    """Iterations per step (a failing step adds its status) and polished J per gear, wall time [s]."""
    p, ema = configuration(config), shipped_surface(config)
    cold, warm = LeverOCP(p, ema), LeverOCP(p, ema, ipopt_options=options)
    its: dict[float, list] = {}
    objective: dict[float, float] = {}
    t0 = time.perf_counter()
    first, *rest = level_steps(speed)
    for gear in PAPER_GEARS:
        start = cold.solve(first.speed, 0.0, gear)
        its[gear] = [start.iterations]
        record = lambda _step, sol, g=gear: its[g].append(sol.iterations)  # noqa: E731
        try:
            if not start.success:
                raise ContinuationError(first, start)
            done = [start] + [sol for _, sol in run_chain(warm, rest, gear, record, start=start)]
        except ContinuationError as exc:  # a failing step adds its status
            its[gear].append(exc.solution.status)
            continue
        objective[gear] = warm.polish(done[-1], gear).objective
    return its, objective, time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status (2 on bad input)."""
    ap = Parser(prog="python benchmarks/warm_options.py", description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="B2", help=f"configuration: {', '.join(CONFIGURATIONS)}")
    ap.add_argument("--speed", type=float, default=1.0,
                    help=f"top speed of the chains [m/s] (0.1 .. {MAX_SPEED})")
    ap.add_argument("--options", action="append", metavar="JSON",
                    help="IPOPT options added to the warm solver (repeatable; default: '{}' only)")
    ap.add_argument("--rounds", type=int, default=1,
                    help=f"times every set is solved, the sets in turn (1 .. {REPEATS}, default 1)")
    args = ap.parse_args(argv)
    if args.config not in CONFIGURATIONS:
        raise UsageError(f"--config must be one of {', '.join(CONFIGURATIONS)}, got {args.config!r}")
    if not 0.1 <= args.speed <= MAX_SPEED:
        raise UsageError(f"--speed must lie in [0.1, {MAX_SPEED}] m/s, got {args.speed}")
    if not 1 <= args.rounds <= REPEATS:
        raise UsageError(f"--rounds must lie in 1 .. {REPEATS}, got {args.rounds}")
    sets = [_options(t) for t in (args.options or ["{}"])]
    if len(sets) > REPEATS:
        raise UsageError(f"at most {REPEATS} --options sets")
    runs: list[tuple[dict, dict, list[float]]] = []  # per set: the first round's steps and J, walls
    for r in range(args.rounds):
        for k, opts in enumerate(sets):
            its, objective, wall = chains(args.config, args.speed, opts)
            if r == 0:
                runs.append((its, objective, []))
            runs[k][2].append(wall)
    reference: dict[float, float] | None = None
    for opts, (its, objective, walls) in zip(sets, runs, strict=True):
        total = sum(n for steps in its.values() for n in steps if isinstance(n, int))
        timing = f"{walls[0]:.1f} s" if len(walls) == 1 else \
            f"wall least {min(walls):.2f} s, median {statistics.median(walls):.2f} s of {len(walls)} rounds"
        print(f"warm options {json.dumps(opts)}: {total} iterations, {timing}")
        for gear, steps in its.items():
            print(f"  i_r {gear:4.2f}: {steps}")
        if reference is None:
            reference = objective
        else:
            common = [g for g in objective if g in reference]
            worst = max((abs(objective[g] / reference[g] - 1) for g in common), default=float("nan"))
            print(f"  polished J against the first set: largest relative difference {worst:.1e} "
                  f"({len(common)} gears)")
    return 0


if __name__ == "__main__":
    sys.exit(run(main, prog="python benchmarks/warm_options.py"))
