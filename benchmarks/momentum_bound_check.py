"""The NA decided before IPOPT (ocp.momentum_bound) against IPOPT's verdict on every case of a study.

    python benchmarks/momentum_bound_check.py [--study results/study] [--solve]

For every case of the stored study: the mean-speed bound of its gear and whether the rule
decides it. A decided case must be NA in the study; a converged one must lie below the bound
(and the momentum identity the bound rests on must hold on it). Where the study holds the
rule's own status instead of an IPOPT verdict (a study run with the rule), ``--solve`` runs the
case's continuation chain with IPOPT to get one. Prints a table of the decided cases and the
agreement counts; exit status 1 on any disagreement. The study must belong to the SPEC grid with
the shipped inputs (its keys are checked).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from machine import REPO, table

from exuchair.result import Result
from ocp.continuation import ContinuationError, chain, run_chain
from ocp.momentum_bound import STATUS, identity_residual, mean_speed_bound, momentum_terms
from ocp.problem import LeverOCP
from ocp.study.decided import decided_cases
from ocp.study.grid import Case, Condition, spec_grid


def ipopt_verdict(grid, case: Case) -> str:
    """IPOPT's status at the end of the case's chain (the rule bypassed)."""
    spec = grid.specs[case.config]
    ocp = LeverOCP(spec.params(), spec.surface(), spec.nodes)
    try:
        *_, (_, sol) = run_chain(ocp, chain(case.cond.speed, case.cond.slope_deg), case.gear)
    except ContinuationError as exc:
        return f"NA ({exc.solution.status} at {exc.step.speed:g} m/s)"
    return f"converged (J = {sol.objective:.5f})"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--study", type=Path, default=REPO / "results" / "study", help="stored study directory")
    ap.add_argument("--solve", action="store_true", help="solve decided cases that hold no IPOPT verdict")
    args = ap.parse_args()
    index = json.loads((args.study / "index.json").read_text())
    grid = spec_grid()
    if index["grid"]["keys"] != {n: s.key for n, s in grid.specs.items()}:
        print(f"error: {args.study} was not solved with the shipped SPEC inputs (keys differ)",
              file=sys.stderr)
        return 2
    rows = {Case(r["config"], float(r["gear"]), Condition(float(r["speed"]), float(r["slope_deg"]))): r
            for r in index["cases"]}
    decided = decided_cases(grid, rows)
    terms = {}
    bad, table_rows, worst_identity = [], [], 0.0
    for case, row in rows.items():
        key = (case.config, case.cond.slope_deg)
        if key not in terms:
            spec = grid.specs[case.config]
            terms[key] = momentum_terms(spec.params(), spec.surface(), case.cond.slope_deg)
        bound = mean_speed_bound(terms[key], case.gear)
        if row["converged"]:
            r = Result.load(args.study / row["file"])
            worst_identity = max(worst_identity, identity_residual(
                r.gamma, r.gamma_dot, r.x_dot, r.phase, r.t1, r.t2, r.speed, r.gear, terms[key]))
            if case in decided or r.speed > bound:
                bad.append(f"{case}: converged at {r.speed:g} m/s, bound {bound:.3f} m/s")
        if case in decided:
            verdict = f"NA ({row['status']})"
            if row["status"] == STATUS and args.solve:
                verdict = ipopt_verdict(grid, case)
            agrees = "yes" if verdict.startswith("NA") else "NO"
            if row["status"] == STATUS and not args.solve:
                agrees = "(no IPOPT verdict stored; --solve)"
            if agrees == "NO":
                bad.append(f"{case}: decided NA, IPOPT {verdict}")
            cond = f"{case.cond.speed:g} m/s, {case.cond.slope_deg:g} deg"
            table_rows.append([case.config, f"{case.gear:g}", cond, f"{bound:.3f}", verdict, agrees])
    print(f"momentum bound vs IPOPT on {args.study}: {len(rows)} cases, {len(decided)} decided NA "
          f"before IPOPT, {sum(r['converged'] for r in rows.values())} converged (all below their bound: "
          f"{'yes' if not any('converged' in b for b in bad) else 'NO'}); momentum identity on the converged "
          f"cases: largest relative residual {worst_identity:.1e}\n")
    print(table(["config", "i_r", "condition", "bound [m/s]", "verdict in the study / IPOPT", "agrees"],
                table_rows))
    for b in bad:
        print(f"DISAGREEMENT: {b}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
