"""What drives the lever in a replay (exuchair.excitation): activations (Eqs. 12-13) and the
fast scalar EMA evaluation, each against an independent computation."""

from __future__ import annotations

import numpy as np
import pytest

from exuchair.ema import EMASurface
from exuchair.excitation import Activations, FastSurface, not_a_knot_slopes
from exuchair.result import Result
from validation.reference import forward_result


@pytest.fixture(scope="module")
def level() -> Result:
    return forward_result("B2", 1.75, 0.0, speed0=1.0)


def test_activations_follow_eqs_12_13(level):
    act = Activations(level, level.t2, 1e-3)
    a = act.evaluate(level.t[1:-1])
    # the reference integrated Eqs. 12-13 with the same excitations to 1e-11
    assert np.max(np.abs(a[0] - level.a_ago[1:-1])) < 1e-8
    assert np.max(np.abs(a[1] - level.a_ant[1:-1])) < 1e-8


def test_fast_surface_equals_casadi_bspline():
    rng = np.random.default_rng(11)
    g = np.linspace(0.1, 1.2, 35)
    gd = np.linspace(-5 * np.pi / 3, 5 * np.pi / 3, 49)
    tab = rng.uniform(0.0, 80.0, (35, 49))
    ema = EMASurface(g, gd, tab, -0.5 * tab[::-1])
    fast = FastSurface(ema)
    pg = rng.uniform(0.0, 1.3, 400)  # includes points outside the grid (clamped)
    pgd = rng.uniform(-6.5, 6.5, 400)
    ago, ant = ema.evaluate(pg, pgd)
    got = np.array([fast(a, b) for a, b in zip(pg, pgd, strict=True)])
    assert np.max(np.abs(got[:, 0] - ago)) < 1e-9 * 80
    assert np.max(np.abs(got[:, 1] - ant)) < 1e-9 * 80


def test_not_a_knot_slopes_match_scipy():
    """The nodal slopes FastSurface builds its cells from are those of scipy's not-a-knot spline
    (an independent implementation) on an uneven grid."""
    scipy_interpolate = pytest.importorskip("scipy.interpolate")
    rng = np.random.default_rng(5)
    x = np.cumsum(rng.uniform(0.05, 0.3, 20))
    y = rng.normal(size=(20, 3))
    ref = scipy_interpolate.CubicSpline(x, y, bc_type="not-a-knot")(x, 1)
    np.testing.assert_allclose(not_a_knot_slopes(x) @ y, ref, rtol=0, atol=1e-11)
