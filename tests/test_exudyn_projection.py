"""Exudyn's equations projected onto the OCP's coordinates (exuchair.exudyn_projection) against
the minimal-coordinate equations (Eqs. 4-5).

The consistency test needs no trajectory: at sampled states it projects Exudyn's mass matrix
and generalized forces onto the OCP's coordinates and compares them with exuchair.dynamics,
term by term, to 1e-8 relative. Two formulations that share only the parameter set and the
four-bar closure must agree there.
"""

from __future__ import annotations

import math
import warnings

import exudyn as exu
import numpy as np
import pytest
from conftest import random_states

from exuchair.dynamics import dynamics
from exuchair.exudyn_model import ChairModel, MinimalState
from exuchair.exudyn_projection import project
from exuchair.params import configuration, preset_params

REL_TOL = 1e-8


def _rel(a, b) -> float:
    a, b = np.asarray(a, float).ravel(), np.asarray(b, float).ravel()
    scale = np.max(np.abs(b))
    return float(np.max(np.abs(a - b)) / scale) if scale > 0 else float(np.max(np.abs(a)))


@pytest.mark.parametrize(
    ("config", "gear", "slope_deg", "preset"),
    [("B2", 1.75, 0.0, None), ("B2", 1.0, 4.0, None), ("C3", 2.25, 4.0, None), ("A0", 0.5, 0.0, None),
     ("B1", 1.25, -3.0, None),
     # the published computation's values: lever mass at the hand, R_w = 0.3048 m in the equations
     ("B2", 1.75, 0.0, "paper"), ("C2", 1.0, 4.0, "paper"), ("A0", 1.25, 0.0, "paper")],
)
def test_projected_dynamics_match_minimal_equations(config, gear, slope_deg, preset):
    p = preset_params(preset, config) if preset else configuration(config)
    phi = math.radians(slope_deg)
    model = ChairModel(p, gear, phi)
    d = dynamics(p)
    worst = {}
    for s in random_states(model, 6, seed=sum(map(ord, config))):
        pt = project(model, s)
        assert pt.constraint_residual < 1e-14
        M, C, kg, kF = d.recovery_terms([s.gamma, s.x], [s.gamma_dot, s.x_dot], phi)  # Eq. 5
        for name, a, b in (("M2", pt.M, M), ("C2", pt.C, C), ("k_g2", pt.k_g, kg), ("k_F2", pt.k_F, kF)):
            worst[name] = max(worst.get(name, 0.0), _rel(a, b))
        np.testing.assert_allclose(pt.Q_tau, [1.0, 0.0], atol=1e-14)  # the torque acts on gamma only
        pt1 = project(model, s, propulsion=True)
        M1, C1, kg1, kF1 = d.propulsion_terms(s.gamma, s.gamma_dot, gear, phi)  # Eq. 4
        for name, a, b in (
            ("M1", pt1.M, M1),
            ("C1", pt1.C, C1),
            ("k_g1", pt1.k_g, kg1),
            ("k_F1", pt1.k_F, kF1),
        ):
            worst[name] = max(worst.get(name, 0.0), _rel(a, b))
    bad = {k: v for k, v in worst.items() if v > REL_TOL}
    assert not bad, f"Exudyn and exuchair.dynamics disagree: {bad}"


def test_projection_detects_a_wrong_parameter():
    """The test has teeth: a 1 % heavier forearm in Exudyn shows up far above tolerance."""
    from dataclasses import replace

    p = configuration("B2")
    u = p.user
    heavier = replace(p, user=replace(u, forearm=replace(u.forearm, mass=1.01 * u.forearm.mass)))
    model = ChairModel(heavier, 1.75)
    s = next(random_states(model, 1, seed=3))
    M = dynamics(p).recovery_terms([s.gamma, s.x], [s.gamma_dot, s.x_dot], 0.0)[0]
    assert _rel(project(model, s).M, M) > 1e-4


def test_no_deprecated_exudyn_api():
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        model = ChairModel(configuration("B2"), 1.75, sensors=True)
        project(model, MinimalState(0.6, 1.0, 0.0, 1.0))
    assert not exu.sys.get("deprecationUse")
