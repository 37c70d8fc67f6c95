"""Model demo: four-bar angles, mass matrix and gravity torque of one configuration.

    python -m exuchair.describe [--config B2] [--params FILE] [--points N] [--gear I_R]

prints, over the configuration's feasible lever range (Eq. 23), lever angle gamma, shoulder
and elbow angles alpha, beta [deg], the kinematic ratios dalpha/dgamma, dbeta/dgamma [-], the
propulsion-phase mass matrix M1 [kg m^2] and the gravity torque on the lever k_g1 [N m] (level
ground), and the recovery-phase 2x2 mass matrix M2 (units kg m^2, kg m; kg) at the ends and the
middle of the range. Bad input gives one line on stderr and exit status 2. ``table`` computes,
``main`` prints.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

import numpy as np

from exuchair.cli import Parser, run
from exuchair.params import CONFIGURATIONS, Params, case_params
from exuchair.size_limits import TABLE_ROWS, check_range

PROG = "python -m exuchair.describe"


def _parser() -> Parser:
    ap = Parser(prog=PROG,
                 description="Print four-bar angles, mass matrices and the gravity torque on the lever "
                             "over a configuration's feasible lever range.")
    ap.add_argument("--config", default="B2", help=f"configuration, one of {', '.join(CONFIGURATIONS)} "
                                                   "(default B2)")
    ap.add_argument("--params", metavar="FILE",
                    help="TOML or JSON parameter file; its values override the configuration's")
    ap.add_argument("--points", type=int, default=11, metavar="N",
                    help=f"number of lever angles in the table, 2 .. {TABLE_ROWS.hard_cap} (default 11)")
    ap.add_argument("--gear", type=float, default=None, metavar="I_R",
                    help="gear ratio i_r for M1 (default: from the parameters, 1.0)")
    return ap


def build_params(config: str, params_file: str | None, gear: float | None) -> Params:
    """Parameter set of ``config``, then the optional file over it (the file wins, so it can
    change even the configuration's pivot, hand distance or lever mass), then ``gear``.
    Raises ParameterError."""
    p = case_params(config, params_file)
    return p.with_gear(gear) if gear is not None else p


def table(p: Params, points: int) -> tuple[tuple[float, float], list[str], list[str]]:
    """Feasible interval [rad], text lines of the main table and of the M2 block (no printing)."""
    from exuchair.dynamics import dynamics  # CasADi-heavy: imported once input is known good
    from exuchair.kinematics import fourbar

    fb, dyn = fourbar(p), dynamics(p)
    lo, hi = fb.feasible_interval()
    gamma = np.linspace(lo, hi, points)
    ang = fb.angles(gamma)
    gear = p.transmission.gear
    M1, _, kg1, _ = (np.asarray(v).ravel() for v in dyn.propulsion_terms(gamma[None, :], 0.0, gear, 0.0))
    head = (f"{'gamma':>8} {'alpha':>8} {'beta':>8} {'dalpha/dg':>10} {'dbeta/dg':>10} "
            f"{'M1':>10} {'k_g1':>10}")
    units = f"{'[deg]':>8} {'[deg]':>8} {'[deg]':>8} {'[-]':>10} {'[-]':>10} {'[kg m^2]':>10} {'[N m]':>10}"
    rows = [head, units]
    alpha, beta = np.degrees(ang["alpha"]), np.degrees(ang["beta"])
    for i, g in enumerate(gamma):
        rows.append(f"{np.degrees(g):8.3f} {alpha[i]:8.3f} {beta[i]:8.3f} {ang['dalpha'][i]:10.4f} "
                    f"{ang['dbeta'][i]:10.4f} {M1[i]:10.4f} {kg1[i]:10.4f}")
    block = ["recovery mass matrix M2 (q = [gamma, x]; entries kg m^2, kg m / kg m, kg):"]
    for g in (lo, 0.5 * (lo + hi), hi):
        M2 = np.asarray(dyn.recovery_terms([g, 0.0], [0.0, 0.0], 0.0)[0])
        block.append(f"  gamma = {np.degrees(g):8.3f} deg: [[{M2[0, 0]:9.4f}, {M2[0, 1]:9.4f}], "
                     f"[{M2[1, 0]:9.4f}, {M2[1, 1]:9.4f}]]")
    return (lo, hi), rows, block


def main(argv: Sequence[str] | None = None) -> int:
    """Run the demo; returns the exit status (0 ok, 2 bad input)."""
    ap = _parser()
    args = ap.parse_args(argv)
    check_range(TABLE_ROWS, args.points, "--points", 2)
    p = build_params(args.config, args.params, args.gear)
    (lo, hi), rows, m2_rows = table(p, args.points)
    lv, c = p.lever, p.chair
    mass, com, inertia = lv.rigid_body()  # both parts of the lever, the grip's included
    radius = f"R_w = {c.wheel_radius:.3f} m" if c.eom_radius == c.wheel_radius else \
        f"R_w = {c.eom_radius:.4f} m in the equations, {c.wheel_radius:.3f} m in the constraints"
    print(f"configuration {args.config}: pivot L_ax = {lv.pivot_x:.3f} m forward of the axle, hand L = "
          f"{lv.hand:.3f} m, lever {mass:.2f} kg / {inertia + mass * com**2:.3f} kg m^2 (about the pivot), "
          f"gear i_r = {p.transmission.gear:g}, {radius}")
    print(f"feasible lever range (joint limits, Eq. 23): {np.degrees(lo):.3f} .. {np.degrees(hi):.3f} deg; "
          "M1 = J^T M2 J with J = [1, i_r R_w]; k_g1 on level ground")
    print("\n".join(rows))
    print()
    print("\n".join(m2_rows))
    return 0


if __name__ == "__main__":
    sys.exit(run(main, prog=PROG))
