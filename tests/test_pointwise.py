"""One mapped call of a CasADi function over many points (exuchair.pointwise) against CasADi's
own mapping of the same call, and its input checks."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from exuchair import pointwise
from exuchair.pointwise import at_points


def _function() -> ca.Function:
    x, y = ca.SX.sym("x"), ca.SX.sym("y", 2)
    return ca.Function("f", [x, y], [ca.sin(x) * y[0] + ca.atan2(y[1], x), ca.vertcat(x * y[1], ca.exp(-x))])


def test_mapped_call_equals_casadi_broadcast_bit_for_bit():
    f = _function()
    rng = np.random.default_rng(3)
    x, y = rng.uniform(-2.0, 2.0, 257), rng.uniform(-2.0, 2.0, (2, 257))
    got = at_points(f, x, y)
    ref = [np.asarray(v) for v in f(ca.DM(x).T, ca.DM(y))]
    assert [v.shape for v in got] == [(1, 257), (2, 257)]
    for a, b in zip(got, ref, strict=True):
        assert np.array_equal(a, b)


def test_a_number_is_the_same_at_every_point():
    """A single number among the inputs (e.g. the slope of every point) is broadcast, bit for bit
    as CasADi broadcasts it."""
    x, s = ca.SX.sym("x"), ca.SX.sym("s")
    f = ca.Function("f", [x, s], [ca.sin(x) * s + s**2, ca.vertcat(x, s)])
    pts = np.linspace(-1.0, 1.0, 9)
    got = at_points(f, pts, 0.7)
    ref = [np.asarray(v) for v in f(ca.DM(pts).T, 0.7)]
    assert [v.shape for v in got] == [(1, 9), (2, 9)]
    assert all(np.array_equal(a, b) for a, b in zip(got, ref, strict=True))
    assert np.all(got[1][1] == 0.7)


def test_one_point_and_one_output():
    x = ca.SX.sym("x")
    f = ca.Function("g", [x], [x**2 + 1.0])
    (v,) = at_points(f, np.array([3.0]))
    assert v.shape == (1, 1) and v[0, 0] == 10.0


@pytest.mark.parametrize("inputs", [(np.zeros(0), np.zeros((2, 0))), (np.zeros(3), np.zeros((2, 4))),
                                    (np.zeros(3), np.zeros((2, 3, 1)))])
def test_points_must_agree(inputs):
    with pytest.raises(ValueError, match="same number"):
        at_points(_function(), *inputs)


def test_the_map_is_built_once_per_function_and_count():
    f = _function()
    x, y = np.linspace(0.1, 1.0, 7), np.ones((2, 7))
    before = pointwise._mapped.cache_info()
    first, again = at_points(f, x, y), at_points(f, x, y)
    after = pointwise._mapped.cache_info()
    assert (after.misses - before.misses, after.hits - before.hits) == (1, 1)
    assert all(np.array_equal(a, b) for a, b in zip(first, again, strict=True))
