"""Whether a parameter set can describe a physical model: each value (type, finite, sign; which
may be negative, zero or unset) and the checks across values. Raises ParameterError naming the
key. Imports nothing of exuchair.params (which calls it from Params.__post_init__).
"""

from __future__ import annotations

import math
from dataclasses import fields, is_dataclass
from typing import Any

from exuchair.size_limits import OCP_NODES

# Fewest collocation points per phase that a two-phase OCP can be transcribed with (bounds.nodes),
# and the most on any machine; where an OCP is built, exuchair.size_limits.OCP_NODES also bounds
# them by this machine's memory.
MIN_NODES = 5
MAX_NODES = OCP_NODES.hard_cap


class ParameterError(ValueError):
    """A parameter file or value that cannot describe a physical model."""


_MAY_BE_NEGATIVE = {"axle_x", "axle_y", "pivot_x", "pivot_y", "shoulder_min_deg", "com", "trunk_com_x",
                    "trunk_com_y", "frame_com_x", "frame_com_y"}
_MAY_BE_ZERO = {"mass", "inertia", "com", "rolling_resistance", "wheel_mass", "wheel_inertia",
                "gravity", "pivot_x", "pivot_y", "t_act", "t_deact", "elbow_min_deg", "trunk_inertia",
                "frame_inertia", "caster_mass", "caster_damping", "hand_mass", "hand_inertia",
                "lever_inset_deg"}
# Values that may be None ("not applied"); a file gives a number or leaves them out.
_OPTIONAL = {"wheel_radius_eom", "propulsion_min", "propulsion_max", "recovery_min", "recovery_max",
             "lever_speed_max_deg", "ema_hand"}


def check_value(key: str, value: Any) -> None:
    """Raise ParameterError if the single value ``key`` cannot be physical (type, finite, sign)."""
    name = key.rsplit(".", 1)[-1]
    if value is None and name in _OPTIONAL:
        return
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"parameter {key}: expected a number, got {value!r}")
    try:
        finite = math.isfinite(value)
    except OverflowError:  # an integer too large for a float
        finite = False
    if not finite:
        raise ParameterError(f"parameter {key}: must be finite, got {value!r}")
    if name in _MAY_BE_NEGATIVE:
        return
    if value < 0 or (value == 0 and name not in _MAY_BE_ZERO):
        bound = ">= 0" if name in _MAY_BE_ZERO else "> 0"
        raise ParameterError(f"parameter {key}: must be {bound}, got {value!r}")


def _walk(obj: Any, prefix: str = ""):
    for f in fields(obj):
        value = getattr(obj, f.name)
        key = f"{prefix}{f.name}"
        if is_dataclass(value):
            yield from _walk(value, key + ".")
        else:
            yield key, value


def validate(p: Any) -> None:
    """Raise ParameterError naming the first non-physical value of the parameter set ``p``
    (an exuchair.params.Params)."""
    for key, value in _walk(p):
        check_value(key, value)
    b, u, c = p.bounds, p.user, p.chair
    if b.elbow_min_deg >= b.elbow_max_deg or b.elbow_max_deg > 180.0:
        raise ParameterError("parameter bounds.elbow_*_deg: need 0 <= min < max <= 180")
    if b.shoulder_min_deg >= b.shoulder_max_deg:
        raise ParameterError("parameter bounds.shoulder_*_deg: need min < max")
    if b.phase_min >= b.phase_max:
        raise ParameterError("parameter bounds.phase_*: need phase_min < phase_max")
    for phase, name in ((1, "propulsion"), (2, "recovery")):
        lo, hi = b.durations(phase)
        if lo <= 0 or lo >= hi:
            raise ParameterError(f"parameter bounds.{name}_*: need 0 < min < max, got {lo!r} .. {hi!r} s")
    if b.lever_inset_deg >= 90.0:
        raise ParameterError(f"parameter bounds.lever_inset_deg: must be < 90, got {b.lever_inset_deg!r}")
    if not MIN_NODES <= b.nodes <= MAX_NODES or int(b.nodes) != b.nodes:
        raise ParameterError(f"parameter bounds.nodes: need an integer in [{MIN_NODES}, {MAX_NODES}], "
                             f"got {b.nodes!r}")
    if c.wheel_mass > c.mass:
        raise ParameterError("parameter chair.wheel_mass: exceeds chair.mass (which includes the wheels)")
    if u.trunk_mass <= 0:
        raise ParameterError("parameter user.mass: arms weigh more than the whole body")
    if p.pitch.caster_mass > c.frame_mass:
        raise ParameterError("parameter pitch.caster_mass: exceeds the frame (chair.mass - chair.wheel_mass)")
    lv = p.lever
    if lv.inertia < lv.mass * lv.com**2 - 1e-12:
        raise ParameterError("parameter lever.inertia: below mass * com^2, but it is taken about the pivot")
    for seg in ("upper_arm", "forearm"):
        s = getattr(u, seg)
        if s.com < 0:
            raise ParameterError(f"parameter user.{seg}.com: must be >= 0 (measured from the proximal joint)")
        if s.com > s.length:
            raise ParameterError(f"parameter user.{seg}.com: lies beyond the segment length")
