"""Tables, paper comparison and findings of a design study (paper Tables 2-9, Sec. 3).

Everything here reads the study index entries (``ocp.study.store.Entry``) and writes text files
atomically: per condition an objective table and a duty-cycle table (CSV + Markdown, paper
layout: configurations in rows, gear ratios in columns, NA + IPOPT status where a case did not
converge), ``comparison.md`` (our numbers beside the paper's), ``findings.md`` (the paper's
claims checked with numbers), and, against a second study, ``versus.md``; ``write_report``
adds the figures (``ocp.study.figures``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from concurrent.futures import Executor
from functools import partial
from pathlib import Path

import numpy as np

from exuchair.child_process import run_jobs
from exuchair.dynamics import dynamics
from exuchair.fileio import atomic_write_text
from ocp.study.cells import NA_LEGEND, QUANTITIES, best_gear, cell, fmt
from ocp.study.comparison import write_comparison
from ocp.study.grid import Case, Condition, Grid
from ocp.study.paper import (
    FIG_GEAR,
    FIG_SPEED,
    PAPER_BEST_GEAR_B2,
    cond_key,
    csv_table,
    layout,
    markdown_table,
    table_number,
)
from ocp.study.store import Entries, load_grid_from_index, load_result, scan


def _text(entries: Entries, cond: Condition, quantity: str, best: dict | None, config: str, g: float) -> str:
    """A table cell's text, bold where g is the row's lowest-objective gear (if ``best`` is given)."""
    t = cell(entries, Case(config, g, cond), quantity)[1]
    g_best = best.get(config) if best else None
    return f"**{t}**" if g_best is not None and abs(g - g_best) < 1e-12 else t


def write_tables(out: Path, grid: Grid, entries: Entries) -> list[Path]:
    """Objective and duty-cycle tables per condition, CSV and Markdown (paper Tables 2-9 layout)."""
    written = []
    (out / "tables").mkdir(exist_ok=True)
    md_all = ["# Study tables", "", "Rows: configurations (paper Fig. 2); columns: gear ratio i_r.", ""]
    for quantity, (label, _, _) in QUANTITIES.items():
        for cond in grid.conditions:
            best = {c: best_gear(entries, grid, c, cond)[0] for c in grid.specs}
            header, rows = layout(grid.specs, grid.gears, partial(_text, entries, cond, quantity, None))
            _, md_rows = layout(grid.specs, grid.gears, partial(_text, entries, cond, quantity, best))
            stem = f"{quantity}_{cond.tag}"
            path = out / "tables" / f"{stem}.csv"
            atomic_write_text(path, csv_table(header, rows))
            written.append(path)
            num = table_number(quantity, cond)
            title = f"{label}, {cond.label}" + (f" (layout of paper {num})" if num else "")
            legend = "Bold: the gear ratio of lowest objective J in the row. " + NA_LEGEND
            lines = [f"## {title}", "", legend, ""]
            lines += markdown_table(header, md_rows)
            atomic_write_text(out / "tables" / f"{stem}.md", "\n".join(lines) + "\n")
            written.append(out / "tables" / f"{stem}.md")
            md_all += lines + [""]
    atomic_write_text(out / "tables.md", "\n".join(md_all))
    written.append(out / "tables.md")
    return written


def _groups(grid: Grid) -> dict[str, list[str]]:
    return {g: [f"{g}{k}" for k in (1, 2, 3) if f"{g}{k}" in grid.specs] for g in ("B", "C")}


def _b_beats_a0(grid: Grid, entries: Entries, conds: list[Condition]) -> list[str]:
    members = _groups(grid)["B"]
    if "A0" not in grid.specs or not members:
        return []
    parts, holds = [], True
    for cond in conds:
        _, a = best_gear(entries, grid, "A0", cond)
        bs = {c: best_gear(entries, grid, c, cond)[1] for c in members}
        if a is None or any(v is None for v in bs.values()):
            parts.append(f"{cond.label}: incomplete")
            holds = False
            continue
        worst_b = max(bs.values())
        holds &= worst_b < a
        listed = ", ".join(f"{c} {v:.5f}" for c, v in bs.items())
        ratio = bs.get("B2", worst_b) / a
        parts.append(f"{cond.label}: best J A0 {a:.5f}, B {listed} (B2/A0 = {ratio:.2f})")
    return [f"- **B beats A0 in every condition** (each B configuration at its best gear below A0 at "
            f"its best gear): {'HOLDS' if holds else 'DOES NOT HOLD'}. " + "; ".join(parts) + "."]


def _c_versus_a0(grid: Grid, entries: Entries, conds: list[Condition]) -> list[str]:
    members = _groups(grid)["C"]
    if "A0" not in grid.specs or not members:
        return []
    parts = []
    ratios = []
    for cond in conds:
        _, a = best_gear(entries, grid, "A0", cond)
        cs = {c: best_gear(entries, grid, c, cond)[1] for c in members}
        if a is None or any(v is None for v in cs.values()):
            parts.append(f"{cond.label}: incomplete")
            continue
        rr = {c: v / a for c, v in cs.items()}
        ratios += list(rr.values())
        listed = ", ".join(f"{c} {v:.2f}" for c, v in rr.items())
        parts.append(f"{cond.label}: best-C/best-A0 = {listed}")
    verdict = "HOLDS" if ratios and min(ratios) > 0.9 else "DOES NOT HOLD"
    return [f"- **C comparable to or worse than A0** (ratio of best objectives >= 0.9 taken as "
            f"comparable): {verdict}. " + "; ".join(parts) + "."]


def _best_lever_length(grid: Grid, entries: Entries, conds: list[Condition]) -> list[str]:
    out = []
    for grp, members in _groups(grid).items():
        if len(members) != 3:
            continue
        parts, holds = [], True
        for cond in conds:
            vals = {c: best_gear(entries, grid, c, cond)[1] for c in members}
            if any(v is None for v in vals.values()):
                holds = False
                parts.append(f"{cond.label}: incomplete")
                continue
            winner = min(vals, key=vals.get)
            holds &= winner == f"{grp}2"
            listed = ", ".join(f"{c} {v:.5f}" for c, v in vals.items())
            parts.append(f"{cond.label}: {listed} -> {winner}")
        out.append(f"- **L = 0.5 m best within group {grp}** (lowest best-gear objective): "
                   f"{'HOLDS' if holds else 'DOES NOT HOLD'}. " + "; ".join(parts) + ".")
    return out


def _best_gear_b2(grid: Grid, entries: Entries, conds: list[Condition]) -> list[str]:
    if "B2" not in grid.specs:
        return []
    parts = []
    for cond in conds:
        g, v = best_gear(entries, grid, "B2", cond)
        ref = PAPER_BEST_GEAR_B2.get(cond_key(cond), "-")
        parts.append(f"{cond.label}: {fmt(g, '{:g}')} (J {fmt(v)}; paper {ref})")
    return ["- **Best gear of B2** (rises with speed, falls on the slope): " + "; ".join(parts) + "."]


def _duty_cycle(grid: Grid, entries: Entries, conds: list[Condition]) -> list[str]:
    """Duty cycle against gear and speed (Tables 6-9)."""
    rises = total = 0
    for config in grid.specs:
        for cond in conds:
            d = [cell(entries, Case(config, g, cond), "duty_cycle")[0] for g in grid.gears]
            for a, b in zip(d, d[1:], strict=False):
                if a is not None and b is not None:
                    total += 1
                    rises += b > a
    out = [f"- **Duty cycle rises with gear**: in {rises} of {total} neighbouring-gear pairs (all "
           f"configurations and conditions)."]
    level = sorted((c for c in conds if c.slope_deg == 0.0), key=lambda c: c.speed)
    falls = tot = 0
    for config in grid.specs:
        for g in grid.gears:
            d = [cell(entries, Case(config, g, c), "duty_cycle")[0] for c in level]
            for a, b in zip(d, d[1:], strict=False):
                if a is not None and b is not None:
                    tot += 1
                    falls += b < a
    out.append(f"- **Duty cycle falls with speed** (level ground): in {falls} of {tot} "
               "neighbouring-speed pairs.")
    return out


def _cadence(grid: Grid, entries: Entries, conds: list[Condition]) -> list[str]:
    """Fig. 8: cadence against gear, A0 and B2."""
    if not {"A0", "B2"} <= set(grid.specs):
        return []
    dec = pairs = lower = both = 0
    exceptions = []
    for cond in conds:
        for config in ("A0", "B2"):
            cad = [(g, entries.get(Case(config, g, cond))) for g in grid.gears]
            cad = [(g, e.cadence) for g, e in cad if e is not None and e.ok]
            for (g0, a), (g1, b) in zip(cad, cad[1:], strict=False):
                pairs += 1
                dec += b < a
                if b >= a:
                    exceptions.append(f"{config} {cond.label} i_r {g0:g}->{g1:g}: {a:.2f}->{b:.2f} Hz")
        for g in grid.gears:
            ea, eb = entries.get(Case("A0", g, cond)), entries.get(Case("B2", g, cond))
            if ea is not None and eb is not None and ea.ok and eb.ok:
                both += 1
                lower += eb.cadence < ea.cadence
    return [f"- **Cadence falls with gear (Fig. 8)**: in {dec} of {pairs} neighbouring-gear pairs of "
            f"A0 "
            f"and B2; exceptions: {'; '.join(exceptions) or 'none'}. **B2 cadence below A0** at the "
            f"same gear and condition: {lower} of {both} cases."]


def _not_converged(grid: Grid, entries: Entries, conds: list[Condition]) -> list[str]:
    na = [f"{c.config} i_r={c.gear:g} at {c.cond.label} ({e.status}"
          + (f", chain broke at {e.failed_at})" if e.failed_at else ")")
          for c, e in entries.items() if not e.ok]
    na_combos = sorted({(c.gear, c.cond.speed, c.cond.slope_deg) for c, e in entries.items() if not e.ok})
    combos = ", ".join(f"i_r {g:g} at {v:g} m/s {s:g} deg" for g, v, s in na_combos) or "none"
    return [f"- **Not converged**: {len(na)} cases; gear/condition combinations: {combos} "
            f"(paper: i_r 0.5 at 1.0 m/s; 0.5 and 0.75 at 1.5 m/s, all configurations). Cases: "
            + ("; ".join(na) if na else "none") + "."]


CLAIMS = (_b_beats_a0, _c_versus_a0, _best_lever_length, _best_gear_b2, _duty_cycle, _cadence, _not_converged)


def findings(grid: Grid, entries: Entries) -> list[str]:
    """The paper's claims of Sec. 3 checked on this study, one Markdown bullet each, with numbers."""
    conds = list(grid.conditions)
    return [line for claim in CLAIMS for line in claim(grid, entries, conds)]


def mechanism_notes(out: Path, grid: Grid) -> list[str]:
    """Numbers behind Figs. 5-7 (i_r = 1, 1.0 m/s level): agonist capacity in propulsion, gravity torque."""
    res = {c: load_result(out, grid, c, FIG_GEAR, FIG_SPEED) for c in ("A0", "B2", "C2")}
    lines = []
    cap = {}
    for c, r in res.items():
        if r is None:
            continue
        sel = r.phase == 1
        ago, _ = r.ema.evaluate(r.gamma, r.gamma_dot)
        cap[c] = (float(np.mean(ago[sel])), float(np.mean(ago[~sel])), float(np.max(r.u_ago)))
    if cap:
        listed = "; ".join(f"{c} {a:.0f} / {b:.0f} N m, u_max {u:.2f}" for c, (a, b, u) in cap.items())
        ratios = "".join(f"; {x}/{y} in propulsion: {cap[x][0] / cap[y][0]:.2f}"
                         for x, y in (("B2", "A0"), ("B2", "C2")) if {x, y} <= cap.keys())
        lines.append("- **Available agonist torque (Figs. 5/6, Eq. 8)**, mean tau_ago_max over the "
                     f"propulsion / recovery nodes, peak u_ago: {listed}{ratios}.")
    if res["B2"] is not None and res["C2"] is not None:
        kg = {}
        for c in ("B2", "C2"):
            r = res[c]
            g = r.gamma[r.phase == 1]
            kg[c] = np.asarray(dynamics(r.params).gravity_torque(g[None, :])).ravel()
        rng = {c: f"{v.min():.2f} .. {v.max():.2f} N m (mean {v.mean():.2f})" for c, v in kg.items()}
        diff = kg["B2"].mean() - kg["C2"].mean()
        lines.append("- **Gravity torque on the lever in propulsion (Fig. 7, k_g1 of Eq. 4)**: "
                     f"B2 {rng['B2']}, "
                     f"C2 {rng['C2']}: B2 higher by {diff:.2f} N m on average (paper: about 6 N m).")
    return lines


def write_findings(out: Path, grid: Grid, entries: Entries, meta: dict | None) -> Path:
    """``findings.md``: the run's metadata, the paper's claims checked, the numbers behind Figs. 5-7."""
    lines = ["# Findings of the paper checked on this study (generated)", ""]
    if meta:
        lines += [f"Study run: wall time {meta.get('wall_time_s')} s on {meta.get('backend')}, "
                  f"{meta.get('builds')} OCP builds ({meta.get('build_s')} s), {meta.get('solves')} solves "
                  f"({meta.get('solve_s')} s of IPOPT), load average at start {meta.get('loadavg_start')}, "
                  f"at end {meta.get('loadavg_end')}, {meta.get('finished_utc')} UTC.", ""]
    lines += findings(grid, entries) + mechanism_notes(out, grid)
    atomic_write_text(out / "findings.md", "\n".join(lines) + "\n")
    return out / "findings.md"


def write_versus(out: Path, grid: Grid, entries: Entries, other_dir: Path) -> Path:
    """``versus.md``: this study against another (e.g. isometric vs as built), cell by cell."""
    other_grid = load_grid_from_index(other_dir)
    other = scan(other_dir, other_grid)
    name_a, name_b = str(out), str(other_dir)
    lines = [f"# {name_a} versus {name_b}", "",
             f"Change of the objective J from {name_b} (B) to {name_a} (A): 100 (J_A / J_B - 1) %.", "",
             "| condition | cells | median change | min | max | optimal gear changed |",
             "| --- | ---: | ---: | ---: | ---: | --- |"]
    detail = ["", "## Optimal gear and its objective per configuration: A / B", "",
              "| Configuration | " + " | ".join(c.label for c in grid.conditions) + " |",
              "| --- " + "| --- " * len(grid.conditions) + "|"]
    for cond in grid.conditions:
        ch, moved = [], []
        for config in grid.specs:
            for g in grid.gears:
                a = cell(entries, Case(config, g, cond), "objective")[0]
                b = cell(other, Case(config, g, cond), "objective")[0]
                if a is not None and b is not None:
                    ch.append(100.0 * (a / b - 1.0))
            ga, _ = best_gear(entries, grid, config, cond)
            gb, _ = best_gear(other, other_grid, config, cond)
            if ga != gb:
                moved.append(f"{config} {fmt(gb, '{:g}')}->{fmt(ga, '{:g}')}")
        c = np.array(ch) if ch else np.array([math.nan])
        lines.append(f"| {cond.label} | {len(ch)} | {np.median(c):+.1f} % | {c.min():+.1f} % | "
                     f"{c.max():+.1f} % | {', '.join(moved) or 'none'} |")
    for config in grid.specs:
        row = []
        for cond in grid.conditions:
            ga, ja = best_gear(entries, grid, config, cond)
            gb, jb = best_gear(other, other_grid, config, cond)
            row.append(f"{fmt(ga, '{:g}')} ({fmt(ja)}) / {fmt(gb, '{:g}')} ({fmt(jb)})")
        detail.append(f"| {config} | " + " | ".join(row) + " |")
    na_a = sum(not e.ok for e in entries.values())
    na_b = sum(not e.ok for e in other.values())
    lines += detail + ["", f"Not converged: A {na_a} cases, B {na_b} cases.", ""]
    atomic_write_text(out / "versus.md", "\n".join(lines))
    return out / "versus.md"


def prepare_figures() -> None:
    """Import what drawing the study's figures needs (matplotlib: 0.35-0.4 s), e.g. in a worker
    that waits at the study's tail while another solves the last chain."""
    from ocp.study import figures  # noqa: F401


def draw(name: str, *args) -> Path | None:
    """Draw the study figure of ``ocp.study.figures.<name>(*args)``: its path, or None when the
    study lacks its cases. Called by name, so that a process that only hands figures to its
    workers never imports matplotlib (0.75 s of the report)."""
    from ocp.study import figures

    return getattr(figures, name)(*args)


def write_figures(out: Path, grid: Grid, entries: Entries, executors: Sequence[Executor] = ()) -> list[Path]:
    """Every figure whose cases the study holds, drawn by ``executors`` (e.g. the study's idle
    worker processes: each free one takes the next figure) or, without any, here; returns the
    written paths."""
    jobs = [(draw, ("fig4_objective", out, grid, entries)), (draw, ("fig8_cadence", out, grid, entries)),
            (draw, ("fig3_case", out, grid)), (draw, ("fig56_case", out, grid, "A0", 5)),
            (draw, ("fig56_case", out, grid, "C2", 6)), (draw, ("fig7_case", out, grid))]
    paths = run_jobs(jobs, executors) if executors else [fn(*args) for fn, args in jobs]
    return [p for p in paths if p is not None]


def write_report(out: Path, grid: Grid, entries: Entries, versus: Path | None = None,
                 executors: Sequence[Executor] = ()) -> list[str]:
    """All tables, the comparison, the findings and the figures (drawn by ``executors`` if given,
    ``write_figures``); returns one line per output."""
    meta = None
    try:
        meta = json.loads((out / "index.json").read_text()).get("run")
    except (OSError, ValueError):
        pass
    tables = write_tables(out, grid, entries)
    per_condition = [p for p in tables if p.parent == out / "tables"]
    msgs = [f"tables      -> {out / 'tables'} ({len(per_condition)} files: CSV + Markdown per condition "
            f"and quantity), all in {out / 'tables.md'}"]
    comp = write_comparison(out, grid, entries)
    if comp:
        msgs.append(f"comparison  -> {comp}")
    msgs.append(f"findings    -> {write_findings(out, grid, entries, meta)}")
    if versus is not None:
        msgs.append(f"versus      -> {write_versus(out, grid, entries, versus)}")
    for path in write_figures(out, grid, entries, executors):
        msgs.append(f"figure      -> {path}")
    return msgs
