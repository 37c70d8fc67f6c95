"""Open-loop Exudyn replay of a reference cycle (exuchair.replay), its metrics and its command line.

The reference cycles come from validation.reference.forward_result: the minimal-coordinate model
with the same clutch physics, integrated to 1e-11, so every deviation measured here is the
Exudyn model's (discretization, switching), not an optimizer's.
"""

from __future__ import annotations

import json
import math
import zipfile

import numpy as np
import pytest

from exuchair.cli import run
from exuchair.replay import JSON_KEYS, PROG, SolverOptions, _hermite, main, metrics, replay
from exuchair.result import Result
from validation.acceptance import check, event_errors
from validation.reference import forward_result


@pytest.fixture(scope="module")
def level() -> Result:
    return forward_result("B2", 1.75, 0.0, speed0=1.0)


@pytest.fixture(scope="module")
def slope() -> Result:
    return forward_result("B2", 1.0, 4.0, speed0=0.5)


@pytest.fixture(scope="module")
def level_file(level, tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "result.npz"
    level.save(path)
    return path


@pytest.fixture(scope="module")
def level_metrics(level):
    return metrics(level, replay(level))


def test_replay_reproduces_the_reference_cycle(level, level_metrics):
    m = level_metrics
    assert m["gamma_max_err_rad"] < 5e-5
    assert m["xdot_max_err_rel"] < 1e-3
    assert m["drift_max_m"] < 1e-9
    assert abs(m["energy_residual_rel"]) < 1e-4
    rel, eng = event_errors(m)
    assert rel < 2e-3 and eng < 2e-3  # the clutch finds t1 and t2 by itself
    assert check(m) == []
    # the reference cycle is not periodic; the metric must see that
    assert m["periodicity_err"] > 1e-3


def test_replay_models_the_paper_presets_physics():
    """A reference cycle of the preset's equations (lever mass at the hand, its own rod inertia,
    wheel rolling on 0.3048 m): the Exudyn model reproduces it within every threshold."""
    from exuchair.params import preset_params

    ref = forward_result("C2", 1.25, 0.0, speed0=1.0, params=preset_params("paper", "C2"))
    m = metrics(ref, replay(ref))
    assert check(m) == []
    assert m["gamma_max_err_rad"] < 5e-5 and m["xdot_max_err_rel"] < 1e-3


def test_replay_on_a_slope(slope):
    m = metrics(slope, replay(slope))
    assert check(m) == []
    assert m["gamma_max_err_rad"] < 5e-5
    # on the slope the muscles also lift the chair: work exceeds the rolling losses
    assert m["muscle_work_J"] > -m["rolling_work_J"] + 0.1


def test_gamma_error_converges_second_order(level):
    e1 = metrics(level, replay(level, 1, SolverOptions(step=1e-3)))["gamma_max_err_rad"]
    e2 = metrics(level, replay(level, 1, SolverOptions(step=5e-4)))["gamma_max_err_rad"]
    assert 3.0 < e1 / e2 < 6.0


def test_joint_forces_balance_the_hand(level):
    rp = replay(level)
    # the forearm's equation: hand force on the lever (reaction on the forearm) and elbow force
    # keep the forearm's CoM acceleration m a = F_elbow - F_hand + m g
    m_fa = rp.model.body["forearm"].mass
    i = 4 * 3 - 3  # forearm x coordinate
    acc = np.gradient(rp.qd[:, i : i + 2], rp.t, axis=0)
    g = rp.model.gravity_vector
    resid = m_fa * acc - (rp.forces["elbow"] - rp.forces["hand"] + m_fa * g)
    k = slice(5, -5)
    assert np.max(np.abs(resid[k])) < 0.05 * np.max(np.abs(rp.forces["hand"]))


def test_hermite_interpolation_matches_scipy():
    """The metrics' interpolant of the replay series (repeated times dropped) against scipy's."""
    scipy_interpolate = pytest.importorskip("scipy.interpolate")
    rng = np.random.default_rng(2)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(1e-3, 2e-3, 50))])
    t = np.insert(t, 20, t[20])  # a repeated step time, as at a clutch switch
    y, yd = rng.normal(size=t.size), rng.normal(size=t.size)
    keep = np.concatenate([[True], np.diff(t) > 0])
    ref = scipy_interpolate.CubicHermiteSpline(t[keep], y[keep], yd[keep])
    tq = np.linspace(t[0], t[-1] + 1e-12, 777)
    np.testing.assert_allclose(_hermite(t, y, yd)(tq), ref(tq), rtol=0, atol=1e-12)


def test_cli_json_keys_and_report(level_file, tmp_path, capsys):
    assert main([str(level_file), "--json", "--report", str(tmp_path / "rep")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert tuple(out) == JSON_KEYS
    assert out["step_s"] == 1e-3 and out["gamma_max_err_rad"] < 5e-5
    text = (tmp_path / "rep" / "REPORT.md").read_text()
    assert "overlay.png" in text and "forces.png" in text
    for png in ("overlay.png", "forces.png"):
        assert (tmp_path / "rep" / png).read_bytes()[:4] == b"\x89PNG"


def test_cli_two_cycles(level_file, capsys):
    assert main([str(level_file), "--cycles", "2", "--step", "2e-3"]) == 0
    assert "2 cycle(s)" in capsys.readouterr().out


def _bad_files(tmp_path, good):
    raw = good.read_bytes()
    (tmp_path / "truncated.npz").write_bytes(raw[: len(raw) // 2])
    (tmp_path / "garbage.npz").write_bytes(np.random.default_rng(0).bytes(2000))
    np.savez(tmp_path / "schema.npz", t=np.arange(3.0))
    with np.load(good) as d:
        data = {k: d[k] for k in d.files}
    data["schema_version"] = np.array(99)
    np.savez(tmp_path / "version.npz", **data)
    data["schema_version"] = np.array(1)
    data["gamma"] = data["gamma"][:-1]
    np.savez(tmp_path / "shape.npz", **data)
    with zipfile.ZipFile(tmp_path / "corrupt.npz", "w") as z:
        z.writestr("t.npy", b"\x93NUMPY garbage")
    return [
        "truncated.npz",
        "garbage.npz",
        "schema.npz",
        "version.npz",
        "shape.npz",
        "corrupt.npz",
        "missing.npz",
    ]


def test_cli_bad_input_exits_2_with_one_line(level_file, tmp_path, capsys):
    for name in _bad_files(tmp_path, level_file):
        assert run(main, [str(tmp_path / name)], prog=PROG) == 2, name
        err = capsys.readouterr().err.strip()
        assert err.startswith(f"{PROG}: error:") and "\n" not in err and "Traceback" not in err, (name, err)


@pytest.mark.parametrize("args", [["--step", "-1"], ["--cycles", "0"], ["--step", "abc"]])
def test_cli_bad_options_exit_2(level_file, args, capsys):
    with pytest.raises(SystemExit) as exc:
        main([str(level_file), *args])
    assert exc.value.code == 2


def test_cli_help(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    assert "--report" in capsys.readouterr().out


@pytest.mark.slow
def test_replay_wall_time_of_one_second_cycle():
    """Issue 4 target: one 1 s cycle at h = 1e-3 in <= 0.2 s (machine-dependent, hence slow-marked)."""
    r = forward_result("B2", 1.75, 0.0, speed0=1.0)
    cycles = math.ceil(1.0 / r.t2)
    best = min(replay(r, cycles).solve_time_s / (cycles * r.t2) for _ in range(3))
    assert best <= 0.2
