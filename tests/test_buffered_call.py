"""ocp.buffered_call: a solver called on numpy arrays gives what its ordinary call gives."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from ocp.buffered_call import BufferedCall


def _rosenbrock_solver() -> ca.Function:
    x = ca.SX.sym("x", 3)
    p = ca.SX.sym("p", 2)
    f = p[0] * (x[1] - x[0] ** 2) ** 2 + (p[1] - x[0]) ** 2 + (x[2] - x[1]) ** 2
    g = ca.vertcat(x[0] + x[1] + x[2], x[0] * x[2])
    return ca.nlpsol("rb", "ipopt", {"x": x, "p": p, "f": f, "g": g},
                     {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False})


def test_a_buffered_solve_equals_the_ordinary_call_bit_for_bit():
    """Same outputs to the last bit and the same IPOPT statistics, with bounds active (the
    multipliers are non-zero), also warm-started from the first solution's multipliers."""
    solver = _rosenbrock_solver()
    call = BufferedCall(solver)
    args = {"x0": np.array([0.5, 0.5, 0.5]), "p": np.array([10.0, 1.2]), "lbx": np.array([-1.0, -1.0, 0.0]),
            "ubx": np.array([0.7, 2.0, 2.0]), "lbg": np.array([1.0, -np.inf]), "ubg": np.array([np.inf, 0.5])}
    warm = {}
    for _ in range(2):  # cold, then warm-started from the first solution's multipliers
        want = solver(**args, **warm)
        want_stats = solver.stats()
        got = call(**args, **warm)
        for name in solver.name_out():
            assert np.array_equal(got[name], np.asarray(want[name]).ravel()), name
        assert got["x"][0] == pytest.approx(0.7) and got["lam_x"][0] == pytest.approx(1.0)  # x_0 <= 0.7
        stats = call.stats()
        assert stats["return_status"] == want_stats["return_status"] == "Solve_Succeeded"
        assert stats["iter_count"] == want_stats["iter_count"]
        warm = {"lam_x0": got["lam_x"], "lam_g0": got["lam_g"]}


def test_missing_inputs_take_the_solver_s_defaults_and_bad_inputs_are_refused():
    solver = _rosenbrock_solver()
    call = BufferedCall(solver)
    want = solver(x0=[0.1, 0.2, 0.3], p=[10.0, 1.2])  # no bounds: lbx = -inf, ubg = +inf, ...
    got = call(x0=[0.1, 0.2, 0.3], p=[10.0, 1.2])
    assert np.array_equal(got["x"], np.asarray(want["x"]).ravel())
    with pytest.raises(ValueError, match="input x0 of rb has 2 values, expected 3"):
        call(x0=[0.1, 0.2], p=[10.0, 1.2])
    with pytest.raises(TypeError, match="no input 'x_0'"):
        call(x_0=[0.1, 0.2, 0.3])
    x = ca.SX.sym("x", 2, 2)
    with pytest.raises(ValueError, match="not dense"):
        BufferedCall(ca.Function("tri", [x], [ca.tril(x)]))
