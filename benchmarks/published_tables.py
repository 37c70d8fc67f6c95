"""Our OCP under the paper preset, driven by the authors' own EMA tables: how much of the gap
to Tables 2-9 is the EMA model, and how much the rest.

    git clone https://github.com/arturvito/Lever-Propelled-Wheelchair-Optimal-Control AUTHORS
    python benchmarks/published_tables.py --repo AUTHORS [--out results/study/paper_published_tables]

Reads ``configs/config_*.mat`` of the authors' repository (their EMA tables: lever angle r_OS
[rad] from the horizontal, lever speed v_OS [deg/s], forces f_pos, f_neg per side), converts
each into a SPEC surface as their main.m evaluated it, and runs the 224-case study with
``preset = "paper"`` on them (``python -m ocp.study``: tables, comparison.md). Nothing of
the authors' files is stored in this repository; the surfaces and the study go to ``--out``.

Their main.m: tau = 2 L3 F(gamma, gamma_dot) with linear interpolation (interp2), the lever
speed in rad/s looked up on the deg/s axis. Their angle is ours mirrored, gamma_ours = pi/2 -
r, so their propulsion has gamma_dot < 0 and their 'neg' units (negative generalized force,
forward) are our agonist, 'pos' our antagonist. Their A0 table was built for a hand 0.30 m
from the pivot; main.m multiplies it by L3 = 0.28 m, and so do we.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import scipy.io
from scipy.interpolate import RegularGridInterpolator

from exuchair.cli import Parser, UsageError, run
from exuchair.ema import EMASurface
from exuchair.fileio import atomic_write_text, check_output_dir
from exuchair.params import preset_params

PROG = "python benchmarks/published_tables.py"
# Our configuration -> the number of the authors' config file (main.m: configurationIndices).
AUTHORS_CONFIG = {"A0": 1, "B1": 2, "B2": 3, "B3": 4, "C1": 8, "C2": 9, "C3": 10}
GAMMA_POINTS = 141  # resampled, so that the smooth spline follows their linear interpolation
SPEED_POINTS = 45
SPEED_SPAN = 5.5  # rad/s, beyond the preset's 300 deg/s lever-speed bound


def published_surface(mat: Path, config: str) -> EMASurface:
    """The SPEC surface of one authors' table, evaluated as their main.m did [N m]."""
    d = scipy.io.loadmat(mat)
    r, v = d["r_OS"].ravel(), d["v_OS"].ravel()  # rad (from the horizontal), deg/s
    lever_arm = preset_params("paper", config).lever.hand  # L3 of main.m
    gamma = np.linspace(np.pi / 2 - r.max(), np.pi / 2 - r.min(), GAMMA_POINTS)
    speed = np.linspace(-SPEED_SPAN, SPEED_SPAN, SPEED_POINTS)
    G, W = np.meshgrid(gamma, speed, indexing="ij")
    # their (v, r): lever speed as the bare rad/s number on the deg/s axis, mirrored angle
    points = np.stack([-W.ravel(), (np.pi / 2 - G).ravel()], axis=1)

    def torque(key: str) -> np.ndarray:
        table = RegularGridInterpolator((v, r), d[key], method="linear")
        return -2.0 * lever_arm * table(points).reshape(G.shape)

    return EMASurface(gamma, speed, np.maximum(torque("f_neg"), 0.0), np.minimum(torque("f_pos"), 0.0),
                      config=config, source=f"authors' EMA table {mat.name}, as their main.m looks it up")


def authors_tables(repo: Path, configs=tuple(AUTHORS_CONFIG)) -> dict[str, Path]:
    """The authors' table file of each configuration; UsageError if one is missing."""
    tables = {c: Path(repo) / "configs" / f"config_{AUTHORS_CONFIG[c]}.mat" for c in configs}
    missing = [str(f) for f in tables.values() if not f.is_file()]
    if missing:
        raise UsageError(f"{missing[0]}: no such file (is the folder a clone of the authors' repository?)")
    return tables


def write_grid(out: Path, tables: dict[str, Path]) -> Path:
    """The surfaces of all seven configurations and a study grid file using them."""
    lines = ['preset = "paper"', "[ema]"]
    (out / "ema").mkdir(parents=True, exist_ok=True)  # --out is created if missing
    for config, mat in tables.items():
        published_surface(mat, config).save(out / "ema" / f"ema_{config}.npz")
        lines.append(f'{config} = "ema/ema_{config}.npz"')
    grid = out / "grid.toml"
    atomic_write_text(grid, "\n".join(lines) + "\n")
    return grid


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status (2 on bad input)."""
    ap = Parser(prog=PROG, description=__doc__.splitlines()[0])
    ap.add_argument("--repo", required=True, type=Path, help="clone of the authors' repository")
    ap.add_argument("--out", type=Path, default=Path("results/study/paper_published_tables"),
                    help="study folder, created if missing (default results/study/paper_published_tables)")
    ap.add_argument("--workers", type=int, default=2, help="local worker processes (default 2)")
    args = ap.parse_args(argv)
    check_output_dir(args.out, "--out")
    tables = authors_tables(args.repo)
    from ocp.study.__main__ import main as study

    grid = write_grid(args.out, tables)
    return study(["--grid", str(grid), "--out", str(args.out), "--workers", str(args.workers),
                  "--no-progress"])


if __name__ == "__main__":
    sys.exit(run(main, prog=PROG))
