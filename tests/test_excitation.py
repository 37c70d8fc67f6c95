"""What drives the lever in a replay (exuchair.excitation): activations (Eqs. 12-13) and the
fast scalar EMA evaluation, each against an independent computation."""

from __future__ import annotations

import numpy as np
import pytest

from exuchair.ema import EMASurface
from exuchair.excitation import Activations, FastSurface, _rk4_affine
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


def test_rk4_step_of_the_linear_activation_ode_is_affine_in_its_start():
    """alpha y0 + beta equals the four stages of classical Runge-Kutta evaluated from y0."""
    rng = np.random.default_rng(5)
    h = rng.uniform(1e-4, 1e-2, 50)
    K, U = rng.uniform(10.0, 100.0, (50, 3)), rng.uniform(0.0, 1.0, (50, 3))
    y0 = rng.uniform(0.0, 1.0, 50)
    s1 = K[:, 0] * (U[:, 0] - y0)
    s2 = K[:, 1] * (U[:, 1] - (y0 + 0.5 * h * s1))
    s3 = K[:, 1] * (U[:, 1] - (y0 + 0.5 * h * s2))
    s4 = K[:, 2] * (U[:, 2] - (y0 + h * s3))
    alpha, beta = _rk4_affine(h, K, U)
    rk4 = y0 + h * (s1 + 2 * s2 + 2 * s3 + s4) / 6
    np.testing.assert_allclose(alpha * y0 + beta, rk4, rtol=1e-14, atol=0)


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
