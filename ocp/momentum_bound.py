"""The highest mean speed a gear allows, from the chair's momentum balance: NA before IPOPT.

In recovery the chair coordinate x is cyclic, so its generalized momentum
p = M_xx x_dot + M_xg(gamma) gamma_dot changes only by the constant force F = rolling resistance
+ the weight's slope component (the EMA torque acts on gamma alone): dp/dt = -F (Eq. 5).
Integrating over the recovery, with x(t1) from Eq. 17, p(t1) from Eqs. 18-20 and p(t2) from
Eqs. 21-22 and the impact-free engagement, gives for every cycle of the OCP

    v t2 = c (gamma_1 - gamma_0) + T2 (p_1 + p_2) / (2 M_xx) + (Phi(gamma_1) - Phi(gamma_0)) / M_xx
    p_1 - p_2 = F T2,          c = i_r R_w,  Phi' = M_xg,  gamma_0 = gamma(0), gamma_1 = gamma(t1)

(``identity_residual`` checks it on solved cycles). With 0 <= gamma_dot <= gamma_dot_max in
propulsion (the OCP's lever-speed bound, ``ocp.problem.lever_speed_range``: the EMA grid, Eq. 15),
p_1 <= M_xx max(0, c + M_xg(gamma_1)/M_xx) gamma_dot_max, T1 >= (gamma_1 - gamma_0) /
gamma_dot_max and each phase duration in its own bounds (``Bounds.durations``), the right-hand
side divided by t2 has a largest value over (gamma_0 <= gamma_1, T1, T2): no cycle of any
excitation reaches a higher mean speed. The maximum over the phase durations is exact (a finite
set of candidates), the one over the lever angles is taken on a grid.

A case is decided NA before IPOPT when its speed exceeds that bound by more than MARGIN: the
NLP is a collocation of these dynamics, on whose solved cycles the identity holds to 5e-7 with
51 points per phase (7e-6 with 25; tests/test_momentum_bound.py), far inside the margin.
Muscle strength does not enter: the bound says only what the lever-speed range and the
momentum balance forbid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from exuchair.dynamics import dynamics
from exuchair.ema import EMASurface
from exuchair.params import Params
from exuchair.pointwise import at_points
from ocp.problem import lever_range, lever_speed_range

STATUS = "Exceeds_Momentum_Bound"  # NA status of a case decided before IPOPT
MARGIN = 0.01  # relative: decide only when v > (1 + MARGIN) * bound
GRID_POINTS = 201  # lever angles of the maximization (the bound moves < 1e-4 at 801 points, tested)


@dataclass(frozen=True)
class MomentumTerms:
    """What the bound needs of one configuration on one slope, lever angles on a grid."""

    gamma: np.ndarray  # lever angles [rad] over the OCP's lever range
    m_xx: float  # chair-coordinate mass [kg] (constant)
    m_xg: np.ndarray  # coupling mass M_xg(gamma) [kg m]
    phi: np.ndarray  # Phi(gamma) = integral of M_xg from the first grid angle [kg m]
    force: float  # F [N]: rolling resistance + m g sin(slope), dp/dt = -F
    gamma_dot_max: float  # lever-speed bound [rad/s] of the OCP
    propulsion: tuple[float, float]  # duration bounds [s] of phase 1
    recovery: tuple[float, float]  # duration bounds [s] of phase 2
    wheel_radius: float  # R_w [m]


def momentum_terms(params: Params, ema: EMASurface, slope_deg: float = 0.0,
                   points: int = GRID_POINTS) -> MomentumTerms:
    """M_xx, M_xg, Phi and F of the recovery equations (``exuchair.dynamics``) over the lever range."""
    lo, hi = lever_range(params, ema)
    gamma = np.linspace(lo, hi, points)
    phi_rad = math.radians(slope_deg)
    dyn = dynamics(params)
    q = np.vstack([gamma, np.zeros(points)])
    M, _, kg, kf = at_points(dyn.recovery_terms, q, np.zeros((2, points)), phi_rad)  # M: 2 x 2n, side by side
    m_xx, m_xg = M[1, 1::2], M[0, 1::2]
    if np.ptp(m_xx) > 1e-9 * m_xx[0]:
        raise ValueError("M_xx varies with the lever angle: the momentum bound does not apply")
    force = -float(kg[1, 0] + kf[1, 0])  # Q_x = -F, same for every gamma
    phi = np.concatenate([[0.0], np.cumsum(0.5 * (m_xg[1:] + m_xg[:-1]) * np.diff(gamma))])
    b = params.bounds
    return MomentumTerms(gamma, float(m_xx[0]), m_xg, phi, force, lever_speed_range(params, ema)[1],
                         b.durations(1), b.durations(2), params.chair.wheel_radius)


def _best_recovery(B: np.ndarray, A: np.ndarray, T1: np.ndarray, f: float, phase) -> np.ndarray:
    """max over T2 in ``phase`` of (B + A T2 - f T2^2) / (T1 + T2): endpoints and stationary points."""
    lo, hi = phase
    cands = [np.full_like(B, lo), np.full_like(B, hi)]
    if f != 0.0:  # roots of the derivative's numerator: f T2^2 + 2 f T1 T2 + (B - A T1) = 0
        disc = T1**2 - (B - A * T1) / f
        root = np.sqrt(np.where(disc >= 0, disc, 0.0))
        for t in (-T1 + root, -T1 - root):
            cands.append(np.where(disc >= 0, np.clip(t, lo, hi), lo))
    return np.max([(B + A * t - f * t * t) / (T1 + t) for t in cands], axis=0)


def mean_speed_bound(terms: MomentumTerms, gear: float) -> float:
    """Upper bound [m/s] on the mean speed of any periodic cycle with gear ratio ``gear`` (module doc)."""
    c = gear * terms.wheel_radius
    gdmax, (tmin, tmax), M = terms.gamma_dot_max, terms.propulsion, terms.m_xx
    g, n = terms.gamma, terms.gamma.size
    i0, i1 = np.triu_indices(n)  # gamma_0 = g[i0] <= gamma_1 = g[i1]
    dg = g[i1] - g[i0]
    T1 = np.maximum(tmin, dg / gdmax)  # the stroke at most at full lever speed
    ok = T1 <= tmax
    A = np.maximum(0.0, c + terms.m_xg[i1] / M) * gdmax  # p_1 / M_xx at most
    B = c * dg + (terms.phi[i1] - terms.phi[i0]) / M
    best = _best_recovery(B[ok], A[ok], T1[ok], terms.force / (2.0 * M), terms.recovery)
    return float(best.max()) if best.size else 0.0


def exceeds(terms: MomentumTerms, gear: float, speed: float, bound: float | None = None) -> str | None:
    """Why no cycle with ``gear`` reaches ``speed`` [m/s] (one line), if it exceeds the bound
    (``mean_speed_bound``, computed unless given) by more than MARGIN; else None."""
    bound = mean_speed_bound(terms, gear) if bound is None else bound
    if speed <= (1.0 + MARGIN) * bound:
        return None
    return (f"{speed:g} m/s exceeds {bound:.3f} m/s, the highest mean speed the chair's momentum "
            f"balance allows for i_r = {gear:g} with the lever at most {terms.gamma_dot_max:.3f} rad/s")


def identity_residual(gamma: np.ndarray, gamma_dot: np.ndarray, x_dot: np.ndarray, phase: np.ndarray,
                      t1: float, t2: float, speed: float, gear: float, terms: MomentumTerms) -> float:
    """Relative residual of the identity v t2 = ... (module doc) on a solved cycle (result arrays)."""
    rec = np.flatnonzero(phase == 2)
    k1, k2 = rec[0], rec[-1]
    g0, g1 = float(gamma[0]), float(gamma[k1])
    mxg = np.interp([g0, g1], terms.gamma, terms.m_xg)
    p1 = terms.m_xx * x_dot[k1] + mxg[1] * gamma_dot[k1]
    p2 = terms.m_xx * x_dot[k2] + mxg[0] * gamma_dot[k2]
    dphi = np.diff(np.interp([g0, g1], terms.gamma, terms.phi))[0]
    T2 = t2 - t1
    rhs = gear * terms.wheel_radius * (g1 - g0) + T2 * (p1 + p2) / (2 * terms.m_xx) + dphi / terms.m_xx
    return abs(speed * t2 - rhs) / (speed * t2)
