"""The model demo CLI: output content, exit codes, one-line errors without traceback."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import loaded_by

from exuchair.cli import run as run_command
from exuchair.describe import PROG, main
from exuchair.dynamics import dynamics
from exuchair.kinematics import fourbar
from exuchair.params import configuration


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    try:
        code = run_command(main, list(argv), prog=PROG)
    except SystemExit as exc:  # argparse --help / usage errors
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def test_default_b2_table(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "--points", "5")
    assert code == 0 and err == ""
    lines = out.splitlines()
    start = next(i for i, line in enumerate(lines) if line.split()[:3] == ["gamma", "alpha", "beta"])
    rows = np.array([[float(v) for v in line.split()] for line in lines[start + 2:start + 7]])
    lo, hi = fourbar(configuration("B2")).feasible_interval()
    assert rows[[0, -1], 0] == pytest.approx(np.degrees([lo, hi]), abs=1e-3)
    gamma = np.linspace(lo, hi, 5)
    kg = np.asarray(dynamics(configuration("B2")).gravity_torque(gamma[None, :])).ravel()
    assert rows[:, 6] == pytest.approx(kg, abs=1e-4)
    beta = np.degrees(fourbar(configuration("B2")).angles(gamma)["beta"])
    assert rows[:, 2] == pytest.approx(beta, abs=1e-3)
    assert "recovery mass matrix M2" in out and out.count("gamma =") == 3


def test_other_config_params_file_and_gear(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "p.toml"
    f.write_text("[lever]\nhand = 0.55\n")
    code, out, _ = run(capsys, "--config", "C2", "--params", str(f), "--points", "3", "--gear", "2.0")
    assert code == 0
    assert "hand L = 0.550 m" in out and "gear i_r = 2" in out and "L_ax = 0.300 m" in out


@pytest.mark.parametrize("argv, message", [
    (["--config", "Z9"], "unknown configuration 'Z9'"),
    (["--points", "1"], "--points must be >= 2"),
    (["--points", "100000"], "--points 100000 is too large: at most 10000 table rows"),
    (["--points", "many"], "invalid int value"),
    (["--gear", "0"], "transmission.gear: must be > 0"),
    (["--params", "/no/such/file.toml"], "cannot read parameter file"),
    (["--frobnicate"], "unrecognized arguments"),
])
def test_bad_input_exit_2(capsys: pytest.CaptureFixture[str], argv: list[str], message: str) -> None:
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    assert message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


@pytest.mark.parametrize("text, message", [
    ("[lever\n", "malformed parameter file"),
    ("[chair]\nseat = 1\n", "unknown parameter chair.seat"),
    ("[chair]\nwheel_radius = 0\n", "chair.wheel_radius: must be > 0"),
    ("[lever]\nhand = 3.0\ninertia = 3.0\n", "four-bar closes nowhere"),
])
def test_bad_params_file_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str,
                                message: str) -> None:
    f = tmp_path / "bad.toml"
    f.write_text(text)
    code, out, err = run(capsys, "--params", str(f))
    assert code == 2 and out == "" and message in err and len(err.strip().splitlines()) == 1


def test_help(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "--help")
    assert code == 0 and "--config" in out and "--points" in out and "--params" in out


def test_module_entry_point(tmp_path: Path) -> None:
    """The real ``python -m`` process: exit 0 on good input, 2 and no traceback on bad input."""
    ok = subprocess.run([sys.executable, "-m", "exuchair.describe", "--points", "2"], capture_output=True,
                        text=True, timeout=60)
    assert ok.returncode == 0 and "k_g1" in ok.stdout
    f = tmp_path / "far.json"
    f.write_text('{"lever": {"hand": 3.0, "inertia": 3.0}}')
    bad = subprocess.run([sys.executable, "-m", "exuchair.describe", "--params", str(f)], capture_output=True,
                         text=True, timeout=60)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr and len(bad.stderr.strip().splitlines()) == 1


def test_help_and_bad_input_need_no_casadi() -> None:
    """exuchair.cli and exuchair.describe import CasADi only once the input is known good."""
    assert loaded_by("exuchair.cli, exuchair.describe", ("casadi", "exuchair.kinematics")) == set()
