"""Model parameters: frozen dataclasses, the paper's seven configurations, TOML/JSON I/O.

Every value is SI (m, kg, kg m^2, s, N, rad) except where a field name ends in ``_deg``.
Segment data for the 1.70 m / 70 kg user follow Winter (2009) (exuchair.anthropometry).
Bilateral symmetry: masses and inertias of arm, forearm, lever and wheels are those of both
sides together. Every value is checked on construction (exuchair.params_validation).

This module imports neither CasADi nor OpenSim, so every process (including the OpenSim
worker) can read a parameter set.
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import asdict, dataclass, field, fields, is_dataclass, replace
from pathlib import Path
from typing import Any

from exuchair.anthropometry import Segment, winter_forearm, winter_upper_arm
from exuchair.fileio import atomic_write_text
from exuchair.params_validation import MAX_NODES as MAX_NODES
from exuchair.params_validation import MIN_NODES as MIN_NODES
from exuchair.params_validation import ParameterError, check_value, validate
from exuchair.presets import PRESETS
from exuchair.seated_body import seated_body


@dataclass(frozen=True)
class User:
    """The user: stature [m], body mass [kg], upper arm (shoulder to elbow) and forearm
    (elbow to the grip centre on the lever, hand included); the rest of the body rides with
    the chair."""

    height: float = 1.70
    mass: float = 70.0
    upper_arm: Segment = field(default_factory=lambda: winter_upper_arm(1.70, 70.0))
    forearm: Segment = field(default_factory=lambda: winter_forearm(1.70, 70.0))

    @property
    def trunk_mass(self) -> float:
        """Mass [kg] of the body without both arms; it moves with the chair."""
        return self.mass - self.upper_arm.mass - self.forearm.mass


@dataclass(frozen=True)
class Wheelchair:
    """Chair geometry and mass. ``mass`` is the whole wheelchair including the rear wheels
    (SPEC: 12 kg); ``wheel_mass``/``wheel_inertia`` are both rear wheels together and are part
    of ``mass``. ``axle_x``/``axle_y`` locate the rear axle relative to the shoulder [m];
    ``rolling_resistance`` is the total force [N] (10 N per wheel)."""

    mass: float = 12.0
    wheel_radius: float = 0.30
    handrim_radius: float = 0.28
    wheel_mass: float = 6.0
    wheel_inertia: float = 0.28
    axle_x: float = 0.05
    axle_y: float = -0.73
    rolling_resistance: float = 20.0
    # R_w inside the equations of motion [m] (the lever-chair coupling while engaged and the
    # wheels' rolling inertia); None: wheel_radius. The kinematic constraints always use
    # wheel_radius. The published computation had 0.3048 m here and 0.30 m there (preset paper).
    wheel_radius_eom: float | None = None

    @property
    def frame_mass(self) -> float:
        """Mass [kg] of the chair without its rear wheels."""
        return self.mass - self.wheel_mass

    @property
    def eom_radius(self) -> float:
        """The wheel radius [m] of the equations of motion (wheel_radius_eom or wheel_radius)."""
        return self.wheel_radius if self.wheel_radius_eom is None else self.wheel_radius_eom


@dataclass(frozen=True)
class Lever:
    """Propulsion lever. ``pivot_x`` is L_ax, the pivot forward of the rear axle [m];
    ``pivot_y`` its height above the axle [m]; ``hand`` is L, the grip distance from the pivot
    [m]; ``com`` the lever CoM from the pivot [m]; ``inertia`` [kg m^2] is taken about the
    pivot (paper Table 1: 0.14 kg m^2 matches a uniform 0.72 m rod about its end).
    ``hand_mass`` [kg] and ``hand_inertia`` [kg m^2, about the grip] are a second part of the
    lever lumped at the grip, L from the pivot (none by default; the published computation
    had 1.2 kg and 0.064 kg m^2 there, a 0.8 m rod centred on the hand). ``ema_hand`` [m] is
    the L the EMA builder computes the surface for (lever grid, four-bar of the moment arms);
    None: ``hand`` (the published A0 surface was built for 0.30 m, its OCP used 0.28 m)."""

    mass: float = 0.8
    inertia: float = 0.14
    com: float = 0.36
    pivot_x: float = 0.0
    pivot_y: float = 0.0
    hand: float = 0.5
    hand_mass: float = 0.0
    hand_inertia: float = 0.0
    ema_hand: float | None = None

    @property
    def inertia_com(self) -> float:
        """Inertia about the lever's own CoM [kg m^2]: I_pivot - m c^2 (never below 0)."""
        return max(self.inertia - self.mass * self.com**2, 0.0)

    def rigid_body(self) -> tuple[float, float, float]:
        """Both parts as one body: mass [kg], CoM from the pivot [m], inertia about it [kg m^2]."""
        m = self.mass + self.hand_mass
        c = self.com if m == 0 else (self.mass * self.com + self.hand_mass * self.hand) / m
        inertia = (self.inertia_com + self.mass * (self.com - c) ** 2
                   + self.hand_inertia + self.hand_mass * (self.hand - c) ** 2)
        return m, c, inertia


@dataclass(frozen=True)
class Transmission:
    """Gear ratio i_r = omega_wheel / gamma_dot (Eq. 1) [-]."""

    gear: float = 1.0


@dataclass(frozen=True)
class Activation:
    """Activation and deactivation time constants [s] of Eqs. 12-13."""

    t_act: float = 0.010
    t_deact: float = 0.040


@dataclass(frozen=True)
class Bounds:
    """Joint limits (Eq. 23) [deg], phase-duration bounds [s], collocation points per phase.

    Optional, for reproducing the published computation (None / 0: not applied):
    ``propulsion_*`` / ``recovery_*`` [s] replace phase_min/phase_max for one phase;
    ``lever_inset_deg`` [deg] narrows the EMA grid's lever range at each end;
    ``lever_speed_max_deg`` [deg/s] bounds |gamma_dot| within the EMA grid's speed range.
    """

    elbow_min_deg: float = 12.0
    elbow_max_deg: float = 138.0
    shoulder_min_deg: float = -28.0
    shoulder_max_deg: float = 80.0
    phase_min: float = 0.1
    phase_max: float = 3.0
    nodes: int = 51
    propulsion_min: float | None = None
    propulsion_max: float | None = None
    recovery_min: float | None = None
    recovery_max: float | None = None
    lever_inset_deg: float = 0.0
    lever_speed_max_deg: float | None = None

    def durations(self, phase: int) -> tuple[float, float]:
        """Duration bounds [s] of phase 1 (propulsion) or 2 (recovery)."""
        lo, hi = (self.propulsion_min, self.propulsion_max) if phase == 1 else \
            (self.recovery_min, self.recovery_max)
        return (self.phase_min if lo is None else lo), (self.phase_max if hi is None else hi)

    @property
    def alpha_range(self) -> tuple[float, float]:
        """Shoulder flexion limits [rad]."""
        return math.radians(self.shoulder_min_deg), math.radians(self.shoulder_max_deg)

    @property
    def beta_range(self) -> tuple[float, float]:
        """Elbow flexion limits [rad]."""
        return math.radians(self.elbow_min_deg), math.radians(self.elbow_max_deg)


def _trunk(user: User | None = None, chair: Wheelchair | None = None) -> tuple[float, float, float]:
    """(CoM x, CoM y relative to the rear axle [m], pitch inertia [kg m^2]) of the seated body
    without arms (exuchair.seated_body, Winter 2009) of ``user`` in ``chair`` (defaults: SPEC's)."""
    user, chair = user or User(), chair or Wheelchair()
    b = seated_body(user.height, user.mass)
    return b.com[0] - chair.axle_x, b.com[1] - chair.axle_y, b.inertia


@dataclass(frozen=True)
class Pitch:
    """Mass layout and front casters for the pitch model (exuchair.pitch_model); the level
    models (OCP, exuchair.exudyn_model) lump all of it into the chair and do not read it.

    Positions are relative to the rear axle [m] (x forward, y up, chair level). ``trunk_*``: the
    seated body without arms (Winter 2009 in the posture of exuchair.seated_body; a new
    user.height or user.mass in a parameter file rescales them, a new chair axle there shifts
    them: the body stays at the shoulder). ``frame_*``: the chair frame without rear wheels
    and casters (chosen: 5 kg centred between axle and casters at seat-rail height, radius of
    gyration about 0.25 m). ``caster_x`` is the wheelbase (caster axles forward of the rear axle),
    ``caster_radius`` the caster wheel radius, ``caster_mass`` both casters (wheel + fork, part of
    chair.mass), ``caster_stiffness`` [N/m] and ``caster_damping`` [N s/m] both casters' radial
    tyre contact together (chosen: solid 150 mm casters deflect about 1 mm under 100 N each;
    with the user at rest the chair rocks on them at 4.7 Hz, damping ratio 0.15)."""

    trunk_com_x: float = field(default_factory=lambda: _trunk()[0])
    trunk_com_y: float = field(default_factory=lambda: _trunk()[1])
    trunk_inertia: float = field(default_factory=lambda: _trunk()[2])
    frame_com_x: float = 0.15
    frame_com_y: float = 0.15
    frame_inertia: float = 0.30
    caster_x: float = 0.45
    caster_radius: float = 0.075
    caster_mass: float = 1.0
    caster_stiffness: float = 2.0e5
    caster_damping: float = 2.0e3


@dataclass(frozen=True)
class Params:
    """The complete parameter set of one model (user + chair + lever + transmission)."""

    user: User = field(default_factory=User)
    chair: Wheelchair = field(default_factory=Wheelchair)
    lever: Lever = field(default_factory=Lever)
    transmission: Transmission = field(default_factory=Transmission)
    activation: Activation = field(default_factory=Activation)
    bounds: Bounds = field(default_factory=Bounds)
    pitch: Pitch = field(default_factory=Pitch)
    gravity: float = 9.81

    def __post_init__(self) -> None:
        validate(self)

    def with_gear(self, gear: float) -> Params:
        """Copy with another gear ratio."""
        return replace(self, transmission=Transmission(gear=gear))

    @property
    def carried_mass(self) -> float:
        """Mass [kg] riding with the chair frame, wheels excluded: the frame and the user's
        body without the arms (the trunk is fixed to the chair)."""
        return self.chair.frame_mass + self.user.trunk_mass


def scaled_user(height: float, mass: float) -> User:
    """A user of another stature and mass with Winter's proportions."""
    return User(height, mass, winter_upper_arm(height, mass), winter_forearm(height, mass))


# Paper Fig. 2: (L_ax [m], L [m], lever without mass?)
CONFIGURATIONS: dict[str, tuple[float, float | None, bool]] = {
    "A0": (0.0, None, True),  # L = R_hr, massless lever: handrim-like reference
    "B1": (0.0, 0.4, False),
    "B2": (0.0, 0.5, False),
    "B3": (0.0, 0.6, False),
    "C1": (0.3, 0.4, False),
    "C2": (0.3, 0.5, False),
    "C3": (0.3, 0.6, False),
}


def configuration(name: str, base: Params | None = None) -> Params:
    """Parameter set of a named configuration (A0, B1..B3, C1..C3) on top of ``base``."""
    if name not in CONFIGURATIONS:
        raise ParameterError(f"unknown configuration {name!r}; choose one of {', '.join(CONFIGURATIONS)}")
    base = base or Params()
    pivot_x, hand, massless = CONFIGURATIONS[name]
    lever = replace(base.lever, pivot_x=pivot_x, hand=base.chair.handrim_radius if hand is None else hand)
    if massless:
        lever = replace(lever, mass=0.0, inertia=0.0, hand_mass=0.0, hand_inertia=0.0)
    return replace(base, lever=lever)


def case_params(config: str, params_file: str | Path | None = None) -> Params:
    """A configuration's parameters with an optional parameter file applied over them, or
    those of a built-in preset when ``params_file`` names one (e.g. "paper"; a file of that
    name is read as "./paper").

    The file wins, so it can change even the configuration's pivot, hand distance or lever mass.
    """
    if isinstance(params_file, str) and params_file in PRESETS:
        return preset_params(params_file, config)
    p = configuration(config)
    return load_params(params_file, base=p) if params_file else p


def preset_params(name: str, config: str) -> Params:
    """Parameters of configuration ``config`` under the built-in preset ``name``
    (exuchair.presets): its common table, then the configuration, then its table for it."""
    if name not in PRESETS:
        raise ParameterError(f"unknown preset {name!r}; choose one of {', '.join(PRESETS)}")
    common, by_config = PRESETS[name]
    p = configuration(config, from_dict(common))
    return from_dict(by_config.get(config, {}), base=p)


# ---------------------------------------------------------------- file I/O


def to_dict(p: Params) -> dict[str, Any]:
    """Nested plain dict of every value of ``p``."""
    return asdict(p)


def to_json(p: Params) -> str:
    """JSON text of every value of ``p``."""
    return json.dumps(to_dict(p), sort_keys=True)


def ocp_json(p: Params) -> str:
    """JSON text of every value the level models use: all but the ``pitch`` group (a study's
    fingerprint, so that changing a caster does not invalidate solved cases), and without the
    values added for the paper preset while they are off (fingerprints from before them hold)."""
    d = to_dict(p)
    d.pop("pitch")
    for key in _ADDED_OFF:
        table, name = key.split(".")
        if d[table][name] in (None, 0.0):
            del d[table][name]
    return json.dumps(d, sort_keys=True)


def from_dict(data: dict[str, Any], base: Params | None = None) -> Params:
    """Parameter set from a (possibly partial) nested dict; missing values come from ``base``.

    Unknown keys and non-physical values raise ParameterError naming the key. A new
    ``user.height`` or ``user.mass`` rescales both arm segments and the seated trunk
    (pitch.trunk_*) with Winter's proportions, placed against the resulting chair's axle; a new
    ``chair.axle_x``/``axle_y`` alone keeps the body where it sits relative to the shoulder, so
    the trunk's axle-relative position shifts the other way. Values given in ``data`` win.
    """
    base = base or Params()
    user = data.get("user") if isinstance(data, dict) else None
    rescaled = isinstance(user, dict) and bool({"height", "mass"} & user.keys())
    if rescaled:
        height, mass = user.get("height", base.user.height), user.get("mass", base.user.mass)
        check_value("user.height", height)
        check_value("user.mass", mass)
        base = replace(base, user=scaled_user(float(height), float(mass)))
    p = _merge(base, data, "")
    if rescaled:
        trunk = _trunk(p.user, p.chair)
    else:  # the body stays on the shoulder: an axle moved by d puts the trunk d behind where it was
        q = base.pitch
        trunk = (q.trunk_com_x - (p.chair.axle_x - base.chair.axle_x),
                 q.trunk_com_y - (p.chair.axle_y - base.chair.axle_y), q.trunk_inertia)
    given = data.get("pitch", {}).keys()
    derived = {k: v for k, v in zip(("trunk_com_x", "trunk_com_y", "trunk_inertia"), trunk, strict=True)
               if k not in given}
    return replace(p, pitch=replace(p.pitch, **derived))


def _keys(data: Any, prefix: str = "") -> set[str]:
    if not isinstance(data, dict):
        return {prefix.rstrip(".")}
    return set().union(*(_keys(v, f"{prefix}{k}.") for k, v in data.items())) if data else set()


# Added for the paper preset (issue 13), off by default: absent from files written before them,
# which did not apply them, so a complete dict may lack them.
_ADDED_OFF = {"chair.wheel_radius_eom", "lever.hand_mass", "lever.hand_inertia", "lever.ema_hand",
              "bounds.propulsion_min", "bounds.propulsion_max", "bounds.recovery_min", "bounds.recovery_max",
              "bounds.lever_inset_deg", "bounds.lever_speed_max_deg"}


def from_complete_dict(data: dict[str, Any]) -> Params:
    """Parameter set from a dict that gives every value explicitly (as a result file stores
    it; values added later and off by default may be absent); unknown, missing or non-physical
    values raise ParameterError naming the key. The ``pitch`` table may be absent as a whole
    (files written before the pitch model existed): its defaults apply, which no level model reads."""
    p = from_dict(data)
    missing = sorted(_keys(to_dict(p)) - _keys(data) - _ADDED_OFF)
    if isinstance(data, dict) and "pitch" not in data:
        missing = [k for k in missing if not k.startswith("pitch.")]
    if missing:
        raise ParameterError(f"missing parameter(s) {', '.join(missing[:3])}"
                             + (f" and {len(missing) - 3} more" if len(missing) > 3 else ""))
    return p


def _merge(obj: Any, data: Any, prefix: str) -> Any:
    if not isinstance(data, dict):
        raise ParameterError(f"parameter {prefix.rstrip('.') or '<root>'}: expected a table, got {data!r}")
    known = {f.name: f for f in fields(obj)}
    changes: dict[str, Any] = {}
    for key, value in data.items():
        if key not in known:
            raise ParameterError(f"unknown parameter {prefix}{key}; known here: {', '.join(known)}")
        current = getattr(obj, key)
        if is_dataclass(current):
            changes[key] = _merge(current, value, f"{prefix}{key}.")
        else:
            check_value(prefix + key, value)
            as_int = isinstance(current, int) and float(value).is_integer()
            changes[key] = None if value is None else int(value) if as_int else float(value)
    try:
        return replace(obj, **changes)
    except ParameterError:
        raise
    except (TypeError, ValueError) as exc:  # pragma: no cover - defensive
        raise ParameterError(f"parameters under {prefix or '<root>'}: {exc}") from exc


def load_params(path: str | Path, base: Params | None = None) -> Params:
    """Read a TOML (``.toml``) or JSON (``.json``) parameter file over ``base``."""
    path = Path(path)
    try:
        text = path.read_bytes()
    except OSError as exc:
        raise ParameterError(f"cannot read parameter file {path}: {exc.strerror}") from exc
    try:
        data = json.loads(text) if path.suffix.lower() == ".json" else tomllib.loads(text.decode())
    except (ValueError, UnicodeDecodeError) as exc:
        raise ParameterError(f"malformed parameter file {path}: {exc}") from exc
    return from_dict(data, base)


def _toml_lines(data: dict[str, Any], prefix: str = "") -> list[str]:
    lines = [f"{k} = {json.dumps(v)}" for k, v in data.items() if not isinstance(v, dict) and v is not None]
    for k, v in data.items():
        if isinstance(v, dict):
            lines += ["", f"[{prefix}{k}]"] + _toml_lines(v, f"{prefix}{k}.")
    return lines


def save_params(p: Params, path: str | Path) -> None:
    """Write every value of ``p`` as TOML or JSON (by suffix), atomically."""
    path = Path(path)
    text = to_json(p) if path.suffix.lower() == ".json" else "\n".join(_toml_lines(to_dict(p))) + "\n"
    atomic_write_text(path, text)
