"""A reference cycle made without the OCP, to isolate the Exudyn model's own error.

``forward_result`` integrates the minimal-coordinate model (exuchair.dynamics, Eqs. 4-5) to
1e-11 with a one-way clutch decided by the same physics as the Exudyn replay (release when the
drive torque on the wheel would turn negative, engage when the lever catches up) and packs the
cycle as a SPEC result.npz. Its excitations are piecewise linear with their kinks on nodes, so
the file describes its own trajectory exactly; replaying it measures only the Exudyn model's
discretization and switching. ``analytic_ema`` is the smooth surface it uses by default.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from exuchair.dynamics import dynamics
from exuchair.ema import GAMMA_DOT_MAX, GAMMA_DOT_POINTS, GAMMA_POINTS, EMASurface, activation_rate
from exuchair.kinematics import fourbar
from exuchair.params import Params, configuration
from exuchair.result import Result


def analytic_ema(p: Params, n_gamma: int = GAMMA_POINTS, n_speed: int = GAMMA_DOT_POINTS) -> EMASurface:
    """A smooth analytic EMA surface over the four-bar's closing range [N m]:
    tau_ago = 60 (1 - 0.1 gamma_dot) >= 0, tau_ant = -40 (1 + 0.1 gamma_dot) <= 0."""
    lo, hi = fourbar(p).feasible_interval()
    g = np.linspace(lo - 0.2, hi + 0.2, n_gamma)
    gd = np.linspace(-GAMMA_DOT_MAX, GAMMA_DOT_MAX, n_speed)
    _, GD = np.meshgrid(g, gd, indexing="ij")
    return EMASurface(
        g,
        gd,
        np.clip(60.0 * (1.0 - 0.1 * GD), 0.0, None),
        np.clip(-40.0 * (1.0 + 0.1 * GD), None, 0.0),
        config="analytic",
        source="analytic test surface (validation.reference.analytic_ema)",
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


class _ReferenceModel:
    """The minimal-coordinate equations with activations and clutch events, state
    y = [gamma, gamma_dot, x, x_dot, a_ago, a_ant]; phase 1 engaged (Eq. 4), 2 free (Eq. 5)."""

    def __init__(self, p: Params, ema: EMASurface, gear: float, phi: float, breakpoints: np.ndarray):
        self.p, self.ema, self.gear, self.phi, self.bp = p, ema, gear, phi, breakpoints
        self.d = dynamics(p)
        self.R = p.chair.eom_radius  # the physics of exuchair.dynamics and the Exudyn model
        self.ratio = gear * self.R  # i_r R_w: chair speed per lever speed, engaged (Eq. 1)

    def u(self, t: float) -> tuple[float, float]:
        bp = self.bp
        return float(np.interp(t, bp[:, 0], bp[:, 1])), float(np.interp(t, bp[:, 0], bp[:, 2]))

    def tau(self, y) -> float:
        return float(self.ema.torque(y[4], y[5], y[0], y[1]))

    def drive_torque(self, y) -> float:
        """T_w [N m] on the wheel with the clutch engaged."""
        d, phi = self.d, self.phi
        gdd = float(d.propulsion_accel(y[0], y[1], self.tau(y), self.gear, phi))
        M, C, kg, kF = (np.array(v, float) for v in d.recovery_terms([y[0], y[2]], [y[1], y[3]], phi))
        qdd = np.array([gdd, self.ratio * gdd])
        # x row of Eq. 5 with the clutch force T_w / R_w on x: M21 g_dd + M22 x_dd + C2 = T_w/R_w + kg2 + kF2
        return self.R * float((M @ qdd + C.ravel() - kg.ravel() - kF.ravel())[1])

    def rhs(self, t, y, phase):
        act = self.p.activation
        ua, un = self.u(t)
        da = [
            activation_rate(ua, y[4], act.t_act, act.t_deact),
            activation_rate(un, y[5], act.t_act, act.t_deact),
        ]
        if phase == 1:  # Eq. 4
            gdd = float(self.d.propulsion_accel(y[0], y[1], self.tau(y), self.gear, self.phi))
            return [y[1], gdd, y[3], self.ratio * gdd, *da]
        qdd = np.array(self.d.recovery_accel([y[0], y[2]], [y[1], y[3]], self.tau(y), self.phi)).ravel()
        return [y[1], qdd[0], y[3], qdd[1], *da]  # Eq. 5

    def integrate(self, y0: np.ndarray) -> list[list[tuple]]:
        """Both phases from y0 at t = 0, each as (t_start, t_end, dense solution) segments
        between excitation kinks; propulsion ends at release, recovery at catch-up."""

        def release(t, y, phase):
            return self.drive_torque(y)

        def catch_up(t, y, phase):
            return self.ratio * y[1] - y[3]

        release.terminal, release.direction = True, -1
        catch_up.terminal, catch_up.direction = True, 1
        kinks_all = self.bp[:, 0]
        sols, t0 = [], 0.0
        for phase, event in ((1, release), (2, catch_up)):
            segs = []
            for tk in np.append(kinks_all[kinks_all > t0], 10.0):
                sol = solve_ivp(self.rhs, (t0, tk), y0, method="DOP853", rtol=1e-11, atol=1e-12,
                                dense_output=True, events=event, args=(phase,))
                segs.append((t0, sol.t[-1], sol.sol))
                t0, y0 = sol.t[-1], sol.y[:, -1]
                if sol.status == 1:
                    break
            else:
                raise RuntimeError(f"reference cycle: phase {phase} did not end")
            sols.append(segs)
        return sols


def _sample(segs, times: np.ndarray) -> np.ndarray:
    out = np.empty((6, times.size))
    for i, t in enumerate(times):
        seg = next(s for s in segs if s[0] - 1e-14 <= t <= s[1] + 1e-14)
        out[:, i] = seg[2](t)
    return out


def forward_result(
    config: str = "B2",
    gear: float = 1.75,
    slope_deg: float = 0.0,
    speed0: float = 1.0,
    nodes: int = 51,
    excitation=REFERENCE_EXCITATION,
    ema: EMASurface | None = None,
    params: Params | None = None,
) -> Result:
    """A SPEC result of one cycle simulated with the minimal-coordinate model (see module doc).

    Starts engaged at the back of the lever range with chair speed ``speed0`` [m/s]; propulsion
    ends where the drive torque on the wheel turns negative (t1), recovery where the lever
    catches up with the wheel (t2). ``nodes`` per phase, uniform, plus the excitation kinks.
    ``params``: the configuration's parameter set (default ``configuration(config)``).
    """
    p = (params or configuration(config)).with_gear(gear)
    ema = ema or analytic_ema(p)
    bp = np.array(excitation, float)
    model = _ReferenceModel(p, ema, gear, math.radians(slope_deg), bp)
    lo, _ = fourbar(p).feasible_interval()
    sols = model.integrate(np.array([lo + 0.02, speed0 / model.ratio, 0.0, speed0, 0.5, 0.0]))
    t1, t2 = sols[0][-1][1], sols[1][-1][1]
    t_nodes = []
    for a, b in ((0.0, t1), (t1, t2)):
        k = bp[:, 0][(bp[:, 0] > a + 1e-9) & (bp[:, 0] < b - 1e-9)]
        t_nodes.append(np.unique(np.concatenate([np.linspace(a, b, nodes), k])))
    t = np.concatenate(t_nodes)
    Y = np.hstack([_sample(sols[0], t_nodes[0]), _sample(sols[1], t_nodes[1])])
    uu = np.array([model.u(ti) for ti in t]).T
    phase = np.concatenate([np.ones(t_nodes[0].size, int), 2 * np.ones(t_nodes[1].size, int)])
    dist = Y[2, -1] - Y[2, 0]
    effort = float(np.trapezoid(uu[0] ** 2 + uu[1] ** 2, t))
    return Result(
        t=t, phase=phase, gamma=Y[0], gamma_dot=Y[1], x=Y[2], x_dot=Y[3], a_ago=Y[4], a_ant=Y[5],
        u_ago=uu[0], u_ant=uu[1], t1=float(t1), t2=float(t2), objective=effort / dist,
        speed=float(dist / t2), slope_deg=float(slope_deg), gear=float(gear), config=config,
        status="forward simulation (validation.reference.forward_result)", iterations=0, solve_time_s=0.0,
        params=p, ema=ema,
    )
