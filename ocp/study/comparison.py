"""Our study beside the paper's Tables 2-9 (``comparison.md``): every cell as ours / paper and
as their ratio, the ratio statistics per table with the goals (median within 10 %, 5 %), the
not-converged pattern beside the paper's and the optimal gear of every row.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from exuchair.fileio import atomic_write_text
from ocp.study.cells import QUANTITIES, best_gear, cell, fmt
from ocp.study.grid import Case, Condition, Grid
from ocp.study.paper import (
    PAPER_CONDITIONS,
    cond_key,
    markdown_table,
    paper_best_gear,
    paper_value,
    table_number,
)
from ocp.study.store import Entries


def _table_cells(grid: Grid, entries: Entries, quantity: str, cond: Condition):
    """Per configuration the cells "ours / paper" and the ratios ours/paper (None where either is
    NA), and the cells NA in ours only, in the paper only and in both."""
    form = QUANTITIES[quantity][2]
    rows, ratios, na = {}, {}, {"ours": [], "paper": [], "both": []}
    for config in grid.specs:
        cells, rr = [], []
        for g in grid.gears:
            ours, _ = cell(entries, Case(config, g, cond), quantity)
            ref = paper_value(quantity, cond, config, g)
            cells.append(f"{fmt(ours, form)} / {fmt(ref, form)}")
            rr.append(ours / ref if ours is not None and ref is not None else None)
            side = "both" if ours is None and ref is None else "ours" if ours is None else \
                "paper" if ref is None else None
            if side:
                na[side].append(f"{config} {g:g}")
        rows[config], ratios[config] = cells, rr
    return rows, ratios, na


def _gear_rows(grid: Grid, entries: Entries, conds: list[Condition]) -> tuple[list[str], int, int]:
    """Optimal gear per configuration and condition, ours / paper; rows compared, rows equal."""
    lines, equal, compared = [], 0, 0
    for config in grid.specs:
        row = []
        for cond in conds:
            g, _ = best_gear(entries, grid, config, cond)
            pg = paper_best_gear(config, cond)
            if g is not None and pg is not None:
                compared += 1
                equal += abs(g - pg) < 1e-9
            row.append(f"{fmt(g, '{:g}')} / {fmt(pg, '{:g}')}")
        lines.append(f"| {config} | " + " | ".join(row) + " |")
    return lines, equal, compared


def _na_pattern(grid: Grid, entries: Entries, conds: list[Condition]) -> list[str]:
    """Per condition and gear: configurations without a solution, ours / the paper's."""
    rows = []
    for cond in conds:
        row = [cond.label]
        for g in grid.gears:
            ours = sum(cell(entries, Case(c, g, cond), "objective")[0] is None for c in grid.specs)
            paper = sum(paper_value("objective", cond, c, g) is None for c in grid.specs)
            row.append(f"{ours} / {paper}" if ours or paper else "-")
        rows.append(row)
    header = ["condition"] + [f"ir={g:g}" for g in grid.gears]
    return ["## Not converged: configurations (of the row's) without a solution, ours / paper", "",
            *markdown_table(header, rows), ""]


def write_comparison(out: Path, grid: Grid, entries: Entries) -> Path | None:
    """``comparison.md``: every cell as ours / paper and as their ratio, the ratio statistics per
    table, the not-converged pattern beside the paper's, and the optimal gears."""
    conds = [c for c in grid.conditions if cond_key(c) in PAPER_CONDITIONS]
    if not conds:
        return None
    head = ["Configuration"] + [f"ir={g:g}" for g in grid.gears]
    summary = ["| table | condition | cells both converged | median ours/paper | min | max | "
               "NA ours only | NA paper only |", "| --- | --- | ---: | ---: | ---: | ---: | --- | --- |"]
    values, ratio_tables, medians, na_count = [], [], [], {"ours": 0, "paper": 0, "both": 0}
    for quantity in QUANTITIES:
        for cond in conds:
            num = table_number(quantity, cond)
            rows, ratios, na = _table_cells(grid, entries, quantity, cond)
            title = f"{num}: {QUANTITIES[quantity][0]}, {cond.label}"
            values += [f"## {title}", "", *markdown_table(head, ([c, *v] for c, v in rows.items())), ""]
            ratio_rows = ([c] + [fmt(x, "{:.3f}") for x in rr] for c, rr in ratios.items())
            ratio_tables += [f"## {title}: ours / paper", "", *markdown_table(head, ratio_rows), ""]
            r = np.array([x for rr in ratios.values() for x in rr if x is not None] or [math.nan])
            if quantity == "objective":
                medians.append(float(np.median(r)))
                for k in na_count:
                    na_count[k] += len(na[k])
            summary.append(f"| {num} | {cond.label} | {int(np.isfinite(r).sum())} | {np.median(r):.3f} | "
                           f"{r.min():.3f} | {r.max():.3f} | {', '.join(na['ours']) or '-'} | "
                           f"{', '.join(na['paper']) or '-'} |")
    gear_lines, equal, compared = _gear_rows(grid, entries, conds)
    dev = np.abs(np.array(medians) - 1.0)
    goals = [f"Objective tables with median ours/paper within 10 %: {int((dev <= 0.10).sum())} of {len(dev)} "
             f"(within 5 %: {int((dev <= 0.05).sum())}). Optimal gear equal to the paper's in {equal} of "
             f"{compared} rows. Not converged (objective tables): {na_count['ours'] + na_count['both']} "
             f"cells ours, {na_count['paper'] + na_count['both']} the paper's, {na_count['both']} of them "
             "in both; the NA columns of the summary list the cells where only one side has no solution.", ""]
    gears = ["## Optimal gear ratio per configuration (lowest objective), ours / paper", "",
             "| Configuration | " + " | ".join(c.label for c in conds) + " |",
             "| --- " + "| --- " * len(conds) + "|", *gear_lines, ""]
    lines = ["# Comparison with the paper's Tables 2-9", "",
             "Each cell: ours / paper, then the ratio ours/paper. NA: no convergence (ours: IPOPT status, "
             "or decided before IPOPT by the momentum bound; legend in tables.md).", "",
             "## Summary", "", *goals, *summary, "", *gears,
             *_na_pattern(grid, entries, conds), *values, *ratio_tables]
    atomic_write_text(out / "comparison.md", "\n".join(lines) + "\n")
    return out / "comparison.md"
