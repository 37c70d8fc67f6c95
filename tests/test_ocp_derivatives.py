"""The compiled block-sparse derivatives equal CasADi's own derivatives of the same NLP."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from exuchair.ema import shipped_surface
from exuchair.params import configuration
from ocp.derivatives import compiled_nlp
from ocp.guess import initial_guess
from ocp.problem import LeverOCP
from ocp.transcription import Constraints, Transcription


@pytest.mark.parametrize("config, gear, speed, slope", [("B2", 1.75, 1.0, 0.0), ("C2", 1.0, 0.5, 4.0)])
def test_compiled_derivatives_match_casadi(config, gear, speed, slope):
    ocp = LeverOCP(configuration(config), shipped_surface(config), nodes=11)
    _check_against_casadi(ocp.transcription, ocp._point_dynamics(), ocp.limits, gear, speed, slope)


class Reversed(Transcription):
    """The same NLP with its constraint blocks in reverse order: the defects come last."""

    def _constraints(self) -> Constraints:
        forward = super()._constraints()
        c = Constraints()
        for name in reversed(list(forward.exprs)):
            add = c.le if name == "lever_behind_wheel" else c.eq
            add(name, forward.exprs[name])
        return c


def test_derivatives_find_the_defects_by_name():
    ocp = LeverOCP(configuration("B2"), shipped_surface("B2"), nodes=11)
    tr = Reversed(lambda: (ocp.f1, ocp.f2), ocp.nodes, ocp.scheme, ocp.params.chair.wheel_radius)
    assert list(tr.constraints.exprs)[-1] == "defects_propulsion"
    _check_against_casadi(tr, ocp._point_dynamics(), ocp.limits, 1.75, 1.0, 2.0)


def _check_against_casadi(tr, points, limits, gear, speed, slope):
    """The compiled NLP of ``tr`` (its dynamics in the per-point form ``points``, the EMA spline
    by cell polynomials) against CasADi's derivatives of ``tr.nlp`` (the B-spline itself)."""
    mx_nlp, opts = compiled_nlp(tr, points)
    ref = ca.nlpsol("reference", "ipopt", tr.nlp, {"ipopt.print_level": 0, "print_time": False})
    p = [speed, np.radians(slope)]
    rng = np.random.default_rng(7)
    w0 = initial_guess(tr, limits, speed, gear)
    g_fun = ca.Function("g", [mx_nlp["x"], mx_nlp["p"]], [mx_nlp["g"]])
    for _ in range(3):
        w = w0 * (1 + 0.05 * rng.standard_normal(w0.size))
        lam = rng.standard_normal(tr.constraints.size)
        _close(opts["hess_lag"](w, p, 1.3, lam), ref.get_function("nlp_hess_l")(w, p, 1.3, lam), 1e-10)
        _close(opts["jac_g"](w, p)[1], ref.get_function("nlp_jac_g")(w, p)[1], 1e-10)
        _close(g_fun(w, p), ref.get_function("nlp_g")(w, p), 1e-12)
        for mine, theirs in zip(opts["grad_f"](w, p), ref.get_function("nlp_grad_f")(w, p), strict=True):
            _close(mine, theirs, 1e-12)


def _close(a, b, rel: float) -> None:
    a, b = np.array(ca.densify(a)), np.array(ca.densify(b))
    assert np.abs(a - b).max() <= rel * max(1.0, np.abs(b).max())


def test_trapezoidal_keeps_casadi_derivatives():
    ocp = LeverOCP(configuration("B2"), shipped_surface("B2"), nodes=11, scheme="trapezoidal")
    with pytest.raises(ValueError, match="Hermite-Simpson"):
        compiled_nlp(ocp.transcription, ocp._point_dynamics())
    sol = ocp.solve(0.1, 0.0, 1.0)
    assert sol.success
