"""``python -m ocp.solve`` on bad input: one line on stderr, exit status 2, files untouched."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest


def _run(*args: str, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ocp.solve", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=120)


@pytest.mark.parametrize("args, needle", [
    (["--config", "B2", "--gear", "-1", "--speed", "1.0"], "--gear"),
    (["--config", "B2", "--gear", "1.75", "--speed", "0"], "--speed"),
    (["--config", "B2", "--gear", "1.75", "--speed", "nan"], "--speed"),
    (["--config", "Z9", "--gear", "1.75", "--speed", "1.0"], "unknown configuration"),
    (["--config", "B2", "--gear", "fast", "--speed", "1.0"], "--gear"),
    (["--config", "B2", "--gear", "1.75", "--speed", "1.0", "--ema", "missing.npz"], "no such file"),
    (["--config", "B2", "--gear", "1.75"], "required"),
    (["--config", "B2", "--gear", "1.75", "--speed", "1.0", "--nodes", "4"], "--nodes must be >= 5"),
])
def test_bad_input_exits_2_with_one_line(args, needle, tmp_path):
    out = tmp_path / "result.npz"
    out.write_bytes(b"earlier result")
    proc = _run(*args, "-o", str(out))
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr
    assert out.read_bytes() == b"earlier result"  # an earlier result is never destroyed


def test_unreadable_ema_file(tmp_path):
    bad = tmp_path / "ema.npz"
    bad.write_bytes(b"PK\x03\x04 truncated zip")
    proc = _run("--config", "B2", "--gear", "1.75", "--speed", "1.0", "--ema", str(bad))
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1


def test_wrong_sign_ema_file(tmp_path):
    g, gd = np.linspace(0.2, 1.0, 5), np.linspace(-5, 5, 7)
    bad = tmp_path / "ema.npz"
    np.savez(bad, gamma=g, gamma_dot=gd, tau_ago=-np.ones((5, 7)), tau_ant=-np.ones((5, 7)))
    proc = _run("--config", "B2", "--gear", "1.75", "--speed", "1.0", "--ema", str(bad))
    assert proc.returncode == 2 and "tau_ago" in proc.stderr


def test_speed_above_the_momentum_bound_exits_1_before_ipopt(tmp_path):
    """B2 at i_r 0.5 cannot reach 1.5 m/s (bound 1.09 m/s): one line naming the bound, status 1,
    no solve, no file."""
    out = tmp_path / "result.npz"
    proc = _run("--config", "B2", "--gear", "0.5", "--speed", "1.5", "-o", str(out))
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 1 and len(lines) == 1 and "exceeds 1.086 m/s" in lines[0], proc.stderr
    assert not out.exists()
