"""Command line of the EMA surfaces: ``python -m exuchair.ema {build,plot,isometric,model}``.

    build --config B2 [-o FILE]         one configuration (default file: ./ema_B2.npz)
    build --all [--out-dir DIR]         all seven; without --model and --out-dir this regenerates
                                        the shipped model and exuchair/data/ema_*.npz
    build ... --model FILE --shoulder NAME --elbow NAME   any OpenSim model
    build ... --isometric               write tau(gamma, gamma_dot) := tau(gamma, 0)
    plot FILE [-o PNG] [--isometric]    both surfaces over (gamma, gamma_dot) and their slices
    isometric FILE -o OUT               isometric variant of any SPEC surface file
    compare FILE_A FILE_B [-o PNG]      agonist torque of B relative to A along the lever range
    model [-o FILE]                     write the upper-limb .osim built in code

Building needs the ``opensim`` extra; it runs in a subprocess (see exuchair.ema_build for why).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from exuchair.cli import Parser, UsageError, run
from exuchair.ema_build import EMABuildError
from exuchair.params import CONFIGURATIONS

PROG = "python -m exuchair.ema"


def _parser() -> argparse.ArgumentParser:
    ap = Parser(prog=PROG, description="Equivalent Muscle Actuator surfaces (Eqs. 6-9).")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=Parser)

    b = sub.add_parser("build", help="build EMA surfaces from an OpenSim model",
                       description="Build agonist/antagonist lever-torque surfaces (needs opensim).")
    which = b.add_mutually_exclusive_group(required=True)
    which.add_argument("--config", choices=list(CONFIGURATIONS), help="configuration (paper Fig. 2)")
    which.add_argument("--all", action="store_true", help="all seven configurations")
    b.add_argument("-o", "--output", help="output .npz for --config (default ./ema_CONFIG.npz)")
    b.add_argument("--out-dir", help="output directory for --all (default: the shipped exuchair/data)")
    b.add_argument("--model", help="OpenSim .osim model (default: shipped exuchair/data/upper_limb.osim)")
    b.add_argument("--shoulder", default="shoulder_flexion", help="shoulder flexion coordinate name")
    b.add_argument("--elbow", default="elbow_flexion", help="elbow flexion coordinate name")
    b.add_argument("--isometric", action="store_true", help="drop the force-velocity dependence")
    b.add_argument("--gamma-points", type=int, default=35, help="lever-angle grid points (default 35)")
    b.add_argument("--gamma-dot-points", type=int, default=49, help="lever-speed grid points (default 49)")
    b.add_argument("--gamma-dot-max", type=float, default=math.degrees(5 * math.pi / 3),
                   help="lever-speed bound [deg/s] (default 300 = 5 pi/3 rad/s)")
    b.add_argument("--sides", type=float, default=2.0, help="arms represented by the surface (default 2)")

    p = sub.add_parser("plot", help="draw a surface file", description="Plot both EMA surfaces and slices.")
    p.add_argument("file", help="SPEC .npz surface")
    p.add_argument("-o", "--output", help="PNG file (default FILE with .png)")
    p.add_argument("--isometric", action="store_true", help="plot the isometric variant")
    p.add_argument("--gamma", type=float, help="lever angle [deg] of the speed slice (default mid-range)")

    i = sub.add_parser("isometric", help="isometric variant of a surface file",
                       description="Write tau(gamma, gamma_dot) := tau(gamma, 0) of any SPEC surface.")
    i.add_argument("file", help="SPEC .npz surface")
    i.add_argument("-o", "--output", required=True, help="output .npz")

    c = sub.add_parser("compare", help="compare the agonist torque of two surfaces",
                       description="Agonist torque capacity of surface B relative to surface A along the "
                                   "lever range (common angles, stroke fraction); prints a Markdown table.")
    c.add_argument("file_a", help="reference SPEC .npz surface (e.g. ema_A0.npz)")
    c.add_argument("file_b", help="compared SPEC .npz surface (e.g. ema_B2.npz)")
    c.add_argument("-o", "--output", help="PNG file of the comparison (optional)")
    c.add_argument("--gamma-dot", type=float, nargs="+", default=[0.0, 1.0 / 0.30],
                   help="lever speeds [rad/s] (default 0 and 3.33 = 1 m/s at i_r = 1, R_w = 0.30 m)")

    m = sub.add_parser("model", help="write the upper-limb .osim",
                       description="Write the model built in code.")
    m.add_argument("-o", "--output", help="output .osim (default: the shipped exuchair/data/upper_limb.osim)")
    return ap


def _check_grid(args) -> dict:
    if args.gamma_points < 4 or args.gamma_dot_points < 4:
        raise UsageError("--gamma-points and --gamma-dot-points must be >= 4")
    if not (math.isfinite(args.gamma_dot_max) and args.gamma_dot_max > 0):
        raise UsageError("--gamma-dot-max must be a positive number of deg/s")
    if not (math.isfinite(args.sides) and args.sides > 0):
        raise UsageError("--sides must be positive")
    if args.model is not None and not Path(args.model).is_file():
        raise UsageError(f"model file {args.model}: no such file")
    return {"n_gamma": args.gamma_points, "n_gamma_dot": args.gamma_dot_points,
            "gamma_dot_max": math.radians(args.gamma_dot_max), "sides": args.sides}


def _build(args) -> int:
    from exuchair import ema_build

    options = _check_grid(args)
    t0 = time.perf_counter()
    if args.all:
        if args.output:
            raise UsageError("-o is for --config; use --out-dir with --all")
        out_dir = Path(args.out_dir) if args.out_dir else ema_build.DATA_DIR
        paths = ema_build.build_all(out_dir, args.model, args.shoulder, args.elbow, args.isometric, **options)
    else:
        if args.out_dir:
            raise UsageError("--out-dir is for --all; use -o with --config")
        b = ema_build.build(args.config, args.model, args.shoulder, args.elbow, **options)
        path = Path(args.output or f"ema_{args.config}{'_isometric' if args.isometric else ''}.npz")
        b.surface(args.isometric).save(path)
        paths = [path]
        ignored = [m for m, v in zip(b.muscles.muscles, b.muscles.velocity_ignored, strict=True) if v]
        if ignored:
            print(f"warning: muscle equilibrium ignored the path speed for {', '.join(ignored)}; "
                  "their forces have no force-velocity dependence", file=sys.stderr)
    for path in paths:
        print(path)
    print(f"built {len(paths)} surface(s) in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0


def _plot(args) -> int:
    from exuchair.ema import EMASurface

    s = EMASurface.load(args.file)
    if args.isometric:
        s = s.isometric()
    out = Path(args.output) if args.output else Path(args.file).with_suffix(".png")
    g_mid = None if args.gamma is None else math.radians(args.gamma)
    if g_mid is not None and not (s.gamma[0] <= g_mid <= s.gamma[-1]):
        raise UsageError(f"--gamma {args.gamma} deg lies outside the surface "
                         f"[{math.degrees(s.gamma[0]):.1f}, {math.degrees(s.gamma[-1]):.1f}] deg")
    plot_surface(s, out, g_mid, title=f"{Path(args.file).name}{' (isometric)' if args.isometric else ''}")
    print(out)
    return 0


def plot_surface(s, out: Path, gamma_slice: float | None = None, title: str = "") -> None:
    """Fig. 5/6-style panels: tau_ago and tau_ant maps over (gamma, gamma_dot), slices at
    gamma_dot = 0 over gamma and at fixed gamma over gamma_dot."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from exuchair.fileio import save_figure

    g, gd = np.degrees(s.gamma), s.gamma_dot
    fig, ax = plt.subplots(2, 2, figsize=(11, 8), constrained_layout=True)
    panels = ((ax[0, 0], "tau_ago", "viridis", "agonist"), (ax[0, 1], "tau_ant", "magma", "antagonist"))
    for a, key, cmap, label in panels:
        mesh = a.pcolormesh(g, gd, getattr(s, key).T, shading="gouraud", cmap=cmap)
        fig.colorbar(mesh, ax=a, label=f"max {label} torque [N m]")
        a.set_xlabel("lever angle gamma [deg]")
        a.set_ylabel("lever speed gamma_dot [rad/s]")
        a.set_title(f"tau_{label[:3]}^max(gamma, gamma_dot)")
    gd_vals = (0.0, 0.5 * gd[-1], 0.5 * gd[0])
    for v, ls in zip(gd_vals, ("-", "--", ":"), strict=True):
        ago, ant = s.evaluate(s.gamma, np.full_like(s.gamma, v))
        ax[1, 0].plot(g, ago, "C0" + ls, label=f"ago, gamma_dot = {v:+.2f} rad/s")
        ax[1, 0].plot(g, ant, "C3" + ls, label=f"ant, gamma_dot = {v:+.2f} rad/s")
    ax[1, 0].axhline(0.0, color="0.6", lw=0.8)
    ax[1, 0].set_xlabel("lever angle gamma [deg]")
    ax[1, 0].set_ylabel("torque on the lever [N m]")
    ax[1, 0].legend(fontsize=7)
    ax[1, 0].set_title("slices at fixed lever speed")
    span = s.gamma[-1] - s.gamma[0]
    gs = [gamma_slice] if gamma_slice is not None else [s.gamma[0] + f * span for f in (0.1, 0.5, 0.9)]
    for k, gv in enumerate(gs):
        ago, ant = s.evaluate(np.full_like(gd, gv), gd)
        ax[1, 1].plot(gd, ago, f"C{k}-", label=f"ago, gamma = {np.degrees(gv):.1f} deg")
        ax[1, 1].plot(gd, ant, f"C{k}--", label=f"ant, gamma = {np.degrees(gv):.1f} deg")
    ax[1, 1].axhline(0.0, color="0.6", lw=0.8)
    ax[1, 1].axvline(0.0, color="0.6", lw=0.8)
    ax[1, 1].set_xlabel("lever speed gamma_dot [rad/s] (> 0: agonists shorten)")
    ax[1, 1].set_ylabel("torque on the lever [N m]")
    ax[1, 1].legend(fontsize=7)
    ax[1, 1].set_title("slices at fixed lever angle")
    fig.suptitle(title or f"EMA surface {s.config}")
    save_figure(fig, out, dpi=110)


def compare_surfaces(a, b, gamma_dots: list[float], n: int = 201) -> list[dict]:
    """Ratios tau_ago_b / tau_ago_a at each lever speed [rad/s]: over the common lever angles and
    at equal fractions of each surface's own lever range (start 0 to end 1)."""
    rows = []
    lo, hi = max(a.gamma[0], b.gamma[0]), min(a.gamma[-1], b.gamma[-1])
    f = np.linspace(0.0, 1.0, n)
    for gd in gamma_dots:
        row: dict = {"gamma_dot": gd}
        if hi > lo:
            g = np.linspace(lo, hi, n)
            r = b.evaluate(g, gd)[0] / a.evaluate(g, gd)[0]
            row.update(common_deg=(math.degrees(lo), math.degrees(hi)), common_min=float(r.min()),
                       common_median=float(np.median(r)), common_max=float(r.max()),
                       common_ge_1_2=float(np.mean(r >= 1.2)), common_ge_2=float(np.mean(r >= 2.0)))
        ga, gb = (s.gamma[0] + f * (s.gamma[-1] - s.gamma[0]) for s in (a, b))
        ta, tb = a.evaluate(ga, gd)[0], b.evaluate(gb, gd)[0]
        at = {q: int(q * (n - 1)) for q in (0.0, 0.25, 0.5, 0.75, 1.0)}
        row.update(stroke_ratio={q: float(tb[i] / ta[i]) for q, i in at.items()},
                   mean_a=float(ta.mean()), mean_b=float(tb.mean()), stroke_min=float((tb / ta).min()),
                   stroke_max=float((tb / ta).max()))
        rows.append(row)
    return rows


def _compare(args) -> int:
    from exuchair.ema import EMASurface

    a, b = EMASurface.load(args.file_a), EMASurface.load(args.file_b)
    if not all(math.isfinite(v) for v in args.gamma_dot):
        raise UsageError("--gamma-dot values must be finite")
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


def plot_comparison(a, b, na: str, nb: str, gamma_dots: list[float], out: Path) -> None:
    """Agonist torque of two surfaces over lever angle and over stroke fraction, with ratios."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from exuchair.fileio import save_figure

    fig, ax = plt.subplots(1, 3, figsize=(15, 4.6), constrained_layout=True)
    f = np.linspace(0.0, 1.0, 201)
    for k, gd in enumerate(gamma_dots):
        for s, name, ls in ((a, na, "--"), (b, nb, "-")):
            g = np.linspace(s.gamma[0], s.gamma[-1], 201)
            ax[0].plot(np.degrees(g), s.evaluate(g, gd)[0], f"C{k}{ls}",
                       label=f"{name}, gamma_dot = {gd:.2f} rad/s")
        ga, gb = (s.gamma[0] + f * (s.gamma[-1] - s.gamma[0]) for s in (a, b))
        ax[1].plot(100 * f, b.evaluate(gb, gd)[0] / a.evaluate(ga, gd)[0], f"C{k}-",
                   label=f"gamma_dot = {gd:.2f} rad/s")
        lo, hi = max(a.gamma[0], b.gamma[0]), min(a.gamma[-1], b.gamma[-1])
        if hi > lo:
            g = np.linspace(lo, hi, 201)
            ax[2].plot(np.degrees(g), b.evaluate(g, gd)[0] / a.evaluate(g, gd)[0], f"C{k}-",
                       label=f"gamma_dot = {gd:.2f} rad/s")
    ax[0].set_xlabel("lever angle gamma [deg]")
    ax[0].set_ylabel("max agonist torque on the lever [N m]")
    ax[0].set_yscale("log")
    ax[0].set_title("tau_ago^max along each lever range")
    ax[1].set_xlabel("fraction of the lever range [%] (start to end)")
    ax[1].set_ylabel(f"tau_ago {nb} / {na} [-]")
    ax[1].set_title("ratio at equal stroke fraction")
    ax[2].set_xlabel("lever angle gamma [deg] (common range)")
    ax[2].set_ylabel(f"tau_ago {nb} / {na} [-]")
    ax[2].set_title("ratio at equal lever angle")
    for x in ax[1:]:
        for level in (1.0, 1.2, 2.0):
            x.axhline(level, color="0.6", lw=0.8, ls=":")
    for x in ax:
        x.legend(fontsize=7)
    fig.suptitle(f"Agonist torque capacity: {nb} vs {na}")
    save_figure(fig, out, dpi=110)


def _isometric(args) -> int:
    from exuchair.ema import EMASurface

    EMASurface.load(args.file).isometric().save(args.output)
    print(args.output)
    return 0


def _model(args) -> int:
    from exuchair import ema_build

    print(ema_build.write_default_model(args.output or ema_build.DEFAULT_MODEL))
    return 0


def _main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    commands = {"build": _build, "plot": _plot, "isometric": _isometric, "compare": _compare,
                "model": _model}
    try:
        return commands[args.command](args)
    except EMABuildError as exc:  # OpenSim missing, bad model or coordinates, worker failure
        raise UsageError(str(exc)) from None


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status (2 on bad input, with a one-line error, exuchair.cli)."""
    return run(_main, argv, prog=PROG)


if __name__ == "__main__":
    raise SystemExit(main())
