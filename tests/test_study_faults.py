"""Faults of a running study (``python -m ocp.study``): its main process killed, Ctrl-C, a second
study on the same folder, library warnings, and what a rerun with nothing to solve says."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import warnings
from contextlib import contextmanager
from pathlib import Path

import casadi as ca
import pytest
from conftest import SignalsInsideCasADi, gone_within, sigint_as_in_a_terminal

from exuchair.cli import run
from ocp.study.__main__ import main as study_main
from ocp.study.grid import Case, Condition, load_grid
from ocp.study.report import write_figures
from ocp.study.store import Entry

GRID = 'configurations = ["A0", "B2"]\ngears = [1.0, 1.5]\nspeeds = [0.3]\n'


def _grid(tmp_path: Path, text: str = GRID) -> Path:
    path = tmp_path / "grid.toml"
    path.write_text(text)
    return path


def _descendants(pid: int) -> set[int]:
    """Every living process below ``pid`` (from /proc)."""
    children: dict[int, list[int]] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            children.setdefault(int(fields[1]), []).append(int(d.name))
    found, todo = set(), [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            found.add(c)
            todo.append(c)
    return found


@contextmanager
def _running_study(tmp_path: Path, out: Path, workers: int = 2):
    """A study of the small grid in its own session, once its workers run: (process, family);
    whatever is left of the session is killed afterwards."""
    cmd = [sys.executable, "-m", "ocp.study", "--grid", str(_grid(tmp_path)), "--out", str(out),
           "--workers", str(workers), "--no-progress", "--no-report"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True,
                            preexec_fn=sigint_as_in_a_terminal)
    try:
        deadline = time.monotonic() + 120
        while len(_descendants(proc.pid)) < workers + 1 or not (out / ".exuchair.lock").is_file():
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, "the study's workers did not start"
            time.sleep(0.05)
        yield proc, _descendants(proc.pid)  # the workers and the resource tracker
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()


def test_sigkill_of_the_main_process_leaves_no_process_and_the_lock_refuses(tmp_path):
    """Issue 12: after a SIGKILL of only the study's main process, 2 pool workers and the resource
    tracker lived on, blocked, 85 MB each; two studies on the same --out each solved every case."""
    out = tmp_path / "study"
    with _running_study(tmp_path, out) as (proc, family):
        second = subprocess.run([sys.executable, "-m", "ocp.study", "--grid", str(_grid(tmp_path)), "--out",
                                 str(out), "--workers", "1", "--no-progress"], capture_output=True, text=True,
                                timeout=120)
        lines = second.stderr.strip().splitlines()
        assert second.returncode == 2 and len(lines) == 1, second.stderr
        assert f"--out {out}: in use by another run (process {proc.pid})" in lines[0]
        os.kill(proc.pid, signal.SIGKILL)  # only the main process
        proc.wait()
        assert gone_within(family, 5.0) == set()


def test_ctrl_c_ends_the_study_and_its_workers(tmp_path):
    with _running_study(tmp_path, tmp_path / "study") as (proc, family):
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=60)
        err = proc.stderr.read().decode()
        assert code == 130 and err.strip().splitlines()[-1] == "python -m ocp.study: interrupted", err
        assert "Traceback" not in err
        assert gone_within(family, 5.0) == set()


def test_figures_of_a_study_without_converged_cases_warn_nothing(tmp_path):
    """Issue 12: a grid with speeds = [100.0] printed matplotlib's legend warnings."""
    grid = load_grid(_grid(tmp_path, 'configurations = ["A0", "B2"]\ngears = [1.0]\nspeeds = [100.0]\n'))
    cond = Condition(100.0, 0.0)
    entries = {Case(c, 1.0, cond): Entry(Case(c, 1.0, cond), False, "Infeasible_Problem_Detected")
               for c in ("A0", "B2")}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        paths = write_figures(tmp_path, grid, entries)
    assert [p.name for p in paths] == ["fig4_objective.png", "fig8_cadence.png"]


def test_commands_hide_library_warnings(capsys):
    def noisy(argv):
        warnings.warn("a library's warning", UserWarning, stacklevel=1)
        return 0

    with warnings.catch_warnings():
        assert run(noisy, [], prog="x") == 0
    assert capsys.readouterr().err == ""


def test_rerun_with_nothing_to_solve_says_so(tmp_path, capsys):
    grid = _grid(tmp_path, 'configurations = ["B2"]\ngears = [1.0]\nspeeds = [0.2]\n')
    args = ["--grid", str(grid), "--out", str(tmp_path / "s"), "--workers", "1", "--no-progress"]
    assert study_main(args) == 0
    first = capsys.readouterr().out
    # 0.1 and 0.2 m/s, then the polish of the recorded case
    assert "study: 1/1 cases stored (0 not converged)" in first and "(1 OCP builds, 3 solves)" in first
    # 2 files per quantity (CSV + Markdown) for the one condition; tables.md beside the folder
    assert f"tables      -> {tmp_path / 's' / 'tables'} (4 files: CSV + Markdown" in first
    assert study_main(args) == 0
    again = [line for line in capsys.readouterr().out.splitlines() if "cases were already stored" in line]
    assert len(again) == 1 and again[0].startswith("study: nothing to solve, all 1/1 cases were already")
    assert "builds" not in again[0] and "solves" not in again[0]


@pytest.mark.parametrize("workers", [65])
def test_workers_are_bounded(tmp_path, workers, capsys):
    assert run(study_main, ["--grid", str(_grid(tmp_path)), "--out", str(tmp_path / "s"), "--workers",
                            str(workers)], prog="study") == 2
    assert f"--workers {workers} is too large: at most 64" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()


def test_ctrl_c_inside_casadi_while_the_bound_is_computed_interrupts_the_study(tmp_path, monkeypatch):
    """CasADi swallows a KeyboardInterrupt raised inside its calls (the study then ran to its
    end with exit status 0: 2 in 6 runs of the Ctrl-C test above once the workers started before
    the bound); run_study defers the signal over the bound and raises it afterwards."""
    import ocp.study.run as study_run

    real = study_run.decided_cases

    def decided_with_ctrl_c(grid, cases):
        ca.SX.sym("x") * SignalsInsideCasADi()
        return real(grid, cases)

    monkeypatch.setattr(study_run, "decided_cases", decided_with_ctrl_c)
    backend = type("NoWorkers", (), {"slots": [], "description": "no workers"})()
    out = tmp_path / "study"
    before = signal.signal(signal.SIGINT, signal.default_int_handler)  # as in a terminal: a runner
    try:  # started in the background has SIGINT ignored
        with pytest.raises(KeyboardInterrupt):
            study_run.run_study(load_grid(_grid(tmp_path)), out, backend, progress=False, log=lambda *a: None)
    finally:
        signal.signal(signal.SIGINT, before)
    assert not (out / "index.json").exists()
