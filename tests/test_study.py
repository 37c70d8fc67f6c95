"""The design study (``python -m ocp.study``): planning, scheduling, grid validation, storage,
report, backends, kill + resume.

The solving tests use a 2 configurations x 2 gears x 1 condition grid (A0, B2; i_r 1.0, 1.5;
0.3 m/s level): three continuation steps per case, so the whole file runs well under a minute.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from exuchair.result import Result
from ocp.continuation import level_steps, slope_steps
from ocp.momentum_bound import STATUS as MOMENTUM_STATUS
from ocp.study.__main__ import main as study_main
from ocp.study.grid import Condition, ConfigSpec, load_grid, spec_grid
from ocp.study.report import write_figures, write_report, write_tables
from ocp.study.run import Scheduler, Slot, Task, plan
from ocp.study.store import scan, write_index

SMALL_GRID = 'configurations = ["A0", "B2"]\ngears = [1.0, 1.5]\nspeeds = [0.3]\n'
KEYS = ("objective", "t1", "t2", "gear", "speed", "slope_deg")


def _grid_file(tmp_path: Path, text: str = SMALL_GRID) -> Path:
    path = tmp_path / "grid.toml"
    path.write_text(text)
    return path


def _cases(out: Path) -> dict[str, Result]:
    return {p.relative_to(out).as_posix(): Result.load(p) for p in sorted(out.glob("cases/*/*.npz"))}


def _assert_same(a: dict[str, Result], b: dict[str, Result]) -> None:
    assert sorted(a) == sorted(b)
    for name in a:
        for k in KEYS:
            assert getattr(a[name], k) == getattr(b[name], k), (name, k)
        for k in ("gamma", "gamma_dot", "u_ago", "u_ant", "x_dot"):
            np.testing.assert_array_equal(getattr(a[name], k), getattr(b[name], k), err_msg=f"{name} {k}")


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> tuple[Path, dict[str, Result]]:
    """The small grid solved once, uninterrupted, by the local process pool."""
    tmp = tmp_path_factory.mktemp("reference")
    out = tmp / "out"
    assert study_main(["--grid", str(_grid_file(tmp)), "--out", str(out), "--workers", "2",
                       "--no-progress", "--no-report"]) == 0
    return out, _cases(out)


# ---------------------------------------------------------------- planning (no solves)
def test_spec_grid_is_224_cases_in_56_chains():
    grid = spec_grid()
    assert len(grid.cases()) == 224
    tasks = plan(grid, set(grid.cases()))
    by_chain: dict[tuple[str, float], list] = {}
    for t in tasks:
        by_chain.setdefault((t.spec.name, t.gear), []).append(t)
    assert len(by_chain) == 56
    tids = {t.tid: t for t in tasks}
    for chain_tasks in by_chain.values():
        level = [t for t in chain_tasks if all(s.slope_deg == 0 for s in t.steps)]
        sloped = [t for t in chain_tasks if t not in level]
        # level segments concatenate to 0.1 .. 1.5 m/s in 0.1 steps (Sec. 2.4), cut at 0.5 and 1.0
        assert [s for t in level for s in t.steps] == level_steps(1.5)
        assert [t.steps[-1].speed for t in level] == [0.5, 1.0, 1.5]
        assert len(sloped) == 1 and sloped[0].steps == slope_steps(0.5, 4.0)
        assert tids[sloped[0].parent].steps[-1].speed == 0.5  # starts from the level 0.5 m/s solution
        assert sum(len(t.records) for t in chain_tasks) == 4


def test_the_direct_slope_path_plans_shorter_slope_chains_under_other_keys(tmp_path, capsys):
    """--slope-path direct: the level tasks as before, each slope task 1 deg steps at 0.5 m/s from
    the level 0.5 m/s solution; other case keys, so its cases never mix with the paper path's,
    and no default folder (which holds the paper path's study)."""
    from exuchair.cli import run
    from ocp.continuation import direct_slope_steps

    paper, direct = spec_grid(configs=["B2"]), spec_grid(configs=["B2"], slope_path="direct")
    assert paper.specs["B2"].key != direct.specs["B2"].key
    a, b = plan(paper, set(paper.cases())), plan(direct, set(direct.cases()))
    assert len(a) == len(b)
    for ta, tb in zip(a, b, strict=True):
        sloped = any(s.slope_deg for s in ta.steps)
        assert tb.steps == (direct_slope_steps(0.5, 4.0) if sloped else ta.steps)
        assert tb.parent == ta.parent and list(tb.records.values()) == list(ta.records.values())
        assert all(k == len(t.steps) - 1 for t in (ta, tb) for k in t.records)  # the last step
    assert run(study_main, ["--configs", "B2", "--slope-path", "direct"], prog="study") == 2
    assert "--slope-path direct needs --out" in capsys.readouterr().err


def test_resume_plans_only_what_is_missing():
    grid = spec_grid(configs=["B2"])
    missing = {c for c in grid.cases() if c.gear == 1.25 and c.cond == Condition(1.5, 0.0)}
    tasks = plan(grid, missing)
    assert len(tasks) == 3 and all(t.gear == 1.25 for t in tasks)  # no slope chain, level to 1.5
    assert [rec for t in tasks for rec in t.records.values()] == [Condition(1.5, 0.0)]


def test_scheduler_keeps_configurations_on_their_slots():
    """A free slot takes its own configuration first, then one nobody holds, then steals from
    the configuration with the most ready tasks; chain heads before warm-started children."""
    spec = {k: ConfigSpec(k, "", {}, None, k) for k in ("B2", "C2")}
    step = level_steps(0.1)

    def task(tid, key, parent=None):
        return Task(tid, spec[key], 1.0, step, {}, parent)

    tasks = [task(0, "B2"), task(1, "C2"), task(2, "C2", parent=1), task(3, "C2")]
    a, b = Slot("a", None), Slot("b", None)
    a.note("B2")
    sched = Scheduler(tasks, [a, b], on_record=lambda rec: None)
    assert sched.ready == [0, 1, 3]
    assert sched.choose(a).tid == 0  # 1. its own configuration
    a.busy = True
    assert sched.choose(b).tid == 1  # 2. a configuration nobody holds (b holds none yet)
    sched.ready = [0, 2, 3]
    b.note("B2")
    a.note("C2")  # a (busy) holds C2 and B2, b holds B2
    assert sched.choose(b).tid == 0
    sched.ready = [2, 3]  # only C2 left, held by the busy slot a: steal, the head first
    assert sched.choose(b).tid == 3
    sched.ready = []
    assert sched.choose(b) is None


def test_a_freed_slot_gets_its_next_task_before_the_cases_are_written():
    """Scheduler.run hands the released child to the slot first, then reports the finished
    task's cases (writing them takes the parent a few ms per case; the worker would wait)."""
    from concurrent.futures import Future

    from ocp.study.grid import Case
    from ocp.study.run import TaskResult
    from ocp.study.store import Record

    spec = ConfigSpec("B2", "", {}, None, "B2")
    cond = Condition(0.5, 0.0)
    tasks = [Task(0, spec, 1.0, level_steps(0.1), {0: cond}),
             Task(1, spec, 1.5, level_steps(0.1), {0: cond}, parent=0)]
    events: list[str] = []

    def submit(task):
        events.append(f"submit {task.tid}")
        fut = Future()
        rec = Record(Case("B2", task.gear, cond), None, "x")
        fut.set_result(TaskResult(task.tid, [rec], final=object(), failure=None, build_s=0.0,
                                  solve_s=0.0, solves=1))
        return fut

    sched = Scheduler(tasks, [Slot("a", submit)],
                      on_record=lambda rec: events.append(f"record {rec.case.gear:g}"))
    sched.run()
    assert events == ["submit 0", "submit 1", "record 1", "record 1.5"]


def test_a_slot_without_a_ready_task_prepares_once_while_others_solve():
    """At the study's tail a free slot runs its ``prepare`` (the figures' imports) once, and only
    while another slot still solves; a failing ``prepare`` does not stop the study, and the
    slot takes tasks again afterwards. A lone slot never prepares (the report follows at once)."""
    from concurrent.futures import Future

    from ocp.study.run import TaskResult

    spec = ConfigSpec("B2", "", {}, None, "B2")
    tasks = [Task(0, spec, 1.0, level_steps(0.1), {}), Task(1, spec, 1.5, level_steps(0.1), {}, parent=0),
             Task(2, spec, 1.25, level_steps(0.1), {}, parent=0)]
    events: list[str] = []

    def submit(name):
        def run(task):
            events.append(f"{name} {task.tid}")
            fut = Future()
            fut.set_result(TaskResult(task.tid, [], final=object(), failure=None, build_s=0.0,
                                      solve_s=0.0, solves=1))
            return fut
        return run

    def prepare():
        events.append("b prepares")
        fut = Future()
        fut.set_exception(ImportError("no matplotlib here"))
        return fut

    a, b = Slot("a", submit("a")), Slot("b", submit("b"), prepare)
    Scheduler(tasks, [a, b], on_record=lambda rec: None).run()
    # a takes the head, b has nothing yet: it prepares; the two children go to a (b still
    # prepares when the first is released) and then to b
    assert events == ["a 0", "b prepares", "a 1", "b 2"] and b.prepare is None and not b.preparing
    events.clear()
    alone = Slot("c", submit("c"), prepare)
    Scheduler(tasks[:1], [alone], on_record=lambda rec: None).run()
    assert events == ["c 0"]


def test_chains_nearest_the_lever_speed_limit_go_first():
    """plan gives every task of a chain v/i_r of its fastest level case; a free slot takes the
    highest first within its own configuration (i_r 0.5 to 1.0 m/s before i_r 1.5 to 1.0 m/s)."""
    grid = spec_grid(configs=["B2"])
    todo = {c for c in grid.cases() if c.gear in (0.5, 1.5) and c.cond.speed <= 1.0}
    tasks = plan(grid, todo)
    lead = {(t.gear, t.steps[-1].speed, t.steps[-1].slope_deg): t.lead for t in tasks}
    assert lead[(0.5, 0.5, 0.0)] == lead[(0.5, 1.0, 0.0)] == pytest.approx(2.0)  # 1.0 m/s / 0.5
    assert lead[(1.5, 1.0, 0.0)] == pytest.approx(1.0 / 1.5) and lead[(0.5, 0.5, 4.0)] == pytest.approx(1.0)
    slot = Slot("a", None)
    slot.note(tasks[0].spec.key)
    sched = Scheduler(tasks, [slot], on_record=lambda rec: None)
    first = sched.choose(slot)
    assert first.gear == 0.5 and first.parent is None
    sched.ready = [t.tid for t in tasks if t.parent is not None]  # every child ready at once
    assert (sched.choose(slot).gear, sched.choose(slot).steps[-1].speed) == (0.5, 1.0)


# ---------------------------------------------------------------- grid validation
@pytest.mark.parametrize("text, needle", [
    ('configurations = ["A0", "Z9"]\ngears = [1.0]\nspeeds = [0.3]\n', "unknown configuration 'Z9'"),
    ('configurations = ["A0"]\ngears = [1.0]\nspeeds = [0.5, -0.3]\n', "speeds must be > 0"),
    ('configurations = ["A0"]\ngears = [1.0]\nslopes = [{speed = -0.5, slope = 4.0}]\n',
     "speeds must be > 0"),
    ('configurations = ["A0"]\ngears = [0.0]\nspeeds = [0.3]\n', "gear ratios must be > 0"),
    ('configurations = ["A0"]\ngears = [1.0]\nspeeds = [0.3]\ncolour = "red"\n', "unknown key"),
    ('configurations = ["B2"]\ngears = [1.0]\nspeeds = [0.3]\n[params]\nuser = {mass = -70}\n', "user.mass"),
    ('configurations = ["B2"]\ngears = [1.0]\nspeeds = [0.3]\n[ema]\nB2 = "missing.npz"\n', "no such file"),
    ('configurations = ["B2"\n', "not valid TOML"),
    ('configurations = ["B2"]\ngears = [1.0]\nspeeds = [0.3]\nnodes = 4\n', "nodes must be an integer >= 5"),
    ('configurations = ["B2"]\ngears = [1.0]\nspeeds = [0.3]\npreset = "papers"\n', "preset must be one of"),
    ('configurations = ["B2"]\ngears = [1.0]\nspeeds = [0.3]\n[params]\nbounds = {lever_inset_deg = 30.0}\n',
     "does not cover"),
])
def test_bad_grid_rejected_before_any_solve(tmp_path, text, needle):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "ocp.study", "--grid", str(_grid_file(tmp_path, text)),
                           "--out", str(out), "--workers", "1"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in proc.stderr, proc.stderr
    assert not out.exists()  # nothing was started


def test_grid_overrides_reach_the_configuration(tmp_path):
    grid = load_grid(_grid_file(tmp_path, SMALL_GRID + "[params]\nuser = {mass = 80.0}\n"))
    default = load_grid(_grid_file(tmp_path))
    assert grid.specs["B2"].params().user.mass == 80.0
    assert grid.specs["B2"].key != default.specs["B2"].key  # another model: stored cases not reused
    iso = load_grid(_grid_file(tmp_path), isometric=True).specs["B2"].surface()
    assert np.ptp(iso.tau_ago, axis=1).max() == 0.0  # no lever-speed dependence left


def test_preset_grid_reaches_every_configuration_and_its_own_directory(tmp_path):
    """preset = "paper" applies the preset per configuration (C pivots 0.25 m, A0 massless), a
    [params] table still goes over it, and --preset writes to results/study/<preset>."""
    from exuchair.ema import shipped_path
    from exuchair.params import preset_params
    from ocp.study.__main__ import default_out

    ema = "".join(f'{c} = "{shipped_path(c)}"\n' for c in ("A0", "C2"))
    text = 'configurations = ["A0", "C2"]\ngears = [1.0]\nspeeds = [0.3]\npreset = "paper"\n'
    grid = load_grid(_grid_file(tmp_path, text + "[params]\nactivation = {t_act = 0.012}\n[ema]\n" + ema))
    for c in ("A0", "C2"):
        p = grid.specs[c].params()
        assert p.activation.t_act == 0.012
        assert p == replace(preset_params("paper", c), activation=replace(p.activation, t_deact=0.030))
    assert grid.specs["C2"].params().lever.pivot_x == 0.25
    assert grid.specs["A0"].params().lever.hand_mass == 0.0
    assert default_out(True, "paper") == Path("results/study/paper")
    assert default_out(False, "paper") == Path("results/study/paper_force_velocity")
    assert default_out(True, None) == Path("results/study/isometric")


def test_untrusted_files_are_ignored(tmp_path, reference):
    ref_out, ref = reference
    grid = load_grid(_grid_file(tmp_path))
    case = grid.cases()[0]
    out = tmp_path / "out"
    path = case.path(out)
    path.parent.mkdir(parents=True)
    path.write_bytes((ref_out / path.relative_to(out)).read_bytes()[:1000])  # a truncated copy
    assert scan(out, grid) == {}
    other = load_grid(_grid_file(tmp_path, SMALL_GRID + "nodes = 25\n"))  # same names, other mesh
    assert scan(ref_out, other) == {}
    assert len(scan(ref_out, grid)) == 4


# ---------------------------------------------------------------- backends and resumption
def test_reference_numbers(reference):
    out, cases = reference
    assert len(cases) == 4
    index = json.loads((out / "index.json").read_text())
    assert len(index["cases"]) == 4 and all(row["converged"] for row in index["cases"])
    J = {(r.config, r.gear): r.objective for r in cases.values()}
    # lever propulsion (B2) costs less effort than the handrim-like A0 (paper Sec. 3), and at
    # 0.3 m/s every effort lies below the paper's Table 2 range at 0.5 m/s (1.6e-3 .. 7e-3) but is
    # of its order (measured with the DAS3 surfaces: 7.8e-4 .. 2.1e-3)
    assert J[("B2", 1.0)] < J[("A0", 1.0)] and J[("B2", 1.5)] < J[("A0", 1.5)]
    assert all(3e-4 < j < 7e-3 for j in J.values())
    assert J[("A0", 1.0)] < 0.00292 and J[("B2", 1.0)] < 0.00168  # Table 2, i_r 1, at 0.5 m/s
    assert all(r.status == "Solve_Succeeded" and 0 < r.duty_cycle < 1 for r in cases.values())
    assert all(float(r.extra["ipopt_tol"]) == 1e-11 for r in cases.values())  # each case polished


def test_ocp_solve_stores_the_number_the_study_stores(tmp_path, reference):
    """`python -m ocp.solve` for a case of the study (B2, 1.5, 0.3 m/s) writes, bit for bit, the
    study's polished case: the same chain, the same polish, in another process."""
    from ocp.solve import main as solve_main

    out = tmp_path / "r.npz"
    assert solve_main(["--config", "B2", "--gear", "1.5", "--speed", "0.3", "--quiet", "-o", str(out)]) == 0
    mine = Result.load(out)
    study = reference[1]["cases/B2/gear1.500_v0.300_slope0.00.npz"]
    assert float(mine.extra["ipopt_tol"]) == float(study.extra["ipopt_tol"]) == 1e-11
    _assert_same({"case": mine}, {"case": study})


def test_the_index_written_from_the_run_equals_one_rebuilt_from_the_files(tmp_path, reference):
    out = reference[0]
    index = json.loads((out / "index.json").read_text())
    grid = load_grid(_grid_file(tmp_path))
    write_index(tmp_path, grid, scan(out, grid), index["run"])
    rebuilt = json.loads((tmp_path / "index.json").read_text())
    assert rebuilt["cases"] == index["cases"] and len(index["cases"]) == 4


def test_report_tables_follow_the_stored_cases(tmp_path, reference):
    out = tmp_path / "study"
    shutil.copytree(reference[0], out)
    grid = load_grid(_grid_file(tmp_path))
    lines = write_report(out, grid, scan(out, grid))
    assert any("fig4_objective.png" in line for line in lines)
    assert (out / "fig4_objective.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (out / "comparison.md").exists()  # 0.3 m/s is not a condition of the paper's tables
    with open(out / "tables" / "objective_v0.3_slope0.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["Configuration", "ir=1", "ir=1.5"]
    cases = reference[1]
    for row in rows[1:]:
        for text, gear in zip(row[1:], (1.0, 1.5), strict=True):
            r = cases[f"cases/{row[0]}/gear{gear:.3f}_v0.300_slope0.00.npz"]
            assert text == f"{r.objective:.5f}"
    md = (out / "tables" / "objective_v0.3_slope0.md").read_text()
    for config in ("A0", "B2"):  # the lower objective of each row is bold
        j = {g: cases[f"cases/{config}/gear{g:.3f}_v0.300_slope0.00.npz"].objective for g in (1.0, 1.5)}
        assert f"**{min(j.values()):.5f}**" in md and f"**{max(j.values()):.5f}**" not in md
    findings = (out / "findings.md").read_text()
    assert "**B beats A0 in every condition**" in findings and "Not converged**: 0 cases" in findings


def test_figures_drawn_by_a_worker_process_equal_those_drawn_here(tmp_path, reference):
    """The study's figures drawn by a spawned worker (as its idle pool draws them): the same
    files, byte for byte, in the same order."""
    from exuchair.child_process import close_pool, worker_pool

    out = tmp_path / "study"
    shutil.copytree(reference[0], out)
    grid = load_grid(_grid_file(tmp_path))
    entries = scan(out, grid)
    here = write_figures(out, grid, entries)
    drawn = {p: p.read_bytes() for p in here}
    for p in here:
        p.unlink()
    pool = worker_pool(1)
    try:
        there = write_figures(out, grid, entries, [pool])
    finally:
        close_pool(pool)
    assert there == here and [p.name for p in here] == ["fig4_objective.png", "fig8_cadence.png"]
    assert all(p.read_bytes() == drawn[p] for p in there)


def test_dask_local_cluster_gives_identical_numbers(tmp_path, reference):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as cluster:
        out = tmp_path / "dask"
        assert study_main(["--grid", str(_grid_file(tmp_path)), "--out", str(out), "--scheduler",
                           cluster.scheduler_address, "--no-progress", "--no-report"]) == 0
    _assert_same(_cases(out), reference[1])


def test_killed_study_resumes_without_loss(tmp_path, reference):
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "ocp.study", "--grid", str(_grid_file(tmp_path)), "--out", str(out),
           "--workers", "1", "--no-progress", "--no-report"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 90
        while not list(out.glob("cases/*/*.npz")):
            assert proc.poll() is None, "study ended before any case was stored"
            assert time.monotonic() < deadline, "no case file appeared"
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the study and its worker processes, mid-run
        proc.wait()
    before = _cases(out)
    assert 1 <= len(before) < 4, "the kill did not land midway"
    assert study_main(cmd[3:]) == 0  # the same command again
    after = _cases(out)
    _assert_same(after, reference[1])
    for name, r in before.items():  # finished cases were kept, not re-solved
        assert after[name].solve_time_s == r.solve_time_s
    assert sorted(p.name for p in out.glob("cases/*/*")) == sorted(Path(n).name for n in after)  # no debris
    index = json.loads((out / "index.json").read_text())["cases"]
    assert len(index) == 4 and len({(r["config"], r["gear"]) for r in index}) == 4


def test_decided_cases_skip_ipopt_and_carry_their_reason(tmp_path):
    """A0 at i_r 0.5 cannot reach 1.0 m/s (momentum bound 0.98 m/s): stored NA with the rule's
    status and reason, no chain solved for it, and the tables say why."""
    grid_file = _grid_file(tmp_path, 'configurations = ["A0"]\ngears = [0.5]\nspeeds = [1.0]\n')
    out = tmp_path / "out"
    assert study_main(["--grid", str(grid_file), "--out", str(out), "--workers", "1", "--no-progress",
                       "--no-report"]) == 0
    record = json.loads(next(out.glob("cases/A0/*.failed.json")).read_text())
    assert record["status"] == MOMENTUM_STATUS and record["iterations"] == 0
    assert "exceeds 0.984 m/s" in record["reason"] and record["failed_at_speed"] is None
    run = json.loads((out / "index.json").read_text())["run"]
    assert run["solves"] == 0 and run["builds"] == 0
    grid = load_grid(grid_file)
    write_tables(out, grid, scan(out, grid))
    md = (out / "tables" / "objective_v1_slope0.md").read_text()
    assert f"NA ({MOMENTUM_STATUS})" in md and f"NA ({MOMENTUM_STATUS}): decided before IPOPT" in md


def _study(*args: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "ocp.study", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=60)


def test_cli_help_and_bad_options():
    ok = _study("--help")
    assert ok.returncode == 0 and "--scheduler" in ok.stdout and "--isometric" in ok.stdout
    for args, needle in ((["--workers", "0"], "--workers"), (["--configs", "B2,X7"], "unknown configuration"),
                         (["--grid", "missing.toml"], "cannot read grid file")):
        bad = _study(*args)
        lines = bad.stderr.strip().splitlines()
        assert bad.returncode == 2 and len(lines) == 1 and needle in lines[0], bad.stderr


def test_comparison_counts_the_goals_the_na_pattern_and_the_gears(tmp_path):
    """A study 7 % above every converged published cell, NA where the paper is (its 21 cases),
    and with one row's optimum moved: the comparison says so in numbers."""
    from ocp.study.comparison import write_comparison
    from ocp.study.grid import Case, Grid
    from ocp.study.paper import PAPER, PAPER_CONDITIONS, PAPER_GEARS
    from ocp.study.store import Entry

    conds = [Condition(v, s) for v, s in PAPER_CONDITIONS]
    grid = Grid({c: None for c in PAPER["2"]}, PAPER_GEARS, tuple(conds))
    entries = {}
    for cond in conds:
        j_table, d_table = PAPER_CONDITIONS[(cond.speed, cond.slope_deg)]
        for config in grid.specs:
            for k, g in enumerate(PAPER_GEARS):
                j, d = PAPER[j_table][config][k], PAPER[d_table][config][k]
                if j is None:
                    entries[Case(config, g, cond)] = Entry(Case(config, g, cond), False, "Infeasible")
                    continue
                if (config, cond.speed, cond.slope_deg, g) == ("B2", 1.0, 0.0, 1.0):
                    j = 0.001  # moves the optimum of this one row
                case = Case(config, g, cond)
                entries[case] = Entry(case, True, "ok", 1.07 * j, 1.07 * d, 1.0)
    text = write_comparison(tmp_path, grid, entries).read_text()
    assert "median ours/paper within 10 %: 4 of 4 (within 5 %: 0)" in text
    assert "equal to the paper's in 27 of 28 rows" in text
    assert "21 cells ours, 21 the paper's, 21 of them in both" in text
    assert "| Table 6 | v = 0.5 m/s, slope 0 deg | 56 | 1.070 | 1.070 | 1.070 | - | - |" in text
    assert "| B2 | 1.25 / 1.25 | 1 / 1.75 | 2.25 / 2.25 |" in text  # the moved row, ours / paper
    assert "| v = 1.5 m/s, slope 0 deg | 7 / 7 | 7 / 7 | - | - |" in text  # the NA pattern
