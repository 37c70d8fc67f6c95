"""The compiled block-sparse derivatives equal CasADi's own derivatives of the same NLP."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from exuchair.ema import shipped_surface
from exuchair.params import configuration, preset_params
from ocp import derivatives
from ocp.derivatives import _point_functions, compiled_nlp
from ocp.guess import initial_guess
from ocp.problem import LeverOCP
from ocp.transcription import NU, NX1, NX2, Constraints, Transcription

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("config, gear, speed, slope", [("B2", 1.75, 1.0, 0.0), ("C2", 1.0, 0.5, 4.0)])
def test_compiled_derivatives_match_casadi(config, gear, speed, slope):
    ocp = LeverOCP(configuration(config), shipped_surface(config), nodes=11)
    _check_against_casadi(ocp.transcription, ocp._point_dynamics(), ocp.limits, gear, speed, slope)


def test_per_point_code_is_the_same_for_every_configuration():
    """The per-point functions read a configuration's numbers and its EMA surface only as inputs,
    so their generated C code (``library``: what is compiled and cached by its hash) is one for all: B2, C3
    (no lever mass) and the paper preset's A0 (another surface grid, the lever lumped at the grip)."""
    codes = set()
    for params, ema in ((configuration("B2"), shipped_surface("B2")),
                        (configuration("C3"), shipped_surface("C3")),
                        (preset_params("paper", "A0"), shipped_surface("A0", "paper"))):
        points = LeverOCP(params, ema, nodes=11)._point_dynamics()
        hf1, jf1, ff1, _ = _point_functions(points.f1, NX1, NU, True, "p1")
        hf2, jf2, ff2, _ = _point_functions(points.f2, NX2, NU, False, "p2")
        codes.add(tuple(derivatives.library(f, "points")[0] for f in (hf1, jf1, ff1, hf2, jf2, ff2)))
    assert len(codes) == 1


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


@pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc: nothing is compiled")
def test_a_process_waits_for_the_one_compiling_and_loads_its_library(tmp_path, monkeypatch):
    """Two processes missing the same library compile it once: the second blocks on the cache's
    compile lock, then finds the library there (it runs gcc on nothing) and loads it."""
    code = (
        "import casadi as ca, ocp.derivatives as d\n"
        "lock, real = d._compile_lock, d._compile\n"
        "d._compile_lock = lambda cache: (print('waiting', flush=True), lock(cache))[1]\n"
        "d._compile = lambda jobs, gcc: (print('jobs', len(jobs), flush=True), real(jobs, gcc))\n"
        "x = ca.SX.sym('x', 2)\n"
        "[f] = d.compile_functions([ca.Function('cube', [x], [x ** 3])], 'lock')\n"
        "print('value', float(f([2.0, 0.0])[0]), flush=True)\n")
    monkeypatch.setenv("EXUCHAIR_JIT_CACHE", str(tmp_path))
    with derivatives._compile_lock(tmp_path):
        proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, cwd=ROOT)
        first = proc.stdout.readline().split()
        x = ca.SX.sym("x", 2)
        derivatives._compile([derivatives.library(ca.Function("cube", [x], [x ** 3]), "lock")],
                             shutil.which("gcc"))
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 0 and first + out.split() == ["waiting", "jobs", "0", "value", "8.0"]
