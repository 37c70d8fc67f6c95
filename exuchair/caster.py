"""The casters' unilateral ground contact, switched by the physics (exuchair.pitch_model).

In contact, the casters are the linear spring-damper N = -(k gap + d gap_dot) normal to the
ground [N], gap [m] < 0 when compressed. The contact

* lifts (on -> off) when N would become negative: a contact cannot pull the chair down;
* touches down (off -> on) when the caster reaches the ground again, gap < 0 with N > 0.

As the clutch, it is switched in Exudyn's PostNewton function (exuchair.switching: the flow, the
state in data coordinates, here 3..5 of the model's ``caster_state``); a touchdown inside a step
is located by a step that ends just before it, a lift is switched at the step end (the force
passes zero there). ``install_switches`` registers clutch and casters in one PostNewton function.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import exudyn as exu

from exuchair.clutch import OneWayClutch
from exuchair.pitch_model import CASTER_CONTACT, PitchChairModel
from exuchair.switching import ClutchEvent, PostNewtonSwitch

OVT = exu.OutputVariableType


@dataclass(frozen=True)
class ContactLogic:
    """Switching rules; ``force_tol`` [N] the dead band, ``locate`` [s] the time tolerance of
    a touchdown (0: switch at the step end), ``dwell`` [s] no switch back within this time."""

    force_tol: float = 1e-9
    locate: float = 0.0
    dwell: float = 0.0

    def should_lift(self, contact: bool, force: float) -> bool:
        """In contact, the casters would have to pull (N < 0)."""
        return contact and force < -self.force_tol

    def should_touch(self, contact: bool, gap: float, force: float) -> bool:
        """Lifted casters reach the ground and would push (gap < 0, N > 0)."""
        return (not contact) and gap < 0.0 and force > self.force_tol


@dataclass
class CasterContact(PostNewtonSwitch):
    """Attach the contact logic to a PitchChairModel's caster connector; log accepted events
    ('touchdown', 'lift'; the switching flow: exuchair.switching)."""

    model: PitchChairModel
    logic: ContactLogic
    events: list[ClutchEvent] = field(default_factory=list)
    restored: int = 0  # switches undone by a rejected step
    _last: tuple[float, float, float] | None = None  # accepted (t, gap, force)
    _active: bool = True

    index = CASTER_CONTACT
    kinds = ("touchdown", "lift")

    def _connector(self) -> int:
        return self.model.caster

    def _read(self, mbs, contact: bool) -> tuple[float, float]:
        """Gap [m] and the force N [N] the contact would push with (scalar copy of caster_gap)."""
        m = self.model
        node = m.node["chassis"]
        _, y, th = mbs.GetNodeOutput(node, OVT.Coordinates)
        _, vy, om = mbs.GetNodeOutput(node, OVT.Coordinates_t)
        lx, ly = m.caster_local
        c, s = math.cos(th), math.sin(th)
        gap = y + s * lx + c * ly - m.caster_plane_y
        rate = vy + om * (c * lx - s * ly)
        pq = m.params.pitch
        return gap, -(pq.caster_stiffness * gap + pq.caster_damping * rate)

    def _turns_on(self, contact: bool, gap: float, force: float) -> bool:
        return self.logic.should_touch(contact, gap, force)

    def _turns_off(self, contact: bool, gap: float, force: float) -> bool:
        return self.logic.should_lift(contact, force)

    def _located_step(self, frac: float, h: float) -> float | None:
        """The touchdown lies inside the step: redo it to end just before the touchdown; the next
        step, which switches the contact on for its whole length, then starts there (a penalty
        force acts over the step it is switched on in, unlike the clutch's velocity constraint)."""
        tol = self.logic.locate
        return frac * h - 0.5 * tol if frac * h > tol else None


def install_switches(clutch: OneWayClutch, caster: CasterContact) -> None:
    """One PostNewton function for both: the clutch first; while it shortens a step to locate
    an engagement, the casters wait for the shorter step."""
    mbs = clutch.model.mbs
    clutch.attach()
    caster.attach()

    def post_newton(mbs_, t: float) -> list[float]:
        err, step = clutch.post_newton(mbs_, t)
        if step > 0.0:
            return [err, step]
        err2, step2 = caster.post_newton(mbs_, t)
        return [max(err, err2), step2]

    mbs.SetPostNewtonUserFunction(post_newton)
