"""Ctrl-C (exuchair.interrupt): a real SIGINT to real commands ends them with status 130 and
"interrupted", and an earlier output file keeps its bytes; CasADi no longer swallows it."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from conftest import SignalsInsideCasADi, sigint_as_in_a_terminal

from exuchair import DATA_DIR, interrupt
from exuchair.cli import EXIT_INTERRUPTED, run

SHIPPED = DATA_DIR / "demo" / "result_B2_1.75_1.0.npz"
EARLIER = b"an earlier result\n"


def test_sigint_inside_deferred_is_raised_after_the_block(python_sigint):
    done = []
    with pytest.raises(KeyboardInterrupt):
        with interrupt.deferred():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)  # the handler has run: only the flag is set
            assert interrupt.requested()
            done.append(True)
    assert done == [True]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored
    with pytest.raises(KeyboardInterrupt):  # outside a block: Python's own behaviour
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(1)


def test_an_error_after_a_sigint_inside_deferred_is_reported_as_the_interrupt(python_sigint):
    """A native call that the same Ctrl-C ended with an error (a compiler killed by the SIGINT of
    its process group) comes out as the interrupt; without a SIGINT the error stays an error."""
    with pytest.raises(KeyboardInterrupt):
        with interrupt.deferred():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)
            raise RuntimeError("gcc: killed")
    with pytest.raises(RuntimeError, match="gcc"):
        with interrupt.deferred():
            raise RuntimeError("gcc: failed")


def test_no_sigint_no_interrupt():
    with interrupt.deferred():
        pass
    assert not interrupt.requested()


def test_casadi_swallows_a_keyboard_interrupt_raised_while_it_converts_an_argument(python_sigint):
    """Why ``watched()`` exists: the KeyboardInterrupt dies inside CasADi's overload matching and
    comes out as a TypeError (a numpy array's conversion, ``DM_from_array``, is Python code too)."""
    with pytest.raises(TypeError):
        ca.SX.sym("x") * SignalsInsideCasADi()


def test_an_error_caused_by_a_swallowed_interrupt_is_reported_as_the_interrupt(python_sigint):
    with pytest.raises(KeyboardInterrupt):
        with interrupt.watched():
            ca.SX.sym("x") * SignalsInsideCasADi()
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored


def test_a_swallowed_interrupt_is_raised_before_the_next_solve(python_sigint):
    """Code that handles the CasADi error and goes on (a bad cache file is rebuilt) meets the
    interrupt on entering the next deferred() block, before its native call starts."""
    ran = []
    with pytest.raises(KeyboardInterrupt):
        with interrupt.watched():
            try:
                ca.SX.sym("x") * SignalsInsideCasADi()
            except TypeError:
                pass
            with interrupt.deferred():
                ran.append("solve")
    assert ran == []


def test_a_command_whose_interrupt_casadi_swallowed_exits_130(python_sigint, capsys):
    def main(argv):
        try:
            ca.SX.sym("x") * SignalsInsideCasADi()
        except TypeError:
            pass
        return 0  # the command went on to its end

    assert run(main, [], prog="cmd") == EXIT_INTERRUPTED
    assert capsys.readouterr().err == "cmd: interrupted\n"


def test_watched_without_sigint_changes_nothing(python_sigint):
    with interrupt.watched():
        with interrupt.deferred():
            pass
        assert signal.getsignal(signal.SIGINT) is not signal.default_int_handler  # watched owns it
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    assert run(lambda argv: 0, []) == 0
    with pytest.raises(KeyboardInterrupt):  # outside: Python's own behaviour again
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(1)


class _Stderr:
    """Collects a child's stderr in a thread (text, also without newlines: tqdm uses \\r)."""

    def __init__(self, proc: subprocess.Popen):
        self.text = ""
        self._thread = threading.Thread(target=self._read, args=(proc,), daemon=True)
        self._thread.start()

    def _read(self, proc) -> None:
        while chunk := proc.stderr.read1(256):
            self.text += chunk.decode(errors="replace")

    def wait_for(self, needle: str, proc: subprocess.Popen, timeout: float = 120) -> None:
        deadline = time.monotonic() + timeout
        while needle not in self.text:
            assert proc.poll() is None, f"ended before {needle!r}: {self.text}"
            assert time.monotonic() < deadline, f"no {needle!r} within {timeout} s: {self.text}"
            time.sleep(0.01)

    def finish(self) -> str:
        self._thread.join(timeout=30)
        return self.text


def _interrupt_when(cmd: list[str], needle: str, cwd: Path, delay: float = 0.0) -> tuple[int, str]:
    proc = subprocess.Popen([sys.executable, *cmd], cwd=cwd, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, preexec_fn=sigint_as_in_a_terminal)
    err = _Stderr(proc)
    try:
        err.wait_for(needle, proc)
        time.sleep(delay)
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    return code, err.finish()


def test_ctrl_c_during_ipopt_ends_the_solve(tmp_path):
    """Issue 12: SIGINT 0.8 s into ocp.solve was swallowed by CasADi; the solve went on, exited 0
    and replaced the file, or reported an IPOPT failure. Here the signal comes while the
    continuation chain is solving (50 ms after its first step: inside IPOPT most of the time; the
    code before this fix then failed with NonIpopt_Exception_Thrown, 5 of 5 tries)."""
    out = tmp_path / "result.npz"
    out.write_bytes(EARLIER)
    cmd = ["-m", "ocp.solve", "--config", "B2", "--gear", "1.75", "--speed", "1.5", "--nodes", "101",
           "-o", str(out)]
    code, err = _interrupt_when(cmd, " m/s  0.0 deg: J = ", tmp_path, delay=0.05)  # first step converged
    assert code == 130, err
    assert err.strip().splitlines()[-1] == "python -m ocp.solve: interrupted"
    assert "Traceback" not in err and "1.50 m/s" not in err  # stopped before the chain's end
    assert out.read_bytes() == EARLIER


def test_ctrl_c_at_any_moment_of_a_solves_start_interrupts_it(tmp_path):
    """SIGINT at 12 moments of ocp.solve's first 0.6 s (imports, the momentum bound, the NLP
    load, the first solves). Before ``interrupt.watched`` 8 of 50 such moments ended with status
    0 (CasADi had swallowed the interrupt; the result was written) or 1 (a SystemError from
    ``DM.__array__``). Now each ends as Python ends at a Ctrl-C during the imports (killed by
    SIGINT) or, from the first line of ``main`` on, with "interrupted" and 130; never with a
    result."""
    out = tmp_path / "result.npz"
    out.write_bytes(EARLIER)
    cmd = [sys.executable, "-m", "ocp.solve", "--config", "B2", "--gear", "1.75", "--speed", "1.0", "--quiet",
           "-o", str(out)]
    codes = []
    for delay in np.linspace(0.15, 0.6, 12):
        proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                preexec_fn=sigint_as_in_a_terminal)
        time.sleep(delay)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        codes.append(proc.returncode)
        last = err.decode(errors="replace").strip().splitlines()[-1:]
        assert proc.returncode in (130, -signal.SIGINT), (delay, proc.returncode, last)
        if proc.returncode == 130:
            assert last == ["python -m ocp.solve: interrupted"], (delay, last)
    assert out.read_bytes() == EARLIER
    assert 130 in codes  # some moments fell after the imports


def test_ctrl_c_during_a_long_replay(tmp_path):
    report = tmp_path / "report"
    report.mkdir()
    (report / "REPORT.md").write_bytes(EARLIER)
    shutil.copy(SHIPPED, tmp_path / "good.npz")
    cmd = ["-m", "exuchair.replay", "good.npz", "--cycles", "300", "--report", str(report)]
    code, err = _interrupt_when(cmd, "s simulated", tmp_path)  # the progress bar of a long replay
    assert code == 130, err
    assert err.strip().splitlines()[-1].endswith("python -m exuchair.replay: interrupted")
    assert "Traceback" not in err
    assert (report / "REPORT.md").read_bytes() == EARLIER and sorted(os.listdir(report)) == ["REPORT.md"]
