"""``python -m validation.pitch [--study results/study] [--out results/pitch] [--workers 2]``:
caster lift and rear tipping of every converged case of a study, and the CoM needed for none
to lift (validation.pitch.run, validation.pitch.tables)."""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path

import numpy as np

from exuchair.cli import Parser, UsageError, run
from exuchair.fileio import check_output_dir, folder_lock
from exuchair.result import Result

PROG = "python -m validation.pitch"
MAX_WORKERS = 16


def parser() -> Parser:
    """Command-line interface."""
    ap = Parser(prog=PROG, description="Replay every converged case of a design study in the pitch model "
                "(chair free to pitch on rear wheels and casters), tabulate caster lift and tipping in the "
                "paper's layout and sweep the seated body's CoM forward until no case lifts its casters.")
    ap.add_argument("--study", default="results/study", help="study directory (default results/study)")
    ap.add_argument("--out", default="results/pitch",
                    help="output folder (default results/pitch; created if missing)")
    ap.add_argument("--workers", type=int, default=2, help=f"worker processes, 1..{MAX_WORKERS} (default 2)")
    ap.add_argument("--step", type=float, default=1e-3, help="time step h [s], 1e-4..1e-2 (default 1e-3)")
    ap.add_argument("--max-shift", type=float, default=0.40,
                    help="largest forward shift of the seated body's CoM [m], 0.01..1 (default 0.40)")
    ap.add_argument("--shift-step", type=float, default=0.05, help="sweep step [m], 0.01..0.2 (default 0.05)")
    ap.add_argument("--configs", help="comma-separated subset of the study's configurations")
    return ap


def _check(args) -> None:
    bounds = {"--workers": (args.workers, 1, MAX_WORKERS), "--step": (args.step, 1e-4, 1e-2),
              "--max-shift": (args.max_shift, 0.01, 1.0), "--shift-step": (args.shift_step, 0.01, 0.2)}
    for name, (v, lo, hi) in bounds.items():
        if not (math.isfinite(v) and lo <= v <= hi):
            raise UsageError(f"{name} must be in [{lo:g}, {hi:g}], got {v:g}")
    if args.shift_step > args.max_shift:
        raise UsageError("--shift-step must not exceed --max-shift")
    check_output_dir(args.out, "--out")
    if not (Path(args.study) / "index.json").is_file():
        raise UsageError(f"--study {args.study}: no study index.json there (run python -m ocp.study first)")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    args = parser().parse_args(argv)
    _check(args)
    from validation.pitch.run import Runner, pitch_pass
    from validation.pitch.tables import write_outputs

    configs = [c.strip() for c in args.configs.split(",")] if args.configs else None
    n = int(round(args.max_shift / args.shift_step))
    shifts = tuple(float(s) for s in np.round(args.shift_step * np.arange(1, n + 1), 6))
    load_start = os.getloadavg()[0]
    with folder_lock(args.out, "--out"):  # a second pass on the same folder refuses at once
        runner = Runner(args.workers, args.step)
        try:
            p = pitch_pass(Path(args.study), runner, shifts, configs)
        except BaseException:  # Ctrl-C or a failed replay: end the running tasks too
            runner.close(terminate=True)
            raise
        runner.close()
        if not p.base:
            which = f" of {args.configs}" if configs else ""
            raise UsageError(f"--study {args.study}: no converged case{which}")
        cmd = " ".join([PROG] + [a for a in (argv if argv is not None else sys.argv[1:])])
        first = next(iter(p.base))
        pitch = asdict(Result.load(first.path(Path(args.study))).params.pitch)
        meta = {"command": cmd, "study": args.study, "workers": args.workers, "step_s": args.step,
                "shifts_m": list(shifts), "seconds": p.seconds, "replays": p.replays,
                "load_start": load_start, "load_end": os.getloadavg()[0], "pitch_params": pitch}
        readme = write_outputs(Path(args.out), p, Path(args.study), meta)
    lifts = sum(1 for r in p.base.values() if r["lifts"])
    print(f"{len(p.base)} cases: {lifts} lift their casters; {p.replays} replays in {p.seconds:.1f} s; "
          f"wrote {readme}")
    return 0


if __name__ == "__main__":
    sys.exit(run(main, prog=PROG))
