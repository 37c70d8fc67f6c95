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

import pytest
from conftest import sigint_as_in_a_terminal

from exuchair import DATA_DIR, interrupt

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


def test_no_sigint_no_interrupt():
    with interrupt.deferred():
        pass
    assert not interrupt.requested()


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
