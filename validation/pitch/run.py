"""The pitch pass: one pitch replay per (case, CoM shift) in worker processes, over every
converged case of a study, then the CoM sweep.

The sweep moves the seated body's CoM forward by ``shift`` [m] (pitch.trunk_com_x + shift; the
four-bar and so the optimal cycle are unchanged) in steps, replaying at each step only the cases
that still lifted at the step before (lift is assumed to stop for good once the CoM is far
enough forward), and then bisects, per condition, between the last step at which some case lifted
and the next: the threshold beyond which no case of the condition lifts. Sweep replays are
probes: they end at the first lift.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from exuchair.child_process import close_pool, worker_pool
from exuchair.pitch_report import pitch_metrics
from exuchair.pitch_statics import system_com
from exuchair.replay import SolverOptions, metrics, replay
from exuchair.result import Result
from ocp.study.grid import Case, Condition, Grid
from ocp.study.store import Entries, load_grid_from_index, scan

ROW_KEYS = ("caster_static_N", "caster_min_N", "caster_min_share", "lifts", "lift_time_s", "lift_duration_s",
            "lift_share", "tipped_over_time_s", "peak_pitch_deg", "rear_min_N", "static_margin_deg",
            "gamma_max_err_rad", "xdot_max_err_rel", "release_time_s", "engage_time_s", "t1_s", "t2_s",
            "energy_residual_rel", "wall_time_s")


@dataclass(frozen=True)
class Task:
    """One pitch replay: a case file, the CoM shift [m] of the seated body; a ``probe`` ends at
    the first lift and says only whether the casters lift."""

    case: Case
    path: str
    shift: float = 0.0
    probe: bool = False


def shifted(r: Result, shift: float) -> Result:
    """``r`` with the seated body's CoM ``shift`` [m] further forward."""
    if shift == 0.0:
        return r
    q = r.params.pitch
    return replace(r, params=replace(r.params, pitch=replace(q, trunk_com_x=q.trunk_com_x + shift)))


def run_task(task: Task, step: float) -> dict:
    """The pitch metrics of one task (ROW_KEYS) and the CoM ahead of the rear axle at rest [m];
    of a probe only ``lifts``."""
    r = shifted(Result.load(task.path), task.shift)
    rp = replay(r, 1, SolverOptions(step=step, stop_at_lift=task.probe), pitch=True)
    if task.probe:
        return {"lifts": bool(rp.caster_events) or not bool(np.all(rp.series["caster_contact"]))}
    m = pitch_metrics(r, rp, metrics(r, rp), model_margin=False)
    _, com = system_com(r.params, float(r.gamma[0]))
    return {**{k: m[k] for k in ROW_KEYS}, "com_ahead_m": float(com[0] - r.params.chair.axle_x)}


class Runner:
    """Runs tasks in this process (workers = 1) or in a pool of spawned worker processes."""

    def __init__(self, workers: int = 1, step: float = 1e-3):
        self.step, self.replays = step, 0
        self.pool = worker_pool(workers) if workers > 1 else None

    def map(self, tasks: Sequence[Task]) -> list[dict]:
        """The rows of ``tasks``, in order."""
        self.replays += len(tasks)
        if self.pool is None:
            return [run_task(t, self.step) for t in tasks]
        # submit, not Executor.map: map cancels its pending tasks on Ctrl-C, which close_pool's
        # terminate cannot take on CPython 3.11 (exuchair.child_process.close_pool)
        futures = [self.pool.submit(run_task, t, self.step) for t in tasks]
        return [f.result() for f in futures]

    def close(self, terminate: bool = False) -> None:
        """End the pool (``exuchair.child_process.close_pool``); ``terminate`` after Ctrl-C or an error."""
        if self.pool is not None:
            close_pool(self.pool, terminate)


@dataclass
class PitchPass:
    """What the pass found: the study's grid and index, one row per converged case at the
    default CoM (``base``), the rows of the sweep per shift, the per-condition thresholds
    (shift [m] from which no case lifts, or None beyond the sweep, and the case that set it)."""

    grid: Grid
    entries: Entries
    base: dict[Case, dict]
    sweep: dict[float, dict[Case, dict]]
    shifts: tuple[float, ...]
    threshold: dict[Condition, tuple[float | None, Case | None]] = field(default_factory=dict)
    seconds: float = 0.0
    replays: int = 0


def _run(runner: Runner, study: Path, cases: Sequence[Case], shift: float,
         probe: bool = True) -> dict[Case, dict]:
    cases = list(cases)
    tasks = [Task(c, str(c.path(study)), shift, probe) for c in cases]
    return dict(zip(cases, runner.map(tasks), strict=True))


def _refine(runner: Runner, study: Path, cases: list[Case], lo: float, hi: float,
            steps: int) -> tuple[float, Case]:
    """Bisect (lo, hi]: lo lifts one of ``cases``, hi none; returns (hi, the last case to lift)."""
    last = cases[0]
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        lifting = [c for c, row in _run(runner, study, cases, mid).items() if row["lifts"]]
        if lifting:
            lo, cases, last = mid, lifting, lifting[0]
        else:
            hi = mid
    return hi, last


def pitch_pass(study: Path, runner: Runner, shifts: Sequence[float], configs: Sequence[str] | None = None,
               refine_steps: int = 3) -> PitchPass:
    """Replay every converged case of the study at ``study`` in the pitch model, then sweep the
    CoM over ``shifts`` [m] (ascending, > 0) and refine each condition's threshold."""
    start = time.perf_counter()
    grid = load_grid_from_index(study)
    if configs:
        grid = replace(grid, specs={n: s for n, s in grid.specs.items() if n in configs})
    entries = scan(study, grid)
    converged = [c for c in grid.cases() if c in entries and entries[c].ok]
    base = _run(runner, study, converged, 0.0, probe=False)
    out = PitchPass(grid, entries, base, {}, tuple(shifts))
    lifting = [c for c in converged if base[c]["lifts"]]
    last_lifting = {c: 0.0 for c in lifting}  # the largest shift at which the case lifted
    for s in shifts:
        if not lifting:
            break
        out.sweep[s] = rows = _run(runner, study, lifting, s)
        lifting = [c for c in lifting if rows[c]["lifts"]]
        last_lifting.update({c: s for c in lifting})
    for cond in grid.conditions:
        mine = {c: s for c, s in last_lifting.items() if c.cond == cond}
        if not mine:
            out.threshold[cond] = (0.0, None)
            continue
        top = max(mine.values())
        nxt = [s for s in shifts if s > top + 1e-12]
        worst = [c for c, s in mine.items() if math.isclose(s, top)]
        out.threshold[cond] = ((None, worst[0]) if not nxt
                               else _refine(runner, study, worst, top, nxt[0], refine_steps))
    out.seconds, out.replays = time.perf_counter() - start, runner.replays
    return out


def needed_shift(p: PitchPass, case: Case) -> float | None:
    """The first sweep shift [m] at which ``case`` does not lift (0 if it never lifts, None if it
    lifts at every shift of the sweep)."""
    if not p.base[case]["lifts"]:
        return 0.0
    for s in p.shifts:
        row = p.sweep.get(s, {}).get(case)
        if row is not None and not row["lifts"]:
            return s
    return None
