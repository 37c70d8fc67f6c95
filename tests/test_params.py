"""Parameters: SPEC defaults, anthropometry, configurations, validation, TOML/JSON files."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
from conftest import ALL_CONFIGS
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from exuchair.params import (
    CONFIGURATIONS,
    MAX_NODES,
    MIN_NODES,
    ParameterError,
    Params,
    configuration,
    from_complete_dict,
    from_dict,
    load_params,
    ocp_json,
    preset_params,
    save_params,
    scaled_user,
    to_dict,
    to_json,
)


def leaves(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Flatten a nested dict to dotted keys."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(leaves(v, f"{prefix}{k}."))
        else:
            out[prefix + k] = v
    return out


def nested(key: str, value: Any) -> dict[str, Any]:
    """``{'a': {'b': value}}`` from ``'a.b'``."""
    *path, last = key.split(".")
    d: dict[str, Any] = {last: value}
    for k in reversed(path):
        d = {k: d}
    return d


def write(tmp_path: Path, text: str, name: str = "p.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


# ---------------------------------------------------------------- defaults


def test_spec_defaults() -> None:
    p = Params()
    c, lv, a, b = p.chair, p.lever, p.activation, p.bounds
    assert (c.wheel_radius, c.handrim_radius) == (0.30, 0.28)
    assert (c.wheel_mass, c.wheel_inertia, c.mass) == (6.0, 0.28, 12.0)
    assert (lv.mass, lv.inertia) == (0.8, 0.14)
    assert (c.axle_x, c.axle_y) == (0.05, -0.73)  # 5 cm forward, 73 cm below the shoulder
    assert c.rolling_resistance == 20.0  # 10 N per wheel
    assert (a.t_act, a.t_deact) == (0.010, 0.040)
    assert (b.elbow_min_deg, b.elbow_max_deg, b.shoulder_min_deg, b.shoulder_max_deg) == (12, 138, -28, 80)
    assert (b.phase_min, b.phase_max, b.nodes) == (0.1, 3.0, 51)
    assert (p.user.height, p.user.mass) == (1.70, 70.0)
    assert p.bounds.beta_range == pytest.approx((math.radians(12), math.radians(138)), abs=1e-15)
    assert p.bounds.alpha_range == pytest.approx((math.radians(-28), math.radians(80)), abs=1e-15)


@pytest.mark.parametrize("config", ALL_CONFIGS)
def test_every_kilogram_is_counted_once(config: str) -> None:
    """Chair-carried mass + wheels + arms + lever = user + wheelchair + lever (no mass twice)."""
    p = configuration(config)
    u = p.user
    total = p.carried_mass + p.chair.wheel_mass + u.upper_arm.mass + u.forearm.mass + p.lever.mass
    assert total == pytest.approx(u.mass + p.chair.mass + p.lever.mass, rel=1e-14)


@pytest.mark.parametrize("config", ALL_CONFIGS)
def test_lever_inertia_about_its_com_by_the_parallel_axis_theorem(config: str) -> None:
    lv = configuration(config).lever
    assert lv.inertia_com + lv.mass * lv.com**2 == pytest.approx(lv.inertia, rel=1e-14)
    assert lv.inertia_com >= 0.0
    if config == "B2":  # Table 1: 0.14 kg m^2 about the pivot, 0.8 kg with its CoM 0.36 m away
        assert lv.inertia_com == pytest.approx(0.14 - 0.8 * 0.36**2, rel=1e-14)


@pytest.mark.parametrize("nodes", [MIN_NODES - 1, MAX_NODES + 1, 100000, 51.5])
def test_nodes_per_phase_bounded(nodes) -> None:
    assert from_dict({"bounds": {"nodes": MIN_NODES}}).bounds.nodes == MIN_NODES
    assert from_dict({"bounds": {"nodes": MAX_NODES}}).bounds.nodes == MAX_NODES
    need = rf"bounds\.nodes: need an integer in \[{MIN_NODES}, {MAX_NODES}\]"
    with pytest.raises(ParameterError, match=need):
        from_dict({"bounds": {"nodes": nodes}})


def test_complete_parameter_set_required_where_asked() -> None:
    full = to_dict(configuration("B2"))
    assert from_complete_dict(full) == configuration("B2")
    del full["lever"]["hand"]
    with pytest.raises(ParameterError, match="missing parameter.*lever.hand"):
        from_complete_dict(full)


def test_files_from_before_the_paper_preset_values_still_load() -> None:
    """A complete set written before the values added for the paper preset (off by default)
    lacks them; it still loads, with them off, while a set under the preset keeps them."""
    old = to_dict(configuration("B2"))
    added = {"chair": ["wheel_radius_eom"], "lever": ["hand_mass", "hand_inertia", "ema_hand"],
             "bounds": ["lever_inset_deg", "lever_speed_max_deg", "propulsion_min", "propulsion_max",
                        "recovery_min", "recovery_max"]}
    for table, keys in added.items():
        for key in keys:
            del old[table][key]
    assert from_complete_dict(old) == configuration("B2")
    paper = preset_params("paper", "C2")
    assert from_complete_dict(to_dict(paper)) == paper


def test_a_result_from_before_the_pitch_model_gets_its_defaults() -> None:
    """A stored parameter set without the pitch table (older result files) is complete: the
    defaults apply; a pitch table that is there must be complete like any other."""
    full = to_dict(configuration("B2"))
    del full["pitch"]
    assert from_complete_dict(full) == configuration("B2")
    full = to_dict(configuration("B2"))
    del full["pitch"]["caster_x"]
    with pytest.raises(ParameterError, match="missing parameter.*pitch.caster_x"):
        from_complete_dict(full)


def test_winter_anthropometry_numbers() -> None:
    """Winter (2009) Table 4.1 for 1.70 m / 70 kg, both arms together (hand computed here)."""
    u = Params().user
    assert u.upper_arm.mass == pytest.approx(2 * 0.028 * 70, rel=1e-14)  # 3.92 kg
    assert u.upper_arm.length == pytest.approx(0.186 * 1.70, rel=1e-14)
    assert u.upper_arm.com == pytest.approx(0.436 * 0.186 * 1.70, rel=1e-14)
    assert u.upper_arm.inertia == pytest.approx(3.92 * (0.322 * 0.3162) ** 2, rel=1e-12)
    assert u.forearm.mass == pytest.approx(2 * 0.022 * 70, rel=1e-14)  # 3.08 kg
    assert u.forearm.length == pytest.approx(0.146 * 1.70 + 0.506 * 0.108 * 1.70, rel=1e-14)
    assert u.forearm.com == pytest.approx(0.682 * 0.146 * 1.70, rel=1e-14)
    assert u.trunk_mass == pytest.approx(70 - 3.92 - 3.08, rel=1e-14)
    tall = scaled_user(1.90, 90.0)
    assert tall.upper_arm.length == pytest.approx(0.186 * 1.90) and tall.forearm.mass == pytest.approx(3.96)


@pytest.mark.parametrize("name", ALL_CONFIGS)
def test_configurations_match_paper_fig2(name: str) -> None:
    p = configuration(name)
    expected_pivot = {"A": 0.0, "B": 0.0, "C": 0.3}[name[0]]
    expected_hand = {"0": 0.28, "1": 0.4, "2": 0.5, "3": 0.6}[name[1]]
    assert p.lever.pivot_x == expected_pivot
    assert p.lever.hand == pytest.approx(expected_hand, abs=1e-15)
    if name == "A0":
        assert (p.lever.mass, p.lever.inertia) == (0.0, 0.0)
    else:
        assert (p.lever.mass, p.lever.inertia) == (0.8, 0.14)
    assert p.chair == Params().chair and p.user == Params().user


def test_configuration_on_top_of_base_and_unknown_name() -> None:
    base = from_dict({"chair": {"handrim_radius": 0.25}, "transmission": {"gear": 1.75}})
    a0 = configuration("A0", base)
    assert a0.lever.hand == 0.25 and a0.transmission.gear == 1.75
    with pytest.raises(ParameterError, match="unknown configuration 'D4'.*A0"):
        configuration("D4")
    assert set(CONFIGURATIONS) == {"A0", "B1", "B2", "B3", "C1", "C2", "C3"}


def test_params_hashable_and_with_gear() -> None:
    p = configuration("B2")
    assert hash(p) == hash(configuration("B2")) and p == configuration("B2")
    q = p.with_gear(2.25)
    assert q.transmission.gear == 2.25 and q.lever == p.lever and p.transmission.gear == 1.0
    with pytest.raises(ParameterError, match="transmission.gear"):
        p.with_gear(0.0)


# ---------------------------------------------------------------- files


@pytest.mark.parametrize("suffix", [".toml", ".json"])
@pytest.mark.parametrize("name", ALL_CONFIGS)
def test_file_round_trip_exact(tmp_path: Path, name: str, suffix: str) -> None:
    p = configuration(name).with_gear(1.75)
    path = tmp_path / f"p{suffix}"
    save_params(p, path)
    q = load_params(path)
    assert q == p
    assert to_json(q) == to_json(p)


finite_pos = st.floats(min_value=1e-6, max_value=1e6, allow_nan=False, allow_infinity=False)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(gear=finite_pos, rr=st.floats(0, 1e3), g=st.floats(0, 30), ay=st.floats(-5, 5),
       t_act=st.floats(1e-9, 1.0), suffix=st.sampled_from([".toml", ".json"]))
def test_round_trip_random_values(tmp_path: Path, gear: float, rr: float, g: float, ay: float,
                                  t_act: float, suffix: str) -> None:
    """Awkward floats (subnormal-ish, long mantissas, exponents) survive both formats bit-exactly."""
    p = from_dict({"transmission": {"gear": gear}, "chair": {"rolling_resistance": rr, "axle_y": ay},
                   "gravity": g, "activation": {"t_act": t_act}})
    path = tmp_path / f"r{suffix}"
    save_params(p, path)
    assert load_params(path) == p


def _override_value(key: str, value: Any) -> Any:
    if value is None:  # an optional bound or radius, not applied by default
        return 0.5
    if isinstance(value, int):
        return value + 1
    return value * 1.1 if value != 0 else 0.01


def test_every_value_is_overridable(tmp_path: Path) -> None:
    """Each leaf of the parameter tree, changed alone in a TOML file, arrives in Params."""
    base = configuration("B2")
    keys = leaves(to_dict(base))
    assert len(keys) >= 35
    for i, (key, value) in enumerate(keys.items()):
        new = _override_value(key, value)
        text = to_toml_fragment(key, new)
        p = load_params(write(tmp_path, text, f"o{i}.toml"), base)
        got = leaves(to_dict(p))
        assert got[key] == new, key
        # stature and body mass rescale the arm segments and the seated trunk, an axle move
        # shifts the trunk (both tested separately); all else stays
        dependent = {"user.height": ("user.", "pitch.trunk_"), "user.mass": ("user.", "pitch.trunk_"),
                     "chair.axle_x": (key, "pitch.trunk_com_x"),
                     "chair.axle_y": (key, "pitch.trunk_com_y")}.get(key, (key,))
        assert {k: v for k, v in got.items() if not k.startswith(dependent)} == \
            {k: v for k, v in keys.items() if not k.startswith(dependent)}
        pj = load_params(write(tmp_path, json.dumps(nested(key, new)), f"o{i}.json"), base)
        assert pj == p


def to_toml_fragment(key: str, value: Any) -> str:
    *table, last = key.split(".")
    head = f"[{'.'.join(table)}]\n" if table else ""
    return f"{head}{last} = {json.dumps(value)}\n"


def test_partial_file_keeps_base(tmp_path: Path) -> None:
    base = configuration("C3")
    p = load_params(write(tmp_path, "[lever]\nmass = 1.2\ninertia = 0.2\n"), base)
    assert p.lever.mass == 1.2 and p.lever.inertia == 0.2 and p.lever.pivot_x == 0.3 and p.lever.hand == 0.6
    assert p.chair == base.chair


@pytest.mark.parametrize(
    "text, pattern",
    [
        ("[chair]\nwheel_radiuss = 0.3\n", r"unknown parameter chair\.wheel_radiuss"),
        ("colour = 'red'\n", r"unknown parameter colour"),
        ("[user.upper_arm]\nmass = -1.0\n", r"user\.upper_arm\.mass: must be >= 0"),
        ("[lever]\nmass = -0.1\n", r"lever\.mass: must be >= 0"),
        ("[chair]\nwheel_radius = 0.0\n", r"chair\.wheel_radius: must be > 0"),
        ("[lever]\nhand = 0\n", r"lever\.hand: must be > 0"),
        ("[chair]\nmass = nan\n", r"chair\.mass: must be finite"),
        ("gravity = inf\n", r"gravity: must be finite"),
        ("[chair]\nmass = 1" + "0" * 400 + "\n", r"chair\.mass: must be finite"),
        ("[chair]\nmass = 'heavy'\n", r"chair\.mass: expected a number"),
        ("[chair]\nmass = true\n", r"chair\.mass: expected a number"),
        ("[chair]\nmass = [1, 2]\n", r"chair\.mass: expected a number"),
        ("chair = 3\n", r"parameter chair: expected a table"),
        ("[bounds]\nnodes = 2.5\n", r"bounds\.nodes"),
        ("[bounds]\nelbow_min_deg = 140.0\n", r"bounds\.elbow"),
        ("[chair]\nwheel_mass = 13.0\n", r"chair\.wheel_mass"),
        ("[lever]\ninertia = 0.01\n", r"lever\.inertia"),
        ("[user.forearm]\ncom = 0.5\n", r"user\.forearm\.com"),
        ("[lever]\nhand_mass = -1.2\n", r"lever\.hand_mass: must be >= 0"),
        ("[chair]\nwheel_radius_eom = 0.0\n", r"chair\.wheel_radius_eom: must be > 0"),
        ("[bounds]\nlever_speed_max_deg = -300.0\n", r"bounds\.lever_speed_max_deg: must be > 0"),
        ("[bounds]\nlever_inset_deg = 95.0\n", r"bounds\.lever_inset_deg: must be < 90"),
        ("[bounds]\npropulsion_min = 2.0\npropulsion_max = 1.5\n", r"bounds\.propulsion_\*"),
        ("[bounds]\nrecovery_min = 4.0\n", r"bounds\.recovery_\*: need 0 < min < max"),
        ("[bounds]\nphase_min = 0.5\nrecovery_max = 0.3\n", r"bounds\.recovery_\*"),
        ("[pitch]\ncaster_mass = 6.5\n", r"pitch\.caster_mass: exceeds the frame"),
        ("[pitch]\ncaster_stiffness = 0\n", r"pitch\.caster_stiffness: must be > 0"),
        ("[pitch]\ncaster_damping = -1\n", r"pitch\.caster_damping: must be >= 0"),
        ("[pitch]\ncaster_x = -0.2\n", r"pitch\.caster_x: must be > 0"),
        ("[chair\nmass = 3\n", r"malformed parameter file"),
        ("mass = = 3\n", r"malformed parameter file"),
    ],
)
def test_bad_toml_rejected_with_key(tmp_path: Path, text: str, pattern: str) -> None:
    with pytest.raises(ParameterError, match=pattern) as info:
        load_params(write(tmp_path, text))
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    "text, pattern",
    [
        ('{"chair": {"mass": NaN}}', r"chair\.mass: must be finite"),
        ('{"chair": {"wheel_radius": 0}}', r"chair\.wheel_radius: must be > 0"),
        ('{"chair": {"foo": 1}}', r"unknown parameter chair\.foo"),
        ("[1, 2]", r"<root>: expected a table"),
        ("{bad", r"malformed parameter file"),
        ("", r"malformed parameter file"),
    ],
)
def test_bad_json_rejected_with_key(tmp_path: Path, text: str, pattern: str) -> None:
    with pytest.raises(ParameterError, match=pattern):
        load_params(write(tmp_path, text, "p.json"))


def test_unreadable_files(tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match="cannot read parameter file"):
        load_params(tmp_path / "missing.toml")
    with pytest.raises(ParameterError, match="cannot read parameter file"):
        load_params(tmp_path)
    (tmp_path / "bin.toml").write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ParameterError, match="malformed parameter file"):
        load_params(tmp_path / "bin.toml")


@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_optional_values_round_trip_set_and_unset(tmp_path: Path, suffix: str) -> None:
    """None (not applied) survives JSON as null and TOML by omission; set values survive too."""
    unset = configuration("C1")
    assert (unset.chair.wheel_radius_eom, unset.bounds.lever_speed_max_deg) == (None, None)
    assert unset.chair.eom_radius == unset.chair.wheel_radius
    assert unset.bounds.durations(1) == unset.bounds.durations(2) == (0.1, 3.0)
    chosen = from_dict({"chair": {"wheel_radius_eom": 0.31}, "bounds": {"recovery_max": 2.0,
                        "propulsion_min": 0.05}}, unset)
    assert chosen.chair.eom_radius == 0.31 and chosen.chair.wheel_radius == 0.30
    assert chosen.bounds.durations(1) == (0.05, 3.0) and chosen.bounds.durations(2) == (0.1, 2.0)
    for p in (unset, chosen):
        path = tmp_path / f"o{suffix}"
        save_params(p, path)
        assert load_params(path) == p
        assert from_dict(json.loads(to_json(p))) == p


def test_lever_as_one_rigid_body() -> None:
    """The lever's two parts (distributed, and lumped at the grip) combine by the parallel-axis
    theorem: mass, CoM and inertia about the pivot are the sums of the parts'."""
    lv = replace(configuration("B2").lever, hand_mass=1.2, hand_inertia=0.064)
    m, c, i_com = lv.rigid_body()
    assert m == pytest.approx(0.8 + 1.2) and c == pytest.approx((0.8 * 0.36 + 1.2 * 0.5) / 2.0)
    assert i_com + m * c**2 == pytest.approx(0.14 + 0.064 + 1.2 * 0.5**2, rel=1e-14)
    assert configuration("A0").lever.rigid_body() == (0.0, configuration("A0").lever.com, 0.0)
    assert configuration("B2").lever.rigid_body() == pytest.approx((0.8, 0.36, 0.14 - 0.8 * 0.36**2))


def test_direct_construction_is_validated() -> None:
    p = Params()
    with pytest.raises(ParameterError, match=r"chair\.wheel_radius"):
        replace(p, chair=replace(p.chair, wheel_radius=0.0))
    with pytest.raises(ParameterError, match=r"user\.upper_arm\.mass"):
        replace(p, user=replace(p.user, upper_arm=replace(p.user.upper_arm, mass=float("nan"))))


def test_new_stature_rescales_the_arm_segments():
    from exuchair.params import from_dict

    tall = from_dict({"user": {"height": 1.90, "mass": 90.0}})
    assert tall.user.upper_arm.length == pytest.approx(0.186 * 1.90)
    assert tall.user.upper_arm.mass == pytest.approx(2 * 0.028 * 90.0)
    assert tall.user.trunk_mass == pytest.approx(90.0 * (1 - 2 * 0.028 - 2 * 0.022))
    # an explicit segment value still wins over the scaled one
    custom = from_dict({"user": {"height": 1.90, "upper_arm": {"length": 0.33}}})
    assert custom.user.upper_arm.length == 0.33
    assert custom.user.forearm.length == pytest.approx(tall.user.forearm.length)


def test_new_stature_rescales_the_seated_trunk():
    """The seated body (exuchair.seated_body) scales with the user like the arms; an explicit
    pitch value still wins."""
    from exuchair.params import from_dict
    from exuchair.seated_body import seated_body

    base = Params()
    tall = from_dict({"user": {"height": 1.90, "mass": 90.0}})
    b = seated_body(1.90, 90.0)
    assert tall.pitch.trunk_com_x == pytest.approx(b.com[0] - base.chair.axle_x)
    assert tall.pitch.trunk_inertia == pytest.approx(b.inertia)
    assert tall.pitch.caster_x == base.pitch.caster_x
    custom = from_dict({"user": {"height": 1.90}, "pitch": {"trunk_com_x": 0.1}})
    assert custom.pitch.trunk_com_x == 0.1


def test_the_seated_body_stays_at_the_shoulder_when_the_axle_moves():
    """A file that moves the axle keeps the trunk where it was relative to the shoulder (the
    origin), with or without a new stature: the axle-relative trunk shifts by minus the move. A
    complete dict (a result file) keeps its explicit trunk: no second shift on reading it back."""
    from exuchair.params import from_complete_dict, from_dict, to_dict
    from exuchair.seated_body import seated_body

    base = Params()
    moved = from_dict({"chair": {"axle_x": 0.10, "axle_y": -0.70}})
    for k, axle in (("x", "axle_x"), ("y", "axle_y")):
        before = getattr(base.chair, axle) + getattr(base.pitch, f"trunk_com_{k}")
        after = getattr(moved.chair, axle) + getattr(moved.pitch, f"trunk_com_{k}")
        assert after == pytest.approx(before, abs=1e-15)
    assert moved.pitch.trunk_com_x == pytest.approx(base.pitch.trunk_com_x - 0.05, abs=1e-15)
    assert moved.pitch.trunk_inertia == base.pitch.trunk_inertia
    # a new stature is placed against the file's own axle, not the base's
    tall = from_dict({"user": {"height": 1.90}, "chair": {"axle_x": 0.10}})
    b = seated_body(1.90, base.user.mass)
    assert (tall.pitch.trunk_com_x, tall.pitch.trunk_com_y) == pytest.approx(
        (b.com[0] - 0.10, b.com[1] - base.chair.axle_y), abs=1e-15)
    # on a base with its own trunk, the move shifts that trunk; explicit values still win
    custom = from_dict({"pitch": {"trunk_com_x": 0.2}})
    assert from_dict({"chair": {"axle_x": 0.0}}, base=custom).pitch.trunk_com_x == pytest.approx(0.25)
    assert from_dict({"chair": {"axle_x": 0.0}, "pitch": {"trunk_com_x": 0.1}}).pitch.trunk_com_x == 0.1
    assert from_complete_dict(to_dict(moved)) == moved
    assert from_dict({}) == base


def test_the_ocps_fingerprint_ignores_the_pitch_values():
    """ocp_json (a study's case key) is the JSON without the pitch group, byte for byte what the
    parameter files held before it existed, so changing a caster does not re-solve a study."""
    from exuchair.params import ocp_json

    p = configuration("B2")
    q = from_dict({"pitch": {"caster_x": 0.6, "trunk_com_x": 0.2}}, base=p)
    assert ocp_json(p) == ocp_json(q) and to_json(p) != to_json(q)
    d = json.loads(to_json(p))
    d.pop("pitch")
    for table, key in (("chair", "wheel_radius_eom"), ("lever", "hand_mass"), ("lever", "hand_inertia"),
                       ("lever", "ema_hand")):  # the paper preset's values, off: not there before
        del d[table][key]
    for key in ("propulsion_min", "propulsion_max", "recovery_min", "recovery_max", "lever_inset_deg",
                "lever_speed_max_deg"):
        del d["bounds"][key]
    assert ocp_json(p) == json.dumps(d, sort_keys=True)


def test_study_fingerprint_leaves_out_the_preset_values_while_off() -> None:
    """ocp_json (a study case's fingerprint) lists the values added for the paper preset only
    where they are on, so the cases of studies solved before them keep their fingerprints."""
    default = json.loads(ocp_json(configuration("B2")))
    assert "wheel_radius_eom" not in default["chair"] and "ema_hand" not in default["lever"]
    assert "hand_mass" not in default["lever"] and "lever_inset_deg" not in default["bounds"]
    paper = json.loads(ocp_json(preset_params("paper", "B2")))
    assert paper["chair"]["wheel_radius_eom"] == 0.3048 and paper["lever"]["hand_mass"] == 1.2
    assert paper["bounds"]["lever_inset_deg"] == 3.0 and "recovery_min" not in paper["bounds"]
