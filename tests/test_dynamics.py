"""Equations of motion (Eqs. 4-5): hand-derived terms, phase coupling, energy conservation."""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
from conftest import ALL_CONFIGS, conservative
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from exuchair.dynamics import Dynamics, Mechanics, dynamics, lagrange, parametric_dynamics
from exuchair.kinematics import fourbar
from exuchair.params import Params, configuration, preset_params

G = 9.81


def col(v) -> np.ndarray:
    return np.asarray(v, dtype=float).ravel()


def moving_mass(p: Params) -> float:
    """Everything that translates with the chair [kg]: chair (incl. wheels), whole user, lever."""
    return p.chair.mass + p.user.mass + p.lever.mass


def point_derivatives(p: Params, gamma: float, h: float = 1e-5) -> dict[str, np.ndarray]:
    """d(point)/dgamma of the CoMs by 5-point central differences of FourBar.points."""
    fb = fourbar(p)
    pts = [fb.points(gamma + k * h) for k in (-2, -1, 1, 2)]
    return {k: ((pts[0][k] - 8 * pts[1][k] + 8 * pts[2][k] - pts[3][k]) / (12 * h))[0]
            for k in ("com_upper_arm", "com_forearm", "com_lever")}


def segment_masses(p: Params) -> dict[str, float]:
    return {"com_upper_arm": p.user.upper_arm.mass, "com_forearm": p.user.forearm.mass,
            "com_lever": p.lever.mass}


def interior(p: Params, n: int = 7) -> np.ndarray:
    lo, hi = fourbar(p).feasible_interval()
    return np.linspace(lo + 0.02, hi - 0.02, n)


# ---------------------------------------------------------------- independent checks of single terms


@pytest.mark.parametrize("name", ALL_CONFIGS)
def test_translational_mass_hand_derived(name: str) -> None:
    """M2[1,1] = all moving mass + wheel inertia / R_w^2 (rolling without slip), independent of q."""
    p = configuration(name)
    d = dynamics(p)
    expected = moving_mass(p) + p.chair.wheel_inertia / p.chair.wheel_radius**2
    assert name != "B2" or expected == pytest.approx(12 + 70 + 0.8 + 0.28 / 0.09, rel=1e-15)
    for g in interior(p):
        M = np.asarray(d.recovery_terms([g, 0.3], [0.5, 1.0], 0.05)[0])
        assert M[1, 1] == pytest.approx(expected, rel=1e-14)


def test_mass_matrix_entries_from_kinematics() -> None:
    """M2[0,1] = sum m_i dx_i/dgamma and M2[0,0] = sum (m_i |dr_i/dgamma|^2 + I_i omega_i^2),
    with the CoM velocities from finite differences of positions and I_lever about its CoM."""
    p = configuration("C2")
    d, fb = dynamics(p), fourbar(p)
    m = segment_masses(p)
    lever_icm = p.lever.inertia - p.lever.mass * p.lever.com**2
    for g in interior(p, 5):
        dr = point_derivatives(p, g)
        a = fb.angles(g)
        M = np.asarray(d.recovery_terms([g, 0.0], [0.0, 0.0], 0.0)[0])
        m01 = sum(m[k] * dr[k][0] for k in m)
        m00 = (sum(m[k] * dr[k] @ dr[k] for k in m) + p.user.upper_arm.inertia * a["dalpha"][0] ** 2
               + p.user.forearm.inertia * (a["dalpha"][0] + a["dbeta"][0]) ** 2 + lever_icm)
        assert M[0, 1] == pytest.approx(m01, rel=1e-9) and M[1, 0] == M[0, 1]
        assert M[0, 0] == pytest.approx(m00, rel=1e-9)


@pytest.mark.parametrize("phi_deg", [0.0, 4.0, -3.0])
def test_gravity_terms_from_virtual_work(phi_deg: float) -> None:
    """k_g2 = -(sum m_i g (dx_i/dgamma sin phi + dy_i/dgamma cos phi), total mass g sin phi)."""
    p = configuration("B3")
    d = dynamics(p)
    phi = np.radians(phi_deg)
    m = segment_masses(p)
    for g in interior(p, 5):
        dr = point_derivatives(p, g)
        kg = col(d.recovery_terms([g, 1.7], [0.0, 0.0], phi)[2])
        expected0 = -sum(m[k] * G * (dr[k][0] * np.sin(phi) + dr[k][1] * np.cos(phi)) for k in m)
        assert kg[0] == pytest.approx(expected0, rel=1e-8, abs=1e-10)
        assert kg[1] == pytest.approx(-moving_mass(p) * G * np.sin(phi), rel=1e-13, abs=1e-13)


def test_gravity_torque_on_lever() -> None:
    """Fig. 7 quantity: on level ground it is the arms' and lever's weight only (gear-free);
    on a slope the chair's weight enters through the transmission."""
    p = configuration("B2")
    d = dynamics(p)
    g = interior(p)
    level = col(d.gravity_torque(g[None, :]))
    for gear in (0.5, 2.25):
        dg = dynamics(p.with_gear(gear))
        np.testing.assert_allclose(col(dg.gravity_torque(g[None, :])), level, rtol=1e-13, atol=1e-12)
        phi = np.radians(4.0)
        slope = col(dg.gravity_torque(g[None, :], phi))
        kg2 = np.array([col(d.recovery_terms([x, 0.0], [0.0, 0.0], phi)[2]) for x in g])
        np.testing.assert_allclose(slope, kg2[:, 0] + gear * p.chair.wheel_radius * kg2[:, 1], rtol=1e-12)
    # the massless-lever handrim reference A0 still feels its arms
    a0 = configuration("A0")
    assert np.all(np.isfinite(col(dynamics(a0).gravity_torque(interior(a0)[None, :]))))


def test_rolling_resistance_terms() -> None:
    p = configuration("B2")
    d = dynamics(p)
    F = p.chair.rolling_resistance
    kF2 = col(d.recovery_terms([0.5, 0.0], [1.0, 1.0], 0.0)[3])
    np.testing.assert_allclose(kF2, [0.0, -F], atol=0)
    for gear in (0.5, 1.75):
        kF1 = float(d.propulsion_terms(0.5, 1.0, gear, 0.0)[3])
        assert kF1 == pytest.approx(-F * gear * p.chair.wheel_radius, rel=1e-15)


def test_lever_part_at_the_hand_hand_derived() -> None:
    """A mass m lumped at the grip with inertia I about it adds, at every lever angle, exactly
    m L^2 + I to M2[0,0], m dx_hand/dgamma = m L cos(gamma) to M2[0,1], m to M2[1,1] and
    m g L sin(gamma) to k_g2[0] (level ground)."""
    p = preset_params("paper", "B3")
    m, inertia, L = p.lever.hand_mass, p.lever.hand_inertia, p.lever.hand
    bare = replace(p, lever=replace(p.lever, hand_mass=0.0, hand_inertia=0.0))
    for g in interior(p, 5):
        M, _, kg, _ = (np.asarray(v) for v in dynamics(p).recovery_terms([g, 0.0], [0.0, 0.0], 0.0))
        M0, _, kg0, _ = (np.asarray(v) for v in dynamics(bare).recovery_terms([g, 0.0], [0.0, 0.0], 0.0))
        np.testing.assert_allclose(M - M0, [[m * L**2 + inertia, m * L * np.cos(g)], [m * L * np.cos(g), m]],
                                   rtol=1e-10, atol=1e-12)
        assert (kg - kg0).ravel() == pytest.approx([m * G * L * np.sin(g), 0.0], rel=1e-10, abs=1e-12)


@pytest.mark.parametrize("gear", [0.75, 2.0])
def test_equations_move_the_chair_on_the_eom_radius(gear: float) -> None:
    """wheel_radius_eom enters the equations only: the wheel's share I_w / R^2 of M2[1,1] and the
    propulsion coupling x = i_r R gamma (M1 = J^T M2 J with J = [1, i_r R]); R_w stays 0.30 m."""
    p = preset_params("paper", "B2")
    same = replace(p, chair=replace(p.chair, wheel_radius_eom=None))
    c = p.chair
    assert (c.wheel_radius, c.eom_radius, same.chair.eom_radius) == (0.30, 0.3048, 0.30)
    q, qd = [0.4, 0.0], [0.0, 0.0]
    M2 = np.asarray(dynamics(p).recovery_terms(q, qd, 0.0)[0])
    M2s = np.asarray(dynamics(same).recovery_terms(q, qd, 0.0)[0])
    assert M2[1, 1] - M2s[1, 1] == pytest.approx(c.wheel_inertia * (1 / 0.3048**2 - 1 / 0.30**2), rel=1e-12)
    J = np.array([1.0, gear * 0.3048])
    assert float(dynamics(p).propulsion_terms(0.4, 0.0, gear, 0.0)[0]) == pytest.approx(J @ M2 @ J, rel=1e-12)
    kF1 = float(dynamics(p).propulsion_terms(0.4, 1.0, gear, 0.0)[3])
    assert kF1 == pytest.approx(-c.rolling_resistance * gear * 0.3048, rel=1e-14)


# ---------------------------------------------------------------- structure


@settings(max_examples=30, deadline=None)
@given(u=st.floats(0.02, 0.98), gd=st.floats(-6, 6), xd=st.floats(-3, 3), phi=st.floats(-0.2, 0.2))
def test_mass_matrix_spd_and_velocity_terms_quadratic(u: float, gd: float, xd: float, phi: float) -> None:
    p = configuration("B2")
    d = dynamics(p)
    lo, hi = fourbar(p).feasible_interval()
    q = [lo + u * (hi - lo), 0.4]
    M, C, _, _ = (np.asarray(v) for v in d.recovery_terms(q, [gd, xd], phi))
    assert np.allclose(M, M.T, rtol=0, atol=1e-14)
    assert np.all(np.linalg.eigvalsh(M) > 0)
    C2 = col(d.recovery_terms(q, [2 * gd, 2 * xd], phi)[1])
    np.testing.assert_allclose(C2, 4 * C.ravel(), rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(col(d.recovery_terms(q, [0.0, 0.0], phi)[1]), 0.0)


def test_power_balance_of_velocity_terms() -> None:
    """Lagrange structure: qd^T C = 1/2 qd^T (dM/dt) qd (so C does no net work beyond dM/dt)."""
    p = configuration("C1")
    d = dynamics(p)
    h = 1e-6
    qd = np.array([1.3, 0.7])

    def M(gg: float) -> np.ndarray:
        return np.asarray(d.recovery_terms([gg, 0.0], qd, 0.0)[0])

    for g in interior(p, 5):
        dM = (M(g + h) - M(g - h)) / (2 * h) * qd[0]
        C = col(d.recovery_terms([g, 0.0], qd, 0.0)[1])
        assert qd @ C == pytest.approx(0.5 * qd @ dM @ qd, rel=1e-7)


@settings(max_examples=40, deadline=None)
@given(u=st.floats(0.0, 1.0), gd=st.floats(-6, 6), gear=st.floats(0.5, 2.25), phi=st.floats(-0.15, 0.15),
       name=st.sampled_from(ALL_CONFIGS), tau=st.floats(-80, 80))
def test_propulsion_equals_recovery_with_coupling(u: float, gd: float, gear: float, phi: float, name: str,
                                                  tau: float) -> None:
    """x = i_r R_w (gamma - gamma0): M1 = J^T M2 J, C1 = J^T C2, k_g1 = J^T k_g2, k_F1 = J^T k_F2."""
    p = configuration(name)
    d = dynamics(p)
    lo, hi = fourbar(p).feasible_interval()
    g = lo + u * (hi - lo)
    J = np.array([1.0, gear * p.chair.wheel_radius])
    x = 2.5  # an arbitrary gamma0 offset: the terms must not depend on it
    M2, C2, kg2, kF2 = (np.asarray(v) for v in d.recovery_terms([g, x], J * gd, phi))
    M1, C1, kg1, kF1 = (float(v) for v in d.propulsion_terms(g, gd, gear, phi))
    scale = 1.0 + abs(M1)
    assert M1 == pytest.approx(J @ M2 @ J, rel=1e-12)
    assert C1 == pytest.approx(J @ C2.ravel(), rel=1e-10, abs=1e-10 * scale * (1 + gd**2))
    assert kg1 == pytest.approx(J @ kg2.ravel(), rel=1e-12, abs=1e-11)
    assert kF1 == pytest.approx(J @ kF2.ravel(), rel=1e-14)
    # and so do the accelerations of the coupled system (a constraint force would not do work)
    acc1 = float(d.propulsion_accel(g, gd, tau, gear, phi))
    assert M1 * acc1 + C1 == pytest.approx(tau + kg1 + kF1, rel=1e-10, abs=1e-9)


def test_accelerations_solve_the_equations() -> None:
    p = configuration("B1")
    d = dynamics(p)
    q, qd, tau, phi = [0.6, 0.1], [1.2, 0.8], 30.0, 0.07
    M, C, kg, kF = (np.asarray(v) for v in d.recovery_terms(q, qd, phi))
    acc = col(d.recovery_accel(q, qd, tau, phi))
    rhs = np.array([tau, 0.0]) + kg.ravel() + kF.ravel()
    np.testing.assert_allclose(M @ acc + C.ravel(), rhs, atol=1e-10)


def test_symbolic_accelerations_for_the_ocp() -> None:
    """The accelerations accept CasADi symbols (the OCP builds on them)."""
    d = dynamics(configuration("B2"))
    g, gd, tau = ca.SX.sym("g"), ca.SX.sym("gd"), ca.SX.sym("tau")
    f = ca.Function("f", [g, gd, tau], [d.propulsion_accel(g, gd, tau, 1.75, 0.0)])
    assert float(f(0.5, 1.0, 20.0)) == pytest.approx(float(d.propulsion_accel(0.5, 1.0, 20.0, 1.75, 0.0)))
    jac = ca.Function("j", [g, gd, tau], [ca.jacobian(d.propulsion_accel(g, gd, tau, 1.75, 0.0), tau)])
    M1 = float(d.propulsion_terms(0.5, 1.0, 1.75, 0.0)[0])
    assert float(jac(0.5, 1.0, 0.0)) == pytest.approx(1.0 / M1, rel=1e-12)


FUNCTIONS = ("recovery_terms", "recovery_accel", "recovery_energy", "propulsion_terms",
             "propulsion_accel", "propulsion_energy")


@pytest.mark.parametrize("name", ["B2", "C3", "A0", "paper:B2", "paper:C1"])
def test_parametric_dynamics_equal_the_built_ones(name: str) -> None:
    """The parametric form fed a parameter set's Mechanics values computes that set's equations:
    every function, at random states inside the chain's range, to 1e-12 relative."""
    p = _case(name)
    d, pd, values = dynamics(p), parametric_dynamics(), Mechanics.of(p).values()
    rng = np.random.default_rng(3)
    for gamma in interior(p, 4):
        for fn in FUNCTIONS:
            f = getattr(d, fn)
            args = [rng.uniform(-1.0, 1.0, f.size1_in(i)) for i in range(f.n_in())]
            args[0][0] = gamma  # the lever angle (first element of q or gamma)
            if fn.startswith("propulsion"):
                args[2] = 1.0 + rng.uniform()  # the gear
            ref = [np.asarray(v) for v in f.call(args)]
            got = [np.asarray(v) for v in getattr(pd, fn).call([*args, values])]
            for a, b in zip(got, ref, strict=True):
                np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * np.abs(b).max())


def test_every_mechanics_number_enters_the_parametric_dynamics() -> None:
    """Each element of the mechanics vector changes some term of the equations (none is dropped
    or read twice in place of another: the test above would then fail for some set)."""
    pd = parametric_dynamics()
    used = np.zeros(len(Mechanics.of(configuration("B2")).values()), dtype=bool)
    for fn in ("recovery_terms", "recovery_energy", "propulsion_terms"):
        f = getattr(pd, fn)
        ins = f.sx_in()
        jac = ca.jacobian(ca.vertcat(*[ca.vec(o) for o in f(*ins)]), ins[-1])
        used |= np.asarray(ca.DM(jac.sparsity(), 1)).any(axis=0)
    assert used.all(), np.flatnonzero(~used)


def test_lagrange_on_a_pendulum() -> None:
    """The generic Lagrange helper on a textbook pendulum: M = m l^2, k_g = -m g l sin(q)."""
    q, qd = ca.SX.sym("q"), ca.SX.sym("qd")
    m, length = 2.0, 0.7
    M, C, kg = lagrange(0.5 * m * length**2 * qd**2, -m * G * length * ca.cos(q), q, qd)
    f = ca.Function("f", [q, qd], [M, C, kg])
    Mv, Cv, kgv = (float(v) for v in f(0.3, 2.0))
    assert (Mv, Cv) == pytest.approx((m * length**2, 0.0))
    assert kgv == pytest.approx(-m * G * length * np.sin(0.3))


def test_dynamics_cached_per_parameter_set() -> None:
    p = configuration("C2")
    assert dynamics(p) is dynamics(configuration("C2"))
    assert dynamics(p.with_gear(2.0)) is not dynamics(p)


# ---------------------------------------------------------------- energy


def _stable_equilibrium(d: Dynamics, p: Params, gear: float, phi: float) -> float:
    """Lever angle where the propulsion-phase gravity torque vanishes with restoring slope."""
    fb = fourbar(p)
    g = np.linspace(-np.pi, np.pi, 4001)
    g = g[fb.closes(g)][5:-5]
    kg = col(d.propulsion_terms(g[None, :], 0.0, gear, phi)[2])
    idx = np.where((kg[:-1] > 0) & (kg[1:] < 0))[0]
    assert idx.size, "no stable equilibrium"
    i = idx[np.argmin(np.abs(g[idx] - np.mean(g)))]
    return brentq(lambda x: float(d.propulsion_terms(x, 0.0, gear, phi)[2]), g[i], g[i + 1], xtol=1e-14)


def _integrate(rhs, y0, t_end: float = 2.0):
    sol = solve_ivp(rhs, (0.0, t_end), y0, method="DOP853", rtol=1e-12, atol=1e-12,
                    t_eval=np.linspace(0.0, t_end, 201))
    assert sol.status == 0, sol.message
    return sol


def _case(name: str) -> Params:
    """A configuration, or one under the paper preset ("paper:B2")."""
    preset, _, config = name.rpartition(":")
    return preset_params(preset, config) if preset else configuration(config)


@pytest.mark.parametrize("name, phi_deg", [("B2", 0.0), ("B2", 4.0), ("C2", 0.0), ("C2", -3.0),
                                           ("paper:B2", 0.0), ("paper:C2", 4.0)])
def test_recovery_conserves_energy(name: str, phi_deg: float) -> None:
    """No muscles, no rolling resistance: T + V constant to relative 1e-8 over 2 s, and the chair
    coasts (level: constant x_dot) or rolls down the slope."""
    p = conservative(_case(name))
    d, fb = Dynamics(p), fourbar(p)
    phi = np.radians(phi_deg)
    g0 = _stable_equilibrium(d, p, 1.0, 0.0) - 0.1

    def rhs(_t, y):
        return np.r_[y[2:], col(d.recovery_accel(y[:2], y[2:], 0.0, phi))]

    sol = _integrate(rhs, [g0, 0.0, 0.5, 1.0])
    assert fb.closes(sol.y[0]).all()
    T, V = (np.array([float(v) for v in vals]) for vals in
            zip(*(d.recovery_energy(y[:2], y[2:], phi) for y in sol.y.T), strict=True))
    E = T + V
    scale = max(abs(E[0]), T.max())
    assert np.abs(E - E[0]).max() < 1e-8 * scale
    assert np.ptp(sol.y[0]) > 0.05  # the arm really swings
    if phi_deg == 0.0:  # horizontal momentum of the whole system is conserved
        P = np.array([(np.asarray(d.recovery_terms(y[:2], y[2:], 0.0)[0]) @ y[2:])[1] for y in sol.y.T])
        assert np.ptp(P) < 1e-8 * abs(P[0])
    else:
        assert (sol.y[3, -1] - sol.y[3, 0]) * phi_deg < 0


@pytest.mark.parametrize("name, gear, phi_deg", [("B2", 1.5, 0.0), ("B2", 1.0, 2.0), ("C2", 2.25, 0.0),
                                                  ("C2", 1.0, -2.0), ("A0", 1.0, 0.0),
                                                  ("paper:B2", 1.75, 0.0), ("paper:C3", 1.0, 2.0)])
def test_propulsion_conserves_energy(name: str, gear: float, phi_deg: float) -> None:
    p = conservative(_case(name))
    d, fb = Dynamics(p), fourbar(p)
    phi = np.radians(phi_deg)
    g0 = _stable_equilibrium(d, p, gear, phi) - 0.05

    def rhs(_t, y):
        return [y[1], float(d.propulsion_accel(y[0], y[1], 0.0, gear, phi))]

    sol = _integrate(rhs, [g0, 0.15])
    lo, hi = fb.feasible_interval()
    assert fb.closes(sol.y[0]).all() and (sol.y[0] < hi + 0.05).all()  # clear of the straight arm
    T, V = (np.array([float(v) for v in vals]) for vals in
            zip(*(d.propulsion_energy(y[0], y[1], gear, phi) for y in sol.y.T), strict=True))
    E = T + V
    assert np.abs(E - E[0]).max() < 1e-8 * max(abs(E[0]), T.max())
    assert np.ptp(sol.y[0]) > 0.05  # the lever really swings (and the chair with it)


def test_rolling_resistance_work_balance() -> None:
    """With F_r on: dE = -F_r dx exactly (and the conservation test above could fail)."""
    p = configuration("B2")
    d = dynamics(p)
    F = p.chair.rolling_resistance

    def rhs(_t, y):
        return np.r_[y[2:], col(d.recovery_accel(y[:2], y[2:], 0.0, 0.0))]

    sol = _integrate(rhs, [0.7, 0.0, 0.0, 1.5], t_end=1.0)
    E = np.array([sum(float(v) for v in d.recovery_energy(y[:2], y[2:], 0.0)) for y in sol.y.T])
    dx = sol.y[1] - sol.y[1, 0]
    assert np.abs(E - E[0] + F * dx).max() < 1e-8 * abs(E[0])
    assert F * dx[-1] > 1.0  # a loss a conservation test would see


def test_broken_model_fails_energy_check() -> None:
    """Negative control: dropping dT/dq from C (a typical derivation slip) breaks conservation."""
    p = conservative(configuration("B2"))
    d = Dynamics(p)
    gs, gds = ca.SX.sym("g"), ca.SX.sym("gd")
    T, _ = d.propulsion_energy(gs, gds, 1.5, 0.0)
    wrong_C = ca.Function("c", [gs, gds], [ca.jacobian(ca.gradient(T, gds), gs) * gds])
    g0 = _stable_equilibrium(d, p, 1.5, 0.0) - 0.08

    def rhs(_t, y):
        M, _, kg, _ = d.propulsion_terms(y[0], y[1], 1.5, 0.0)
        return [y[1], float((kg - wrong_C(y[0], y[1])) / M)]

    sol = _integrate(rhs, [g0, 0.3], t_end=0.5)
    E = np.array([sum(float(v) for v in d.propulsion_energy(y[0], y[1], 1.5, 0.0)) for y in sol.y.T])
    assert np.abs(E - E[0]).max() > 1e-6 * abs(E[0])


def test_parameters_enter_the_equations() -> None:
    """A heavier chair raises M2[1,1] by exactly the added mass; a heavier lever changes M1."""
    p = configuration("B2")
    heavy = replace(p, chair=replace(p.chair, mass=p.chair.mass + 10.0))
    M = np.asarray(dynamics(p).recovery_terms([0.5, 0], [0, 0], 0)[0])
    Mh = np.asarray(dynamics(heavy).recovery_terms([0.5, 0], [0, 0], 0)[0])
    assert Mh[1, 1] - M[1, 1] == pytest.approx(10.0, rel=1e-12) and Mh[0, 0] == M[0, 0]
    light = configuration("B2", replace(Params(), lever=replace(Params().lever, mass=0.4, inertia=0.07)))
    m1_light = float(dynamics(light).propulsion_terms(0.5, 0, 1, 0)[0])
    assert m1_light < float(dynamics(p).propulsion_terms(0.5, 0, 1, 0)[0])
