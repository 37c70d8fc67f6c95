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


@pytest.mark.parametrize("config, gear, speed, slope", [("B2", 1.75, 1.0, 0.0), ("C2", 1.0, 0.5, 4.0)])
def test_compiled_derivatives_match_casadi(config, gear, speed, slope):
    ocp = LeverOCP(configuration(config), shipped_surface(config), nodes=11)
    mx_nlp, opts = compiled_nlp(ocp)
    ref = ca.nlpsol("reference", "ipopt", ocp._nlp, {"ipopt.print_level": 0, "print_time": False})
    p = [speed, np.radians(slope)]
    rng = np.random.default_rng(7)
    w0 = initial_guess(ocp, speed, gear)
    g_fun = ca.Function("g", [mx_nlp["x"], mx_nlp["p"]], [mx_nlp["g"]])
    for _ in range(3):
        w = w0 * (1 + 0.05 * rng.standard_normal(w0.size))
        lam = rng.standard_normal(ocp._lbg.size)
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
        compiled_nlp(ocp)
    sol = ocp.solve(0.1, 0.0, 1.0)
    assert sol.success
