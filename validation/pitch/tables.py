"""Outputs of the pitch pass (validation.pitch.run.PitchPass): per condition the caster-lift
table and the CoM-shift table in the paper's layout (ocp.study.paper.layout), a CSV of every
row, two charts and the README with the answers."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from exuchair.fileio import atomic_write_text, save_figure
from exuchair.pitch_statics import system_com, tipping_slope
from exuchair.result import Result
from ocp.study.grid import Case, Condition
from ocp.study.paper import layout, markdown_table
from validation.pitch.run import ROW_KEYS, PitchPass, needed_shift, shifted


def lift_text(p: PitchPass, case: Case) -> str:
    """Cell of the lift table: min caster force / static at rest, or how long the casters
    were lifted, or when the chair tipped over; NA where the study did not converge."""
    e = p.entries.get(case)
    if e is None or not e.ok:
        return "NA"
    row = p.base[case]
    if row["tipped_over_time_s"] is not None:
        return f"tips {row['tipped_over_time_s']:.2f} s"
    if row["lifts"]:
        return f"lift {row['lift_duration_s']:.2f} s"
    return f"{row['caster_min_share']:.2f}"


def shift_text(p: PitchPass, case: Case) -> str:
    """Cell of the CoM table: the first swept shift [cm] at which the case keeps its casters down."""
    e = p.entries.get(case)
    if e is None or not e.ok:
        return "NA"
    s = needed_shift(p, case)
    return f"> {100 * p.shifts[-1]:g}" if s is None else f"{100 * s:g}"


def com_at(p: PitchPass, case: Case, shift: float, study: Path) -> tuple[float, float]:
    """(system CoM ahead of the rear axle [m], static margin [deg]) of a case at rest at gamma(0)."""
    r = shifted(Result.load(case.path(study)), shift)
    _, com = system_com(r.params, float(r.gamma[0]))
    return float(com[0] - r.params.chair.axle_x), math.degrees(tipping_slope(r.params, float(r.gamma[0])))


def _table(p: PitchPass, cond: Condition, text) -> tuple[list[str], list[list[str]]]:
    return layout(p.grid.specs, p.grid.gears, lambda c, g: text(p, Case(c, g, cond)))


def write_tables(out: Path, p: PitchPass) -> dict[str, list[str]]:
    """CSV + Markdown per condition and kind ('lift', 'com_shift'); returns the Markdown lines."""
    md = {}
    for cond in p.grid.conditions:
        for kind, text in (("lift", lift_text), ("com_shift", shift_text)):
            header, rows = _table(p, cond, text)
            buf = io.StringIO()
            csv.writer(buf, lineterminator="\n").writerows([header] + rows)
            atomic_write_text(out / "tables" / f"{kind}_{cond.tag}.csv", buf.getvalue())
            lines = markdown_table(header, rows)
            atomic_write_text(out / "tables" / f"{kind}_{cond.tag}.md", "\n".join(lines) + "\n")
            md[f"{kind}_{cond.tag}"] = lines
    return md


def write_rows(out: Path, p: PitchPass) -> Path:
    """cases.csv: every converged case's row at the default CoM and its needed shift [m]."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["config", "gear", "speed", "slope_deg", *ROW_KEYS, "com_ahead_m", "needed_shift_m"])
    for case, row in p.base.items():
        s = needed_shift(p, case)
        w.writerow([case.config, case.gear, case.cond.speed, case.cond.slope_deg,
                    *(row[k] for k in ROW_KEYS), row["com_ahead_m"], "" if s is None else s])
    atomic_write_text(out / "cases.csv", buf.getvalue())
    return out / "cases.csv"


def margin_figure(p: PitchPass) -> Figure:
    """Per condition: min caster force / static (colour) of every case; L = lifted [s], T = tipped."""
    conds = list(p.grid.conditions)
    cols = 2 if len(conds) > 1 else 1
    rows_n = math.ceil(len(conds) / cols)
    fig = Figure(figsize=(5.6 * cols + 1.0, 3.3 * rows_n + 0.6), layout="constrained")
    axs = np.atleast_1d(fig.subplots(rows_n, cols, squeeze=False)).ravel()
    configs, gears = list(p.grid.specs), list(p.grid.gears)
    im = None
    for ax, cond in zip(axs, conds, strict=False):
        val = np.full((len(configs), len(gears)), np.nan)
        for i, c in enumerate(configs):
            for j, g in enumerate(gears):
                case = Case(c, g, cond)
                row = p.base.get(case)
                if row is None:
                    ax.text(j, i, "NA", ha="center", va="center", fontsize=7, color="0.5")
                elif row["lifts"]:
                    mark = "T" if row["tipped_over_time_s"] is not None else f"L{row['lift_duration_s']:.2f}"
                    ax.text(j, i, mark, ha="center", va="center", fontsize=7, color="k")
                else:
                    val[i, j] = row["caster_min_share"]
        im = ax.imshow(val, vmin=0.0, vmax=1.0, cmap="viridis", aspect="auto")
        ax.set_xticks(range(len(gears)), [f"{g:g}" for g in gears], fontsize=8)
        ax.set_yticks(range(len(configs)), configs, fontsize=8)
        ax.set_xlabel("gear ratio i_r")
        ax.set_title(cond.label, fontsize=10)
    for ax in axs[len(conds):]:
        ax.set_visible(False)
    if im is not None:
        fig.colorbar(im, ax=list(axs[: len(conds)]), shrink=0.6, label="min caster force / at rest")
    fig.suptitle("Caster load over the cycle in the pitch model (L: lifted for that many s; T: tipped over)")
    return fig


def sweep_figure(p: PitchPass) -> Figure:
    """Share of converged cases that lift their casters against the CoM shift, per condition."""
    fig = Figure(figsize=(6.5, 4.0))
    ax = fig.subplots()
    xs = (0.0, *p.shifts)
    for cond in p.grid.conditions:
        cases = [c for c in p.base if c.cond == cond]
        if not cases:
            continue
        need = [needed_shift(p, c) for c in cases]
        share = [100.0 * sum(1 for n in need if n is None or n > s + 1e-12) / len(cases) for s in xs]
        ax.plot(100 * np.array(xs), share, "o-", label=cond.label)
    ax.set_xlabel("seated body's CoM moved forward [cm]")
    ax.set_ylabel("cases whose casters lift [%]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def write_outputs(out: Path, p: PitchPass, study: Path, meta: dict) -> Path:
    """Every output file; returns the README's path."""
    (out / "tables").mkdir(parents=True, exist_ok=True)
    md = write_tables(out, p)
    write_rows(out, p)
    save_figure(margin_figure(p), out / "caster_margin.png", dpi=100)
    save_figure(sweep_figure(p), out / "com_sweep.png", dpi=100)
    summary = summary_rows(p, study)
    doc = {"run": meta, "summary": summary}
    atomic_write_text(out / "index.json", json.dumps(doc, indent=1) + "\n")
    return write_readme(out, p, md, summary, meta)


def summary_rows(p: PitchPass, study: Path) -> list[dict]:
    """Per condition: cases, how many lift and tip, and the CoM needed for none to lift."""
    rows = []
    for cond in p.grid.conditions:
        cases = [c for c in p.base if c.cond == cond]
        lifting = [c for c in cases if p.base[c]["lifts"]]
        thr, worst = p.threshold.get(cond, (0.0, None))
        d = com_at(p, worst, thr if thr is not None else p.shifts[-1], study) if worst else None
        rows.append({"condition": cond.label, "tag": cond.tag, "converged": len(cases), "lift": len(lifting),
                     "tip": sum(1 for c in cases if p.base[c]["tipped_over_time_s"] is not None),
                     "lifting": [f"{c.config} {c.gear:g}" for c in lifting],
                     "threshold_shift_m": thr,
                     "threshold_case": f"{worst.config} {worst.gear:g}" if worst else None,
                     "threshold_com_ahead_m": d[0] if d else None,
                     "threshold_margin_deg": d[1] if d else None})
    return rows


def _readme_summary(summary: list[dict], p: PitchPass) -> list[str]:
    lines = ["| condition | converged | casters lift | tip over | CoM shift for none to lift | "
             "last case to stop | its CoM ahead of the axle / static margin |",
             "| --- | ---: | ---: | ---: | ---: | --- | --- |"]
    for s in summary:
        thr = s["threshold_shift_m"]
        shift = f"> {100 * p.shifts[-1]:g} cm" if thr is None else f"{100 * thr:.1f} cm"
        com = "-" if s["threshold_com_ahead_m"] is None else (
            f"{100 * s['threshold_com_ahead_m']:.1f} cm / {s['threshold_margin_deg']:.1f} deg")
        lines.append(f"| {s['condition']} | {s['converged']} | {s['lift']} | {s['tip']} | {shift} | "
                     f"{s['threshold_case'] or '-'} | {com} |")
    return lines


def _parameter_lines(meta: dict) -> list[str]:
    """The pitch parameters the cases were replayed with (from the first case's file)."""
    q = meta.get("pitch_params")
    if not q:
        return []
    cells = ", ".join(f"`{k}` {v:.4g}" for k, v in q.items())
    return [f"Pitch parameters (SI; `[pitch]` of exuchair/params.py, positions relative to the rear "
            f"axle): {cells}.", ""]


def write_readme(out: Path, p: PitchPass, md: dict, summary: list[dict], meta: dict) -> Path:
    """results/pitch/README.md: how it was made, the answers, the tables."""
    step_cm = 100 * (p.shifts[1] - p.shifts[0]) if len(p.shifts) > 1 else 100 * p.shifts[0]
    text = [
        "# Caster lift and rear tipping of every optimal cycle (pitch model)", "",
        "Generated by", "", f"    {meta['command']}", "",
        f"from the study in `{meta['study']}`: every converged case replayed open loop for one cycle in "
        "the pitch model (`exuchair/pitch_model.py`: chair and trunk free to pitch on rear wheels and "
        "unilateral casters), then the seated body's CoM moved forward in steps of "
        f"{step_cm:g} cm (cases that still lift only) and bisected per condition.",
        f"Cost: {meta['seconds']:.0f} s for {meta['replays']} replays with {meta['workers']} worker(s); "
        f"1-minute load average {meta['load_start']:.1f} at the start, {meta['load_end']:.1f} at the end "
        "(the machine is shared).", "",
        "Lift table cells: the lowest caster normal force over the cycle as a share of the caster force "
        "at rest (user holding the lever at gamma(0) on the same slope); `lift X s`: the casters left the "
        "ground for X s in total; `tips T s`: the chair pitched back beyond 30 deg at T (replay ended); "
        "NA: the study did not converge. CoM table cells: the first swept forward shift of the seated "
        "body's CoM [cm] at which the casters stay down over the cycle.", "",
        "## Summary", "", *_readme_summary(summary, p), "",
        *_parameter_lines(meta),
        "![caster margin per case](caster_margin.png)", "",
        "![lifting cases against CoM shift](com_sweep.png)", "",
    ]
    for cond in p.grid.conditions:
        text += [f"## {cond.label}", "", "Caster lift:", "", *md[f"lift_{cond.tag}"], "",
                 "CoM shift needed [cm]:", "", *md[f"com_shift_{cond.tag}"], ""]
    path = out / "README.md"
    atomic_write_text(path, "\n".join(text))
    return path
