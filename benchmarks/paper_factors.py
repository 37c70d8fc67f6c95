"""How our numbers relate to the paper's, one factor at a time (README; issue 13 item 4).

    python benchmarks/paper_factors.py [-o results/study/paper/factors.md] [--authors-repo DIR]

Starts from the published setting (preset paper, isometric surfaces built for its geometry) and
changes one value at a time to ours, solving B2, A0 and C2 at 1.0 m/s on level ground, each at
the paper's best gear there (Table 3), by the paper's continuation; the last row is our default
setting (default parameters, the shipped velocity-dependent surfaces). A variant that changes
the arm or lever geometry gets surfaces built for it (DAS3, or the 15-unit teaching model; the
opensim extra is needed). With ``--authors-repo`` (a clone of the authors' repository,
benchmarks/published_tables.py) a first row solves the published setting on their own tables.
Writes the Markdown table to ``-o`` and prints it.
"""

from __future__ import annotations

import importlib.util
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from exuchair.cli import Parser, run
from exuchair.ema import EMASurface, shipped_surface
from exuchair.ema.build import build
from exuchair.fileio import atomic_write_text, check_output_file
from exuchair.params import Params, configuration, from_dict, preset_params, winter_forearm, winter_upper_arm
from ocp.continuation import ContinuationError, level_steps, run_chain
from ocp.problem import LeverOCP
from ocp.study.paper import PAPER, PAPER_GEARS

PROG = "python benchmarks/paper_factors.py"
SPEED = 1.0  # m/s, level ground (Table 3)
CONFIGS = ("B2", "A0", "C2")
GEAR = {c: min((v, g) for v, g in zip(PAPER["3"][c], PAPER_GEARS, strict=True) if v is not None)[1]
        for c in CONFIGS}  # the paper's best gear at 1.0 m/s


@dataclass(frozen=True)
class Variant:
    """One row: overrides over the preset's parameters (a function of the configuration), which
    surface it needs, and the configurations it does not change."""

    label: str
    change: str
    overrides: object = None  # callable(config) -> dict of parameter-file keys, or None
    rebuild: str | None = None  # model to build surfaces with for the variant's geometry
    velocity: bool = False  # velocity-dependent surfaces (the published setting is isometric)
    only: tuple[str, ...] = CONFIGS
    default: bool = False  # our default setting instead of the preset


def _segments(p: Params) -> dict:
    return {"upper_arm": asdict(p.user.upper_arm), "forearm": asdict(p.user.forearm)}


def _ours_lever(config: str) -> dict:
    d = Params().lever
    return {"lever": {"mass": d.mass, "inertia": d.inertia, "com": d.com, "hand_mass": 0.0,
                      "hand_inertia": 0.0}}


def variants() -> list[Variant]:
    """The rows of the table, in order (published values -> ours)."""
    paper_user = _segments(preset_params("paper", "B2"))
    winter = {"upper_arm": asdict(winter_upper_arm(1.70, 70.0)),
              "forearm": asdict(winter_forearm(1.70, 70.0))}
    rest = {"chair": {"wheel_inertia": 0.28}, "bounds": {"propulsion_min": None, "propulsion_max": None,
                                                         "recovery_max": None, "lever_speed_max_deg": None}}
    return [
        Variant("published setting", "preset paper, isometric DAS3 surfaces of its geometry"),
        Variant("body mass", "80 -> 70 kg (arm segments kept)",
                lambda c: {"user": {"mass": 70.0, **paper_user}}),
        Variant("arm segments", "published -> Winter (1.70 m, 70 kg): upper arm 0.3196 -> 0.316 m, "
                "forearm to grip 0.2465 -> 0.341 m, masses, CoMs, inertias",
                lambda c: {"user": winter}, rebuild="das3"),
        Variant("lever mass and place", "1.2 kg at the hand + 0.064 kg m^2 -> 0.8 kg, 0.14 kg m^2 "
                "about the pivot, CoM 0.36 m", _ours_lever, only=("B2", "C2")),
        Variant("C pivot", "0.25 -> 0.30 m forward of the axle", lambda c: {"lever": {"pivot_x": 0.30}},
                rebuild="das3", only=("C2",)),
        Variant("A0 surface geometry", "built for L = 0.30 -> 0.28 m",
                lambda c: {"lever": {"ema_hand": None}}, rebuild="das3", only=("A0",)),
        Variant("deactivation", "30 -> 40 ms", lambda c: {"activation": {"t_deact": 0.040}}),
        Variant("force-velocity", "off (the published lookup) -> on", velocity=True),
        Variant("EMA model", "DAS3 -> the 15-unit teaching model (isometric)", rebuild="upper_limb"),
        Variant("wheel radius in the equations", "0.3048 -> 0.30 m",
                lambda c: {"chair": {"wheel_radius_eom": None}}),
        Variant("lever range", "EMA grid minus 3 deg at each end -> the whole grid",
                lambda c: {"bounds": {"lever_inset_deg": 0.0}}),
        Variant("remaining values", "wheel inertia 0.27908 -> 0.28 kg m^2, phase durations -> 0.1..3 s, "
                "lever-speed bound -> the grid's (also 300 deg/s)", lambda c: rest),
        Variant("our default setting", "all of the above", velocity=True, default=True),
    ]


def case(v: Variant, config: str) -> tuple[Params, EMASurface]:
    """Parameters and surface of one variant and configuration."""
    if v.default:
        return configuration(config), shipped_surface(config)
    base = preset_params("paper", config)
    p = from_dict(v.overrides(config), base) if v.overrides else base
    surface = build(config, v.rebuild, params=p).surface() if v.rebuild else shipped_surface(config, "paper")
    return p, surface if v.velocity else surface.isometric()


def solve(p: Params, surface: EMASurface, gear: float) -> float | None:
    """J (Eq. 14) at 1.0 m/s by the paper's continuation, or None if a step does not converge."""
    ocp = LeverOCP(p.with_gear(gear), surface)
    try:
        *_, (_, last) = run_chain(ocp, level_steps(SPEED), gear)
    except ContinuationError:
        return None
    return ocp.polish(last, gear).objective  # as the study reports a case


def table(rows: list[tuple[str, str, dict[str, float | None]]]) -> list[str]:
    """Markdown: J per configuration and its change from the published setting."""
    ref = next(r[2] for r in rows if r[0] == "published setting")

    def pair(c: str, j: dict) -> str:
        if c not in j:
            return "= | "
        if j[c] is None:
            return "NA | "
        change = f"{100 * (j[c] / ref[c] - 1):+.1f} %" if ref.get(c) else ""
        return f"{j[c]:.5f} | {change}"

    head = " | ".join(f"{c} (i_r {GEAR[c]:g}) J | change" for c in CONFIGS)
    paper = " | ".join(f"{PAPER['3'][c][PAPER_GEARS.index(GEAR[c])]:.5f} | " for c in CONFIGS)
    lines = [f"| factor | published -> ours | {head} |", "| --- | --- |" + " ---: | ---: |" * len(CONFIGS),
             f"| paper, Table 3 | | {paper} |"]
    lines += [f"| {label} | {change} | " + " | ".join(pair(c, j) for c in CONFIGS) + " |"
              for label, change, j in rows]
    return lines


def _published_tables():
    """The sibling script benchmarks/published_tables.py as a module (the authors' tables)."""
    path = Path(__file__).with_name("published_tables.py")
    spec = importlib.util.spec_from_file_location("published_tables", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status (2 on bad input)."""
    ap = Parser(prog=PROG, description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", default="results/study/paper/factors.md",
                    help="Markdown output in an existing folder (default results/study/paper/factors.md)")
    ap.add_argument("--authors-repo", type=Path, help="clone of the authors' repository (optional row)")
    args = ap.parse_args(argv)
    check_output_file(args.output, "-o", (".md",))  # before minutes of building and solving
    published = _published_tables() if args.authors_repo else None
    tables = published.authors_tables(args.authors_repo, CONFIGS) if published else {}
    t0 = time.perf_counter()
    rows = []
    if tables:
        surface = published.published_surface
        j = {c: solve(preset_params("paper", c), surface(tables[c], c), GEAR[c]) for c in CONFIGS}
        rows.append(("published setting, the authors' EMA tables", "their tables as main.m reads them", j))
    for v in variants():
        j = {c: solve(*case(v, c), GEAR[c]) for c in v.only}
        rows.append((v.label, v.change, j))
        print(f"{v.label}: " + ", ".join(f"{c} {x}" for c, x in j.items()), file=sys.stderr, flush=True)
    ref = next(r[2] for r in rows if r[0] == "published setting")
    vs_paper = ", ".join(f"{c} {ref[c] / PAPER['3'][c][PAPER_GEARS.index(GEAR[c])]:.3f}" for c in CONFIGS
                         if ref.get(c))
    command = "python benchmarks/paper_factors.py" + (" --authors-repo DIR" if args.authors_repo else "")
    lines = ["# One factor at a time from the published setting to ours (generated)", "",
             f"J (Eq. 14) at {SPEED:g} m/s, level ground, each configuration at the paper's best gear there "
             "(Table 3), by the paper's continuation. 'change': against the published setting's row; '=': "
             f"the factor does not apply there. The published setting is at {vs_paper} of Table 3. "
             f"Regenerate: `{command}` ({time.perf_counter() - t0:.0f} s with the EMA builds).", "",
             *table(rows)]
    atomic_write_text(args.output, "\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(run(main, prog=PROG))
