"""The Exudyn redundant-coordinate model (exuchair.exudyn_model): degrees of freedom, states
consistent with every constraint, energy conservation; the projection onto the minimal
equations is tested in test_exudyn_projection.py."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import free_run, random_states
from exudyn.solver import ComputeSystemDegreeOfFreedom

from exuchair.exudyn_model import ChairModel, MinimalState
from exuchair.params import configuration, preset_params


@pytest.mark.parametrize("config", ["B2", "A0", "C3"])
def test_degrees_of_freedom_are_the_ocps_coordinates(config):
    """Exudyn's own count (as in its TestModels): 15 coordinates, 14 independent constraints with
    the clutch engaged leave 1 DOF (propulsion, q = [gamma]), 2 with it free (recovery, [gamma, x])."""
    model = ChairModel(configuration(config), 1.75)
    dof = ComputeSystemDegreeOfFreedom(model.mbs)
    assert (dof["nODE2"], dof["nAE"], dof["redundantConstraints"]) == (15, 14, 0)
    assert dof["degreeOfFreedom"] == 1
    model.mbs.SetObjectParameter(model.clutch, "activeConnector", False)
    assert ComputeSystemDegreeOfFreedom(model.mbs)["degreeOfFreedom"] == 2


@pytest.mark.parametrize("preset", [None, "paper"])
def test_full_state_is_consistent_with_every_constraint(preset):
    p = preset_params(preset, "C2") if preset else configuration("C2")
    model = ChairModel(p, 1.5)
    for s in random_states(model, 5, seed=7):
        q, qd = model.full_state(s)
        assert model.constraint_violation(q)[0] < 1e-14
        # velocity consistency: the violation along q_dot is second order in the step
        eps = 1e-5
        assert model.constraint_violation(q + eps * qd)[0] < 1e-8
        back = model.minimal(q, qd)
        assert abs(back.gamma - s.gamma) < 1e-14 and abs(back.gamma_dot - s.gamma_dot) < 1e-14
        assert abs(back.x_dot - s.x_dot) < 1e-15


@pytest.mark.parametrize("preset", [None, "paper"])
def test_free_system_conserves_energy_without_loads(preset):
    """No torque, no rolling resistance, level ground, clutch free: T + V stays constant and the
    constraints do not drift (index-3 generalized-alpha, h = 1e-3); also with the lever's mass at
    the hand and the wheel rolling on 0.3048 m (preset paper)."""
    p = preset_params(preset, "B2") if preset else configuration("B2")
    s0 = MinimalState(0.6, 1.5, 0.0, 1.0)
    model = ChairModel(p, 1.75, 0.0, initial=s0, clutch_engaged=False, sensors=True)
    model.mbs.SetLoadParameter(model.rolling_load, "loadVector", [0.0, 0.0, 0.0])
    q, qd = free_run(model, 0.5)
    T, V = model.energies(q, qd)
    E = T + V
    assert model.body["lever"].mass == pytest.approx(p.lever.mass + p.lever.hand_mass, rel=1e-15)
    assert np.max(np.abs(E - E[0])) / T[0] < 1e-4
    assert np.max(model.constraint_violation(q)) < 1e-9
