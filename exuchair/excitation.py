"""What drives the lever in a replay: activations from the excitations, and the EMA surface
evaluated fast enough for Exudyn's load user function.

``Activations`` integrates Eqs. 12-13 for the stored excitations u(t) of a result;
``FastSurface`` evaluates tau_ago_max, tau_ant_max (Eqs. 8-9) at one point in pure Python with
the numbers of EMASurface's CasADi spline. Together: tau = a_ago tau_ago + a_ant tau_ant
(Eqs. 10-11), called once per Newton iteration of every step.
"""

from __future__ import annotations

import math
from bisect import bisect_right

import numpy as np

from exuchair.ema import EMASurface
from exuchair.ema.cells import hermite_cells, not_a_knot_slopes
from exuchair.result import Result


class Activations:
    """a_ago(t), a_ant(t) [-] from Eqs. 12-13 driven by the result's excitations.

    The excitations are linear between the OCP's nodes (and may jump at t1 and at each cycle
    end), so the integration grid is the union of the replay's step times and all node times;
    each interval is split into ``substeps`` classical Runge-Kutta steps with one-sided values
    of u at its ends (local error ~ (dt / T_act)^5, below 1e-10 at h = 1e-3). Between substep
    points the activations are cubic Hermite interpolants with the exact slopes of Eqs. 12-13,
    so the load user function gets accurate values at any time, also on shortened steps.
    """

    def __init__(self, r: Result, t_end: float, step: float, substeps: int = 4):
        act = r.params.activation
        n = int(round(t_end / step))
        n_cyc = int(math.ceil(t_end / r.t2 - 1e-12))
        kinks = np.concatenate([_distinct(r.t) + k * r.t2 for k in range(n_cyc)])
        grid = _distinct(np.concatenate([np.arange(n + 1) * step, kinks[kinks < t_end]]))
        t0, t1 = grid[:-1], grid[1:]
        eps = 1e-11
        frac = np.arange(2 * substeps + 1) / (2 * substeps)  # stage times within each interval
        ts = t0[:, None] + frac[None, :] * (t1 - t0)[:, None]
        ts[:, 0] += eps  # right limit at the start, left limit at the end
        ts[:, -1] -= eps
        cyc = np.floor(0.5 * (t0 + t1) / r.t2)
        ua, un = r.u_at((ts - cyc[:, None] * r.t2).ravel())
        u = np.stack([ua.reshape(ts.shape), un.reshape(ts.shape)])  # (2, intervals, stages)
        k = u / act.t_act + (1.0 - u) / act.t_deact  # Eqs. 12-13: a' = k(t) (u - a)
        ts[:, 0] -= eps
        ts[:, -1] += eps
        # substep j of an interval spans its stages 2j, 2j+1, 2j+2; flattened in time order
        h = np.repeat((t1 - t0) / substeps, substeps)
        K, U = (np.stack([v[:, :, 2 * j:2 * j + 3] for j in range(substeps)], axis=2).reshape(2, -1, 3)
                for v in (k, u))
        alpha, beta = _rk4_affine(h, K, U)  # each step: y1 = alpha y0 + beta
        y0 = np.empty_like(alpha)
        for m, first in enumerate((r.a_ago[0], r.a_ant[0])):  # the recursion, in floats
            ym, y = [], float(first)
            for al, be in zip(alpha[m].tolist(), beta[m].tolist(), strict=True):
                ym.append(y)
                y = al * y + be
            y0[m] = ym
        y1 = alpha * y0 + beta
        d0, d1 = K[:, :, 0] * (U[:, :, 0] - y0), K[:, :, 2] * (U[:, :, 2] - y1)  # slopes at both ends
        T0 = ts[:, 0:2 * substeps:2].ravel()
        self.t0 = T0.tolist()
        # per substep: h, then y0, y1, d0, d1 of a_ago and of a_ant (one tuple read per call of ``at``)
        cols = (h, y0[0], y1[0], d0[0], d1[0], y0[1], y1[1], d0[1], d1[1])
        self._seg = list(zip(*(v.tolist() for v in cols), strict=True))
        self._arr = [T0, h, y0, y1, d0, d1]

    def evaluate(self, t) -> np.ndarray:
        """Activations at times t [s], shape (2, n)."""
        T0, H, Y0, Y1, D0, D1 = self._arr
        t = np.atleast_1d(np.asarray(t, float))
        i = np.clip(np.searchsorted(T0, t, side="right") - 1, 0, T0.size - 1)
        s = (t - T0[i]) / H[i]
        return hermite01(s, H[i], Y0[:, i], Y1[:, i], D0[:, i], D1[:, i])

    def at(self, t: float) -> tuple[float, float]:
        """Activations at one time t [s] (scalar, for the load user function)."""
        i = min(max(bisect_right(self.t0, t) - 1, 0), len(self.t0) - 1)
        h, y0, y1, d0, d1, z0, z1, e0, e1 = self._seg[i]
        s = (t - self.t0[i]) / h
        b0, b1, b2, b3 = hermite_basis(s, h)  # once for both activations
        return b0 * y0 + b1 * d0 + b2 * y1 + b3 * d1, b0 * z0 + b1 * e0 + b2 * z1 + b3 * e1


def _distinct(x: np.ndarray) -> np.ndarray:
    """The distinct values of x in ascending order, as np.unique, which imports numpy.ma
    (about 12 ms of a replay's start)."""
    x = np.sort(x)
    return x[np.concatenate([[True], x[1:] != x[:-1]])]


def hermite_basis(s, h):
    """The weights of y0, d0, y1, d1 in cubic Hermite interpolation at s in [0, 1] of an interval
    of length h (floats or arrays)."""
    s2 = s * s
    s3 = s2 * s
    return 2 * s3 - 3 * s2 + 1, (s3 - 2 * s2 + s) * h, -2 * s3 + 3 * s2, (s3 - s2) * h


def hermite01(s, h, y0, y1, d0, d1):
    """Cubic Hermite interpolation at s in [0, 1] of an interval of length h (floats or arrays)."""
    b0, b1, b2, b3 = hermite_basis(s, h)
    return b0 * y0 + b1 * d0 + b2 * y1 + b3 * d1


def _rk4_affine(h: np.ndarray, K: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One classical Runge-Kutta step of the linear y' = k(t) (u(t) - y) is affine in its start:
    y1 = alpha y0 + beta. Stage values of k and u at t, t + h/2, t + h in K[..., 0:3], U[..., 0:3]."""
    k0, k1, k2, u0, u1, u2 = K[..., 0], K[..., 1], K[..., 2], U[..., 0], U[..., 1], U[..., 2]
    c1, d1 = k0 * u0, -k0  # the stage slopes s = c + d y0
    c2, d2 = k1 * (u1 - 0.5 * h * c1), -k1 * (1.0 + 0.5 * h * d1)
    c3, d3 = k1 * (u1 - 0.5 * h * c2), -k1 * (1.0 + 0.5 * h * d2)
    c4, d4 = k2 * (u2 - h * c3), -k2 * (1.0 + h * d3)
    return 1.0 + h * (d1 + 2.0 * d2 + 2.0 * d3 + d4) / 6.0, h * (c1 + 2.0 * c2 + 2.0 * c3 + c4) / 6.0


class FastSurface:
    """Pure-Python scalar evaluation of an EMASurface for the load user function.

    CasADi's ``bspline`` interpolant of gridded data is the tensor-product not-a-knot cubic
    spline, which is unique; here it is built from its nodal slopes (``not_a_knot_slopes`` along
    each axis, agreement with CasADi ~1e-9 N m, see tests), stored as one bicubic polynomial per
    grid cell (``exuchair.ema.cells.hermite_cells``, as the OCP's compiled derivatives store it)
    and evaluated by Horner's rule with the same clamping to the grid as ``EMASurface.casadi``:
    ~2 us a call instead of ~12 us for the CasADi function, and no scipy to import.
    """

    def __init__(self, ema: EMASurface):
        g, gd = ema.gamma, ema.gamma_dot
        self.g, self.gd = g.tolist(), gd.tolist()
        self.ig, self.igd = (1.0 / np.diff(g)).tolist(), (1.0 / np.diff(gd)).tolist()
        Dg, Dgd = not_a_knot_slopes(g), not_a_knot_slopes(gd)
        # per cell (i, j): for p = 3, 2, 1, 0 the coefficients of s^p t^q, q = 0..3, of tau_ago,
        # then of tau_ant (from the cell's lower corner; Horner's order in s)
        A = np.concatenate([hermite_cells(g, gd, tab, Dg @ tab, tab @ Dgd.T, Dg @ tab @ Dgd.T)
                            for tab in (ema.tau_ago, ema.tau_ant)], axis=1)  # (p, 8, i, j)
        self.cells = np.moveaxis(A[::-1], (0, 1), (2, 3)).tolist()

    def __call__(self, gamma: float, gamma_dot: float) -> tuple[float, float]:
        """(tau_ago_max, tau_ant_max) [N m] at one point."""
        g, gd = self.g, self.gd
        x = min(max(gamma, g[0]), g[-1])
        y = min(max(gamma_dot, gd[0]), gd[-1])
        i = min(bisect_right(g, x) - 1, len(g) - 2)
        j = min(bisect_right(gd, y) - 1, len(gd) - 2)
        s, t = (x - g[i]) * self.ig[i], (y - gd[j]) * self.igd[j]
        ago = ant = 0.0
        for c0, c1, c2, c3, e0, e1, e2, e3 in self.cells[i][j]:
            ago = ago * s + (c0 + t * (c1 + t * (c2 + t * c3)))
            ant = ant * s + (e0 + t * (e1 + t * (e2 + t * e3)))
        return ago, ant
