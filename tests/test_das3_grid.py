"""DAS3 entry point: process separation, moment arms along the map (two derivations), element
selection, and lambda = -dl/dgamma on a four-bar."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import loaded_by
from das3_evaluation import CHECK_ALPHA, CHECK_BETA, evaluation, needs_opensim

from exuchair.das3_grid import DAS3Error, das3_lever_grid, run_paths, used_elements
from exuchair.ema import build as ema_build
from exuchair.fileio import save_npz
from exuchair.kinematics import fourbar
from exuchair.params import configuration

ROOT = Path(__file__).resolve().parents[1]


def test_worker_side_never_imports_casadi_and_entry_point_never_imports_opensim():
    worker = ("exuchair.opensim_worker, exuchair.das3_worker, exuchair.das3_map, exuchair.das3_geometry, "
              "exuchair.shoulder_rhythm, exuchair.muscle")
    assert loaded_by(worker, ("casadi",)) == set()
    assert loaded_by("exuchair.das3_grid", ("opensim", "casadi")) == set()


@needs_opensim
def test_worker_rejects_a_bad_das3_request_with_one_line(tmp_path):
    bad = tmp_path / "req.npz"
    save_npz(bad, {"kind": np.array("das3"), "model": np.array(str(ROOT / "exuchair/data/upper_limb.osim")),
                   "scale": np.ones(2), "ps_y": np.array(1.0), "plane_alpha": np.array(0.4),
                   "alpha": np.zeros(2), "beta": np.ones(2), "step": np.array(1e-4)})
    cmd = [sys.executable, "-m", "exuchair.opensim_worker", str(bad), str(tmp_path / "o.npz")]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert "model has no joint 'sc1'" in proc.stderr  # the teaching model has no DAS3 arm


def test_entry_point_errors_are_das3_errors(tmp_path):
    with pytest.raises(DAS3Error, match="girdle must be one of"):
        run_paths(configuration("B2"), [0.1], [1.0], girdle="floating")
    with pytest.raises(DAS3Error, match="cannot read model"):
        run_paths(configuration("B2"), [0.1], [1.0], model=tmp_path / "missing.osim")


def test_entry_point_checks_shapes():
    with pytest.raises(DAS3Error, match="must be"):
        das3_lever_grid(configuration("B2"), [0.1, 0.2], [1.0], [1.0, 1.0], [1.0, 1.0], [0.0])


def _map_derivatives(smap, h=1e-5):
    """dq/dalpha, dq/dbeta (k, 11) of the map at the check poses, central differences (numpy)."""
    out = []
    for da, db in ((h, 0.0), (0.0, h)):
        out.append(np.array([(smap.coordinates(a + da, b + db) - smap.coordinates(a - da, b - db)) / (2 * h)
                             for a, b in zip(CHECK_ALPHA, CHECK_BETA, strict=True)]))
    return out


@needs_opensim
def test_dl_dalpha_along_the_map_equals_the_chain_rule_over_coordinates():
    grid, smap = evaluation("B2")
    raw = grid.raw
    along = grid  # path lengths along the map at the check poses
    dqa, dqb = _map_derivatives(smap)
    grad = raw["length_gradient"]  # dl/dq per coordinate, OpenSim path lengths
    np.testing.assert_allclose(np.einsum("knc,kc->kn", grad, dqa), along.dl_dalpha, atol=1e-4)
    np.testing.assert_allclose(np.einsum("knc,kc->kn", grad, dqb), along.dl_dbeta, atol=1e-4)
    # OpenSim's computeMomentArm: the same where it equals its own -dl/dq; where it does not,
    # the element wraps over an ellipsoid or cylinder (OpenSim's wrap moment arm, not the map)
    r = raw["moment_arm"]
    solver_ok = (np.abs(r + grad) < 1e-5).all(axis=(0, 2))
    chain = -np.einsum("knc,kc->kn", r, dqa)
    np.testing.assert_allclose(chain[:, solver_ok], along.dl_dalpha[:, solver_ok], atol=1e-4)
    assert solver_ok.mean() > 0.6
    wraps = [str(w) for w in raw["wrap"]]
    off = [w for w, ok in zip(wraps, solver_ok, strict=True) if not ok]
    assert all("WrapEllipsoid" in w or "WrapCylinder" in w for w in off)


@needs_opensim
def test_moment_arm_along_the_map_differs_from_the_one_about_gh_elevation():
    grid, _ = evaluation("B2")
    i = grid.names.index("coracobr_1")
    gh_z = -grid.raw["moment_arm"][:, i, 7]
    along = grid.dl_dalpha[:, i]
    assert np.abs(along - gh_z).max() > 0.005  # the rhythm and GH plane matter (issue 11)


@needs_opensim
def test_elements_left_out_are_exactly_those_of_constant_length():
    grid, _ = evaluation("B2")
    use, excluded = used_elements(grid)
    assert len(grid.names) == 138 and use.sum() + len(excluded) == 138
    assert all(n.startswith(("pron_quad", "supinator", "pron_teres")) for n in excluded)
    assert {"trap_scap_1", "serr_ant_1", "rhomboid_1", "anconeus_1", "coracobr_1"} <= {
        n for n, u in zip(grid.names, use, strict=True) if u}


@needs_opensim
def test_lambda_is_minus_dl_dgamma_through_the_four_bar():
    p = configuration("B2")
    fb = fourbar(p)
    gamma = np.linspace(*ema_build.lever_grid(p, 5, 3)[0][[1, 3]], 3)
    ang = fb.angles(gamma)
    names, lam, force, excluded, meta = das3_lever_grid(p, ang["alpha"], ang["beta"], ang["dalpha"],
                                                        ang["dbeta"], np.array([-1.0, 0.0, 1.0]))
    h = 1e-4
    moved = fb.angles(np.concatenate([gamma + h, gamma - h]))
    length = run_paths(p, moved["alpha"], moved["beta"])[0]
    use = [length.names.index(n) for n in names]
    dl = (length.length[:3] - length.length[3:])[:, use] / (2 * h)
    np.testing.assert_allclose(lam, -dl, atol=1e-4)
    assert force.shape == (3, 3, len(names)) and (force >= 0).all()
    agonist = lam > 0  # shortening at gamma_dot > 0: less force than isometric
    assert (force[:, 2][agonist] <= force[:, 1][agonist] + 1e-9).all()
    assert meta["scale"]["upper_arm"] == pytest.approx(p.user.upper_arm.length / 0.29078, rel=1e-3)
