"""Minimal-coordinate equations of motion of the two phases (Eqs. 4-5), derived by Lagrange.

The kinetic and potential energies of the five bodies are written in CasADi from the four-bar
kinematics; mass matrix M, velocity terms C, gravity terms k_g and rolling-resistance terms k_F
follow by symbolic differentiation, never typed by hand:

    M(q) q_dd + C(q, q_d) = Q_ema + k_g(q) + k_F                                   (Eqs. 4, 5)
    M = d2T/dq_d2,  C = d/dq(dT/dq_d) q_d - dT/dq,  k_g = -dV/dq,  k_F = (dr_chair/dq)^T F

Recovery (phase 2): q = [gamma, x], lever free of the wheel. Propulsion (phase 1): q = [gamma],
the chair coupled to the lever by x = i_r R_w (gamma - gamma_0). R_w here is the chair's
``eom_radius`` (= wheel_radius unless wheel_radius_eom sets another). The chair frame moves along
the ground line; on a slope phi (> 0 uphill) gravity is tilted in that frame:
g = -g (sin phi, cos phi). Gear ratio and slope are inputs of every function, so one build
serves every case of a configuration. The equations read a parameter set only through its
``Mechanics`` (the chain's geometry, masses, inertias, gravity, rolling resistance); its
parametric form (``parametric_dynamics``) takes those numbers as an input, so one build, and one
compiled code (``ocp.derivatives``), serves every parameter set.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from functools import cache, lru_cache

import casadi as ca
import numpy as np

from exuchair.kinematics import Geometry, chain_angles, chain_points
from exuchair.params import Params
from exuchair.pointwise import at_points


@dataclass(frozen=True)
class Mechanics:
    """The numbers the equations of motion read (SI: m, kg, kg m^2, N, m/s^2): the four-bar's
    geometry, both sides' arm segments, the lever (inertia about its CoM, the grip part about the
    grip), the mass riding with the chair frame, both rear wheels and the R_w of the equations;
    floats, or CasADi symbols (``symbolic``)."""

    geometry: Geometry
    upper_arm_mass: float
    upper_arm_inertia: float
    forearm_mass: float
    forearm_inertia: float
    lever_mass: float
    lever_inertia: float
    hand_mass: float
    hand_inertia: float
    carried_mass: float
    wheel_mass: float
    wheel_inertia: float
    wheel_radius: float
    rolling_resistance: float
    gravity: float

    @staticmethod
    def of(p: Params) -> Mechanics:
        """The mechanics of parameter set ``p``."""
        u, c, lv = p.user, p.chair, p.lever
        return Mechanics(Geometry.of(p), u.upper_arm.mass, u.upper_arm.inertia, u.forearm.mass,
                         u.forearm.inertia, lv.mass, lv.inertia_com, lv.hand_mass, lv.hand_inertia,
                         p.carried_mass, c.wheel_mass, c.wheel_inertia, c.eom_radius,
                         c.rolling_resistance, p.gravity)

    def values(self) -> list[float]:
        """The numbers in the order of ``symbolic``'s vector: the geometry's, then the rest."""
        g = self.geometry
        return [*g.pivot, *(getattr(g, f.name) for f in fields(g)[1:]),
                *(getattr(self, f.name) for f in fields(self)[1:])]

    @staticmethod
    def symbolic() -> tuple[Mechanics, ca.SX]:
        """Mechanics whose numbers are the elements of an SX vector (returned too)."""
        ng = len(fields(Geometry)) + 1  # the pivot takes two
        v = ca.SX.sym("mechanics", ng + len(fields(Mechanics)) - 1)
        e = [v[i] for i in range(v.numel())]
        return Mechanics(Geometry((e[0], e[1]), *e[2:ng]), *e[ng:]), v


@dataclass(frozen=True)
class Energies:
    """Symbolic kinetic energy T [J], potential energy V [J] and chair position [m]."""

    T: ca.SX
    V: ca.SX
    x_chair: ca.SX


def _energies(m: Mechanics, gamma, gamma_dot, x, x_dot, phi) -> Energies:
    """T and V of all bodies for lever angle/speed and chair position/speed (SX; ``gamma`` a symbol)."""
    alpha, beta, _ = chain_angles(m.geometry, gamma)
    dalpha, dbeta = ca.jacobian(alpha, gamma), ca.jacobian(beta, gamma)
    pts = chain_points(m.geometry, gamma, alpha, beta)
    g = m.gravity

    def vel(point):  # velocity of a chair-frame point, chair moving at x_dot
        r = ca.vertcat(*point)
        return ca.vertcat(x_dot, 0) + ca.jacobian(r, gamma) * gamma_dot

    def height_work(mass, point):  # m g (x sin phi + y cos phi): potential in the tilted field
        return mass * g * ((x + point[0]) * ca.sin(phi) + point[1] * ca.cos(phi))

    omega_arm = dalpha * gamma_dot
    omega_fore = (dalpha + dbeta) * gamma_dot
    v_ua, v_fa, v_lv = vel(pts["com_upper_arm"]), vel(pts["com_forearm"]), vel(pts["com_lever"])
    v_grip = vel(pts["hand_lever"])  # the lever's part lumped at the grip
    T = 0.5 * (
        (m.carried_mass + m.wheel_mass) * x_dot**2  # frame + trunk, wheels
        + m.wheel_inertia * (x_dot / m.wheel_radius) ** 2  # rolling without slip
        + m.upper_arm_mass * ca.dot(v_ua, v_ua) + m.upper_arm_inertia * omega_arm**2
        + m.forearm_mass * ca.dot(v_fa, v_fa) + m.forearm_inertia * omega_fore**2
        + m.lever_mass * ca.dot(v_lv, v_lv) + m.lever_inertia * gamma_dot**2  # Table 1: I about the pivot
        + m.hand_mass * ca.dot(v_grip, v_grip) + m.hand_inertia * gamma_dot**2
    )
    # Chassis and wheel CoM heights are constant in the chair frame; only x matters for them.
    V = (height_work(m.carried_mass + m.wheel_mass, (0.0, 0.0))
         + height_work(m.upper_arm_mass, pts["com_upper_arm"])
         + height_work(m.forearm_mass, pts["com_forearm"])
         + height_work(m.lever_mass, pts["com_lever"])
         + height_work(m.hand_mass, pts["hand_lever"]))
    return Energies(T, V, x)


def lagrange(T, V, q, qd):
    """M, C, k_g of Lagrange's equations for energies T(q, qd), V(q)."""
    dT_dqd = ca.gradient(T, qd)
    M = ca.jacobian(dT_dqd, qd)
    C = ca.jacobian(dT_dqd, q) @ qd - ca.gradient(T, q)
    k_g = -ca.gradient(V, q)
    return M, C, k_g


class Dynamics:
    """Equations of motion of one parameter set, built once and reused for every gear/slope.

    ``Dynamics(None)`` is the parametric form: its mechanics are symbols, and every function
    takes their values (``Mechanics.of(p).values()``) as a last input "mechanics".
    """

    def __init__(self, p: Params | None):
        self.params = p
        if p is None:
            m, values = Mechanics.symbolic()
            extra, extra_names = [values], ["mechanics"]
        else:
            m, extra, extra_names = Mechanics.of(p), [], []
        gamma, gamma_dot, x, x_dot = (ca.SX.sym(n) for n in ("gamma", "gamma_dot", "x", "x_dot"))
        gear, phi, tau = ca.SX.sym("gear"), ca.SX.sym("phi"), ca.SX.sym("tau")
        rolling = -m.rolling_resistance  # force on the chair, opposing forward travel

        def function(name, inputs, outputs, names_in, names_out):
            return ca.Function(name, inputs + extra, outputs, names_in + extra_names, names_out)

        # ---- recovery: q2 = [gamma, x]  (Eq. 5)
        q2, qd2 = ca.vertcat(gamma, x), ca.vertcat(gamma_dot, x_dot)
        e2 = _energies(m, gamma, gamma_dot, x, x_dot, phi)
        M2, C2, kg2 = lagrange(e2.T, e2.V, q2, qd2)
        kF2 = ca.jacobian(e2.x_chair, q2).T * rolling
        Q2 = ca.vertcat(tau, 0) + kg2 + kF2
        acc2 = ca.solve(M2, Q2 - C2)
        args2, names2 = [q2, qd2, phi], ["q", "qd", "phi"]
        self.recovery_terms = function("recovery_terms", args2, [M2, C2, kg2, kF2], names2,
                                       ["M", "C", "k_g", "k_F"])
        self.recovery_accel = function("recovery_accel", [q2, qd2, tau, phi], [acc2],
                                       ["q", "qd", "tau", "phi"], ["qdd"])
        self.recovery_energy = function("recovery_energy", args2, [e2.T, e2.V], names2, ["T", "V"])

        # ---- propulsion: q1 = [gamma], x = i_r R_w gamma (+ const)  (Eq. 4); R_w of the equations
        ratio = gear * m.wheel_radius
        e1 = _energies(m, gamma, gamma_dot, ratio * gamma, ratio * gamma_dot, phi)
        M1, C1, kg1 = lagrange(e1.T, e1.V, gamma, gamma_dot)
        kF1 = ca.jacobian(e1.x_chair, gamma).T * rolling
        acc1 = (tau + kg1 + kF1 - C1) / M1
        args1, names1 = [gamma, gamma_dot, gear, phi], ["gamma", "gamma_dot", "gear", "phi"]
        self.propulsion_terms = function("propulsion_terms", args1, [M1, C1, kg1, kF1], names1,
                                         ["M", "C", "k_g", "k_F"])
        self.propulsion_accel = function("propulsion_accel", [gamma, gamma_dot, tau, gear, phi],
                                         [acc1], ["gamma", "gamma_dot", "tau", "gear", "phi"],
                                         ["gamma_ddot"])
        self.propulsion_energy = function("propulsion_energy", args1, [e1.T, e1.V], names1, ["T", "V"])

    def gravity_torque(self, gamma, phi: float = 0.0):
        """Generalized gravity torque on the lever in propulsion, k_g1 [N m] (paper Fig. 7), at
        lever angles ``gamma`` [rad] (numbers; returned as an array of shape (1, n)).

        Only the arms and lever count (phi = 0); on a slope the chair's weight adds its part
        through the gear. Depends on the gear only through that slope term.
        """
        if self.params is None:
            raise ValueError("the parametric dynamics have no parameter set")
        return at_points(self.propulsion_terms, np.ravel(gamma), 0.0, self.params.transmission.gear, phi)[2]


@lru_cache(maxsize=64)
def dynamics(p: Params) -> Dynamics:
    """Cached Dynamics of a parameter set."""
    return Dynamics(p)


@cache
def parametric_dynamics() -> Dynamics:
    """The parametric Dynamics (built once): the mechanics are an input of every function."""
    return Dynamics(None)
