"""Exudyn's redundant equations projected onto the OCP's coordinates (Eqs. 4-5).

With full coordinates q = q(q_min), q_dot = J q_min_dot, q_ddot = J q_min_ddot + a_c, the
redundant equations M_f q_ddot + C_q^T lambda = f project (J^T C_q^T = 0) to
(J^T M_f J) q_min_ddot + J^T M_f a_c = J^T f, i.e. Eqs. 4-5 with M = J^T M_f J and
C = J^T M_f a_c - J^T f_velocity. J is the null space of Exudyn's constraint Jacobian C_q
(rows of gamma and x fixed to the identity); a_c solves C_q a_c = -(C_q)_dot q_dot, with
(C_q)_dot q_dot from central differences of C_q along q_dot (Richardson-extrapolated, error
~ eps^4). Propulsion adds Exudyn's clutch relation to J: x = i_r R_w gamma. The test of
dynamics consistency compares these terms with exuchair.dynamics, which shares only the
parameter set and the four-bar closure with the Exudyn model.
"""

from __future__ import annotations

from dataclasses import dataclass

import exudyn as exu
import numpy as np

from exuchair.exudyn_model import ChairModel, MinimalState


@dataclass(frozen=True)
class ProjectedTerms:
    """Exudyn's equations projected onto the OCP's coordinates: mass matrix M [kg, kg m, kg m^2],
    velocity terms C, gravity k_g, rolling resistance k_F and the lever torque's generalized
    force per unit torque Q_tau (recovery: q = [gamma, x]; propulsion: q = [gamma])."""

    M: np.ndarray
    C: np.ndarray
    k_g: np.ndarray
    k_F: np.ndarray
    Q_tau: np.ndarray
    constraint_residual: float


def _quiet_settings() -> exu.SimulationSettings:
    ss = exu.SimulationSettings()
    ss.timeIntegration.verboseMode = 0
    ss.staticSolver.verboseMode = 0
    ss.solution.file.write = False
    ss.solution.sensors.active = False
    return ss


class _Evaluator:
    """Exudyn's system quantities at one full state (q, qd) through a static solver's functions."""

    def __init__(self, model: ChairModel, solver, q: np.ndarray, qd: np.ndarray):
        self.model, self.solver, self.q, self.qd = model, solver, q, qd
        self.n = solver.GetODE2size()
        self.sd = model.mbs.systemData

    def set_state(self, qv: np.ndarray, qdv: np.ndarray) -> None:
        self.sd.SetODE2Coordinates(list(qv), configuration=exu.ConfigurationType.Current)
        self.sd.SetODE2Coordinates_t(list(qdv), configuration=exu.ConfigurationType.Current)

    def constraint_jacobian(self, qv: np.ndarray) -> np.ndarray:
        """C_q at positions qv (rows of active constraints only)."""
        mbs, solver, n = self.model.mbs, self.solver, self.n
        self.set_state(qv, self.qd)
        # The ODE2 part (here with zero factors) resets the stored Jacobian; the AE part adds to it.
        solver.ComputeJacobianODE2RHS(mbs, scalarFactor_ODE2=0.0, scalarFactor_ODE2_t=0.0,
                                      scalarFactor_ODE1=0.0)
        solver.ComputeJacobianAE(mbs, scalarFactor_ODE2=1.0, scalarFactor_ODE2_t=0.0, scalarFactor_ODE1=0.0,
                                 velocityLevel=False)
        Cq = np.array(solver.GetSystemJacobian())[n:, :n]
        return Cq[np.any(Cq != 0.0, axis=1)]  # the inactive clutch gives an empty row

    def null_space(self, eps: float) -> tuple[np.ndarray, np.ndarray]:
        """J (n, 2) with q_dot = J [gamma_dot, x_dot], and the constraint acceleration a_c."""
        model, q, qd, n = self.model, self.q, self.qd, self.n
        Cq = self.constraint_jacobian(q)
        indep = [model.index["lever"] + 2, model.index["chassis"]]
        dep = [k for k in range(n) if k not in indep]
        J_I = np.array([[-1.0, 0.0], [0.0, 1.0]])  # theta_lever = pi/2 - gamma, x_chassis = x
        J = np.zeros((n, 2))
        J[indep] = J_I
        J[dep] = np.linalg.solve(Cq[:, dep], -Cq[:, indep] @ J_I)

        def dCq_v(h: float) -> np.ndarray:
            jac = self.constraint_jacobian
            return (jac(q + h * qd) - jac(q - h * qd)) @ qd / (2.0 * h)

        cdot_v = (4.0 * dCq_v(0.5 * eps) - dCq_v(eps)) / 3.0
        a_c = np.zeros(n)
        a_c[dep] = np.linalg.solve(Cq[:, dep], -cdot_v)
        return J, a_c

    def mass_matrix(self) -> np.ndarray:
        self.set_state(self.q, self.qd)
        self.solver.ComputeMassMatrix(self.model.mbs)
        return np.array(self.solver.GetSystemMassMatrix())[: self.n, : self.n]

    def forces(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Generalized forces f of the velocity terms, gravity, rolling resistance and a unit
        lever torque, each alone; the model's loads and torque are restored afterwards."""
        model, mbs = self.model, self.model.mbs
        torque, p = model.torque, model.params
        gvec = [*model.gravity_vector, 0.0]
        roll = [-p.chair.rolling_resistance, 0.0, 0.0]

        def rhs(gravity: bool, rolling: bool, tau: float, velocity: bool) -> np.ndarray:
            for ld in model.gravity_loads:
                mbs.SetLoadParameter(ld, "loadVector", gvec if gravity else [0.0, 0.0, 0.0])
            mbs.SetLoadParameter(model.rolling_load, "loadVector", roll if rolling else [0.0, 0.0, 0.0])
            model.torque = lambda t, g, gd: tau
            self.set_state(self.q, self.qd if velocity else np.zeros(self.n))
            self.solver.ComputeODE2RHS(mbs)
            return np.array(self.solver.GetSystemResidual())[: self.n]

        try:
            return (rhs(False, False, 0.0, True), rhs(True, False, 0.0, False), rhs(False, True, 0.0, False),
                    rhs(False, False, 1.0, False))
        finally:
            rhs(True, True, 0.0, False)
            model.torque = torque


def project(model: ChairModel, s: MinimalState, propulsion: bool = False,
            eps: float = 1e-4) -> ProjectedTerms:
    """Project Exudyn's redundant mass matrix and forces onto the OCP's coordinates at ``s``
    (see the module docstring). The model's torque function and loads are switched temporarily
    and restored; its initial state is set to ``s`` with the clutch free."""
    mbs = model.mbs
    if propulsion:
        s = model.engaged(s)
    model.set_initial_state(s, clutch_engaged=False)
    ss = _quiet_settings()
    solver = exu.MainSolverStatic()
    solver.InitializeSolver(mbs, ss)
    q, qd = model.full_state(s)
    ev = _Evaluator(model, solver, q, qd)
    J, a_c = ev.null_space(eps)
    M_f = ev.mass_matrix()
    f_v, f_g, f_F, f_tau = ev.forces()
    solver.FinalizeSolver(mbs, ss)
    if propulsion:  # the engaged clutch: omega_w = i_r omega_lever, i.e. x = i_r R_w gamma (Eq. 1)
        factor = mbs.GetObjectParameter(model.clutch, "factor1")
        J = J @ np.array([[1.0], [factor * model.params.chair.eom_radius]])
    M = J.T @ M_f @ J
    C = J.T @ (M_f @ a_c - f_v)
    viol = float(model.constraint_violation(q)[0])
    return ProjectedTerms(M, C, J.T @ f_g, J.T @ f_F, J.T @ f_tau, viol)
