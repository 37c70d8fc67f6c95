"""Open-loop replay of an optimal cycle in the Exudyn model, and its validation metrics.

``python -m exuchair.replay result.npz [--report DIR] [--cycles N] [--step H] [--json] [--pitch]``

The replay starts from the OCP's initial state (t = 0, propulsion, clutch engaged), integrates
the activations (Eqs. 12-13, exuchair.excitation) from the stored excitations u(t) (piecewise
linear per phase, as transcribed; repeated with period t2 for several cycles), applies
a * tau_max(gamma, gamma_dot) (Eqs. 10-11) to the lever of the redundant-coordinate model
(exuchair.exudyn_model) and lets the one-way clutch (exuchair.clutch) decide by the physics
when it engages and releases.
Nothing of the OCP's solution other than u(t) and the initial state enters the simulation.

Errors are measured at the OCP's nodes (the replay is interpolated there with cubic Hermite
splines), so they say how far the optimum is from a trajectory of the multibody model.

``--pitch`` replays in exuchair.pitch_model instead (the chair free to pitch on rear wheels and
unilateral casters) and reports caster loads and lift (exuchair.pitch_report).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import exudyn as exu
import exudyn.solver as exu_solver
import numpy as np

from exuchair import interrupt
from exuchair.caster import CasterContact, ContactLogic, install_switches
from exuchair.cli import Parser, UsageError, run
from exuchair.clutch import ClutchLogic, OneWayClutch
from exuchair.excitation import Activations, FastSurface, hermite01
from exuchair.exudyn_model import BODIES, CLUTCH_ENGAGED, JOINTS, ChairModel, MinimalState
from exuchair.fileio import check_output_dir
from exuchair.kinematics import KinematicsError
from exuchair.pitch_model import PitchChairModel
from exuchair.pitch_report import (
    pitch_json,
    pitch_metrics,
    pitch_summary_text,
    with_pitch_params,
    write_pitch_report,
)
from exuchair.replay_report import summary_text, write_report
from exuchair.replay_series import Replay
from exuchair.result import Result
from exuchair.size_limits import REPLAY_STEPS, check

PROG = "python -m exuchair.replay"
PROGRESS_STEPS = 20_000  # replays of more steps show a progress bar (about 2 s of Exudyn here)
JSON_KEYS = ("gamma_max_err_rad", "gamma_rms_err_rad", "xdot_max_err_mps", "engage_time_s", "release_time_s",
             "t1_s", "t2_s", "drift_max_m", "periodicity_err", "energy_residual_rel", "wall_time_s", "step_s")


@dataclass(frozen=True)
class SolverOptions:
    """Time integration (Exudyn's implicit generalized-alpha, index 3): step h [s];
    spectral radius rho_inf [-] (Exudyn's default 0.9 damps the constraint-force transients
    after a clutch switch; 1 is the undamped trapezoidal rule); Newton relative tolerance [-].
    Full Newton: the EMA torque depends on the lever state but is not in Exudyn's Jacobian, and
    a fresh Jacobian per iteration halves the user-function calls of modified Newton.
    ``locate`` [-]: an engagement is located to this fraction of h by shortening the step (the
    lever catches up with a finite relative acceleration, so a late switch is an impact of
    size O(h)); a release is switched at the step end (the drive torque passes zero there, so
    a late release costs only O(h^2)). ``dwell`` [steps]: no switch back within this time."""

    step: float = 1e-3
    spectral_radius: float = 0.9
    newton_tol: float = 1e-8
    newton_max_iterations: int = 25  # Exudyn's default; a step that needs more is retried shorter
    locate: float = 0.01
    dwell: float = 2.0
    tip_deg: float = 30.0  # pitch model: a chair pitched back beyond this has tipped over; the replay ends
    stop_at_lift: bool = False  # pitch model: end the replay when the casters first lift (a probe)


# ---------------------------------------------------------------------- the replay


def initial_state(r: Result) -> MinimalState:
    """The OCP's state at t = 0."""
    return MinimalState(float(r.gamma[0]), float(r.gamma_dot[0]), float(r.x[0]), float(r.x_dot[0]))


def replay_steps(r: Result, cycles: int, step: float) -> int:
    """Time steps of a replay of ``cycles`` cycles with step h [s] (memory grows with them)."""
    return int(math.ceil(cycles * r.t2 / step - 1e-9))


def replay(r: Result, cycles: int = 1, options: SolverOptions | None = None,
           progress: Callable[[float], None] | None = None, pitch: bool = False) -> Replay:
    """Replay ``cycles`` cycles of the result's excitations open loop in the Exudyn model (with
    ``pitch``: in the pitch model, exuchair.pitch_model); ``progress(t)`` is called every 1000
    steps. Ctrl-C stops Exudyn and raises KeyboardInterrupt."""
    opt = options or SolverOptions()
    start = time.perf_counter()
    n_steps = replay_steps(r, cycles, opt.step)
    check(REPLAY_STEPS, n_steps, "", what=f"a replay of {n_steps} steps")
    t_end = n_steps * opt.step  # integrate over whole steps; metrics interpolate at t2
    act = Activations(r, t_end, opt.step)
    surface = FastSurface(r.ema)
    model, clutch, caster, calls = _model_with_clutch(r, act, surface, opt, pitch)
    stop = model.stop_beyond(math.radians(opt.tip_deg), opt.stop_at_lift) if pitch else None
    model.mbs.SetPreStepUserFunction(_StepHook(progress, stop))
    ss = _settings(opt, n_steps, t_end)
    exu_solver.solverCheckMemoryAllocationsThreshold = math.inf  # its warning is about our user functions
    solve_start = time.perf_counter()
    with interrupt.deferred():  # Ctrl-C: the step hook stops Exudyn, KeyboardInterrupt follows
        try:
            ok = model.mbs.SolveDynamic(ss, showHints=False)
        except Exception as exc:  # Exudyn's SolverError and errors raised inside user functions
            raise RuntimeError(f"Exudyn time integration failed: {exc}") from None
    solve_time = time.perf_counter() - solve_start
    if not ok:
        raise RuntimeError("Exudyn time integration failed")
    out = _series(r, model, clutch, act, surface, solve_time, opt.step, cycles)
    out.extra["torque_calls"] = float(calls[0])
    out.extra["clutch_switches_undone"] = float(clutch.restored)
    if caster is not None:
        out.caster_events = list(caster.events)
        out.extra["caster_switches_undone"] = float(caster.restored)
    out.wall_time_s = time.perf_counter() - start
    return out


class _StepHook:
    """Exudyn pre-step function: False (stop) once Ctrl-C was pressed or ``stop(mbs, t)`` says so
    (the pitch model: the chair tipped over); progress every 1000 steps."""

    def __init__(self, progress: Callable[[float], None] | None, stop: Callable | None = None):
        self.progress, self.stop, self.k = progress, stop, 0

    def __call__(self, mbs, t: float) -> bool:
        if interrupt.requested() or (self.stop is not None and self.stop(mbs, t)):
            return False
        self.k += 1
        if self.progress is not None and self.k % 1000 == 0:
            self.progress(t)
        return True


def _model_with_clutch(r: Result, act: Activations, ema: FastSurface, opt: SolverOptions,
                       pitch: bool = False):
    """The Exudyn model of the result, started in its initial state, with the EMA torque
    a * tau_max (Eqs. 10-11) on the lever and the one-way clutch installed (the pitch model:
    and the caster contact, else None); a counter of torque evaluations."""
    calls = [0]

    def torque(t: float, gamma: float, gamma_dot: float) -> float:
        calls[0] += 1
        a_ago, a_ant = act.at(t)
        ago, ant = ema(gamma, gamma_dot)
        return a_ago * ago + a_ant * ant  # Eqs. 10-11

    kind = PitchChairModel if pitch else ChairModel
    model = kind(r.params, r.gear, math.radians(r.slope_deg), torque=torque, initial=initial_state(r),
                 clutch_engaged=int(r.phase[0]) == 1, sensors=True)
    clutch = OneWayClutch(model, ClutchLogic(locate=opt.locate * opt.step, dwell=opt.dwell * opt.step))
    if not pitch:
        clutch.install()
        return model, clutch, None, calls
    caster = CasterContact(model, ContactLogic(locate=opt.locate * opt.step, dwell=opt.dwell * opt.step))
    install_switches(clutch, caster)
    return model, clutch, caster, calls


def _settings(opt: SolverOptions, n_steps: int, t_end: float) -> exu.SimulationSettings:
    """Exudyn's time integration settings of ``opt`` over n_steps steps up to t_end [s]."""
    ss = exu.SimulationSettings()
    ti = ss.timeIntegration
    ti.numberOfSteps, ti.endTime = n_steps, t_end
    ti.verboseMode = 0
    ti.generalizedAlpha.spectralRadius = opt.spectral_radius
    ti.newton.relativeTolerance = opt.newton_tol
    ti.newton.useModifiedNewton = False
    ti.newton.maxIterations = opt.newton_max_iterations
    ti.discontinuous.iterationTolerance = 0.5  # the clutch returns 1 after a switch, else 0
    ti.discontinuous.maxIterations = 4
    ss.solution.file.write = False
    ss.solution.sensors.writePeriod = 0.5 * opt.step  # every step
    return ss


def _series(r: Result, model: ChairModel, clutch: OneWayClutch, act: Activations, ema: FastSurface,
            solve_time: float, step: float, cycles: int) -> Replay:
    """The replay's time series from the model's stored sensors."""
    data = {k: model.mbs.GetSensorStoredData(s) for k, s in model.sensors.items()}
    t = data["q_chassis"][:, 0]
    q = np.hstack([data[f"q_{n}"][:, 1:4] for n in BODIES])
    qd = np.hstack([data[f"qd_{n}"][:, 1:4] for n in BODIES])
    eng = data["clutch_state"][:, 1 + CLUTCH_ENGAGED] > 0.5  # the clutch state, part of the solution
    s = model.minimal(q, qd)
    gamma_ddot, x_ddot = model.minimal_accelerations(data)
    activations = act.evaluate(t)
    ago, ant = np.array([ema(g, gd) for g, gd in zip(s.gamma.tolist(), s.gamma_dot.tolist(), strict=True)]).T
    return Replay(
        t=t, q=q, qd=qd, gamma=s.gamma, gamma_dot=s.gamma_dot,
        gamma_ddot=gamma_ddot, x=s.x, x_dot=s.x_dot, x_ddot=x_ddot,
        torque=activations[0] * ago + activations[1] * ant,  # Eqs. 10-11, as in the load
        activations=activations,
        forces={j: data[f"force_{j}"][:, 1:3] for j in JOINTS},
        clutch_torque=np.where(eng, -data["clutch"][:, 1], 0.0),
        engaged=eng, events=list(clutch.events), model=model, wall_time_s=0.0, solve_time_s=solve_time,
        step=step, cycles=cycles, series=model.extra_series(data),
    )


# ---------------------------------------------------------------------- metrics


def _hermite(t, y, yd):
    """The piecewise cubic Hermite interpolant of samples y, slopes yd at times t (repeated
    times dropped), as a function of an array of times (the end pieces extend beyond)."""
    keep = np.concatenate([[True], np.diff(t) > 0])
    t, y, yd = t[keep], y[keep], yd[keep]

    def at(tq):
        i = np.clip(np.searchsorted(t, tq, side="right") - 1, 0, t.size - 2)
        h = t[i + 1] - t[i]
        return hermite01((tq - t[i]) / h, h, y[i], y[i + 1], yd[i], yd[i + 1])

    return at


def metrics(r: Result, rp: Replay) -> dict[str, float | None]:
    """Validation metrics of one replay against the OCP (see the module docstring).

    Errors over all replayed cycles at the OCP's nodes; engage/release times of the first
    cycle (release expected at t1, engage at t2); drift = largest position-level constraint
    violation over every step; periodicity = state at t2 minus initial state (max of |dgamma|
    [rad], |dgamma_dot| [rad/s], |dx_dot| [m/s]); energy residual = (W_muscle + W_rolling -
    dT - dV) / W_muscle, power integrated by the trapezoidal rule.
    """
    f_g = _hermite(rp.t, rp.gamma, rp.gamma_dot)
    f_gd = _hermite(rp.t, rp.gamma_dot, rp.gamma_ddot)
    f_xd = _hermite(rp.t, rp.x_dot, rp.x_ddot)
    eg, egd, exd = [], [], []
    for k in range(rp.cycles):
        tk = r.t + k * r.t2
        sel = tk <= rp.t[-1] + 1e-12
        eg.append(f_g(tk[sel]) - r.gamma[sel])
        egd.append(f_gd(tk[sel]) - r.gamma_dot[sel])
        exd.append(f_xd(tk[sel]) - r.x_dot[sel])
    eg, egd, exd = (np.concatenate(v) for v in (eg, egd, exd))
    first = [e for e in rp.events if e.t_step <= r.t2 + 10 * rp.step]
    release = next((e.t_est for e in first if e.kind == "release"), None)
    engage = next((e.t_est for e in rp.events if e.kind == "engage" and e.t_step > (release or 0.0)), None)
    s0 = initial_state(r)
    d_gamma = float(f_g(r.t2)) - s0.gamma
    d_gdot = float(f_gd(r.t2)) - s0.gamma_dot
    d_xdot = float(f_xd(r.t2)) - s0.x_dot
    m = rp.model
    T, V = m.energies(rp.q, rp.qd)
    p_muscle = rp.torque * rp.gamma_dot
    p_roll = -m.params.chair.rolling_resistance * rp.x_dot
    w_muscle = float(np.trapezoid(p_muscle, rp.t))
    w_roll = float(np.trapezoid(p_roll, rp.t))
    resid = (w_muscle + w_roll - (T[-1] - T[0]) - (V[-1] - V[0])) / abs(w_muscle)
    return {
        "gamma_max_err_rad": float(np.max(np.abs(eg))),
        "gamma_rms_err_rad": float(np.sqrt(np.mean(eg**2))),
        "gamma_dot_max_err_radps": float(np.max(np.abs(egd))),
        "gamma_dot_rms_err_radps": float(np.sqrt(np.mean(egd**2))),
        "xdot_max_err_mps": float(np.max(np.abs(exd))),
        "xdot_rms_err_mps": float(np.sqrt(np.mean(exd**2))),
        "xdot_max_err_rel": float(np.max(np.abs(exd)) / max(abs(r.speed), 1e-12)),
        "engage_time_s": engage,
        "release_time_s": release,
        "t1_s": float(r.t1),
        "t2_s": float(r.t2),
        "drift_max_m": float(np.max(m.constraint_violation(rp.q))),
        "periodicity_err": float(max(abs(d_gamma), abs(d_gdot), abs(d_xdot))),
        "periodicity_gamma_rad": d_gamma,
        "periodicity_gamma_dot_radps": d_gdot,
        "periodicity_xdot_mps": d_xdot,
        "energy_residual_rel": float(resid),
        "muscle_work_J": w_muscle,
        "rolling_work_J": w_roll,
        "wall_time_s": float(rp.wall_time_s),
        "solve_time_s": float(rp.solve_time_s),
        "step_s": float(rp.step),
        "cycles": rp.cycles,
        "clutch_events": len(rp.events),
        "hand_force_max_N": float(np.max(np.linalg.norm(rp.forces["hand"], axis=1))),
        "shoulder_force_max_N": float(np.max(np.linalg.norm(rp.forces["shoulder"], axis=1))),
        "elbow_force_max_N": float(np.max(np.linalg.norm(rp.forces["elbow"], axis=1))),
    }


# ---------------------------------------------------------------------- CLI


def _positive(kind):
    def parse(text: str):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not (v > 0 and math.isfinite(v)):
            raise argparse.ArgumentTypeError(f"must be positive, got {text!r}")
        return v

    return parse


def build_parser() -> argparse.ArgumentParser:
    """Command-line interface of the replay."""
    ap = Parser(
        prog=PROG,
        description="Replay an optimal cycle (result.npz) open loop in the Exudyn "
        "redundant-coordinate model with a one-way clutch and print the "
        "validation summary.",
        epilog=f"A replay keeps every step in memory: cycles x t2 / step is bounded by this machine's "
        f"memory (at most {REPLAY_STEPS.hard_cap} steps); replays of more than {PROGRESS_STEPS} steps "
        "show a progress bar.",
    )
    ap.add_argument("result", help="result file written by python -m ocp.solve")
    ap.add_argument("--report", metavar="DIR",
                    help="write DIR/REPORT.md with PNG overlays (DIR is created if missing)")
    ap.add_argument("--cycles", type=_positive(int), default=1, help="number of cycles to replay (default 1)")
    ap.add_argument("--step", type=_positive(float), default=1e-3, help="time step h [s] (default 1e-3)")
    ap.add_argument("--json", action="store_true", help="print one JSON object with the key metrics")
    ap.add_argument("--pitch", action="store_true",
                    help="replay with the chair free to pitch on rear wheels and casters; report caster "
                         "loads, lift, pitch and the static rear-stability margin")
    ap.add_argument("--params", metavar="FILE",
                    help="with --pitch: parameter file (TOML/JSON) whose [pitch] values override the "
                    "result's")
    return ap


class _NoBar:
    """The progress bar of a short replay: shows nothing (and needs no tqdm import, ~0.06 s)."""

    n = 0.0

    def update(self, _dt: float) -> None:
        pass

    def close(self) -> None:
        pass


def _progress_bar(steps: int, t_end: float):
    """A progress bar over the replay's simulated time [s] on stderr (only for long replays)."""
    if steps <= PROGRESS_STEPS:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=round(t_end, 3), unit="s", desc="replay", file=sys.stderr, dynamic_ncols=True,
                bar_format="{desc}: {percentage:3.0f}% |{bar}| {n:.1f}/{total:.1f} s simulated "
                "[{elapsed}<{remaining}]")


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status (2 on bad input, 1 if the replay fails)."""
    ap = build_parser()
    args = ap.parse_args(argv)
    if args.step > 0.05:
        ap.error(f"--step {args.step} s is too coarse (at most 0.05 s)")
    if args.params and not args.pitch:
        ap.error("--params needs --pitch (a replay without pitch uses the result's own parameters)")
    if args.report:
        check_output_dir(args.report, "--report")
    r = Result.load(args.result)
    if args.pitch:
        r = with_pitch_params(r, args.params)
    steps = replay_steps(r, args.cycles, args.step)
    check(REPLAY_STEPS, steps, "--cycles", what=f"--cycles {args.cycles} of t2 = {r.t2:.3f} s at --step "
          f"{args.step:g} s ({steps} steps)")
    bar = _progress_bar(steps, steps * args.step)
    try:
        rp = replay(r, args.cycles, SolverOptions(step=args.step), progress=lambda t: bar.update(t - bar.n),
                    pitch=args.pitch)
    except KinematicsError as exc:
        raise UsageError(f"result file {args.result}: initial state: {exc}") from None
    except (RuntimeError, ValueError) as exc:
        print(f"{PROG}: error: replay failed: {exc}", file=sys.stderr)
        return 1
    finally:
        bar.close()
    m = metrics(r, rp)
    if args.pitch:
        return _print_pitch(r, rp, m, args)
    if args.report:
        from exuchair.loads_figures import report_section  # DAS3 arm, scipy, matplotlib: reports only

        write_report(r, rp, m, args.report, extra=report_section(r, rp))
    if args.json:
        print(json.dumps({k: m[k] for k in JSON_KEYS}))
    else:
        print(summary_text(r, m))
        if args.report:
            print(f"report: {Path(args.report) / 'REPORT.md'}")
    return 0


def _print_pitch(r: Result, rp: Replay, level: dict, args) -> int:
    m = pitch_metrics(r, rp, level)
    if args.report:
        write_pitch_report(r, rp, m, args.report)
    print(pitch_json(m) if args.json else pitch_summary_text(r, m))
    if args.report and not args.json:
        print(f"report: {Path(args.report) / 'REPORT.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(run(main, prog=PROG))
