"""Continuation chains of the paper (Section 2.4) and conversion of solutions to result files.

Level ground: 0.1 m/s, then up in 0.1 m/s steps, each solve warm-started from the previous one.
Slope: from the level 0.5 m/s solution, 1 deg at 0.1 m/s, up to 0.5 m/s in 0.1 m/s steps, then
1 deg steps to the target slope. A step that does not converge stops its chain and is reported
with IPOPT's status; it never becomes a result.

A step that at least doubles the speed (0.1 -> 0.2 m/s, on level ground and on the slope) starts
from the previous solution's cycle run that much faster (``time_scaled``): at 0.1 m/s the stroke
is slow, T1 up to its 3 s bound, and the plain warm start took 13-51 IPOPT iterations for that
step (B2), the scaled one 10-25 (README, "Performance"). Smaller steps keep the plain warm start:
scaled, B2's failing chains took up to 937 iterations in one step.

``direct_slope_steps`` is a shorter slope path, not the paper's (a study's ``--slope-path
direct``): from the level 0.5 m/s solution 1 deg steps at 0.5 m/s, then 0.1 m/s steps to the
target speed. Measured on the 56 slope cases of the study: the same polished optimum to 2.6e-8
and 2536 instead of 8784 iterations (README, "Performance").
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace

import numpy as np

from exuchair.result import Result
from ocp.problem import LeverOCP, Solution

SPEED_STEP = 0.1  # m/s
SLOPE_STEP = 1.0  # deg
SLOPE_CHAIN_SPEED = 0.5  # m/s, speed at which the slope is raised
SCALED_START_RATIO = 2.0  # a step to at least this multiple of the speed starts time-scaled (measured)
VELOCITY_ROWS = {"X1": (1,), "Xm1": (1,), "X2": (1, 3), "Xm2": (1, 3)}  # gamma_dot; x_dot in recovery


@dataclass(frozen=True)
class Step:
    """One solve of a chain: mean speed [m/s] and slope [deg]."""

    speed: float
    slope_deg: float


class ContinuationError(RuntimeError):
    """A continuation step that did not converge."""

    def __init__(self, step: Step, solution: Solution):
        self.step, self.solution = step, solution
        super().__init__(f"no convergence at {step.speed:.2f} m/s, {step.slope_deg:g} deg: "
                         f"IPOPT {solution.status} after {solution.iterations} iterations")


def _ramp(start: float, stop: float, step: float) -> list[float]:
    n = int(math.floor((stop - start) / step + 1e-9))
    values = [round(start + k * step, 10) for k in range(n + 1)]
    if stop - values[-1] > 1e-9:
        values.append(stop)
    return values


def level_steps(speed: float) -> list[Step]:
    """0.1, 0.2, ... up to ``speed`` [m/s] on level ground."""
    return [Step(v, 0.0) for v in _ramp(SPEED_STEP, speed, SPEED_STEP)] if speed > SPEED_STEP \
        else [Step(speed, 0.0)]


def slope_steps(speed: float, slope_deg: float) -> list[Step]:
    """The paper's slope chain after the level 0.5 m/s solve (``speed`` <= 0.5 m/s climbs first)."""
    first = min(SLOPE_STEP, slope_deg)
    top = min(speed, SLOPE_CHAIN_SPEED) if slope_deg > first else speed
    steps = [Step(v, first) for v in _ramp(SPEED_STEP, top, SPEED_STEP)]
    steps += [Step(top, s) for s in _ramp(first, slope_deg, SLOPE_STEP)[1:]]
    if abs(top - speed) > 1e-9:  # a slope case faster than 0.5 m/s: raise speed on the slope
        steps += [Step(v, slope_deg) for v in _ramp(top, speed, SPEED_STEP)[1:]]
    return steps


def direct_slope_steps(speed: float, slope_deg: float) -> list[Step]:
    """The shorter slope path after the level 0.5 m/s solve (module doc): the slope in 1 deg steps
    at 0.5 m/s, then ``speed`` [m/s] in 0.1 m/s steps, up or down."""
    top = SLOPE_CHAIN_SPEED
    steps = [Step(top, s) for s in _ramp(min(SLOPE_STEP, slope_deg), slope_deg, SLOPE_STEP)]
    if speed > top + 1e-9:
        steps += [Step(v, slope_deg) for v in _ramp(top, speed, SPEED_STEP)[1:]]
    elif speed < top - 1e-9:
        down = [round(top - k * SPEED_STEP, 10) for k in range(1, int((top - speed) / SPEED_STEP + 1e-9) + 1)]
        steps += [Step(v, slope_deg) for v in down if v > speed + 1e-9] + [Step(speed, slope_deg)]
    return steps


SLOPE_PATHS = {"paper": slope_steps, "direct": direct_slope_steps}  # a study's --slope-path


def chain(speed: float, slope_deg: float) -> list[Step]:
    """All steps needed to reach (speed, slope) by the paper's continuation."""
    if slope_deg == 0.0:
        return level_steps(speed)
    return level_steps(SLOPE_CHAIN_SPEED) + slope_steps(speed, slope_deg)


def time_scaled(ocp: LeverOCP, sol: Solution, speed: float) -> Solution:
    """``sol``'s cycle run ``s = speed / sol.speed`` times faster, a warm start at ``speed`` [m/s]:
    phase durations / s, lever and chair velocities * s (so Eq. 24 holds), the multipliers of the
    duration bounds dropped (the scaled durations leave those bounds)."""
    s = speed / sol.speed
    layout = ocp.transcription.layout
    w, lam_x = sol.w.copy(), sol.lam_x.copy()
    for name, rows in VELOCITY_ROWS.items():
        if name in layout:
            block = layout.get(w, name).copy()
            block[list(rows)] *= s
            layout.put(w, name, block)
    for name in ("T1", "T2"):
        layout.put(w, name, layout.get(w, name) / s)
        lam_x[layout.start(name)] = 0.0
    return replace(sol, X1=layout.get(w, "X1"), X2=layout.get(w, "X2"), T1=sol.T1 / s, T2=sol.T2 / s,
                   speed=speed, w=w, lam_x=lam_x)


def warm_start(ocp: LeverOCP, previous: Solution, step: Step) -> Solution:
    """The start of ``step`` from the previous converged solution: time-scaled where the step at
    least doubles the speed (module doc), else the solution itself."""
    if step.speed >= SCALED_START_RATIO * previous.speed - 1e-9:
        return time_scaled(ocp, previous, step.speed)
    return previous


def run_chain(ocp: LeverOCP, steps: list[Step], gear: float | str,
              on_step: Callable[[Step, Solution], None] | None = None,
              start: Solution | None = None) -> Iterator[tuple[Step, Solution]]:
    """Solve ``steps`` in order, each warm-started from the previous converged solution
    (``warm_start``).

    Yields (step, solution) for converged steps; raises ContinuationError at the first failure.
    """
    previous = start
    for step in steps:
        sol = ocp.solve(step.speed, step.slope_deg, gear,
                        None if previous is None else warm_start(ocp, previous, step))
        if on_step is not None:
            on_step(step, sol)
        if not sol.success:
            raise ContinuationError(step, sol)
        previous = sol
        yield step, sol


def to_result(ocp: LeverOCP, sol: Solution, config: str) -> Result:
    """The SPEC result of a solution: both phases on their nodes, x filled in for propulsion."""
    n = ocp.nodes
    ir_rw = sol.gear * ocp.params.chair.wheel_radius  # x_dot = i_r R_w gamma_dot in propulsion (Eq. 1)
    X1, X2 = sol.X1, sol.X2
    t = np.concatenate([np.linspace(0.0, sol.T1, n), np.linspace(sol.T1, sol.T1 + sol.T2, n)])
    cat = np.concatenate
    return Result(
        t=t, phase=np.repeat([1, 2], n),
        gamma=cat([X1[0], X2[0]]), gamma_dot=cat([X1[1], X2[1]]),
        x=cat([ir_rw * (X1[0] - X1[0, 0]), X2[2]]), x_dot=cat([ir_rw * X1[1], X2[3]]),
        a_ago=cat([X1[2], X2[4]]), a_ant=cat([X1[3], X2[5]]),
        u_ago=cat([sol.U1[0], sol.U2[0]]), u_ant=cat([sol.U1[1], sol.U2[1]]),
        t1=sol.T1, t2=sol.T1 + sol.T2, objective=sol.objective, speed=sol.speed,
        slope_deg=sol.slope_deg, gear=sol.gear, config=config, status=sol.status,
        iterations=sol.iterations, solve_time_s=sol.solve_time_s,
        params=ocp.params.with_gear(sol.gear), ema=ocp.ema,
        extra={"scheme": np.array(ocp.scheme), "nodes": np.array(n), "ipopt_tol": np.array(sol.tol)})
