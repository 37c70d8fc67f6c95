"""The OpenSim worker (exuchair.opensim_worker): its process boundary, its report of muscle
models whose equilibrium ignores the path speed, its request kinds and its one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
from conftest import loaded_by, needs_opensim

from exuchair.ema import build as ema_build
from exuchair.fileio import save_npz
from exuchair.musculoskeletal import DEFAULT_MODEL


def test_worker_side_never_imports_casadi_and_builder_never_imports_opensim():
    worker = "exuchair.opensim_worker, exuchair.musculoskeletal, exuchair.params, exuchair.fileio"
    assert loaded_by(worker, ("casadi",)) == set()
    builder = "exuchair.ema, exuchair.ema.build, exuchair.ema.plots, exuchair.ema.__main__"
    assert loaded_by(builder, ("opensim",)) == set()


@needs_opensim
def test_speed_blind_muscle_models_are_reported(tmp_path):
    other = tmp_path / "millard.osim"  # Millard2012Equilibrium's equilibrium ignores the path speed
    text = DEFAULT_MODEL.read_text()
    other.write_text(text.replace("Thelen2003Muscle", "Millard2012EquilibriumMuscle"))
    b = ema_build.build("B2", model=other, n_gamma=4, n_gamma_dot=5)
    assert b.elements.velocity_ignored == b.elements.names and len(b.elements.names) == 15
    assert np.ptp(b.tau_ago, axis=1).max() < 1e-6 * b.tau_ago.max()
    assert json.loads(b.source)["velocity_ignored"] == list(b.elements.names)


@needs_opensim
def test_a_bad_request_is_one_line_and_status_2(tmp_path):
    request, answer = tmp_path / "missing.npz", tmp_path / "out.npz"
    cmd = [sys.executable, "-m", "exuchair.opensim_worker", str(request), str(answer)]
    done = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert done.returncode == 2 and done.stderr.startswith("error: worker request")
    assert len(done.stderr.strip().splitlines()) == 1 and not answer.exists()
    for bad, expect in (({"kind": np.array("frobnicate")}, "unknown request kind 'frobnicate'"),
                        ({"kind": np.array("das3"), "model": np.array("x")}, "worker request lacks scale"),
                        ({"kind": np.array("joint_grid")}, "request lacks the array 'alpha'")):
        save_npz(request, bad)
        done = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=120)
        assert done.returncode == 2 and done.stderr.startswith("error: ") and expect in done.stderr
        assert len(done.stderr.strip().splitlines()) == 1 and not answer.exists()
