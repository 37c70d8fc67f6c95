"""Direct-collocation schemes for one phase: dynamics defects and effort quadrature.

States X (nx, N) and controls U (nu, N) live on N equidistant nodes of a phase of duration T;
controls are piecewise linear between nodes in every scheme, so a replay that interpolates them
linearly sees exactly the controls the optimizer saw.

- ``hermite-simpson`` (separated: midpoint states x_m are decision variables; midpoint control
  = mean of the neighbours): defects x_{k+1} - x_k - h/6 (f_k + 4 f_m + f_{k+1}) and
  x_m - (x_k + x_{k+1})/2 - h/8 (f_k - f_{k+1}). Separating keeps every dynamics evaluation a
  function of one point's variables, so the Lagrangian Hessian stays block-diagonal and cheap.
- ``trapezoidal``: defect x_{k+1} - x_k - h/2 (f_k + f_{k+1}).
"""

from __future__ import annotations

import casadi as ca

SCHEMES = ("hermite-simpson", "trapezoidal")


def midpoints(scheme: str) -> bool:
    """Whether a scheme carries midpoint states as decision variables."""
    return scheme == "hermite-simpson"


def defects(f: ca.Function, X, U, T, args: list, scheme: str, Xm=None):
    """Collocation defects of xdot = f(x, u, *args) over a phase of duration T.

    ``Xm`` (nx, N-1) are the midpoint states of Hermite-Simpson (unused by trapezoidal).
    """
    n = X.shape[1]
    h = T / (n - 1)
    F = _columns(f, X, U, args)
    Xk, Xk1, Fk, Fk1 = X[:, :-1], X[:, 1:], F[:, :-1], F[:, 1:]
    if scheme == "trapezoidal":
        return Xk1 - Xk - h / 2 * (Fk + Fk1)
    if scheme == "hermite-simpson":
        Um = (U[:, :-1] + U[:, 1:]) / 2
        Fm = _columns(f, Xm, Um, args)
        return ca.vertcat(Xk1 - Xk - h / 6 * (Fk + 4 * Fm + Fk1),
                          Xm - (Xk + Xk1) / 2 - h / 8 * (Fk - Fk1))
    raise ValueError(f"unknown collocation scheme {scheme!r}; choose one of {', '.join(SCHEMES)}")


def _columns(f: ca.Function, X, U, args: list):
    """f evaluated node by node; with SX inputs the calls are inlined (faster derivatives than map)."""
    return ca.horzcat(*[f(X[:, k], U[:, k], *args) for k in range(X.shape[1])])


def effort(U, T):
    """Exact integral of sum(u^2) over the phase [s] for piecewise-linear controls (Eq. 14)."""
    n = U.shape[1]
    h = T / (n - 1)
    a, b = U[:, :-1], U[:, 1:]
    return h / 3 * ca.sum1(ca.sum2(a * a + a * b + b * b))
