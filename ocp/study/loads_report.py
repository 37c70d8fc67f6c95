"""Tables, chart and README of a study's shoulder loads (ocp.study.loads; issue 14).

Per condition the peak and the cycle-mean glenohumeral (GH) contact force per arm in body
weights, in the layout of the paper's Tables 2-9 (ocp.study.paper.layout; bold: the row's lowest
peak), a Fig. 4-style chart of the peak (ocp.study.figures.fig4_bars), the loads of the Fig. 3
case in the style of Fig. 3, ``loads.json`` / ``loads.csv`` with every case's summary, and
``README.md``, which answers with the numbers of this study: does the effort-optimal design also
minimise the shoulder load, and which configuration and gear minimise the peak GH force in each
condition.
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.stats import spearmanr

from exuchair.fileio import atomic_write_text
from exuchair.loads import write_plots
from exuchair.replay import replay
from exuchair.shoulder_loads import shoulder_loads
from ocp.study.figures import fig4_bars
from ocp.study.grid import Case, Condition, Grid
from ocp.study.paper import FIG3_CASE, csv_table, layout, markdown_table
from ocp.study.report import cell
from ocp.study.store import Entries, load_result

COLUMNS = ("config", "gear", "speed", "slope_deg", "objective", "gh_peak_N", "gh_peak_bw", "gh_mean_bw",
           "gh_peak_time_s", "gh_peak_phase", "shear_ratio_at_peak", "hand_peak_N", "muscle_sum_peak_N",
           "torque_identity_error", "path_torque_error_rel", "residual_path_max_Nm")
QUANTITIES = {"gh_peak_bw": "peak GH contact force per arm [body weight]",
              "gh_mean_bw": "cycle-mean GH contact force per arm [body weight]"}


@dataclass(frozen=True)
class CaseLoads:
    """The loads summary of one case (exuchair.shoulder_loads.summary), or why there is none."""

    case: Case
    summary: dict | None
    error: str = ""


def _value(loads: dict[Case, CaseLoads], case: Case, key: str) -> float | None:
    c = loads.get(case)
    return None if c is None or c.summary is None else float(c.summary[key])


def _text(loads: dict[Case, CaseLoads], entries: Entries, case: Case, key: str) -> str:
    v = _value(loads, case, key)
    if v is not None:
        return f"{v:.3f}"
    c = loads.get(case)
    return f"NA (loads: {c.error})" if c is not None else cell(entries, case, "objective")[1]


def best(loads: dict[Case, CaseLoads], cases: list[Case], key: str) -> tuple[Case | None, float | None]:
    """The case of lowest ``key`` among ``cases`` (None if none has loads)."""
    vals = [(v, c) for c in cases if (v := _value(loads, c, key)) is not None]
    if not vals:
        return None, None
    v, c = min(vals, key=lambda t: t[0])
    return c, v


def _write_tables(out: Path, grid: Grid, entries: Entries, loads: dict[Case, CaseLoads]) -> list[str]:
    """CSV + Markdown table per quantity and condition; returns the Markdown of all of them."""
    md = []
    for key, label in QUANTITIES.items():
        for cond in grid.conditions:
            def gear_of(config, k=key, c=cond):
                case, _ = best(loads, [Case(config, g, c) for g in grid.gears], k)
                return None if case is None else case.gear

            def text(config, g, k=key, c=cond):
                return _text(loads, entries, Case(config, g, c), k)

            def bold(config, g, k=key, c=cond):
                t = text(config, g)
                return f"**{t}**" if gear_of(config) == g else t

            header, rows = layout(grid.specs, grid.gears, text)
            stem = f"{key}_{cond.tag}"
            atomic_write_text(out / "tables" / f"{stem}.csv", csv_table(header, rows))
            table = markdown_table(header, layout(grid.specs, grid.gears, bold)[1])
            lines = [f"### {label}, {cond.label}", "", "Bold: the row's lowest value.", ""] + table + [""]
            atomic_write_text(out / "tables" / f"{stem}.md", "\n".join(lines))
            md += lines
    return md


def _write_records(out: Path, results: list[CaseLoads], meta: dict) -> None:
    rows = [{k: r.summary.get(k) for k in COLUMNS} for r in results if r.summary is not None]
    failed = [{"config": r.case.config, "gear": r.case.gear, "speed": r.case.cond.speed,
               "slope_deg": r.case.cond.slope_deg, "error": r.error} for r in results if r.summary is None]
    doc = {"run": meta, "cases": [r.summary for r in results if r.summary is not None], "failed": failed}
    atomic_write_text(out / "loads.json", json.dumps(doc, indent=1) + "\n")
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(COLUMNS), lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    atomic_write_text(out / "loads.csv", buf.getvalue())


def _answer(grid: Grid, loads: dict[Case, CaseLoads], cond: Condition) -> tuple[list[str], dict]:
    """One condition's effort optimum against its load optimum (table row and numbers)."""
    cases = [Case(c, g, cond) for c in grid.specs for g in grid.gears]
    j_case, j = best(loads, cases, "objective")
    f_case, f = best(loads, cases, "gh_peak_bw")
    if j_case is None:
        return [f"| {cond.label} | no case with loads | | | | |"], {}
    f_at_j = _value(loads, j_case, "gh_peak_bw")
    pairs = np.array([(_value(loads, c, "objective"), _value(loads, c, "gh_peak_bw")) for c in cases
                      if _value(loads, c, "gh_peak_bw") is not None])
    rho = float(spearmanr(pairs[:, 0], pairs[:, 1])[0]) if len(pairs) > 2 else math.nan
    same_gear = 0
    for config in grid.specs:
        row = [Case(config, g, cond) for g in grid.gears]
        gj, gf = best(loads, row, "objective")[0], best(loads, row, "gh_peak_bw")[0]
        same_gear += int(gj is not None and gf is not None and gj.gear == gf.gear)
    same = j_case == f_case
    line = (f"| {cond.label} | {j_case.config} {j_case.gear:g} (J {j:.5f}, {f_at_j:.3f} BW) | "
            f"{f_case.config} {f_case.gear:g} ({f:.3f} BW, J {_value(loads, f_case, 'objective'):.5f}) | "
            f"{'yes' if same else f'no: +{100 * (f_at_j / f - 1):.0f} %'} | {rho:+.2f} | "
            f"{same_gear} of {len(grid.specs)} |")
    return [line], {"effort_optimum": j_case, "load_optimum": f_case, "same": same}


def _answers(grid: Grid, loads: dict[Case, CaseLoads]) -> list[str]:
    lines = ["| condition | effort optimum (lowest J): configuration, gear | lowest peak GH force: "
             "configuration, gear | same design? (peak at the effort optimum over the lowest) | Spearman "
             "rho(J, peak GH) over all cases | configurations whose effort-optimal gear is load-optimal |",
             "| --- | --- | --- | --- | ---: | ---: |"]
    verdicts = []
    for cond in grid.conditions:
        row, info = _answer(grid, loads, cond)
        lines += row
        if info:
            f = info["load_optimum"]
            verdicts.append(f"{cond.label}: lowest peak GH force with {f.config} at i_r = {f.gear:g} "
                            f"({_value(loads, f, 'gh_peak_bw'):.3f} BW per arm); the effort optimum "
                            f"{'is' if info['same'] else 'is not'} the same design.")
    return lines + [""] + [f"- {v}" for v in verdicts]


def _headline(grid: Grid, loads: dict[Case, CaseLoads]) -> list[str]:
    config, gear, speed = FIG3_CASE
    cond = next((c for c in grid.conditions if abs(c.speed - speed) < 1e-9 and c.slope_deg == 0.0), None)
    if cond is None:
        return []
    rows = ["| case | J | peak GH [N] | peak GH [BW] | mean GH [BW] | shear/compression at peak | "
            "peak hand force, both hands [N] |", "| --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    a0_best, _ = best(loads, [Case("A0", g, cond) for g in grid.gears], "objective")
    for case in dict.fromkeys([Case(config, gear, cond), Case("A0", gear, cond), a0_best]):
        if case is None or _value(loads, case, "gh_peak_bw") is None:
            continue
        s = loads[case].summary
        rows.append(f"| {case.config}, i_r {case.gear:g}, {speed:g} m/s | {s['objective']:.5f} | "
                    f"{s['gh_peak_N']:.0f} | {s['gh_peak_bw']:.3f} | {s['gh_mean_bw']:.3f} | "
                    f"{s['shear_ratio_at_peak']:.2f} | {s['hand_peak_N']:.0f} |")
    return rows


def _fig3(out: Path, study: Path, grid: Grid) -> list[Path]:
    """The Fig. 3 case's muscle-force and shoulder-load figures, if the study holds it."""
    config, gear, speed = FIG3_CASE
    r = load_result(study, grid, config, gear, speed)
    if r is None:
        return []
    L = shoulder_loads(r, replay(r))
    return write_plots(L, out / f"fig3_loads_{config}_{gear:g}_{speed:.1f}.png")


README = """# Shoulder loads of the design study (issue 14; beyond the paper)

Generated by `python -m ocp.study.loads --study {study} --out {out}` from the {n} converged cases of
`{study}` ({failed} without loads). For every case: the Exudyn replay of one cycle, every DAS3
element's force from the EMA itself (agonists at a_ago, antagonists at a_ant; torque identity
max error {identity:.1e} of the peak EMA torque over all cases), the hand force of the
muscle-driven arm, and the glenohumeral (GH) contact force on the scapula by Newton-Euler on
humerus + forearm + hand (DAS3 scaled to the user, the user's segment masses), per arm, in body
weights (BW = {bw:.1f} N). Method, frames and limits: `exuchair/shoulder_loads.py`,
`exuchair/gh_force.py`, and the README section "Shoulder loads".

Where the paper's method ends: the EMA fixes the co-contraction. One activation drives all
agonist elements and one all antagonists, so these are the EMA's muscle forces and the GH forces
they produce, not those of an optimized load sharing (no GH stability constraint either).

## Does the effort-optimal design also minimise the shoulder load?

{answers}

## Headline cases (1.0 m/s, level)

{headline}

## Peak GH contact force per case (Fig. 4 layout)

![peak GH contact force per configuration and gear](fig4_gh_peak.png)

{fig3}

## Tables (paper Tables 2-9 layout)

{tables}

## Files and run time

`tables/gh_peak_bw_<condition>.{{csv,md}}`, `tables/gh_mean_bw_<condition>.{{csv,md}}`,
`loads.json` (every case's summary: GH force, its direction relative to the glenoid, hand force,
muscle forces, residual moments), `loads.csv`, `fig4_gh_peak.png`{fig3_files}.

Wall time of the loads pass: {wall:.1f} s with {workers} worker processes on this machine
({cpus} CPUs, 1-minute load average {load:.1f} at the start; shared with other jobs), DAS3
evaluations of the configurations included unless cached.
"""


def write_loads_report(out: Path, study: Path, grid: Grid, entries: Entries, results: list[CaseLoads],
                       meta: dict) -> list[str]:
    """Every output of the loads pass into ``out``; returns one line per output."""
    loads = {r.case: r for r in results}
    (out / "tables").mkdir(parents=True, exist_ok=True)
    _write_records(out, results, meta)
    tables = _write_tables(out, grid, entries, loads)
    fig4_bars(out / "fig4_gh_peak.png", grid, lambda case: _value(loads, case, "gh_peak_bw"),
              "peak GH force [BW]")
    figs = _fig3(out, study, grid)
    ok = [r.summary for r in results if r.summary is not None]
    fig3 = "\n\n".join(f"![{p.stem}]({p.name})" for p in figs)
    text = README.format(
        study=study, out=out, n=len(ok), failed=len(results) - len(ok),
        identity=max((s["torque_identity_error"] for s in ok), default=math.nan),
        bw=ok[0]["body_weight_N"] if ok else math.nan, answers="\n".join(_answers(grid, loads)),
        headline="\n".join(_headline(grid, loads)), fig3=("## Fig. 3 case\n\n" + fig3) if figs else "",
        tables="\n".join(tables), fig3_files="".join(f", `{p.name}`" for p in figs),
        wall=meta["wall_time_s"], workers=meta["workers"], cpus=meta["cpus"], load=meta["load_average_start"])
    atomic_write_text(out / "README.md", text)
    return [f"loads       -> {out / 'loads.json'} ({len(ok)} cases)", f"tables      -> {out / 'tables'}",
            f"figure      -> {out / 'fig4_gh_peak.png'}", *[f"figure      -> {p}" for p in figs],
            f"README      -> {out / 'README.md'}"]
