"""Figures of the design study (paper Figs. 3-8), PNG written atomically (no pyplot backend needed).

- Fig. 3: traces of one cycle (B2, i_r = 1.75, 1.0 m/s), drawn by ``ocp.figures.fig3_traces``.
- Fig. 4: objective J (Eq. 14) per configuration and gear, one panel per condition.
- Fig. 5/6: maximal agonist torque tau_ago_max (Eq. 8) along the simulated cycle against lever
  angle and lever speed, points coloured by the agonist excitation u_ago (A0 vs B2, C2 vs B2).
- Fig. 7: generalized gravity torque on the lever in propulsion, k_g1 (Eq. 4), B2 vs C2.
- Fig. 8: cadence 1/t2 of A0 and B2 against gear, per condition, effort optimum marked with *.
Figures whose cases are not in the grid (or did not converge) are skipped.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from exuchair.dynamics import dynamics
from exuchair.result import Result
from ocp.figures import fig3_traces, save
from ocp.study.grid import Case, Grid
from ocp.study.paper import FIG3_CASE, FIG_GEAR, FIG_SPEED
from ocp.study.store import Entries, load_result


def fig4_bars(path: Path, grid: Grid, value: Callable[[Case], float | None], ylabel: str) -> Path:
    """Fig. 4 layout: bars of ``value(case)`` (None: NA) per configuration (groups) and gear ratio
    (bars), one panel per condition."""
    n = len(grid.conditions)
    fig = Figure(figsize=(10, 2.8 * n))
    axes = fig.subplots(n, 1, squeeze=False)
    configs, gears = list(grid.specs), list(grid.gears)
    width = 0.8 / len(gears)
    colors = matplotlib.colormaps["viridis"](np.linspace(0.05, 0.95, len(gears)))
    for ax, cond, letter in zip(axes[:, 0], grid.conditions, "abcdefghij", strict=False):
        top = 0.0
        for j, g in enumerate(gears):
            xs = np.arange(len(configs)) + (j - (len(gears) - 1) / 2) * width
            for x, c in zip(xs, configs, strict=True):
                v = value(Case(c, g, cond))
                if v is not None:
                    label = f"i_r={g:g}" if c == configs[0] else None
                    ax.bar(x, v, width, color=colors[j], label=label)
                    top = max(top, v)
                else:
                    ax.text(x, 0, "NA", rotation=90, ha="center", va="bottom", fontsize=6, color="C3")
        ax.set_xticks(np.arange(len(configs)), configs)
        ax.set_ylabel(ylabel)
        ax.set_title(f"({letter}) {cond.label}", fontsize=10, loc="left")
        ax.set_ylim(0, 1.08 * top if top > 0 else 1)
        ax.grid(axis="y", alpha=0.3)
    if axes[0, 0].get_legend_handles_labels()[0]:  # no bars at all when nothing converged
        axes[0, 0].legend(ncol=len(gears), fontsize=7, loc="upper center", bbox_to_anchor=(0.5, 1.35))
    fig.tight_layout()
    save(fig, path)
    return path


def fig4_objective(out: Path, grid: Grid, entries: Entries) -> Path:
    """Fig. 4: bars of J per configuration (groups) and gear ratio (bars), one panel per condition."""

    def objective(case: Case) -> float | None:
        e = entries.get(case)
        return e.objective if e is not None and e.ok else None

    return fig4_bars(out / "fig4_objective.png", grid, objective, "objective J")


def fig8_cadence(out: Path, grid: Grid, entries: Entries) -> Path | None:
    """Fig. 8: cadence 1/t2 [Hz] of A0 and B2 against gear ratio; * marks each curve's lowest J."""
    configs = [c for c in ("A0", "B2") if c in grid.specs]
    if not configs:
        return None
    fig = Figure(figsize=(7.5, 4.5))
    ax = fig.subplots()
    styles = {"A0": "--", "B2": "-"}
    for k, cond in enumerate(grid.conditions):
        for c in configs:
            pts = [(g, entries[Case(c, g, cond)]) for g in grid.gears
                   if Case(c, g, cond) in entries and entries[Case(c, g, cond)].ok]
            if not pts:
                continue
            g = np.array([p[0] for p in pts])
            cad = np.array([p[1].cadence for p in pts])
            J = np.array([p[1].objective for p in pts])
            ax.plot(g, cad, styles[c], color=f"C{k}", marker="o", ms=3, label=f"{c}, {cond.label}")
            i = int(np.argmin(J))
            ax.plot(g[i], cad[i], "*", color=f"C{k}", ms=14, mec="k")
    ax.set_xlabel("gear ratio i_r")
    ax.set_ylabel("cadence 1/t2 [cycles/s]")
    ax.set_title("Cadence of A0 (dashed) and B2 (solid); * lowest effort J (Eq. 14) of each curve",
                 fontsize=9)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, ncol=2)
    else:
        ax.text(0.5, 0.5, "no converged case", transform=ax.transAxes, ha="center", color="C3")
    ax.grid(alpha=0.3)
    path = out / "fig8_cadence.png"
    save(fig, path)
    return path


def fig56_capacity(results: list[Result], path: Path, title: str) -> Path:
    """Figs. 5/6: tau_ago_max(gamma, gamma_dot) (Eq. 8) along the simulated cycle, coloured by u_ago."""
    fig = Figure(figsize=(11, 4.3))
    ax = fig.subplots(1, 2, sharey=True)
    markers = ["o", "^", "s"]
    sc = None
    vmax = max(float(np.max(r.u_ago)) for r in results)  # colour scale up to the highest excitation
    for r, m in zip(results, markers, strict=False):
        cap, _ = r.ema.evaluate(r.gamma, r.gamma_dot)
        for a, x in zip(ax, (np.degrees(r.gamma), np.degrees(r.gamma_dot)), strict=True):
            a.plot(x, cap, color="0.6", lw=0.7, zorder=1)
            sc = a.scatter(x, cap, c=r.u_ago, cmap="jet", vmin=0, vmax=vmax, s=16, marker=m,
                           edgecolors="k", linewidths=0.2, zorder=2, label=r.config)
    ax[0].set_xlabel("lever angle gamma [deg]")
    ax[1].set_xlabel("lever speed gamma_dot [deg/s]")
    ax[0].set_ylabel("available agonist torque tau_ago_max [N m]")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.colorbar(sc, ax=ax, label="agonist excitation u_ago [-]")
    fig.suptitle(title, fontsize=10)
    save(fig, path)
    return path


def fig7_gravity(results: list[Result], path: Path) -> Path:
    """Fig. 7: k_g1(gamma) of Eq. 4 along the propulsion phase (level ground), per configuration."""
    fig = Figure(figsize=(10, 4))
    ax = fig.subplots(1, 2, sharey=True)
    means = []
    for k, r in enumerate(results):
        sel = r.phase == 1
        g = r.gamma[sel]
        kg = np.asarray(dynamics(r.params).gravity_torque(g[None, :])).ravel()
        pct = 100.0 * r.t[sel] / r.t1
        means.append(kg.mean())
        ax[0].plot(pct, kg, f"C{k}", label=f"{r.config}: mean {kg.mean():.2f} N m")
        ax[1].plot(np.degrees(g), kg, f"C{k}", label=r.config)
    ax[0].set_xlabel("propulsion phase [%]")
    ax[1].set_xlabel("lever angle gamma [deg]")
    ax[0].set_ylabel("gravity torque on the lever k_g1 [N m]")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    diff = f"; mean {results[0].config} - {results[1].config} = {means[0] - means[1]:.2f} N m" \
        if len(means) == 2 else ""
    fig.suptitle(f"Generalized gravity torque in propulsion (Eq. 4), i_r = {results[0].gear:g}, "
                 f"v = {results[0].speed:g} m/s, level{diff}", fontsize=10)
    save(fig, path)
    return path


def fig3_case(out: Path, grid: Grid) -> Path | None:
    """Fig. 3 of the study's FIG3_CASE, or None when the study does not hold it converged."""
    config, gear, speed = FIG3_CASE
    r = load_result(out, grid, config, gear, speed)
    if r is None:
        return None
    path = out / f"fig3_traces_{config}_{gear:g}_{speed:.1f}.png"  # fig3_traces_B2_1.75_1.0.png
    fig3_traces(r, path)
    return path


def fig56_case(out: Path, grid: Grid, other: str, number: int) -> Path | None:
    """Fig. ``number`` (5 or 6): ``other`` against B2 at FIG_GEAR, FIG_SPEED, or None without both."""
    r, b2 = (load_result(out, grid, c, FIG_GEAR, FIG_SPEED) for c in (other, "B2"))
    if r is None or b2 is None:
        return None
    tag = f"i_r = {FIG_GEAR:g}, v = {FIG_SPEED:g} m/s, level"
    return fig56_capacity([r, b2], out / f"fig{number}_capacity_{other}_B2.png",
                          f"Fig. {number}: available agonist torque along the cycle, {other} vs B2, {tag}")


def fig7_case(out: Path, grid: Grid) -> Path | None:
    """Fig. 7: B2 against C2 at FIG_GEAR, FIG_SPEED, or None without both."""
    b2, c2 = (load_result(out, grid, c, FIG_GEAR, FIG_SPEED) for c in ("B2", "C2"))
    return fig7_gravity([b2, c2], out / "fig7_gravity_B2_C2.png") if b2 and c2 else None
