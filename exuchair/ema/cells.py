"""The EMA surface's spline as one bicubic polynomial per grid cell, for cheap exact derivatives.

The surface's cubic B-spline (``EMASurface.casadi``) is a bicubic polynomial on every cell of its
(gamma, gamma_dot) grid. On a cell [g0, g0 + dg] x [d0, d0 + dd], with s = (gamma - g0) / dg and
t = (gamma_dot - d0) / dd in [0, 1], it is P(s, t) = sum_ij A_ij s^i t^j, and A follows from the
value, the two first derivatives and the cross derivative at the four corners (bicubic Hermite
interpolation, exact for a bicubic; all four are continuous across cells for a C2 spline):
A = M F M^T with the 1-D Hermite matrix M (``hermite_cells``). ``EMACells`` takes the corner data
from CasADi's spline itself, so the OCP's cells equal it to round-off; the replay's pure-Python
``exuchair.excitation.FastSurface`` takes them from the not-a-knot spline's nodal slopes
(``not_a_knot_slopes``), without CasADi, to about 1e-9 N m.

Evaluated this way a point costs a few dozen multiplications and its derivatives follow by
CasADi's AD of the polynomial, where CasADi's own B-spline evaluates a de Boor recursion for the
value and for every derivative apart (callgrind's per-function counts: about 48 000 of the 63 000
instructions of a propulsion point's Hessian block). The OCP's compiled
derivatives (``ocp.derivatives``) take each point's cell coefficients as an input: ``lookup``
picks them (a table read, never differentiated: they are constant on a cell) and ``torque_max``
evaluates the polynomial. Inputs are clamped to the grid as in ``EMASurface.casadi``, by bounds
the coefficients carry: the code of ``torque_max`` is the same for every surface.

CasADi is imported inside the methods that build with it, so that a replay (numpy cells,
``hermite_cells``) never loads it (0.03 s of its start-up).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import casadi as ca

# 1-D cubic Hermite: coefficients of p(s) = sum_i a_i s^i from [p(0), p(1), p'(0), p'(1)]
HERMITE = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0],
                    [-3.0, 3.0, -2.0, -1.0], [2.0, -2.0, 1.0, 1.0]])
# a cell's coefficient column: g0, d0, 1/dg, 1/dd, the grid's range (gamma from, to, gamma_dot from,
# to: the clamp, read from the column so that code evaluating it is the same for every surface),
# then A of tau_ago and of tau_ant (row-major)
ORIGIN = 8
CELL_SIZE = ORIGIN + 2 * 16


@dataclass(frozen=True, eq=False)
class EMACells:
    """Per-cell bicubic coefficients of a surface's two torques (module doc)."""

    gamma: np.ndarray  # grid [rad]
    gamma_dot: np.ndarray  # grid [rad/s]
    table: np.ndarray  # (CELL_SIZE, cells): column i + (gamma.size - 1) * j is cell (i, j)

    @staticmethod
    def of_spline(spline: ca.Function, gamma: np.ndarray, gamma_dot: np.ndarray) -> EMACells:
        """The cells of ``spline`` [gamma, gamma_dot] -> [2 torques] [N m] on the given grid."""
        import casadi as ca  # here, not at the top: module doc

        x = ca.SX.sym("x", 2)
        y = spline(x)
        jac = ca.jacobian(y, x)
        corners = ca.Function("corners", [x], [y, jac[:, 0], jac[:, 1], ca.jacobian(jac[:, 0], x)[:, 1]])
        G, D = np.meshgrid(gamma, gamma_dot, indexing="ij")
        ng, nd = G.shape[0] - 1, G.shape[1] - 1  # cells along each axis
        f, fg, fd, fgd = (np.asarray(v).reshape(2, ng + 1, nd + 1, order="F")
                          for v in corners(np.vstack([G.ravel(order="F"), D.ravel(order="F")])))
        dg, dd = np.diff(gamma)[:, None], np.diff(gamma_dot)[None, :]
        origin = (gamma[:-1, None], gamma_dot[None, :-1], 1 / dg, 1 / dd,
                  gamma[0], gamma[-1], gamma_dot[0], gamma_dot[-1])
        columns = [np.broadcast_to(v, (ng, nd)) for v in origin]
        for k in range(2):
            A = hermite_cells(gamma, gamma_dot, f[k], fg[k], fd[k], fgd[k])
            columns += list(A.reshape(16, ng, nd))  # row 4 i + j: the coefficient of s^i t^j
        table = np.stack([c.ravel(order="F") for c in columns])  # cell (i, j) -> column i + ng j
        return EMACells(np.asarray(gamma, float), np.asarray(gamma_dot, float), table)

    @cached_property
    def _column(self) -> ca.Function:
        """[i + 1/2, j + 1/2] -> the column of cell (i, j): a degree-0 B-spline on the cell
        indices, which reads the table in place (an MX constant is copied at every call). It is
        evaluated only at cell centres: CasADi's degree-0 B-spline aborts on a knot."""
        import casadi as ca

        knots = [list(range(self.gamma.size)), list(range(self.gamma_dot.size))]  # cell k: [k, k + 1]
        return ca.Function.bspline("ema_cell", knots, self.table.ravel(order="F").tolist(), [0, 0],
                                   CELL_SIZE, {})

    def lookup(self, gamma: ca.MX, gamma_dot: ca.MX) -> ca.MX:
        """Coefficient columns (CELL_SIZE x n) of the cells holding n points (1 x n rows each),
        a point outside the grid taking its nearest edge cell."""
        import casadi as ca

        i = ca.low(ca.DM(self.gamma), gamma)  # cell indices, clamped to the grid's cells
        j = ca.low(ca.DM(self.gamma_dot), gamma_dot)
        return self._column.map(gamma.numel())(ca.vertcat(i, j) + 0.5)

    @staticmethod
    def torque_max(c, gamma, gamma_dot):
        """(tau_ago_max, tau_ant_max) [N m] at (gamma [rad], gamma_dot [rad/s]) from the point's cell
        coefficients ``c`` (a CELL_SIZE column, ``lookup``); SX or MX."""
        import casadi as ca

        g = ca.fmin(ca.fmax(gamma, c[4]), c[5])
        gd = ca.fmin(ca.fmax(gamma_dot, c[6]), c[7])
        s, t = (g - c[0]) * c[2], (gd - c[1]) * c[3]
        out = []
        for k in range(2):
            a = c[ORIGIN + 16 * k:ORIGIN + 16 * (k + 1)]
            rows = [((a[4 * i + 3] * t + a[4 * i + 2]) * t + a[4 * i + 1]) * t + a[4 * i] for i in range(4)]
            out.append(((rows[3] * s + rows[2]) * s + rows[1]) * s + rows[0])  # Horner in t, then s
        return out[0], out[1]


def hermite_cells(gamma: np.ndarray, gamma_dot: np.ndarray, f: np.ndarray, fg: np.ndarray,
                  fd: np.ndarray, fgd: np.ndarray) -> np.ndarray:
    """Coefficients A[i, j, cell_g, cell_gd] of s^i t^j (s, t in [0, 1] from each cell's lower
    corner) of the bicubic Hermite interpolant of nodal values f and slopes fg = df/dgamma,
    fd = df/dgamma_dot, fgd = d2f/dgamma dgamma_dot, each (gamma.size, gamma_dot.size)."""
    ng, nd = gamma.size - 1, gamma_dot.size - 1
    dg, dd = np.diff(gamma)[:, None], np.diff(gamma_dot)[None, :]
    # F[m, n] per cell: m = value at s = 0, 1, then d/ds at 0, 1 (scaled to the cell); n in t
    F = np.empty((4, 4, ng, nd))
    for a in (0, 1):
        for b in (0, 1):
            corner = (slice(a, ng + a), slice(b, nd + b))
            F[a, b], F[2 + a, b] = f[corner], fg[corner] * dg
            F[a, 2 + b], F[2 + a, 2 + b] = fd[corner] * dd, fgd[corner] * dg * dd
    return np.einsum("im,mnab,jn->ijab", HERMITE, F, HERMITE)  # A = M F M^T


def not_a_knot_slopes(x: np.ndarray) -> np.ndarray:
    """Matrix D with D @ y = the nodal slopes of the not-a-knot cubic spline through (x, y)."""
    n = x.size
    h = np.diff(x)
    A, R = np.zeros((n, n)), np.zeros((n, n))
    for i in range(1, n - 1):  # continuity of the second derivative at interior nodes
        A[i, i - 1:i + 2] = [h[i], 2.0 * (h[i - 1] + h[i]), h[i - 1]]
        R[i, i - 1:i + 2] = 3.0 * np.array([-h[i] / h[i - 1], h[i] / h[i - 1] - h[i - 1] / h[i],
                                            h[i - 1] / h[i]])
    # not-a-knot: the third derivative is continuous at the second and the last-but-one node
    s0, s1 = h[0] + h[1], h[-1] + h[-2]
    A[0, :2] = [h[1], s0]
    R[0, :3] = np.array([-(h[0] + 2 * s0) * h[1] / h[0], (h[0] + 2 * s0) * h[1] / h[0] - h[0] ** 2 / h[1],
                         h[0] ** 2 / h[1]]) / s0
    A[-1, -2:] = [s1, h[-2]]
    R[-1, -3:] = np.array([-h[-1] ** 2 / h[-2], h[-1] ** 2 / h[-2] - (2 * s1 + h[-1]) * h[-2] / h[-1],
                           (2 * s1 + h[-1]) * h[-2] / h[-1]]) / s1
    return np.linalg.solve(A, R)
