"""Running a study: tasks, the worker's OCP cache, execution backends and the scheduler.

- ``plan`` cuts every (configuration, gear) chain that still has unfinished cases into tasks at
  the recorded conditions; each task names its parent, whose final Solution is its warm start.
- ``run_task`` (worker side) solves one task with the worker's cached LeverOCP.
- ``LocalBackend`` / ``DaskBackend`` offer worker slots; ``Scheduler`` sends ready tasks to free
  slots, configuration-affine, and hands every finished case to a callback as it arrives.
- ``run_study`` ties them together: scan, plan, schedule, store, index.
"""

from __future__ import annotations

import json
import os
import queue
import sys
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from exuchair import interrupt
from exuchair.child_process import DirectWorker
from exuchair.cli import UsageError
from exuchair.fileio import atomic_write_text
from ocp.continuation import (
    SLOPE_CHAIN_SPEED,
    SLOPE_PATHS,
    ContinuationError,
    Step,
    level_steps,
    run_chain,
    to_result,
)
from ocp.momentum_bound import STATUS as MOMENTUM_STATUS
from ocp.problem import LeverOCP, Solution
from ocp.study.decided import decided_cases
from ocp.study.grid import Case, Condition, ConfigSpec, Grid
from ocp.study.store import Entries, Record, entry_of, scan, store, write_index

CACHE_SIZE = 2  # LeverOCPs kept per worker (thread)


# ====================================================================== tasks (worker side)
@dataclass
class Task:
    """A piece of one chain: steps to solve, the conditions recorded on the way, the warm start."""

    tid: int
    spec: ConfigSpec
    gear: float
    steps: list[Step]
    records: dict[int, Condition]  # step index -> condition recorded there
    parent: int | None = None  # task whose final Solution is the warm start
    start: Solution | None = None  # None: cold start
    lead: float = 0.0  # v / i_r [m/s] of the fastest level case it leads to (proportional to the
    # lever speed that case needs): the scheduler sends the chains nearest the lever's limit first


@dataclass
class TaskResult:
    """What a worker returns: the records, the final Solution, and timing."""

    tid: int
    records: list[Record]
    final: Solution | None  # None if the chain broke
    failure: tuple[str, float, float] | None  # (status, speed, slope) that broke the chain
    build_s: float
    solve_s: float
    solves: int
    iterations: int = 0
    worker: str = ""
    span: tuple[float, float] = (0.0, 0.0)  # wall-clock start and end of the task [s since the epoch]


_CACHE: OrderedDict[tuple[int, str], LeverOCP] = OrderedDict()
_CACHE_LOCK = threading.Lock()


def _ocp_for(spec: ConfigSpec) -> tuple[LeverOCP, float]:
    """The worker's LeverOCP of a configuration (built once per worker thread, LRU of CACHE_SIZE),
    and the build time [s] (0 when it was cached)."""
    key = (threading.get_ident(), spec.key)
    with _CACHE_LOCK:
        if key in _CACHE:
            _CACHE.move_to_end(key)
            return _CACHE[key], 0.0
    t0 = time.perf_counter()
    opts = {"ipopt.max_iter": spec.max_iter} if spec.max_iter else None
    ocp = LeverOCP(spec.params(), spec.surface(), spec.nodes, ipopt_options=opts)
    ocp.solver(False)
    ocp.solver(True)
    with _CACHE_LOCK:
        _CACHE[key] = ocp
        while len(_CACHE) > CACHE_SIZE:
            _CACHE.popitem(last=False)
    return ocp, time.perf_counter() - t0


def run_task(task: Task) -> TaskResult:
    """Solve a task's steps in order, warm-starting each from the previous converged one."""
    started = time.time()
    ocp, build_s = _ocp_for(task.spec)
    records: list[Record] = []
    solve_s, solves, iterations, final, failure = 0.0, 0, 0, None, None
    surface = task.spec.surface()
    try:
        for k, (_step, sol) in enumerate(run_chain(ocp, task.steps, task.gear, start=task.start)):
            solve_s += sol.solve_time_s
            solves += 1
            iterations += sol.iterations
            final = sol
            if k in task.records:  # reported: polished; the chain goes on from the step itself
                done = ocp.polish(sol, task.gear)
                solve_s += done.solve_time_s - sol.solve_time_s
                solves += 1
                iterations += done.iterations - sol.iterations
                res = to_result(ocp, done, task.spec.name)
                res = replace(res, ema=surface, extra={**res.extra, "study_key": np.array(task.spec.key)})
                records.append(Record(Case(task.spec.name, task.gear, task.records[k]), res,
                                      res.status, iterations=done.iterations))
    except ContinuationError as exc:
        solve_s += exc.solution.solve_time_s
        solves += 1
        iterations += exc.solution.iterations
        final = None
        failure = (exc.solution.status, exc.step.speed, exc.step.slope_deg)
        done = {r.case.cond for r in records}
        for cond in task.records.values():
            if cond not in done:
                records.append(Record(Case(task.spec.name, task.gear, cond), None, failure[0],
                                      (failure[1], failure[2]), exc.solution.iterations))
    return TaskResult(task.tid, records, final, failure, build_s, solve_s, solves, iterations,
                      f"{os.getpid()}:{threading.get_ident()}", (started, time.time()))


def plan(grid: Grid, todo: set[Case]) -> list[Task]:
    """Tasks of every chain that still has unfinished cases (resumed chains restart from 0.1 m/s)."""
    tasks: list[Task] = []
    level = sorted({c.speed for c in grid.conditions if c.slope_deg == 0.0})
    sloped = sorted((c for c in grid.conditions if c.slope_deg != 0.0), key=lambda c: (c.slope_deg, c.speed))
    cuts = sorted(set(level) | ({SLOPE_CHAIN_SPEED} if sloped else set()))
    for name, spec in grid.specs.items():
        for gear in grid.gears:
            mine = [t for t in (Case(name, gear, c) for c in grid.conditions) if t in todo]
            if not mine:
                continue
            chain_tasks: list[Task] = []
            parent, prev = None, 0.0
            need_speed = max([c.cond.speed for c in mine if c.cond.slope_deg == 0.0]
                             + ([SLOPE_CHAIN_SPEED] if any(c.cond.slope_deg for c in mine) else []))
            base_tid = None
            for v in cuts:
                if v > need_speed + 1e-9:
                    break
                steps = [s for s in level_steps(v) if s.speed > prev + 1e-9]
                cond = Condition(v, 0.0)
                rec = {len(steps) - 1: cond} if Case(name, gear, cond) in todo else {}
                t = Task(len(tasks) + len(chain_tasks), spec, gear, steps, rec, parent,
                         lead=need_speed / gear)
                chain_tasks.append(t)
                parent, prev = t.tid, v
                if abs(v - SLOPE_CHAIN_SPEED) < 1e-9:
                    base_tid = t.tid
            for c in sloped:
                if Case(name, gear, c) in todo:
                    steps = SLOPE_PATHS[grid.slope_path](c.speed, c.slope_deg)  # default: Sec. 2.4 steps 1-3
                    chain_tasks.append(Task(len(tasks) + len(chain_tasks), spec, gear, steps,
                                            {len(steps) - 1: c}, base_tid, lead=c.speed / gear))
            tasks += chain_tasks
    return tasks


# ====================================================================== execution backends
class Slot:
    """One place a task can run (a local worker process, or one thread of a Dask worker).
    ``prepare``: work for the slot's worker the first time no task is ready for it (the study's
    tail), e.g. the report's imports; it returns a Future, like ``submit``."""

    def __init__(self, name: str, submit: Callable[[Task], Any], prepare: Callable[[], Any] | None = None):
        self.name, self.submit, self.prepare = name, submit, prepare
        self.busy = False
        self.preparing = False  # busy with ``prepare``
        self.cached: OrderedDict[str, None] = OrderedDict()  # mirror of the worker's LRU

    def note(self, key: str) -> None:
        self.cached[key] = None
        self.cached.move_to_end(key)
        while len(self.cached) > CACHE_SIZE:
            self.cached.popitem(last=False)


class LocalBackend:
    """``--workers N`` spawned worker processes ('spawn': CasADi and fork do not mix), each fed
    directly by the scheduler (``exuchair.child_process.DirectWorker``)."""

    def __init__(self, workers: int, prepare: Callable[[], Any] | None = None):
        """``prepare``: a function (picklable by reference) each worker runs once when it first
        has no task while others still solve, e.g. ``ocp.study.report.prepare_figures``."""
        self.workers = [DirectWorker() for _ in range(workers)]  # end with this process, ignore Ctrl-C
        self.slots = [Slot(f"local-{k}", (lambda t, w=w: w.submit(run_task, t)),
                           (lambda w=w: w.submit(prepare)) if prepare is not None else None)
                      for k, w in enumerate(self.workers)]
        self.description = f"local process pool, {workers} worker(s)"
        self.executors = self.workers  # where other work can run (the study's figures)

    def close(self, terminate: bool = False) -> None:
        """End the workers (after their calls, or at once: ``terminate``), all at the same time."""
        for w in self.workers:
            w.stop(terminate)
        for w in self.workers:
            w.join()


class DaskBackend:
    """Workers of a running Dask cluster; each worker thread is a slot (run workers with 1 thread)."""

    def __init__(self, address: str):
        try:
            from distributed import Client
        except ImportError:
            raise UsageError("--scheduler needs Dask distributed: pip install exuchair[dist]") from None
        try:
            self.client = Client(address, timeout="10s", set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise UsageError(f"cannot connect to the Dask scheduler at {address}: {exc}") from None
        workers = self.client.scheduler_info().get("workers", {})
        if not workers:
            self.client.close()
            raise UsageError(f"the Dask scheduler at {address} has no workers")
        self.slots = []
        for addr, info in sorted(workers.items()):
            for k in range(int(info.get("nthreads", 1))):
                self.slots.append(Slot(f"{addr}#{k}", (lambda t, a=addr: self.client.submit(
                    run_task, t, workers=[a], allow_other_workers=False, pure=False))))
        self.description = f"Dask cluster {address}, {len(workers)} worker(s), {len(self.slots)} slot(s)"
        self.executors: list = []  # none: the cluster's workers need not see the study's folder

    def close(self, terminate: bool = False) -> None:
        self.client.close()


# ====================================================================== the scheduler
class Scheduler:
    """Sends ready tasks to free slots, configuration-affine, and reports cases as they arrive."""

    def __init__(self, tasks: list[Task], slots: list[Slot], on_record: Callable[[Record], None]):
        self.tasks = {t.tid: t for t in tasks}
        self.children: dict[int, list[int]] = {}
        for t in tasks:
            if t.parent is not None:
                self.children.setdefault(t.parent, []).append(t.tid)
        self.ready = [t.tid for t in tasks if t.parent is None]
        self.slots, self.on_record = slots, on_record
        self.events: queue.Queue = queue.Queue()
        self.builds = 0
        self.solves = 0
        self.solve_s = 0.0
        self.build_s = 0.0
        self.iterations = 0
        self.profile: list[dict] = []  # per task: configuration, gear, steps, IPOPT iterations, time
        self.started = time.time()  # the epoch of the tasks' spans in the profile

    def _remaining(self, key: str) -> int:
        return sum(1 for tid in self.ready if self.tasks[tid].spec.key == key)

    def choose(self, slot: Slot) -> Task | None:
        """The ready task for a free ``slot``: 1. of a configuration it has built, 2. of one nobody
        holds, 3. else stolen from the configuration with the most ready tasks. Within each, the
        highest ``lead`` first (the long chains that end near the lever's speed limit start early
        and do not finish last), then chain heads."""
        if not self.ready:
            return None
        t = self.tasks
        order = sorted(self.ready, key=lambda tid: (-t[tid].lead, t[tid].parent is not None, tid))
        for tid in order:  # 1. a configuration this slot has built
            if self.tasks[tid].spec.key in slot.cached:
                return self.tasks[tid]
        held = {k for s in self.slots for k in s.cached if s.busy or s is not slot}
        for tid in order:  # 2. a configuration nobody holds yet
            if self.tasks[tid].spec.key not in held:
                return self.tasks[tid]
        best = max({self.tasks[t].spec.key for t in self.ready}, key=self._remaining)
        return next(self.tasks[t] for t in order if self.tasks[t].spec.key == best)  # 3. steal

    def _dispatch(self) -> int:
        running = 0
        for slot in self.slots:
            if not slot.busy:
                task = self.choose(slot)
                if task is not None:
                    self.ready.remove(task.tid)
                    slot.note(task.spec.key)
                    fut = slot.submit(task)
                elif slot.prepare is not None and any(s.busy for s in self.slots):
                    fut, slot.prepare = slot.prepare(), None  # once, while others still solve
                    slot.preparing = True
                else:
                    continue
                slot.busy = True
                fut.add_done_callback(lambda f, s=slot: self.events.put((s, f)))
            running += slot.busy
        return running

    def _fail_subtree(self, tid: int, failure: tuple[str, float, float]) -> None:
        for child in self.children.get(tid, []):
            t = self.tasks[child]
            for cond in t.records.values():
                case = Case(t.spec.name, t.gear, cond)
                self.on_record(Record(case, None, failure[0], (failure[1], failure[2])))
            self._fail_subtree(child, failure)

    def _account(self, res: TaskResult) -> None:
        self.builds += res.build_s > 0
        self.build_s += res.build_s
        self.solves += res.solves
        self.solve_s += res.solve_s
        self.iterations += res.iterations
        t = self.tasks[res.tid]
        self.profile.append({"config": t.spec.name, "gear": t.gear, "first": [t.steps[0].speed,
                             t.steps[0].slope_deg], "last": [t.steps[-1].speed, t.steps[-1].slope_deg],
                             "solves": res.solves, "iterations": res.iterations,
                             "solve_s": round(res.solve_s, 3), "build_s": round(res.build_s, 3),
                             "worker": res.worker, "failed": res.failure is not None,
                             "span_s": [round(t - self.started, 3) for t in res.span]})

    def run(self) -> None:
        """Until every task has run: dispatch, wait for one result, release its children, dispatch
        again (the freed slot starts its next task), then report the result's cases."""
        running = self._dispatch()
        while running:
            slot, fut = self.events.get()
            slot.busy = False
            if slot.preparing:  # its outcome does not matter to the study (the report sees it)
                slot.preparing = False
                fut.exception()
                running = self._dispatch()
                continue
            res: TaskResult = fut.result()  # a worker crash propagates
            self._account(res)
            if res.final is not None:
                for child in self.children.get(res.tid, []):
                    self.tasks[child].start = res.final
                    self.ready.append(child)
            self.tasks[res.tid].start = None  # free the warm start
            running = self._dispatch()  # before the case files are written: workers do not wait
            if res.records and hasattr(os, "sched_yield"):  # and the worker just sent its task
                os.sched_yield()  # starts now, not after this process's time slice (1-3 ms less
                # per task when both cores are busy: the other worker and these writes)
            for rec in res.records:
                self.on_record(rec)
            if res.final is None:
                self._fail_subtree(res.tid, res.failure)


def _run_metadata(wall: float, solved: int, sched: Scheduler, backend, load0: tuple) -> dict:
    return {"wall_time_s": round(wall, 2), "solved_now": solved, "builds": sched.builds,
            "build_s": round(sched.build_s, 2), "solves": sched.solves, "solve_s": round(sched.solve_s, 2),
            "ipopt_iterations": sched.iterations,
            "backend": backend.description, "loadavg_start": [round(x, 2) for x in load0],
            "loadavg_end": [round(x, 2) for x in os.getloadavg()], "cpus": os.cpu_count(),
            "finished_utc": time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime())}


def run_study(grid: Grid, out: Path, backend, progress: bool = True, log=print) -> tuple[dict, Entries]:
    """Solve every unfinished case of ``grid`` into ``out``; returns the run metadata and the
    index of every stored case (what ``scan`` would read back, kept as the cases were stored)."""
    out.mkdir(parents=True, exist_ok=True)
    for tmp in out.glob("cases/*/.*.part"):  # leftovers of a killed write: never trusted, removed
        tmp.unlink(missing_ok=True)
    t0 = time.perf_counter()
    load0 = os.getloadavg()
    entries = scan(out, grid)
    all_cases = grid.cases()
    todo = {c for c in all_cases if c not in entries}
    with interrupt.deferred():  # Ctrl-C while the bound's CasADi dynamics are built: raised
        decided = decided_cases(grid, todo)  # after them (CasADi swallows it inside its calls)
    tasks = plan(grid, todo - set(decided))
    log(f"study: {len(all_cases)} cases, {len(entries)} already stored in {out}, {len(todo)} to solve "
        f"({len(decided)} decided NA before IPOPT) in {len(tasks)} tasks on {backend.description}")
    failed = sum(not e.ok for e in entries.values())
    bar = tqdm(total=len(todo), unit="case", disable=not progress, dynamic_ncols=True, file=sys.stderr)
    bar.set_postfix(failed=failed)

    def on_record(rec: Record) -> None:
        nonlocal failed
        if rec.case in entries:  # already stored (a resumed chain re-solving a recorded speed)
            return
        store(out, rec, grid.specs[rec.case.config].key)
        entries[rec.case] = entry_of(rec)
        failed += rec.result is None
        bar.update(1)
        bar.set_postfix(failed=failed)

    for case in sorted(decided, key=lambda c: (c.config, c.name)):
        on_record(Record(case, None, MOMENTUM_STATUS, reason=decided[case]))
    sched = Scheduler(tasks, backend.slots, on_record)
    try:
        sched.run()
    finally:
        bar.close()
    wall = time.perf_counter() - t0
    meta = _run_metadata(wall, len(todo), sched, backend, load0)
    prev = out / "index.json"
    if not todo and prev.is_file():  # nothing solved: keep the timing of the run that solved them
        try:
            meta = {**json.loads(prev.read_text()).get("run", {}), "rerun_wall_time_s": round(wall, 2)}
        except (OSError, ValueError):
            pass
    entries = {c: entries[c] for c in grid.cases() if c in entries}  # the grid's order, as scan gives
    write_index(out, grid, entries, meta)
    if sched.profile:
        atomic_write_text(out / "profile.json", json.dumps(sched.profile, indent=0) + "\n")
    return meta, entries
