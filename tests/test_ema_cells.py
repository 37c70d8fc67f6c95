"""The EMA spline as per-cell bicubics (exuchair.ema.cells): the same surface and derivatives."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from exuchair.ema import EMASurface, shipped_surface
from exuchair.ema.cells import CELL_SIZE, EMACells, not_a_knot_slopes


def _looked_up(surface: EMASurface, gamma: np.ndarray, gamma_dot: np.ndarray) -> np.ndarray:
    """The cell coefficient columns ``EMACells.lookup`` gives for the points (CELL_SIZE x n)."""
    G, D = ca.MX.sym("g", 1, gamma.size), ca.MX.sym("d", 1, gamma.size)
    return np.asarray(ca.Function("look", [G, D], [surface.cells.lookup(G, D)])(gamma[None], gamma_dot[None]))


def _cell_and_spline(surface: EMASurface, gamma: np.ndarray, gamma_dot: np.ndarray):
    """At each point: (value, gradient, Hessians) of both torques from the cells and from the
    surface's own CasADi function, stacked per point."""
    n = gamma.size
    c = _looked_up(surface, gamma, gamma_dot)
    x, cs = ca.SX.sym("x", 2), ca.SX.sym("c", CELL_SIZE)

    def derivatives(ago, ant):
        y = ca.vertcat(ago, ant)
        return [y, ca.jacobian(y, x), ca.hessian(ago, x)[0], ca.hessian(ant, x)[0]]

    mine = ca.Function("mine", [x, cs], derivatives(*surface.cells.torque_max(cs, x[0], x[1])))
    ref = ca.Function("ref", [x], derivatives(*surface.casadi(x[0], x[1])))
    out = []
    for k in range(n):
        a, b = mine([gamma[k], gamma_dot[k]], c[:, k]), ref([gamma[k], gamma_dot[k]])
        out.append([(np.asarray(u), np.asarray(v)) for u, v in zip(a, b, strict=True)])
    return out, c


def _points(surface: EMASurface, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Random points over and just outside the grid, and grid nodes (cell corners)."""
    g = rng.uniform(surface.gamma[0] - 0.05, surface.gamma[-1] + 0.05, n)
    gd = rng.uniform(surface.gamma_dot[0] - 0.2, surface.gamma_dot[-1] + 0.2, n)
    g[: n // 5], gd[: n // 5] = rng.choice(surface.gamma, n // 5), rng.choice(surface.gamma_dot, n // 5)
    return g, gd


@pytest.mark.parametrize("config", ["B2", "C3"])
def test_cells_are_the_shipped_spline_with_its_derivatives(config):
    """Value, gradient and Hessian of both torques agree with CasADi's B-spline: to round-off
    (value 1e-13, gradient 1e-10, Hessian 1e-8 of the largest entry; measured 2.6e-15, 1.6e-12,
    7.8e-10 on B2), at cell corners, inside cells and outside the grid (clamped)."""
    s = shipped_surface(config)
    pairs, _ = _cell_and_spline(s, *_points(s, 300, np.random.default_rng(3)))
    for tol, k in ((1e-13, 0), (1e-10, 1), (1e-8, 2), (1e-8, 3)):
        worst = max(np.abs(m - r).max() / max(1.0, np.abs(r).max()) for m, r in (p[k] for p in pairs))
        assert worst <= tol, (k, worst)


def test_cells_reproduce_a_bicubic_surface_exactly():
    """A surface that is one bicubic polynomial on a non-uniform grid: its not-a-knot spline is
    the polynomial itself, so the cells must give the polynomial's own value and derivatives
    (an independent derivation: the analytic formula against spline + Hermite conversion)."""
    rng = np.random.default_rng(11)

    def jittered(lo, hi, n):  # a non-uniform grid: interior points moved by up to 30 % of a step
        x = np.linspace(lo, hi, n)
        x[1:-1] += rng.uniform(-0.3, 0.3, n - 2) * (x[1] - x[0])
        return x

    g, gd = jittered(-0.6, 1.2, 16), jittered(-5.0, 5.0, 20)
    a = rng.uniform(-1.0, 1.0, (4, 4)) / (1.2 ** np.arange(4)[:, None] * 5.0 ** np.arange(4)[None, :])

    def poly(x, y, dx=0, dy=0):
        """d^dx/dgamma^dx d^dy/dgamma_dot^dy of sum a_ij x^i y^j."""
        out = 0.0
        for i in range(dx, 4):
            for j in range(dy, 4):
                fi = np.prod(range(i - dx + 1, i + 1)) if dx else 1
                fj = np.prod(range(j - dy + 1, j + 1)) if dy else 1
                out = out + a[i, j] * fi * fj * x ** (i - dx) * y ** (j - dy)
        return out

    G, D = np.meshgrid(g, gd, indexing="ij")
    shift = 1.0 - poly(G, D).min()  # keep tau_ago >= 0 as the format requires
    scale = np.abs(poly(G, D) + shift).max()
    s = EMASurface(g, gd, poly(G, D) + shift, -np.full(G.shape, 3.0))
    x = rng.uniform(g[0], g[-1], 200)
    y = rng.uniform(gd[0], gd[-1], 200)
    pairs, c = _cell_and_spline(s, x, y)
    for k, p in enumerate(pairs):
        value, jac, hess = p[0][0][0, 0], p[1][0][0], p[2][0]
        assert abs(value - poly(x[k], y[k]) - shift) <= 1e-12 * scale
        np.testing.assert_allclose(jac, [poly(x[k], y[k], 1, 0), poly(x[k], y[k], 0, 1)], rtol=0,
                                   atol=1e-10 * scale)
        np.testing.assert_allclose(hess, [[poly(x[k], y[k], 2, 0), poly(x[k], y[k], 1, 1)],
                                          [poly(x[k], y[k], 1, 1), poly(x[k], y[k], 0, 2)]], rtol=0,
                                   atol=1e-8 * scale)
    # each point's coefficients are those of the cell that holds it
    assert np.all((c[0] <= x) & (x <= c[0] + 1 / c[2] + 1e-15))
    assert np.all((c[1] <= y) & (y <= c[1] + 1 / c[3] + 1e-15))


def test_lookup_clamps_to_the_edge_cells():
    s = shipped_surface("B2")
    x = np.array([s.gamma[0] - 1.0, s.gamma[0], s.gamma[-1], s.gamma[-1] + 1.0])
    y = np.array([s.gamma_dot[-1] + 3.0, s.gamma_dot[0], s.gamma_dot[-1], s.gamma_dot[0] - 3.0])
    c = _looked_up(s, x, y)
    np.testing.assert_array_equal(c[0], [s.gamma[0], s.gamma[0], s.gamma[-2], s.gamma[-2]])
    np.testing.assert_array_equal(c[1], [s.gamma_dot[-2], s.gamma_dot[0], s.gamma_dot[-2], s.gamma_dot[0]])
    assert isinstance(s.cells, EMACells) and s.cells.table.shape == (CELL_SIZE, 34 * 48)


def test_not_a_knot_slopes_match_scipy():
    """The nodal slopes the replay's FastSurface builds its cells from are those of scipy's
    not-a-knot spline (an independent implementation) on an uneven grid."""
    scipy_interpolate = pytest.importorskip("scipy.interpolate")
    rng = np.random.default_rng(5)
    x = np.cumsum(rng.uniform(0.05, 0.3, 20))
    y = rng.normal(size=(20, 3))
    ref = scipy_interpolate.CubicSpline(x, y, bc_type="not-a-knot")(x, 1)
    np.testing.assert_allclose(not_a_knot_slopes(x) @ y, ref, rtol=0, atol=1e-11)
