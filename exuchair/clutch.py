"""One-way clutch (ratchet) between lever and rear wheel, decided by the physics.

Engaged, the clutch is Exudyn's velocity-level coordinate constraint
omega_wheel = i_r omega_lever (Eq. 1), i.e. x_dot = i_r R_w gamma_dot. Its Lagrange multiplier
lambda [N m] is the torque the clutch applies to the wheel's rotation coordinate
(counter-clockwise positive), so the forward (clockwise) drive torque on the wheel is
T_w = -lambda, and the lever feels -i_r T_w.

* free -> engaged when the lever catches up with the wheel: the slip
  s = i_r R_w gamma_dot - x_dot [m/s] reaches zero from below (the ratchet's pawl catches);
* engaged -> free when the transmitted torque would have to become negative, T_w < 0: a one-way
  clutch cannot hold the wheel back by the lever (nor pull the lever ahead by the wheel), so the
  lever's forward push has ended.

The decision is made in Exudyn's PostNewton user function (exuchair.switching, shared with the
casters of the pitch model): a switch toggles the constraint and returns a discontinuous error,
so the solver re-solves the same step with the new state (clean switching; a PreStep switch
would be one step late and chatter). Optionally an engagement is located in time: while the
slip's zero crossing lies inside the step by more than ``locate`` seconds, the step is redone
shorter (PostNewton's recommended step size), ending just past the crossing. A dwell time after
each switch prevents chattering. Event times are estimated by linear interpolation of the
switching indicator across the step.

The clutch's state is part of the solution, as in Exudyn's TestModels
(postNewtonStepContactTest.py): the model's NodeGenericData ``clutch_state`` holds
[engaged (1/0), end time of the step of the last switch [s], estimated switch time [s]]; a
rejected step restores it to the step's start and the constraint follows (exuchair.switching).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from exuchair.exudyn_model import CLUTCH_ENGAGED, ChairModel
from exuchair.switching import ClutchEvent, PostNewtonSwitch

__all__ = ["ClutchEvent", "ClutchLogic", "OneWayClutch"]


@dataclass(frozen=True)
class ClutchLogic:
    """Pure switching rules (no Exudyn) and their thresholds.

    ``slip_tol`` [m/s] and ``torque_tol`` [N m] are the dead bands below which a switch is not
    triggered (numerical noise of the Newton solution).
    """

    slip_tol: float = 1e-12
    torque_tol: float = 1e-9
    locate: float = 0.0  # > 0: time tolerance [s] of locating an engagement (shorter steps until within)
    dwell: float = 0.0  # [s] no switch back within this time after a switch (no chattering)

    def should_engage(self, engaged: bool, slip: float) -> bool:
        """Free lever caught up with the wheel: slip = i_r R_w gamma_dot - x_dot >= 0."""
        return (not engaged) and slip > self.slip_tol

    def should_release(self, engaged: bool, drive_torque: float) -> bool:
        """Engaged clutch would have to transmit a negative drive torque T_w [N m]."""
        return engaged and drive_torque < -self.torque_tol


@dataclass
class OneWayClutch(PostNewtonSwitch):
    """Attach the clutch logic to a ChairModel's constraint and record the accepted events
    (the switching flow: exuchair.switching)."""

    model: ChairModel
    logic: ClutchLogic
    events: list[ClutchEvent] = field(default_factory=list)
    restored: int = 0  # switches undone by a rejected step (the constraint followed the state back)
    _last: tuple[float, float, float] | None = None  # accepted (t, slip, drive torque)
    _active: bool = False  # what the constraint is switched to

    index = CLUTCH_ENGAGED
    kinds = ("engage", "release")

    def _connector(self) -> int:
        return self.model.clutch

    def _read(self, mbs, engaged: bool) -> tuple[float, float]:
        m = self.model
        return m.clutch_slip(mbs), (m.clutch_drive_torque(mbs) if engaged else 0.0)

    def _turns_on(self, engaged: bool, slip: float, drive: float) -> bool:
        return self.logic.should_engage(engaged, slip)

    def _turns_off(self, engaged: bool, slip: float, drive: float) -> bool:
        return self.logic.should_release(engaged, drive)

    def _located_step(self, frac: float, h: float) -> float | None:
        """The slip's crossing lies inside the step: redo the step, ending just past it (the
        velocity constraint then acts at the end of the step, i.e. at the crossing)."""
        tol = self.logic.locate
        return max(frac * h + 0.5 * tol, tol) if (1.0 - frac) * h > tol else None
