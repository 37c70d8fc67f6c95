"""``python -m ocp.solve``: solve one case by the paper's continuation and write ``result.npz``.

Example: ``python -m ocp.solve --config B2 --gear 1.75 --speed 1.0 -o result.npz``
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence

from exuchair.cli import Parser, UsageError, run
from exuchair.ema import EMASurface, shipped_surface
from exuchair.fileio import atomic_write_many, check_distinct, check_output_file, npz_bytes
from exuchair.params import CONFIGURATIONS, MIN_NODES, Params, case_params
from exuchair.presets import PRESETS
from exuchair.size_limits import OCP_NODES, check_range
from ocp.collocation import SCHEMES
from ocp.continuation import ContinuationError, chain, run_chain, to_result
from ocp.momentum_bound import exceeds, momentum_terms
from ocp.problem import POLISH_TOL, LeverOCP
from ocp.transcription import GEAR_FREE_BOUNDS


def _gear(text: str) -> float | str:
    if text == "free":
        return "free"
    try:
        value = float(text)
    except ValueError:
        raise UsageError(f"--gear must be a number or 'free', got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise UsageError(f"--gear must be > 0, got {text}")
    return value


def parser() -> Parser:
    """Command-line interface of ``ocp.solve``."""
    ap = Parser(prog="python -m ocp.solve", description=__doc__.splitlines()[0])
    ap.add_argument("--config", required=True, help=f"configuration: {', '.join(CONFIGURATIONS)}")
    ap.add_argument("--gear", required=True,
                    help=f"gear ratio i_r, or 'free' to optimize it within {GEAR_FREE_BOUNDS}")
    ap.add_argument("--speed", type=float, required=True, help="mean speed [m/s], > 0")
    ap.add_argument("--slope", type=float, default=0.0, help="slope [deg], > 0 uphill (default 0)")
    ap.add_argument("--ema", help="EMA surface file (.npz, SPEC format); default: the shipped one")
    ap.add_argument("--params", help="parameter file (TOML/JSON) applied over the configuration, or a "
                    f"built-in preset ({', '.join(PRESETS)}; then its shipped EMA surface by default)")
    ap.add_argument("--nodes", type=int, help=f"collocation points per phase (default 51; {MIN_NODES} .. "
                    f"{OCP_NODES.hard_cap}, fewer where memory is short)")
    ap.add_argument("--scheme", choices=SCHEMES, default=SCHEMES[0], help="collocation scheme")
    ap.add_argument("--plot", metavar="PNG", help="also draw the paper's Fig. 3 traces of the cycle "
                    "(a .png file in an existing folder)")
    ap.add_argument("--quiet", action="store_true", help="print only the summary")
    ap.add_argument("-o", "--output", default="result.npz",
                    help="result file (default result.npz) in an existing folder; nothing is written "
                    "unless the solve converges and every output can be written")
    return ap


def setup(config: str, params_file: str | None, ema_file: str | None,
          nodes: int | None) -> tuple[Params, EMASurface, int | None]:
    """Validated parameters, EMA surface and mesh of a case (raises one-line errors); the mesh
    (``--nodes``, else the parameters' bounds.nodes) is bounded by this machine's memory."""
    if nodes is not None:
        check_range(OCP_NODES, nodes, "--nodes", MIN_NODES)
    p = case_params(config, params_file)  # an unknown configuration raises ParameterError
    if nodes is None:
        check_range(OCP_NODES, p.bounds.nodes, "parameter bounds.nodes", MIN_NODES)
    preset = params_file if params_file in PRESETS else None
    ema = EMASurface.load(ema_file) if ema_file else shipped_surface(config, preset)
    return p, ema, nodes


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    args = parser().parse_args(argv)
    gear = _gear(args.gear)
    if not (math.isfinite(args.speed) and args.speed > 0):
        raise UsageError(f"--speed must be > 0 m/s, got {args.speed}")
    if not (math.isfinite(args.slope) and abs(args.slope) < 45):
        raise UsageError(f"--slope must be a finite angle below 45 deg, got {args.slope}")
    check_output_file(args.output, "-o")
    if args.plot:
        check_output_file(args.plot, "--plot", (".png",))
    check_distinct(args.output, args.plot)
    p, ema, nodes = setup(args.config, args.params, args.ema, args.nodes)
    t0 = time.perf_counter()
    p = p.with_gear(gear if gear != "free" else p.transmission.gear)  # one parameter set: its four-bar
    reason = None if gear == "free" else exceeds(momentum_terms(p, ema, args.slope), gear, args.speed)
    if reason is not None:  # physics decides before IPOPT (ocp.momentum_bound)
        print(f"python -m ocp.solve: error: no cycle reaches this speed: {reason}", file=sys.stderr)
        return 1
    ocp = LeverOCP(p, ema, nodes, args.scheme)  # and lever range are computed once (cached by p)
    steps = chain(args.speed, args.slope)
    iterations = 0

    def report(step, sol):
        nonlocal iterations
        iterations += sol.iterations
        if not args.quiet:
            print(f"  {step.speed:4.2f} m/s {step.slope_deg:4.1f} deg: J = {sol.objective:.6g}  "
                  f"{sol.status} ({sol.iterations} it, {sol.solve_time_s:.3f} s)", file=sys.stderr)

    try:
        *_, (_, last) = run_chain(ocp, steps, gear, on_step=report)
    except ContinuationError as exc:
        print(f"python -m ocp.solve: error: {exc}", file=sys.stderr)
        return 1
    sol = ocp.polish(last, gear)  # the study stores the same number (LeverOCP.polish)
    iterations += sol.iterations - last.iterations
    if not args.quiet:
        print(f"  polish to tol {POLISH_TOL:g}: J = {sol.objective:.6g}  "
              f"{'converged' if sol.tol == POLISH_TOL else 'did not converge: the step is kept'} "
              f"({sol.iterations - last.iterations} it)", file=sys.stderr)
    wall = time.perf_counter() - t0
    result = to_result(ocp, sol, args.config)
    files = {args.output: npz_bytes(result.arrays())}
    if args.plot:
        from ocp.figures import fig3_png

        files[args.plot] = fig3_png(result)
    atomic_write_many(files)  # all or nothing
    label = f"{result.gear:g}"
    if gear == "free":
        label = f"{result.gear:.4f} (optimized within {GEAR_FREE_BOUNDS})"
    print(f"{args.config} gear {label} speed {args.speed:g} m/s slope {args.slope:g} deg")
    print(f"objective J      {result.objective:.6g}")
    print(f"duty cycle t1/t2 {result.duty_cycle:.4f}  (t1 = {result.t1:.4f} s, t2 = {result.t2:.4f} s)")
    print(f"cadence 1/t2     {result.cadence:.4f} Hz")
    print(f"IPOPT            {sol.status} to tol {sol.tol:g}, {sol.iterations} iterations with the polish "
          f"(chain: {len(steps)} solves and the polish, {iterations} iterations)")
    print(f"wall time        {wall:.2f} s (build {ocp.build_time_s:.2f} s)  -> {args.output}")
    if args.plot:
        print(f"Fig. 3 traces    -> {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(run(main, prog="python -m ocp.solve"))
