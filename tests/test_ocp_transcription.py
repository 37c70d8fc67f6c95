"""The NLP layout of ``ocp.transcription``: the documented order, access by name, the guess."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from exuchair.ema import shipped_surface
from exuchair.params import configuration
from ocp.guess import initial_guess
from ocp.problem import LeverOCP
from ocp.transcription import GEAR_FREE_BOUNDS, NU, NX1, NX2, Constraints, Layout

N = 11
BLOCKS = ["X1", "U1", "X2", "U2", "T1", "T2", "gear", "Xm1", "Xm2"]
CONSTRAINTS = ["defects_propulsion", "defects_recovery", "lever_behind_wheel", "chair_travel_t1",
               "chair_speed_t1", "lever_t1", "activation_t1", "lever_periodic", "activation_periodic",
               "engagement", "mean_speed"]


@pytest.fixture(scope="module")
def ocp() -> LeverOCP:
    return LeverOCP(configuration("B2"), shipped_surface("B2"), nodes=N)


def test_decision_vector_order_and_sizes(ocp):
    L = ocp.transcription.layout
    assert list(L.blocks) == BLOCKS
    sizes = {"X1": NX1 * N, "U1": NU * N, "X2": NX2 * N, "U2": NU * N, "T1": 1, "T2": 1, "gear": 1,
             "Xm1": NX1 * (N - 1), "Xm2": NX2 * (N - 1)}
    start = 0
    for name in BLOCKS:  # contiguous, in the documented order
        assert L.start(name) == start
        start += sizes[name]
    assert L.size == start == ocp.transcription.nlp["x"].numel()
    trapezoidal = LeverOCP(configuration("B2"), shipped_surface("B2"), nodes=N, scheme="trapezoidal")
    assert list(trapezoidal.transcription.layout.blocks) == BLOCKS[:-2]  # no midpoint states


def test_constraint_blocks_partition_g_in_the_documented_order(ocp):
    tr = ocp.transcription
    c = tr.constraints
    assert list(c.exprs) == CONSTRAINTS
    rows = [c.rows(name) for name in CONSTRAINTS]
    assert rows[0].start == 0 and rows[-1].stop == c.size == tr.nlp["g"].numel() == tr.lbg.size
    assert all(a.stop == b.start for a, b in zip(rows, rows[1:], strict=False))
    hs_rows = 2 * (N - 1)  # Hermite-Simpson: a node and a midpoint defect per interval
    assert c.rows("defects_propulsion").stop == NX1 * hs_rows
    assert c.rows("lever_behind_wheel").stop - c.rows("lever_behind_wheel").start == N
    inequality = c.rows("lever_behind_wheel")
    assert np.all(np.isneginf(tr.lbg[inequality])) and np.all(tr.ubg == 0.0)
    assert np.all(np.delete(tr.lbg, np.arange(inequality.start, inequality.stop)) == 0.0)


def test_unknown_names_raise():
    L = Layout()
    L.add("X", 2, 3)
    w = np.zeros(L.size)
    L.put(w, "X", np.arange(6.0).reshape(2, 3))
    np.testing.assert_array_equal(L.get(w, "X"), np.arange(6.0).reshape(2, 3))
    assert w.tolist() == [0.0, 3.0, 1.0, 4.0, 2.0, 5.0]  # column by column
    for call in (lambda: L.get(w, "Y"), lambda: L.put(w, "Y", 1.0), lambda: L.start("Y"),
                 lambda: L.symbol("Y"), lambda: L.add("X"), lambda: L.get(np.zeros(5), "X"),
                 lambda: L.put(w, "X", np.zeros(4))):
        with pytest.raises(ValueError):
            call()
    c = Constraints()
    c.eq("a", ca.SX.sym("a", 2))
    with pytest.raises(ValueError, match="unknown constraint block 'b'"):
        c.rows("b")
    with pytest.raises(ValueError):
        c.eq("a", ca.SX.sym("b"))
    with pytest.raises(ValueError):
        c.vector({"a": ca.SX.sym("c", 3)})  # a replacement of another size


def test_guess_satisfies_every_transition_and_the_mean_speed(ocp):
    """The generated cold start holds every equality but the defects (guess docstring)."""
    tr = ocp.transcription
    speed, gear = 0.8, 1.5
    w = initial_guess(tr, ocp.limits, speed, gear)
    g = np.asarray(ca.Function("g", [tr.nlp["x"], tr.nlp["p"]], [tr.nlp["g"]])(w, [speed, 0.0])).ravel()
    for name in CONSTRAINTS[3:]:
        np.testing.assert_allclose(tr.constraints.get(g, name), 0.0, atol=1e-12, err_msg=name)
    assert np.abs(tr.constraints.get(g, "defects_propulsion")).max() > 1e-3  # not a solution yet
    lo, hi = ocp.bounds(gear)
    assert np.all(lo <= w) and np.all(w <= hi)  # the guess is inside the bounds


def test_gear_bounds_pin_or_free_it(ocp):
    L = ocp.transcription.layout
    lo, hi = ocp.bounds(1.25)
    assert L.get(lo, "gear")[0, 0] == L.get(hi, "gear")[0, 0] == 1.25
    lo, hi = ocp.bounds("free")
    assert (L.get(lo, "gear")[0, 0], L.get(hi, "gear")[0, 0]) == GEAR_FREE_BOUNDS


def test_bounds_are_kept_per_gear_and_read_only(ocp):
    """LeverOCP keeps each gear's bounds (and their DMs for the solver): a caller cannot alter them."""
    lo, hi = ocp.bounds(1.5)
    assert ocp.bounds(1.5)[0] is lo and ocp.bounds(1.50)[1] is hi
    fresh = ocp.transcription.bounds(ocp.limits, 1.5)
    np.testing.assert_array_equal(lo, fresh[0])
    np.testing.assert_array_equal(hi, fresh[1])
    with pytest.raises(ValueError, match="read-only"):
        lo[0] = 0.0
    assert ocp.bounds(1.75)[0] is not lo
