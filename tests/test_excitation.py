"""What drives the lever in a replay (exuchair.excitation): activations (Eqs. 12-13) and the
fast scalar EMA evaluation, each against an independent computation."""

from __future__ import annotations

import numpy as np
import pytest

from exuchair.ema import EMASurface
from exuchair.excitation import Activations, FastSurface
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
