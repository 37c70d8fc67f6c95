"""Command line of the EMA surfaces: ``python -m exuchair.ema {build,plot,isometric,compare,summary,model}``.

    build --config B2 [-o FILE]         one configuration (default file: ./ema_B2.npz)
    build --all [--out-dir DIR]         all seven; without --out-dir this rewrites the shipped
                                        exuchair/data/ema_*.npz
    build ... --model das3              the default: DAS3, scaled to the user, sagittal map
    build ... --model upper_limb        the 15-unit teaching model
    build ... --model FILE [--shoulder NAME --elbow NAME]   any OpenSim model
    build ... --params FILE             the user (and chair, lever) of a parameter file
    build --all --params paper          a built-in preset's geometry (exuchair.presets), into
                                        exuchair/data/paper/ (the preset's shipped surfaces)
    build ... --girdle fixed            DAS3 with the shoulder girdle held neutral (no rhythm)
    build ... --isometric               write tau(gamma, gamma_dot) := tau(gamma, 0)
    plot FILE [-o PNG] [--isometric]    both surfaces over (gamma, gamma_dot) and their slices
    isometric FILE -o OUT               isometric variant of any SPEC surface file
    compare FILE_A FILE_B [-o PNG]      agonist torque of B relative to A along the lever range
    summary FILE... [--versus FILE...]  min / mean / max of both torques at given lever speeds
    model [-o FILE]                     write the teaching model's .osim built in code

Building needs the ``opensim`` extra; OpenSim runs in a subprocess (exuchair.opensim_worker says why).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from exuchair import DATA_DIR
from exuchair.cli import Parser, UsageError, run
from exuchair.das3_map import GIRDLES
from exuchair.ema import GAMMA_DOT_MAX, GAMMA_DOT_POINTS, GAMMA_POINTS, EMASurface
from exuchair.ema.build import MODELS, SIDES, EMABuildError, build, build_all, write_default_model
from exuchair.ema.plots import capacity_summary, compare_surfaces, plot_comparison, plot_surface
from exuchair.fileio import check_output_dir, check_output_file
from exuchair.musculoskeletal import DEFAULT_MODEL, ELBOW, SHOULDER
from exuchair.params import CONFIGURATIONS, Wheelchair, case_params
from exuchair.presets import PRESETS
from exuchair.size_limits import EMA_AXIS_POINTS, EMA_GRID_POINTS, REPEATS, check

PROG = "python -m exuchair.ema"


def _parser() -> argparse.ArgumentParser:
    ap = Parser(prog=PROG, description="Equivalent Muscle Actuator surfaces (Eqs. 6-9).")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=Parser)

    b = sub.add_parser("build", help="build EMA surfaces from an OpenSim model",
                       description="Build agonist/antagonist lever-torque surfaces (needs opensim).")
    which = b.add_mutually_exclusive_group(required=True)
    which.add_argument("--config", choices=list(CONFIGURATIONS), help="configuration (paper Fig. 2)")
    which.add_argument("--all", action="store_true", help="all seven configurations")
    b.add_argument("-o", "--output", help="output .npz for --config (default ./ema_CONFIG.npz), in an "
                   "existing folder")
    b.add_argument("--out-dir", help="output folder for --all, created if missing (default: the shipped "
                   "exuchair/data, or exuchair/data/PRESET for --params PRESET)")
    b.add_argument("--model", default="das3",
                   help=f"{' or '.join(MODELS)} (shipped; default das3) or an OpenSim .osim file")
    b.add_argument("--shoulder",
                   help=f"shoulder flexion coordinate of a two-coordinate model (default {SHOULDER})")
    b.add_argument("--elbow", help=f"elbow flexion coordinate of a two-coordinate model (default {ELBOW})")
    b.add_argument("--params", help="parameter file (TOML/JSON) applied over each configuration, or a "
                   f"built-in preset ({', '.join(PRESETS)})")
    b.add_argument("--girdle", choices=GIRDLES, default=GIRDLES[0],
                   help="DAS3's shoulder girdle: de Groot & Brand rhythm (default) or held neutral")
    b.add_argument("--isometric", action="store_true", help="drop the force-velocity dependence")
    b.add_argument("--gamma-points", type=int, default=GAMMA_POINTS,
                   help=f"lever-angle grid points (default {GAMMA_POINTS}; 4 .. {EMA_AXIS_POINTS})")
    b.add_argument("--gamma-dot-points", type=int, default=GAMMA_DOT_POINTS,
                   help=f"lever-speed grid points (default {GAMMA_DOT_POINTS}; 4 .. {EMA_AXIS_POINTS})")
    b.add_argument("--gamma-dot-max", type=float, default=math.degrees(GAMMA_DOT_MAX),
                   help="lever-speed bound [deg/s] (default 300 = 5 pi/3 rad/s)")
    b.add_argument("--sides", type=float, default=float(SIDES),
                   help=f"arms represented by the surface (default {SIDES})")

    p = sub.add_parser("plot", help="draw a surface file", description="Plot both EMA surfaces and slices.")
    p.add_argument("file", help="SPEC .npz surface")
    p.add_argument("-o", "--output", help="PNG file in an existing folder (default FILE with .png)")
    p.add_argument("--isometric", action="store_true", help="plot the isometric variant")
    p.add_argument("--gamma", type=float, help="lever angle [deg] of the speed slice (default mid-range)")

    i = sub.add_parser("isometric", help="isometric variant of a surface file",
                       description="Write tau(gamma, gamma_dot) := tau(gamma, 0) of any SPEC surface.")
    i.add_argument("file", help="SPEC .npz surface")
    i.add_argument("-o", "--output", required=True, help="output .npz in an existing folder")

    c = sub.add_parser("compare", help="compare the agonist torque of two surfaces",
                       description="Agonist torque capacity of surface B relative to surface A along the "
                                   "lever range (common angles, stroke fraction); prints a Markdown table.")
    c.add_argument("file_a", help="reference SPEC .npz surface (e.g. ema_A0.npz)")
    c.add_argument("file_b", help="compared SPEC .npz surface (e.g. ema_B2.npz)")
    c.add_argument("-o", "--output", help="PNG file of the comparison in an existing folder (optional)")
    wheel_radius = Wheelchair().wheel_radius
    c.add_argument("--gamma-dot", type=float, nargs="+", default=[0.0, 1.0 / wheel_radius],
                   help=f"lever speeds [rad/s] (default 0 and {1.0 / wheel_radius:.2f} = 1 m/s at i_r = 1, "
                        f"R_w = {wheel_radius:.2f} m)")

    y = sub.add_parser("summary", help="capacity ranges of surface files",
                       description="Markdown table: min / mean / max of tau_ago and tau_ant over the lever "
                                   "grid at the given lever speeds, per file (and beside --versus files).")
    y.add_argument("files", nargs="+", help="SPEC .npz surfaces")
    y.add_argument("--versus", nargs="+", help="as many other surfaces, shown beside the first ones")
    y.add_argument("--labels", nargs=2, default=["A", "B"], help="column labels of files and --versus files")
    y.add_argument("--gamma-dot", type=float, nargs="+", default=[0.0, 1.905, -1.905],
                   help="lever speeds [rad/s] (default 0, +1.905, -1.905)")

    m = sub.add_parser("model", help="write the teaching model's .osim",
                       description="Write the 15-unit teaching model built in code.")
    m.add_argument("-o", "--output", help="output .osim in an existing folder (default: the shipped "
                   "exuchair/data/upper_limb.osim)")
    return ap


def _check_grid(args) -> dict:
    for option, n in (("--gamma-points", args.gamma_points), ("--gamma-dot-points", args.gamma_dot_points)):
        if not 4 <= n <= EMA_AXIS_POINTS:
            raise UsageError(f"{option} must lie in [4, {EMA_AXIS_POINTS}], got {n}")
    n = args.gamma_points * args.gamma_dot_points
    check(EMA_GRID_POINTS, n, "", what=f"a grid of {args.gamma_points} x {args.gamma_dot_points} points")
    if not (math.isfinite(args.gamma_dot_max) and args.gamma_dot_max > 0):
        raise UsageError("--gamma-dot-max must be a positive number of deg/s")
    if not (math.isfinite(args.sides) and args.sides > 0):
        raise UsageError("--sides must be positive")
    if args.model not in MODELS and not Path(args.model).is_file():
        names = ", ".join(MODELS)
        raise UsageError(f"model {args.model!r}: neither one of {names} nor an existing .osim file")
    return {"n_gamma": args.gamma_points, "n_gamma_dot": args.gamma_dot_points,
            "gamma_dot_max": math.radians(args.gamma_dot_max), "sides": args.sides}


def _build(args) -> int:
    options = _check_grid(args)
    t0 = time.perf_counter()
    if args.all:
        if args.output:
            raise UsageError("-o is for --config; use --out-dir with --all")
        # a built-in preset's surfaces go next to the default ones, in exuchair/data/<preset>/
        out_dir = check_output_dir(args.out_dir, "--out-dir") if args.out_dir else \
            DATA_DIR / args.params if args.params in PRESETS else DATA_DIR
        case_params(next(iter(CONFIGURATIONS)), args.params)  # a bad file fails before any build
        out_dir.mkdir(parents=True, exist_ok=True)
        paths = build_all(out_dir, args.model, args.shoulder, args.elbow, args.isometric, args.params,
                          args.girdle, **options)
    else:
        if args.out_dir:
            raise UsageError("--out-dir is for --all; use -o with --config")
        p = case_params(args.config, args.params)
        path = Path(args.output or f"ema_{args.config}{'_isometric' if args.isometric else ''}.npz")
        check_output_file(path, "-o")
        b = build(args.config, args.model, args.shoulder, args.elbow, params=p, girdle=args.girdle, **options)
        b.surface(args.isometric).save(path)
        paths = [path]
        ignored = b.elements.velocity_ignored
        if ignored:
            print(f"warning: muscle equilibrium ignored the path speed for {', '.join(ignored)}; "
                  "their forces have no force-velocity dependence", file=sys.stderr)
    for path in paths:
        print(path)
    print(f"built {len(paths)} surface(s) in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0


def _plot(args) -> int:
    out = Path(args.output) if args.output else Path(args.file).with_suffix(".png")
    check_output_file(out, "-o", (".png",))
    s = EMASurface.load(args.file)
    if args.isometric:
        s = s.isometric()
    g_mid = None if args.gamma is None else math.radians(args.gamma)
    if g_mid is not None and not (s.gamma[0] <= g_mid <= s.gamma[-1]):
        raise UsageError(f"--gamma {args.gamma} deg lies outside the surface "
                         f"[{math.degrees(s.gamma[0]):.1f}, {math.degrees(s.gamma[-1]):.1f}] deg")
    plot_surface(s, out, g_mid, title=f"{Path(args.file).name}{' (isometric)' if args.isometric else ''}")
    print(out)
    return 0


def _compare(args) -> int:
    if args.output:
        check_output_file(args.output, "-o", (".png",))
    if not all(math.isfinite(v) for v in args.gamma_dot) or len(args.gamma_dot) > REPEATS:
        raise UsageError(f"--gamma-dot takes 1 .. {REPEATS} finite values")
    a, b = EMASurface.load(args.file_a), EMASurface.load(args.file_b)
    rows = compare_surfaces(a, b, args.gamma_dot)
    na, nb = a.config or Path(args.file_a).stem, b.config or Path(args.file_b).stem
    print(f"| gamma_dot [rad/s] | common angles [deg] | {nb}/{na} min / median / max | share >= 1.2 / >= 2 "
          f"| stroke 0 / 25 / 50 / 75 / 100 % | mean {na} / {nb} [N m] |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        common = (f"{r['common_deg'][0]:.1f} to {r['common_deg'][1]:.1f} | {r['common_min']:.2f} / "
                  f"{r['common_median']:.2f} / {r['common_max']:.2f} | {100 * r['common_ge_1_2']:.0f} % / "
                  f"{100 * r['common_ge_2']:.0f} %") if "common_deg" in r else "none | - | -"
        stroke = " / ".join(f"{v:.2f}" for v in r["stroke_ratio"].values())
        print(f"| {r['gamma_dot']:+.2f} | {common} | {stroke} | {r['mean_a']:.0f} / {r['mean_b']:.0f} |")
    if args.output:
        plot_comparison(a, b, na, nb, args.gamma_dot, Path(args.output))
        print(args.output)
    return 0


def _summary(args) -> int:
    versus = args.versus or []
    if versus and len(versus) != len(args.files):
        raise UsageError(f"--versus needs as many files as given before it ({len(args.files)})")
    if not all(math.isfinite(v) for v in args.gamma_dot) or len(args.gamma_dot) > REPEATS:
        raise UsageError(f"--gamma-dot takes 1 .. {REPEATS} finite values")
    if len(args.files) > REPEATS:
        raise UsageError(f"summary takes at most {REPEATS} files")
    pairs = [(EMASurface.load(f), EMASurface.load(v) if versus else None)
             for f, v in zip(args.files, versus or args.files, strict=True)]
    la, lb = args.labels
    head = (f"| config | gamma_dot [rad/s] | {la} tau_ago min / mean / max [N m] "
            f"| {la} tau_ant min / mean / max |")
    print(head + (f" {lb} tau_ago | {lb} tau_ant |" if versus else ""))
    print("|---|---|---|---|" + ("---|---|" if versus else ""))

    def cells(s: EMASurface, gd: float) -> str:
        c = capacity_summary(s, gd)
        return " | ".join(" / ".join(f"{v:.0f}" for v in c[k]) for k in ("tau_ago", "tau_ant"))

    for a, b in pairs:
        for gd in args.gamma_dot:
            row = f"| {a.config or '-'} | {gd:+.3f} | {cells(a, gd)} |"
            print(row + (f" {cells(b, gd)} |" if b is not None else ""))
    return 0


def _isometric(args) -> int:
    check_output_file(args.output, "-o")
    EMASurface.load(args.file).isometric().save(args.output)
    print(args.output)
    return 0


def _model(args) -> int:
    print(write_default_model(check_output_file(args.output or DEFAULT_MODEL, "-o", (".osim",))))
    return 0


def _main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    commands = {"build": _build, "plot": _plot, "isometric": _isometric, "compare": _compare,
                "summary": _summary, "model": _model}
    try:
        return commands[args.command](args)
    except EMABuildError as exc:  # OpenSim missing, bad model or coordinates, worker failure
        raise UsageError(str(exc)) from None


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status (2 on bad input, with a one-line error, exuchair.cli)."""
    return run(_main, argv, prog=PROG)


if __name__ == "__main__":
    raise SystemExit(main())
