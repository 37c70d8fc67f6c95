"""Validation metrics beyond one replay: thresholds, convergence studies, reference cycles.

* ``THRESHOLDS`` — the acceptance limits of issue 4 (gamma error, chair-speed error, clutch
  event timing, drift, energy residual, wall time) and ``check`` that names each violation.
* ``step_study`` — replay errors against the OCP for a sequence of time steps h: what the
  Exudyn discretization contributes.
* ``forward_result`` — a reference cycle made without the OCP: the minimal-coordinate model
  (exuchair.dynamics, Eqs. 4-5) integrated to 1e-11 with a one-way clutch decided by the
  same physics (release when the drive torque on the wheel would turn negative, engage when
  the lever catches up), packed as a SPEC result.npz. Its excitations are piecewise linear
  with their kinks on nodes, so the file describes its own trajectory exactly; replaying it
  isolates the Exudyn model's error from any OCP error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from exuchair.dynamics import dynamics
from exuchair.ema import EMASurface, activation_rate
from exuchair.kinematics import fourbar
from exuchair.params import Params, configuration
from exuchair.replay import Replay, SolverOptions, metrics, replay
from exuchair.result import Result

# Issue 4 acceptance limits.
THRESHOLDS = {
    "gamma_max_err_rad": 2e-3,
    "xdot_max_err_rel": 0.01,
    "event_err_rel": 0.01,  # |t_event - t_OCP| / t2
    "drift_max_m": 1e-9,
    "energy_residual_abs": 1e-3,
}
WALL_TIME_LIMIT_S = 0.2  # one 1 s cycle at h = 1e-3


def event_errors(m: dict) -> tuple[float, float]:
    """|release - t1| / t2 and |engage - t2| / t2 [-] (inf when the event is missing)."""
    t2 = m["t2_s"]
    rel = math.inf if m["release_time_s"] is None else abs(m["release_time_s"] - m["t1_s"]) / t2
    eng = math.inf if m["engage_time_s"] is None else abs(m["engage_time_s"] - t2) / t2
    return rel, eng


def check(m: dict) -> list[str]:
    """Violated thresholds of one replay's metrics, one line each (empty: all pass)."""
    bad = []
    if m["gamma_max_err_rad"] > THRESHOLDS["gamma_max_err_rad"]:
        bad.append(f"gamma error {m['gamma_max_err_rad']:.2e} rad > {THRESHOLDS['gamma_max_err_rad']:g}")
    if m["xdot_max_err_rel"] > THRESHOLDS["xdot_max_err_rel"]:
        bad.append(f"chair-speed error {100 * m['xdot_max_err_rel']:.2f} % > 1 %")
    rel, eng = event_errors(m)
    if rel > THRESHOLDS["event_err_rel"]:
        bad.append(f"clutch release off t1 by {100 * rel:.2f} % of the cycle")
    if eng > THRESHOLDS["event_err_rel"]:
        bad.append(f"clutch engagement off t2 by {100 * eng:.2f} % of the cycle")
    if m["drift_max_m"] > THRESHOLDS["drift_max_m"]:
        bad.append(f"constraint drift {m['drift_max_m']:.2e} m > 1e-9 m")
    if abs(m["energy_residual_rel"]) > THRESHOLDS["energy_residual_abs"]:
        bad.append(f"energy residual {m['energy_residual_rel']:.2e} > 1e-3")
    return bad


@dataclass(frozen=True)
class StudyRow:
    """One line of an error table."""

    label: str
    metrics: dict


def step_study(r: Result, steps=(1e-3, 1e-4), cycles: int = 1) -> list[StudyRow]:
    """Replay ``r`` with each time step h [s] and collect the metrics."""
    rows = []
    for h in steps:
        rp: Replay = replay(r, cycles, SolverOptions(step=h))
        rows.append(StudyRow(f"h = {h:g} s", metrics(r, rp)))
    return rows


# ---------------------------------------------------------------------- reference cycle


def analytic_ema(p: Params, n_gamma: int = 35, n_speed: int = 49) -> EMASurface:
    """A smooth analytic EMA surface over the four-bar's closing range [N m]:
    tau_ago = 60 (1 - 0.1 gamma_dot) >= 0, tau_ant = -40 (1 + 0.1 gamma_dot) <= 0."""
    lo, hi = fourbar(p).feasible_interval()
    g = np.linspace(lo - 0.2, hi + 0.2, n_gamma)
    gd = np.linspace(-5 * np.pi / 3, 5 * np.pi / 3, n_speed)
    G, GD = np.meshgrid(g, gd, indexing="ij")
    del G
    return EMASurface(
        g,
        gd,
        np.clip(60.0 * (1.0 - 0.1 * GD), 0.0, None),
        np.clip(-40.0 * (1.0 + 0.1 * GD), None, 0.0),
        config="analytic",
        source="analytic test surface (validation.metrics.analytic_ema)",
    )


# Excitation breakpoints (t [s], u_ago, u_ant) of the reference cycle: push, pull back, reach forward.
REFERENCE_EXCITATION = (
    (0.00, 0.85, 0.00),
    (0.14, 0.85, 0.00),
    (0.20, 0.00, 0.00),
    (0.22, 0.00, 0.00),
    (0.26, 0.00, 0.80),
    (0.42, 0.00, 0.80),
    (0.52, 0.00, 0.00),
    (0.60, 0.00, 0.00),
    (0.74, 0.75, 0.00),
    (3.00, 0.75, 0.00),
)


def forward_result(
    config: str = "B2",
    gear: float = 1.75,
    slope_deg: float = 0.0,
    speed0: float = 1.0,
    nodes: int = 51,
    excitation=REFERENCE_EXCITATION,
    ema: EMASurface | None = None,
) -> Result:
    """A SPEC result of one cycle simulated with the minimal-coordinate model (see module doc).

    Starts engaged at the back of the lever range with chair speed ``speed0`` [m/s]; propulsion
    ends where the drive torque on the wheel turns negative (t1), recovery where the lever
    catches up with the wheel (t2). ``nodes`` per phase, uniform, plus the excitation kinks.
    """
    p = configuration(config).with_gear(gear)
    ema = ema or analytic_ema(p)
    d = dynamics(p)
    phi = math.radians(slope_deg)
    R = p.chair.wheel_radius
    ratio = gear * R
    lo, hi = fourbar(p).feasible_interval()
    bp = np.array(excitation, float)

    def u(t: float) -> tuple[float, float]:
        return float(np.interp(t, bp[:, 0], bp[:, 1])), float(np.interp(t, bp[:, 0], bp[:, 2]))

    act = p.activation

    def tau(y) -> float:
        return float(ema.torque(y[4], y[5], y[0], y[1]))

    def drive_torque(y, t) -> float:  # T_w on the wheel with the clutch engaged
        gdd = float(d.propulsion_accel(y[0], y[1], tau(y), gear, phi))
        M, C, kg, kF = (np.array(v, float) for v in d.recovery_terms([y[0], y[2]], [y[1], y[3]], phi))
        qdd = np.array([gdd, ratio * gdd])
        # x row of Eq. 5 with the clutch force T_w / R_w on x: M21 g_dd + M22 x_dd + C2 = T_w/R_w + kg2 + kF2
        return R * float((M @ qdd + C.ravel() - kg.ravel() - kF.ravel())[1])

    def rhs(t, y, phase):
        ua, un = u(t)
        da = [
            activation_rate(ua, y[4], act.t_act, act.t_deact),
            activation_rate(un, y[5], act.t_act, act.t_deact),
        ]
        if phase == 1:  # Eq. 4
            gdd = float(d.propulsion_accel(y[0], y[1], tau(y), gear, phi))
            return [y[1], gdd, y[3], ratio * gdd, *da]
        qdd = np.array(d.recovery_accel([y[0], y[2]], [y[1], y[3]], tau(y), phi)).ravel()  # Eq. 5
        return [y[1], qdd[0], y[3], qdd[1], *da]

    def release(t, y, phase):
        return drive_torque(y, t)

    def catch_up(t, y, phase):
        return ratio * y[1] - y[3]

    release.terminal, release.direction = True, -1
    catch_up.terminal, catch_up.direction = True, 1
    y0 = np.array([lo + 0.02, speed0 / ratio, 0.0, speed0, 0.5, 0.0])
    sols, t0 = [], 0.0
    for phase, event in ((1, release), (2, catch_up)):
        segs = []
        kinks = bp[:, 0][bp[:, 0] > t0]
        for tk in np.append(kinks, 10.0):
            sol = solve_ivp(
                rhs,
                (t0, tk),
                y0,
                method="DOP853",
                rtol=1e-11,
                atol=1e-12,
                dense_output=True,
                events=event,
                args=(phase,),
            )
            segs.append((t0, sol.t[-1], sol.sol))
            t0, y0 = sol.t[-1], sol.y[:, -1]
            if sol.status == 1:
                break
        else:
            raise RuntimeError(f"reference cycle: phase {phase} did not end")
        sols.append(segs)
    t1, t2 = sols[0][-1][1], sols[1][-1][1]

    def sample(segs, times):
        out = np.empty((6, times.size))
        for i, t in enumerate(times):
            seg = next(s for s in segs if s[0] - 1e-14 <= t <= s[1] + 1e-14)
            out[:, i] = seg[2](t)
        return out

    t_nodes = []
    for a, b in ((0.0, t1), (t1, t2)):
        k = bp[:, 0][(bp[:, 0] > a + 1e-9) & (bp[:, 0] < b - 1e-9)]
        t_nodes.append(np.unique(np.concatenate([np.linspace(a, b, nodes), k])))
    y1, y2 = sample(sols[0], t_nodes[0]), sample(sols[1], t_nodes[1])
    t = np.concatenate(t_nodes)
    Y = np.hstack([y1, y2])
    uu = np.array([u(ti) for ti in t]).T
    phase = np.concatenate([np.ones(t_nodes[0].size, int), 2 * np.ones(t_nodes[1].size, int)])
    dist = Y[2, -1] - Y[2, 0]
    effort = float(np.trapezoid(uu[0] ** 2 + uu[1] ** 2, t))
    return Result(
        t=t,
        phase=phase,
        gamma=Y[0],
        gamma_dot=Y[1],
        x=Y[2],
        x_dot=Y[3],
        a_ago=Y[4],
        a_ant=Y[5],
        u_ago=uu[0],
        u_ant=uu[1],
        t1=float(t1),
        t2=float(t2),
        objective=effort / dist,
        speed=float(dist / t2),
        slope_deg=float(slope_deg),
        gear=float(gear),
        config=config,
        status="forward simulation (validation.metrics.forward_result)",
        iterations=0,
        solve_time_s=0.0,
        params=p,
        ema=ema,
    )
