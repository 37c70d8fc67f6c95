"""EMA builder (exuchair.ema.build): Eqs. 6-9 on known numbers and against OpenSim, the DAS3
builder path and its parameters, any model plugs in, the shipped (DAS3) surfaces.

OpenSim is never imported in this process (exuchair/opensim_worker.py says why). Tests that
need OpenSim run it through the worker subprocess, and are skipped (without importing it) only
where the package is not installed; CI installs the ``opensim`` extra, so there they run.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import replace

import numpy as np
import pytest
from conftest import ema_cli, needs_opensim

from exuchair.das3_geometry import DAS3_MODEL
from exuchair.ema import EMASurface, shipped_surface
from exuchair.ema import build as ema_build
from exuchair.kinematics import fourbar
from exuchair.musculoskeletal import DEFAULT_MODEL, ELBOW, SHOULDER
from exuchair.params import CONFIGURATIONS, case_params, configuration, from_dict, preset_params

# ---------------------------------------------------------------- Eqs. 7-9 on known numbers


def test_ema_torques_split_by_sign_of_lambda_and_count_both_arms():
    lam = np.array([[0.10, -0.20, 0.0]])  # m/rad, one gamma, three muscles
    force = np.array([[[100.0, 50.0, 900.0], [200.0, 10.0, 900.0]]])  # two speeds
    ago, ant = ema_build.ema_torques(lam, force, sides=2)
    np.testing.assert_allclose(ago, [[20.0, 40.0]])  # Eq. 8: 2 * 0.1 * F_1
    np.testing.assert_allclose(ant, [[-20.0, -4.0]])  # Eq. 9: 2 * (-0.2) * F_2


@needs_opensim
@pytest.mark.parametrize("config", ["B2", "C2", "A0"])
def test_lambda_equals_minus_the_length_derivative_along_the_lever(config):
    p = configuration(config)
    fb = fourbar(p)
    lo, hi = fb.feasible_interval()
    gamma = np.linspace(lo + 0.02, hi - 0.02, 5)
    h = 1e-5
    g_all = np.concatenate([gamma, gamma - h, gamma + h])
    ang = fb.angles(g_all)
    grid = ema_build.run_worker(DEFAULT_MODEL, SHOULDER, ELBOW, ang["alpha"], ang["beta"],
                                np.zeros((15, 1)), np.zeros((15, 1)))
    lam = ema_build.lever_moment_arms(grid, ang["dalpha"], ang["dbeta"])[:5]  # Eq. 7
    dl = (grid.length[10:] - grid.length[5:10]) / (2 * h)
    np.testing.assert_allclose(lam, -dl, rtol=1e-5, atol=2e-7)
    i = {n: grid.muscles.index(n) for n in ("DELT1", "TRIlat", "BRA", "LAT2")}
    # pushing the lever forward flexes the shoulder and extends the elbow
    assert np.all(lam[:, i["DELT1"]] > 0) and np.all(lam[:, i["TRIlat"]] > 0)
    assert np.all(lam[:, i["BRA"]] < 0) and np.all(lam[:, i["LAT2"]] < 0)


@needs_opensim
@pytest.mark.parametrize("config", ["B2", "C2"])
def test_rebuilding_on_a_coarse_grid_reproduces_the_shipped_file(config):
    s = shipped_surface(config)
    ig, igd = [0, 11, 23, 34], [0, 12, 24, 36, 48]
    b = ema_build.build(config, gamma=s.gamma[ig], gamma_dot=s.gamma_dot[igd])  # DAS3, the default
    np.testing.assert_allclose(b.tau_ago, s.tau_ago[np.ix_(ig, igd)], rtol=1e-9)
    np.testing.assert_allclose(b.tau_ant, s.tau_ant[np.ix_(ig, igd)], rtol=1e-9)


@needs_opensim
@pytest.mark.parametrize("config", ["A0", "C2"])
def test_rebuilding_reproduces_the_paper_presets_shipped_file(config):
    """The preset's surfaces (exuchair/data/paper/) are DAS3 built for its parameters: A0 for the
    hand at 0.30 m (lever.ema_hand), C2 for the pivot 0.25 m forward of the axle."""
    s = shipped_surface(config, "paper")
    ig, igd = [0, 17, 34], [0, 24, 48]
    b = ema_build.build(config, params=preset_params("paper", config), gamma=s.gamma[ig],
                        gamma_dot=s.gamma_dot[igd])
    np.testing.assert_allclose(b.tau_ago, s.tau_ago[np.ix_(ig, igd)], rtol=1e-9)
    np.testing.assert_allclose(b.tau_ant, s.tau_ant[np.ix_(ig, igd)], rtol=1e-9)


@needs_opensim
def test_params_file_scales_das3_to_the_user_and_source_lists_the_elements(tmp_path):
    params = tmp_path / "tall.toml"
    params.write_text("[user]\nheight = 1.85\nmass = 82.0\n")
    out = tmp_path / "tall_B2.npz"
    r = ema_cli("build", "--config", "B2", "--params", str(params), "--gamma-points", "4",
                "--gamma-dot-points", "4", "-o", str(out))
    assert r.returncode == 0, r.stderr
    meta = json.loads(EMASurface.load(out).source)
    p, default = case_params("B2", params), configuration("B2")
    links = meta["links_m"]  # where OpenSim's scaled model puts GH centre, elbow and grip
    for key, seg in (("opensim_upper_arm", p.user.upper_arm), ("opensim_forearm", p.user.forearm)):
        assert max(abs(v - seg.length) for v in links[key]) < 1e-3
    assert p.user.upper_arm.length - default.user.upper_arm.length > 0.02  # the geometry did change
    scale = meta["scale"]
    assert scale["upper_arm"] == pytest.approx(p.user.upper_arm.length / scale["das3_upper_arm_m"])
    used, left = meta["elements_used"], meta["elements_left_out"]
    assert len(used) + len(left) == 138 and not set(used) & set(left)
    assert all("length constant along the map" in why for why in left.values())
    assert meta["model"] == "das3" and meta["map"]["girdle"] == "rhythm" and meta["user"]["height_m"] == 1.85
    assert meta["model_sha256"] == hashlib.sha256(DAS3_MODEL.read_bytes()).hexdigest()


@needs_opensim
def test_the_teaching_model_is_rebuilt_for_the_user_of_a_params_file():
    tall = from_dict({"user": {"height": 1.85}}, configuration("B2"))
    (lo, hi), (lo2, hi2) = fourbar(tall).feasible_interval(), fourbar(configuration("B2")).feasible_interval()
    gamma = np.linspace(max(lo, lo2), min(hi, hi2), 3)  # lever angles both arms reach
    own = ema_build.build("B2", "upper_limb", gamma=gamma, gamma_dot=np.array([0.0]), params=tall)
    shipped_arm = ema_build.build("B2", "upper_limb", gamma=gamma, gamma_dot=np.array([0.0]))
    assert json.loads(own.source)["model_rebuilt_for_user"] is True
    assert json.loads(shipped_arm.source)["model_rebuilt_for_user"] is False
    assert np.abs(own.tau_ago / shipped_arm.tau_ago - 1.0).max() > 0.01  # another arm, other moment arms


@needs_opensim
def test_girdle_held_fixed_leaves_the_muscles_between_thorax_and_girdle_out():
    gamma = ema_build.lever_grid(configuration("B2"), 3, 3)[0]
    rhythm = ema_build.build("B2", gamma=gamma, gamma_dot=np.array([0.0]))
    fixed = ema_build.build("B2", gamma=gamma, gamma_dot=np.array([0.0]), girdle="fixed")
    assert json.loads(fixed.source)["map"]["girdle"] == "fixed"
    prefixes = ("trap_", "serr_ant", "rhomboid", "lev_scap", "pect_min")
    girdle_only = {n for n in rhythm.elements.names if n.startswith(prefixes)}
    assert len(girdle_only) == 36  # the rhythm makes them work; a fixed girdle keeps their length
    assert girdle_only <= set(fixed.elements.left_out) and not girdle_only & set(fixed.elements.names)
    i, j = rhythm.elements.names.index("delt_scap_1"), fixed.elements.names.index("delt_scap_1")
    assert np.abs(rhythm.lam[:, i] - fixed.lam[:, j]).max() > 1e-3  # the moving GH centre changes it


@needs_opensim
def test_any_model_with_named_coordinates_plugs_in(tmp_path):
    text = DEFAULT_MODEL.read_text()
    other = tmp_path / "lab_model.osim"
    other.write_text(text.replace(SHOULDER, "arm_flex_r").replace(ELBOW, "elbow_flex_r"))
    out = tmp_path / "lab_B2.npz"
    r = ema_cli("build", "--config", "B2", "--model", str(other), "--shoulder", "arm_flex_r",
             "--elbow", "elbow_flex_r", "--gamma-points", "5", "--gamma-dot-points", "5", "-o", str(out))
    assert r.returncode == 0, r.stderr
    lab = EMASurface.load(out)
    ref = ema_build.build("B2", "upper_limb", gamma=lab.gamma, gamma_dot=lab.gamma_dot)
    np.testing.assert_allclose(lab.tau_ago, ref.tau_ago, rtol=1e-12)
    assert json.loads(lab.source)["shoulder"] == "arm_flex_r"
    r = ema_cli("build", "--config", "B2", "--model", str(other), "-o", str(out))  # default names absent
    assert r.returncode == 2 and "no coordinate 'shoulder_flexion'" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr


# ---------------------------------------------------------------- shipped surfaces


@pytest.mark.parametrize("config", list(CONFIGURATIONS))
def test_shipped_surface_grid_signs_and_metadata(config):
    s = shipped_surface(config)
    lo, hi = fourbar(configuration(config)).feasible_interval()
    np.testing.assert_allclose(s.gamma, np.linspace(lo, hi, 35), rtol=0, atol=1e-12)
    np.testing.assert_allclose(s.gamma_dot, np.linspace(-5 * math.pi / 3, 5 * math.pi / 3, 49), atol=1e-12)
    assert np.all(s.tau_ago >= 0) and np.all(s.tau_ant <= 0)
    assert np.all(s.tau_ago[:, 24] > 10.0) and np.all(s.tau_ant[:, 24] < -10.0)  # real muscles on both sides
    meta = json.loads(s.source)
    assert s.config == meta["config"] == config
    assert meta["model"] == "das3" and meta["model_file"] == "exuchair/data/das3.osim" and meta["sides"] == 2
    assert meta["model_sha256"] == hashlib.sha256(DAS3_MODEL.read_bytes()).hexdigest()
    assert meta["grid"]["n_gamma"] == 35 and meta["grid"]["n_gamma_dot"] == 49
    assert len(meta["elements_used"]) == 129 and len(meta["elements_left_out"]) == 9  # 138 in DAS3
    user = configuration(config).user
    assert max(abs(v - user.upper_arm.length) for v in meta["links_m"]["opensim_upper_arm"]) < 1e-3
    assert max(abs(v - user.forearm.length) for v in meta["links_m"]["opensim_forearm"]) < 1e-3


@pytest.mark.parametrize("config", list(CONFIGURATIONS))
def test_paper_preset_surfaces_span_its_own_lever_ranges(config):
    """Shipped for the preset's geometry: the grid spans its four-bar's Eq. 23 interval (A0: of the
    hand at 0.30 m, the published A0 table's), DAS3 scaled to its arm (0.3196 / 0.2465 m)."""
    p = preset_params("paper", config)
    s = shipped_surface(config, "paper")
    built_for = replace(p, lever=replace(p.lever, hand=p.lever.ema_hand or p.lever.hand))
    lo, hi = fourbar(built_for).feasible_interval()
    np.testing.assert_allclose(s.gamma, np.linspace(lo, hi, 35), rtol=0, atol=1e-12)
    meta = json.loads(s.source)
    assert meta["model"] == "das3" and meta["lever_hand_m"] == (0.30 if config == "A0" else p.lever.hand)
    assert max(abs(v - 0.3196) for v in meta["links_m"]["opensim_upper_arm"]) < 1e-3
    assert max(abs(v - 0.2465) for v in meta["links_m"]["opensim_forearm"]) < 1e-3
    assert np.all(s.tau_ago >= 0) and np.all(s.tau_ant <= 0)


@pytest.mark.parametrize("config", list(CONFIGURATIONS))
def test_force_velocity_concentric_below_and_eccentric_above_isometric(config):
    s = shipped_surface(config)
    iso = s.tau_ago[:, 24]  # gamma_dot = 0
    assert np.all(s.tau_ago[:, 36] < iso) and np.all(s.tau_ago[:, 12] > iso)  # +-0.5 gd_max
    # agonists shorten faster as gamma_dot grows: monotone decreasing; antagonists lengthen
    assert np.all(np.diff(s.tau_ago, axis=1) < 0)
    assert np.all(np.diff(s.tau_ant, axis=1) < 0)  # more negative: eccentric antagonists
    assert np.all(s.tau_ago[:, -1] < 0.8 * iso)


def test_lever_mechanical_advantage_orders_b_configurations():
    """Longer levers (B1 < B2 < B3) give more isometric agonist torque at mid-stroke."""
    mid = [float(np.median(shipped_surface(c).tau_ago[:, 24])) for c in ("A0", "B1", "B2", "B3")]
    assert mid == sorted(mid) and mid[2] > 1.2 * mid[0]
