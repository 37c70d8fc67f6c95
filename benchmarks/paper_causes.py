"""Where our efforts differ from the paper's, cause by cause: B2, A0, C2, B3 at 1.0 m/s, their best gear.

    python benchmarks/paper_causes.py [-o results/study/causes.md]

Each case (configuration at the paper's lowest-J gear of Table 3) is solved by the paper's
continuation with the shipped DAS3 surfaces and our defaults ("as built"), then with one
modelling choice switched to the alternative the paper's text or computation suggests, one at a
time, and with all of them together:

- isometric: the surface without force-velocity, tau(gamma, gamma_dot) := tau(gamma, 0);
- paper lever: the lever as 1.2 kg at the hand (a point mass at L from the pivot) instead of
  0.8 kg, 0.14 kg m^2 about the pivot (A0's lever is massless either way);
- DAS3 arm: the four-bar's upper arm and forearm of DAS3 unscaled (0.291 / 0.350 m) instead of
  Winter's 0.316 / 0.341 m (CoM and radius of gyration in proportion, masses unchanged); the EMA
  surfaces are rebuilt for that arm (scale factors 1);
- girdle fixed: the EMA surfaces rebuilt with clavicle and scapula held at DAS3's neutral
  angles instead of the de Groot & Brand rhythm (the paper: "all the other generalized
  coordinates fixed at their neutral positions").

Writes a Markdown table of J, duty cycle and their ratios to the paper (Tables 3 and 7), and the
change of J against "as built". Builds twelve EMA surfaces with OpenSim (the opensim extra) and
solves 24 continuation chains; a few minutes on a 2-core machine.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, replace
from functools import cache

from exuchair.cli import Parser, run
from exuchair.das3_geometry import read_arm_geometry
from exuchair.das3_map import PS_NEUTRAL
from exuchair.ema import EMASurface, shipped_surface
from exuchair.ema.build import build
from exuchair.fileio import atomic_write_text, check_output_file
from exuchair.params import Params, Segment, configuration
from ocp.continuation import ContinuationError, chain, run_chain
from ocp.problem import LeverOCP
from ocp.study.paper import PAPER, PAPER_GEARS, paper_best_gear

SPEED = 1.0  # m/s, level ground (paper Tables 3 and 7)
CONFIGS = ("B2", "A0", "C2", "B3")  # B3: the longest lever, where the paper's lever mass matters most
VARIANTS = ("as built", "isometric", "paper lever", "DAS3 arm", "girdle fixed", "all four")
PAPER_LEVER_MASS = 1.2  # kg, both sides, at the hand (the published computation; issue 13)


@dataclass(frozen=True)
class Condition:
    """The paper's table key: mean speed [m/s] and slope [deg]."""

    speed: float = SPEED
    slope_deg: float = 0.0


def _scaled(seg: Segment, length: float) -> Segment:
    """``seg`` with another link length [m]: CoM and radius of gyration in the same proportion, same mass."""
    k = length / seg.length
    return replace(seg, length=length, com=k * seg.com, inertia=k**2 * seg.inertia)


def variant_params(config: str, variant: str) -> Params:
    """The configuration's parameters under one variant (or all four)."""
    p = configuration(config)
    if variant in ("paper lever", "all four") and p.lever.mass > 0:
        hand = p.lever.hand
        lever = replace(p.lever, mass=PAPER_LEVER_MASS, com=hand, inertia=PAPER_LEVER_MASS * hand**2)
        p = replace(p, lever=lever)
    if variant in ("DAS3 arm", "all four"):
        g = read_arm_geometry()
        user = replace(p.user, upper_arm=_scaled(p.user.upper_arm, g.upper_arm),
                       forearm=_scaled(p.user.forearm, g.forearm(PS_NEUTRAL)))
        p = replace(p, user=user)
    return p


@cache
def variant_surface(config: str, variant: str) -> EMASurface:
    """The EMA surface of a variant: shipped, its isometric variant, or rebuilt from DAS3."""
    rebuild_arm = variant in ("DAS3 arm", "all four")
    girdle = "fixed" if variant in ("girdle fixed", "all four") else "rhythm"
    if rebuild_arm or girdle == "fixed":
        s = build(config, params=variant_params(config, variant), girdle=girdle).surface()
    else:
        s = shipped_surface(config)
    return s.isometric() if variant in ("isometric", "all four") else s


def solve(config: str, variant: str, gear: float) -> tuple[float | None, float | None, str]:
    """(J, duty cycle, IPOPT status) of the case at ``gear`` by the paper's continuation."""
    ocp = LeverOCP(variant_params(config, variant).with_gear(gear), variant_surface(config, variant))
    try:
        *_, (_, last) = run_chain(ocp, chain(SPEED, 0.0), gear)
    except ContinuationError as exc:
        return None, None, exc.solution.status
    sol = ocp.polish(last, gear)  # as the study reports a case
    return sol.objective, sol.T1 / (sol.T1 + sol.T2), sol.status


def _paper(table: str, config: str, gear: float) -> float:
    return PAPER[table][config][PAPER_GEARS.index(gear)]


def table(rows: list[tuple]) -> list[str]:
    """Markdown lines of the results (config, variant, gear, J, duty, status)."""
    lines = ["| case | variant | J | J / paper | J vs as built | duty cycle | duty / paper |",
             "| --- | --- | ---: | ---: | ---: | ---: | ---: |"]
    base = {c: j for c, v, _, j, _, _ in rows if v == "as built"}
    for config, variant, gear, j, duty, status in rows:
        case = f"{config} i_r {gear:g}"
        if j is None:
            lines.append(f"| {case} | {variant} | NA ({status}) | | | | |")
            continue
        pj, pd = _paper("3", config, gear), _paper("7", config, gear)
        ref = None if variant == "as built" else base.get(config)
        change = "" if ref is None else f"{100 * (j / ref - 1):+.1f} %"
        lines.append(f"| {case} | {variant} | {j:.5f} | {j / pj:.2f} | {change} | {duty:.3f} "
                     f"| {duty / pd:.2f} |")
    return lines


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status (2 on bad input)."""
    ap = Parser(prog="python benchmarks/paper_causes.py", description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", default="results/study/causes.md",
                    help="Markdown output in an existing folder (default results/study/causes.md)")
    args = ap.parse_args(argv)
    check_output_file(args.output, "-o", (".md",))  # before minutes of building and solving
    t0 = time.perf_counter()
    rows = []
    for config in CONFIGS:
        gear = paper_best_gear(config, Condition())
        for variant in VARIANTS:
            j, duty, status = solve(config, variant, gear)
            rows.append((config, variant, gear, j, duty, status))
            print(f"{config} {gear:g} {variant:>12}: J = {j} ({status})", flush=True)
    g = read_arm_geometry()
    head = [f"# Causes of the difference from the paper: {', '.join(CONFIGS)} at {SPEED} m/s",
            "",
            "Generated by `python benchmarks/paper_causes.py` (module docstring: the variants). Gear:",
            "the paper's lowest-J gear of Table 3 for each configuration. Paper: J from Table 3, duty",
            "cycle from Table 7. \"J vs as built\": the change one variant alone makes.",
            f"DAS3 arm: upper arm {g.upper_arm:.4f} m, forearm {g.forearm(PS_NEUTRAL):.4f} m "
            f"(ours {configuration('B2').user.upper_arm.length:.4f} / "
            f"{configuration('B2').user.forearm.length:.4f} m).",
            ""]
    foot = ["", f"Wall time {time.perf_counter() - t0:.0f} s (EMA builds included)."]
    text = "\n".join(head + table(rows) + foot) + "\n"
    atomic_write_text(args.output, text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(run(main, prog="python benchmarks/paper_causes.py"))
