"""A two-state element switched by the physics in Exudyn's PostNewton function: the common part
of the one-way clutch (exuchair.clutch) and the casters' ground contact (exuchair.caster).

Each PostNewton call reads two indicators of the current Newton solution (``_read``: the one
that decides switching on, the one that decides switching off); a switch toggles the element's
connector and returns a discontinuous error, so the solver re-solves the same step with the new
state. A switch on can be located in time (``_located_step``: the step to redo, or None to switch
now); a dwell time after each switch prevents chattering; event times are the indicator's zero
crossing, interpolated linearly across the step.

The state is part of the solution, as in Exudyn's TestModels (postNewtonStepContactTest.py):
three data coordinates from ``index`` on hold [on (1/0), end time of the step of the last switch
[s], estimated switch time [s]]. A discontinuous iteration keeps them; a rejected step (a shorter
retry after a failed Newton solve) restores them to the step's start and the connector follows
them there. An event is logged only when its step is accepted.
"""

from __future__ import annotations

from dataclasses import dataclass

import exudyn as exu

START_OF_STEP = exu.ConfigurationType.StartOfStep
SWITCH_STEP, EVENT_TIME = 1, 2  # data coordinates after a switch's state: end time [s] of the step
# of its last switch, and that switch's estimated time [s]


@dataclass
class ClutchEvent:
    """One switch: ``kind`` 'engage' or 'release' of the clutch ('touchdown' or 'lift' of the
    casters), ``t_step`` [s] the end of the step where it happened, ``t_est`` [s] the indicator's
    interpolated zero crossing within that step."""

    kind: str
    t_step: float
    t_est: float


class PostNewtonSwitch:
    """The switching flow; subclasses give the connector, the indicators and the rules.

    Needs the attributes ``model``, ``logic`` (with ``dwell`` and ``locate`` [s]), ``events``,
    ``restored``, ``_last`` and ``_active`` (the dataclass fields of the subclasses)."""

    index = 0  # first of the three data coordinates: on (1) / off (0), then SWITCH_STEP, EVENT_TIME
    kinds = ("on", "off")  # event names of switching on and off

    # ------------------------------------------------------------------ the subclasses' part
    def _connector(self) -> int:
        raise NotImplementedError

    def _read(self, mbs, on: bool) -> tuple[float, float]:
        """(indicator of switching on, indicator of switching off) of the current solution."""
        raise NotImplementedError

    def _turns_on(self, on: bool, a: float, b: float) -> bool:
        raise NotImplementedError

    def _turns_off(self, on: bool, a: float, b: float) -> bool:
        raise NotImplementedError

    def _located_step(self, frac: float, h: float) -> float | None:
        """Step [s] to redo the current one with, to locate a switch on (None: switch now)."""
        return None

    # ------------------------------------------------------------------ the flow
    def install(self) -> None:
        """This switch alone as the model's PostNewton function, following the connector's state
        (``exuchair.caster.install_switches`` combines the clutch and the casters)."""
        self.attach()
        self.model.mbs.SetPostNewtonUserFunction(self.post_newton)

    def attach(self) -> None:
        """Follow the connector's current state (call before the simulation)."""
        self._active = bool(self.model.mbs.GetObjectParameter(self._connector(), "activeConnector"))

    def _switch(self, mbs, on: bool) -> None:
        mbs.SetObjectParameter(self._connector(), "activeConnector", on)
        self._active = on

    def _accept(self, t: float, a: float, b: float) -> list[float]:
        self._last = (t, a, b)  # returning 0 accepts the step: remember its state
        return [0.0, -1.0]

    def post_newton(self, mbs, t: float) -> list[float]:
        """Exudyn's PostNewton function: [discontinuous error, recommended step (-1: none)]."""
        sd, k = mbs.systemData, self.index
        state = sd.GetDataCoordinates()
        on = bool(state[k] > 0.5)
        if on != self._active:  # a rejected step restored the state of its start: follow it
            self._switch(mbs, on)
            self.restored += 1
            return [1.0, -1.0]
        a, b = self._read(mbs, on)
        if t <= state[k + SWITCH_STEP] + self.logic.dwell:  # one switch per step and dwell
            if on != bool(sd.GetDataCoordinates(configuration=START_OF_STEP)[k] > 0.5):
                self.events.append(ClutchEvent(self.kinds[0 if on else 1], t, float(state[k + EVENT_TIME])))
            return self._accept(t, a, b)
        if self._turns_on(on, a, b):
            turn_on, now, before = True, a, (self._last[1] if self._last else a)
        elif self._turns_off(on, a, b):
            turn_on, now, before = False, b, (self._last[2] if self._last else b)
        else:
            return self._accept(t, a, b)
        t0 = self._last[0] if self._last else t
        frac = min(max(before / (before - now) if before != now else 1.0, 0.0), 1.0)
        h = t - t0
        redo = self._located_step(frac, h) if turn_on and self.logic.locate > 0.0 else None
        if redo is not None:
            return [1.0, redo]
        state[k], state[k + SWITCH_STEP], state[k + EVENT_TIME] = float(turn_on), t, t0 + frac * h
        sd.SetDataCoordinates(state)
        self._switch(mbs, turn_on)
        return [1.0, -1.0]
