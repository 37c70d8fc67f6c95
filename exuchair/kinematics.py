"""Four-bar kinematics of the closed chain shoulder - elbow - hand - lever pivot.

Frame: chair-fixed, x forward, y up, origin at the shoulder. The lever angle gamma is measured
from the upward vertical, clockwise positive (tilting forward): hand = pivot + L (sin g, cos g).
The shoulder angle alpha is the flexion of the upper arm from the downward vertical (trunk
axis), the elbow angle beta the flexion of the forearm relative to the upper arm, both
positive counter-clockwise; the elbow always flexes (beta >= 0), which picks the human
assembly of the two possible ones.

The chain is written once (``chain_angles``, ``chain_points``) over a namespace of sin, cos,
acos and atan2: CasADi's for the symbolic functions that the OCP and the numpy interface
evaluate (so the optimizer and the simulator see the same numbers), Python's ``math`` for one
point (``FourBar.at``, a replay's initial state, whose derivatives come from the closure's 2x2
velocity equations and agree with CasADi's to round-off, tested). CasADi is imported on first
use: a replay never loads it (0.03 s of its start-up).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache
from types import ModuleType
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from exuchair.params import Params
from exuchair.pointwise import at_points

if TYPE_CHECKING:
    import casadi

BISECTIONS = 60  # at most, refining an end of the feasible interval (to 1e-12 rad)
LOOKAHEAD = 8  # halvings decided by one vectorized test of their 2^8 - 1 possible midpoints


class KinematicsError(ValueError):
    """The four-bar chain cannot close, or closes nowhere within the joint limits."""


@dataclass(frozen=True)
class Geometry:
    """The four-bar's link data [m]: shoulder at the origin, pivot position, lever arm L,
    upper-arm and forearm (to grip) lengths, and the CoM distances from each link's
    proximal joint (shoulder, elbow, pivot); floats, or CasADi symbols in the parametric
    dynamics (``exuchair.dynamics.Mechanics``)."""

    pivot: tuple[float, float]
    hand: float
    upper_arm: float
    forearm: float
    upper_arm_com: float
    forearm_com: float
    lever_com: float

    @staticmethod
    def of(p: Params) -> Geometry:
        """Geometry of parameter set ``p``."""
        c, lv, u = p.chair, p.lever, p.user
        pivot = (c.axle_x + lv.pivot_x, c.axle_y + lv.pivot_y)
        return Geometry(pivot, lv.hand, u.upper_arm.length, u.forearm.length,
                        u.upper_arm.com, u.forearm.com, lv.com)


def chain_angles(g: Geometry, gamma, ca: ModuleType | None = None):
    """alpha, beta [rad] and cos(beta) closing the chain at lever angle gamma, in the functions
    of ``ca``: CasADi (default; symbols or numbers) or ``math`` (floats)."""
    if ca is None:
        import casadi as ca  # here, not at the top: module doc
    px, py = g.pivot
    hx = px + g.hand * ca.sin(gamma)
    hy = py + g.hand * ca.cos(gamma)
    lu, lf = g.upper_arm, g.forearm
    cos_beta = (hx**2 + hy**2 - lu**2 - lf**2) / (2.0 * lu * lf)  # law of cosines
    beta = ca.acos(cos_beta)
    delta = ca.atan2(lf * ca.sin(beta), lu + lf * ca.cos(beta))  # arm to shoulder-hand line
    alpha = ca.atan2(hx, -hy) - delta
    return alpha, beta, cos_beta


def chain_points(g: Geometry, gamma, alpha, beta, ca: ModuleType | None = None) -> dict[str, tuple]:
    """Joint and CoM positions [m] in the chair frame from lever, shoulder and elbow angles (in
    the functions of ``ca``, as ``chain_angles``).

    ``hand`` is reached through the arm, ``hand_lever`` along the lever; they coincide
    wherever alpha, beta close the chain.
    """
    if ca is None:
        import casadi as ca
    px, py = g.pivot
    arm = (ca.sin(alpha), -ca.cos(alpha))  # unit vectors of upper arm, forearm, lever
    fore = (ca.sin(alpha + beta), -ca.cos(alpha + beta))
    lev = (ca.sin(gamma), ca.cos(gamma))
    elbow = (g.upper_arm * arm[0], g.upper_arm * arm[1])
    return {
        "shoulder": (0.0, 0.0),
        "elbow": elbow,
        "hand": (elbow[0] + g.forearm * fore[0], elbow[1] + g.forearm * fore[1]),
        "hand_lever": (px + g.hand * lev[0], py + g.hand * lev[1]),
        "pivot": (px, py),
        "com_upper_arm": (g.upper_arm_com * arm[0], g.upper_arm_com * arm[1]),
        "com_forearm": (elbow[0] + g.forearm_com * fore[0], elbow[1] + g.forearm_com * fore[1]),
        "com_lever": (px + g.lever_com * lev[0], py + g.lever_com * lev[1]),
    }


class _ChainFunctions(NamedTuple):
    """The chain's CasADi functions of gamma (``FourBar``, built on first use)."""

    angles: casadi.Function  # alpha, beta and their first and second derivatives
    cos_beta: casadi.Function  # |cos beta| <= 1 where the chain closes
    limits: casadi.Function  # cos beta, alpha, beta: what Eq. 23's test reads
    points: casadi.Function  # the joint and CoM positions, in the order of point_names
    point_names: list[str]  # chain_points' keys, sorted


class FourBar:
    """Kinematics of one parameter set: angles, derivatives, points, limits (the CasADi
    functions built once, on first use)."""

    def __init__(self, p: Params):
        self.params = p
        self.geometry = Geometry.of(p)
        self._intervals: dict[int, tuple[float, float]] = {}  # feasible_interval by sample count

    @cached_property
    def _fn(self) -> _ChainFunctions:
        import casadi as ca

        g = self.geometry
        gamma = ca.SX.sym("gamma")
        alpha, beta, cos_beta = chain_angles(g, gamma, ca)
        da, db = ca.jacobian(alpha, gamma), ca.jacobian(beta, gamma)
        dda, ddb = ca.jacobian(da, gamma), ca.jacobian(db, gamma)
        pts = chain_points(g, gamma, alpha, beta, ca)
        names = sorted(pts)
        return _ChainFunctions(
            ca.Function("fourbar_angles", [gamma], [alpha, beta, da, db, dda, ddb], ["gamma"],
                        ["alpha", "beta", "dalpha", "dbeta", "ddalpha", "ddbeta"]),
            ca.Function("fourbar_cos_beta", [gamma], [cos_beta]),
            ca.Function("fourbar_limits", [gamma], [cos_beta, alpha, beta]),
            ca.Function("fourbar_points", [gamma], [ca.vertcat(*pts[k]) for k in names]), names)

    # ---- one point, Python floats (no CasADi)
    def at(self, gamma: float) -> tuple[float, float, float, float]:
        """alpha, beta [rad] and dalpha/dgamma, dbeta/dgamma [-] at one lever angle: the chain in
        Python's math, the derivatives from the hand's velocity along both paths (lever, arm)."""
        g = self.geometry
        try:
            alpha, beta, _ = chain_angles(g, gamma, math)
        except ValueError:  # math.acos: the hand is out of the arm's reach
            raise self._open_chain(gamma) from None
        lu, lf, fa = g.upper_arm, g.forearm, alpha + beta
        # lu (cos a, sin a) a' + lf (cos fa, sin fa) fa' = L (cos g, -sin g); determinant lu lf sin b
        sb = math.sin(beta)
        da = g.hand * math.sin(fa + gamma) / (lu * sb)
        dfa = -g.hand * math.sin(alpha + gamma) / (lf * sb)
        return alpha, beta, da, dfa - da

    # ---- symbolic interface (for dynamics and the OCP)
    def symbolic(self, gamma):
        """(alpha, beta, dalpha/dgamma, dbeta/dgamma) as CasADi expressions of ``gamma``."""
        out = self._fn.angles(gamma)
        return out[0], out[1], out[2], out[3]

    # ---- numpy interface
    def angles(self, gamma) -> dict[str, np.ndarray]:
        """alpha, beta [rad] and their first and second derivatives w.r.t. gamma."""
        gamma = np.atleast_1d(np.asarray(gamma, dtype=float))
        keys = self._fn.angles.name_out()
        if gamma.size == 0:  # CasADi would read an empty input as gamma = 0
            return {k: np.empty(0) for k in keys}
        self.check_closes(gamma)
        out = at_points(self._fn.angles, gamma)
        return {k: v.ravel() for k, v in zip(keys, out, strict=True)}

    def points(self, gamma) -> dict[str, np.ndarray]:
        """Joint positions [m], each of shape (n, 2), chair frame."""
        gamma = np.atleast_1d(np.asarray(gamma, dtype=float))
        if gamma.size == 0:
            return {k: np.empty((0, 2)) for k in self._fn.point_names}
        self.check_closes(gamma)
        out = at_points(self._fn.points, gamma)
        return {k: v.T for k, v in zip(self._fn.point_names, out, strict=True)}

    def closes(self, gamma) -> np.ndarray:
        """True where the shoulder-hand distance is reachable by the arm."""
        gamma = np.atleast_1d(np.asarray(gamma, dtype=float))
        if gamma.size == 0:
            return np.zeros(0, dtype=bool)
        c = at_points(self._fn.cos_beta, gamma)[0].ravel()
        return np.abs(c) <= 1.0

    def check_closes(self, gamma) -> None:
        """Raise KinematicsError if the chain cannot close at some gamma."""
        gamma = np.atleast_1d(gamma)
        bad = ~self.closes(gamma)
        if bad.any():
            raise self._open_chain(float(gamma[bad][0]))

    def _open_chain(self, gamma: float) -> KinematicsError:
        return KinematicsError(f"four-bar cannot close at gamma = {math.degrees(gamma):.2f} deg "
                               f"(hand out of the arm's reach for L = {self.geometry.hand} m)")

    def within_limits(self, gamma) -> np.ndarray:
        """True where the chain closes and shoulder and elbow respect Eq. 23."""
        gamma = np.atleast_1d(np.asarray(gamma, dtype=float))
        if gamma.size == 0:
            return np.zeros(0, dtype=bool)
        cos_beta, alpha, beta = (v.ravel() for v in at_points(self._fn.limits, gamma))  # NaN where open
        (a0, a1), (b0, b1) = self.params.bounds.alpha_range, self.params.bounds.beta_range
        with np.errstate(invalid="ignore"):
            return (np.abs(cos_beta) <= 1.0) & (alpha >= a0) & (alpha <= a1) & (beta >= b0) & (beta <= b1)

    def feasible_interval(self, samples: int = 2001) -> tuple[float, float]:
        """The widest contiguous gamma interval [rad] in which the chain closes within the
        joint limits (Eq. 23); endpoints refined by bisection to 1e-12 rad (computed once)."""
        if samples not in self._intervals:
            self._intervals[samples] = _feasible_interval(self, samples)
        return self._intervals[samples]


def _refine(fb: FourBar, inside: float, outside: float) -> float:
    """Bisection of [inside, outside] to 1e-12 rad (at most BISECTIONS halvings), the midpoints
    of the next LOOKAHEAD halvings tested in one call: every midpoint either outcome can lead
    to, so the walk takes exactly the steps, and returns exactly the point, of plain bisection
    (64 calls of ``within_limits`` become 8; 0.9 of its 1.4 ms a call is CasADi's call)."""
    done = 0
    while done < BISECTIONS:
        pairs, mids = [(inside, outside)], []
        for _ in range(LOOKAHEAD):  # the tree of reachable intervals, level by level
            level = []
            for a, b in pairs:
                m = 0.5 * (a + b)
                mids.append(m)
                level += [(m, b), (a, m)]  # m inside, m outside
            pairs = level
        ok = fb.within_limits(np.array(mids))
        node = 0  # index of the current interval's midpoint in the tree (heap order)
        for _ in range(LOOKAHEAD):
            mid = mids[node]
            if ok[node]:
                inside, node = mid, 2 * node + 1
            else:
                outside, node = mid, 2 * node + 2
            done += 1
            if abs(outside - inside) < 1e-12 or done == BISECTIONS:
                return inside
    return inside


def _feasible_interval(fb: FourBar, samples: int) -> tuple[float, float]:
    grid = np.linspace(-np.pi, np.pi, samples)
    ok = fb.within_limits(grid)
    if not ok.any():
        raise KinematicsError(
            f"four-bar closes nowhere within the joint limits (pivot {fb.geometry.pivot} m, "
            f"L = {fb.geometry.hand} m)")
    # widest run of True
    best, start, runs = None, None, []
    for i, flag in enumerate(np.append(ok, False)):
        if flag and start is None:
            start = i
        elif not flag and start is not None:
            runs.append((start, i - 1))
            start = None
    best = max(runs, key=lambda r: r[1] - r[0])
    lo_i, hi_i = best
    lo = grid[lo_i] if lo_i == 0 else _refine(fb, grid[lo_i], grid[lo_i - 1])
    hi = grid[hi_i] if hi_i == samples - 1 else _refine(fb, grid[hi_i], grid[hi_i + 1])
    return float(lo), float(hi)


@lru_cache(maxsize=64)
def fourbar(p: Params) -> FourBar:
    """Cached FourBar of a parameter set (Params is frozen, hence hashable)."""
    return FourBar(p)
