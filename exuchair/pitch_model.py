"""The replay model with the chair free to pitch and heave on rear wheels and casters.

The bodies, joints and sign conventions of exuchair.exudyn_model.ChairModel, with these changes:

* chassis: trunk (seated body without arms), frame and casters as one rigid body
  (exuchair.pitch_statics.chassis_layout), its node at their CoM, its own pitch inertia;
* support: the rear wheels' centre held at axle height above the (sloped) ground line, rolling
  without slip; the chassis' y and theta are free, it turns about the axle;
* casters: a unilateral contact, a penalty spring-damper normal to the ground between the caster
  axle and the ground line raised by the caster radius (Exudyn's CartesianSpringDamper with
  stiffness and damping in y only), on while it pushes and off when it would pull; the switch
  is exuchair.caster (PostNewton, as the clutch). A penalty was chosen over Exudyn's general
  contact (3D bodies) and over a switched force in a user function (no analytic Jacobian):
  while on, the contact is a linear spring-damper with Exudyn's own Jacobian;
* clutch: on the rotations relative to the chassis, (omega_w - omega_c) = i_r (omega_l - omega_c)
  (Eq. 1 in the chair), a CoordinateVectorConstraint on wheel, lever and chassis coordinates,
  grouped by a massless ObjectGenericODE2 (Exudyn TestModels
  coordinateVectorConstraintGenericODE2.py); its (i_r - 1) lambda on the chassis is the
  reaction of the gear housing;
* EMA torque: between lever and chassis, at the lever angle relative to the chassis (a torque
  load on each), so the muscles' reaction acts on the trunk: no external moment on the whole
  system;
* rolling resistance: at the rear axle.

Start: the OCP's initial state with the chassis pitched to the caster deflection that carries
the t = 0 loads. A first, one-step solve holds the pitch by a constraint (the level model); its
moment is what the casters must carry, N_c = M / b. Pitch is counter-clockwise (nose up)
positive, ``pitch`` series [rad]; caster and rear normal forces [N], pushing positive.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import exudyn as exu
import numpy as np
from exudyn.itemInterface import (
    LoadTorqueVector,
    MarkerBodyRigid,
    MarkerNodeCoordinates,
    MarkerNodePosition,
    MarkerObjectODE2Coordinates,
    NodeGenericData,
    NodePointGround,
    ObjectConnectorCartesianSpringDamper,
    ObjectConnectorCoordinate,
    ObjectConnectorCoordinateVector,
    ObjectGenericODE2,
    SensorNode,
    SensorObject,
)

from exuchair.exudyn_model import BODIES, BodyData, ChairModel, MinimalState, clutch_state, lever_gamma
from exuchair.params import Params
from exuchair.pitch_statics import caster_axle, chassis_layout

OVT = exu.OutputVariableType
# Data coordinates of the caster state node (after the clutch's three): in contact (1) or
# lifted (0), end time [s] of the step of the last switch, its estimated time [s].
CASTER_CONTACT = 3  # (offsets of the other two: exuchair.switching)
REL = [2, 5, 8]  # theta of wheel, lever, chassis in the grouped coordinates (wheel, lever, chassis)


def _rotate(theta: float, x, y):
    c, s = math.cos(theta), math.sin(theta)
    return c * x - s * y, s * x + c * y


class PitchChairModel(ChairModel):
    """ChairModel with pitch and heave free (see the module docstring); ``settle`` starts it in
    the caster deflection of the t = 0 loads (else level, casters undeflected)."""

    ACCELERATIONS = ("lever", "chassis", "wheel")

    def __init__(self, *args, settle: bool = True, **kwargs):
        self.pitch0 = 0.0
        self._settle_start = settle
        super().__init__(*args, **kwargs)

    # ------------------------------------------------------------------ construction
    def _body_data(self) -> dict[str, BodyData]:
        body = super()._body_data()
        lay = chassis_layout(self.params)
        cx, cy = lay.com
        c = self.params.chair
        body["chassis"] = BodyData(lay.mass, lay.inertia, (-cx, -cy), (c.axle_x - cx, c.axle_y - cy))
        self.chassis_com = lay.com
        return body

    def _build(self, initial: MinimalState, clutch_engaged: bool, sensors: bool) -> None:
        super()._build(initial, clutch_engaged, sensors)
        if self._settle_start:
            self._settle(initial, clutch_engaged)

    def _add_support(self, q0: np.ndarray) -> None:
        """Rear wheels on the ground (y_w = axle_y), rolling; the pitch lock used to settle."""
        mbs, c = self.mbs, self.params.chair
        g0 = self._coordinate_marker(self.ground, 0)
        self.support = mbs.AddObject(ObjectConnectorCoordinate(
            markerNumbers=[g0, self._coordinate_marker(self.node["wheel"], 1)], offset=c.axle_y))
        self.pitch_lock = mbs.AddObject(ObjectConnectorCoordinate(
            markerNumbers=[g0, self._coordinate_marker(self.node["chassis"], 2)], activeConnector=False))
        self._add_rolling(q0)

    def _grouped_marker(self) -> int:
        """Marker on the coordinates of wheel, lever and chassis (a massless GenericODE2)."""
        group = self.mbs.AddObject(ObjectGenericODE2(
            nodeNumbers=[self.node[n] for n in ("wheel", "lever", "chassis")], massMatrix=np.zeros((9, 9))))
        return self.mbs.AddMarker(MarkerObjectODE2Coordinates(objectNumber=group))

    def _add_clutch(self, engaged: bool) -> None:
        """The clutch on relative rotations: -(w_w - w_c) + i_r (w_l - w_c) = 0 (Eq. 1)."""
        state = clutch_state(engaged)
        self.clutch_state = self.mbs.AddNode(NodeGenericData(initialCoordinates=state,
                                                             numberOfDataCoordinates=len(state)))
        self.grouped = self._grouped_marker()
        row = np.zeros((1, 9))
        row[0, REL] = [-1.0, self.gear, 1.0 - self.gear]
        self.clutch = self.mbs.AddObject(ObjectConnectorCoordinateVector(
            markerNumbers=[self.mbs.AddMarker(MarkerNodeCoordinates(nodeNumber=self.ground)), self.grouped],
            scalingMarker1=row, velocityLevel=True, activeConnector=bool(engaged)))

    def rolling_point(self) -> tuple[str, tuple[float, float]]:
        """The rolling resistance acts at the rear axle."""
        return "wheel", (0.0, 0.0)

    def _add_loads(self) -> None:
        """Gravity, rolling resistance, the EMA torque between lever and chassis; the casters."""
        super()._add_loads()
        self._add_casters()

    def _add_lever_torque(self) -> None:
        """tau on the lever, -tau on the chassis (clockwise positive) at the relative lever angle:
        two torque loads; the chassis' reuses the lever's value of the same state (Exudyn
        evaluates the loads in order, so the key (t, theta_lever) only guards the reuse)."""
        mbs = self.mbs
        n_lever, n_chassis = self.node["lever"], self.node["chassis"]
        last: list = [None, 0.0]  # (t, theta_lever), tau

        def tau(mbs_, t, th_lever) -> float:
            rel = th_lever - float(mbs_.GetNodeOutput(n_chassis, OVT.Coordinates)[2])
            rel_t = float(mbs_.GetNodeOutput(n_lever, OVT.Coordinates_t)[2]
                          - mbs_.GetNodeOutput(n_chassis, OVT.Coordinates_t)[2])
            last[0], last[1] = (t, th_lever), self.torque(t, lever_gamma(rel), -rel_t)
            return last[1]

        def on_lever(mbs_, t, load_vector):
            th = float(mbs_.GetNodeOutput(n_lever, OVT.Coordinates)[2])
            return [0.0, 0.0, -tau(mbs_, t, th)]  # clockwise tau is -tau about z

        def on_chassis(mbs_, t, load_vector):
            th = float(mbs_.GetNodeOutput(n_lever, OVT.Coordinates)[2])
            return [0.0, 0.0, last[1] if last[0] == (t, th) else tau(mbs_, t, th)]

        self.torque_load, self.torque_reaction = (
            mbs.AddLoad(LoadTorqueVector(markerNumber=mbs.AddMarker(MarkerBodyRigid(bodyNumber=self.obj[b])),
                                         loadVector=[0.0, 0.0, 0.0], loadVectorUserFunction=f))
            for b, f in (("lever", on_lever), ("chassis", on_chassis)))

    def _add_casters(self) -> None:
        """Penalty contact of the casters (on at the start) and the node of its state."""
        mbs, q = self.mbs, self.params.pitch
        n_data = len(clutch_state(True))
        assert CASTER_CONTACT == n_data  # the caster's data coordinates follow the clutch's
        self.caster_state = mbs.AddNode(NodeGenericData(initialCoordinates=[1.0, -np.inf, 0.0],
                                                        numberOfDataCoordinates=3))
        c = self.params.chair
        ground_y = c.axle_y - c.wheel_radius + q.caster_radius  # caster axle height in contact
        plane = mbs.AddNode(NodePointGround(referenceCoordinates=[0.0, ground_y, 0.0]))
        self.caster_local = self.chassis_point(caster_axle(self.params))
        self.caster = mbs.AddObject(ObjectConnectorCartesianSpringDamper(
            markerNumbers=[mbs.AddMarker(MarkerNodePosition(nodeNumber=plane)),
                           self._position_marker("chassis", self.caster_local)],
            stiffness=[0.0, q.caster_stiffness, 0.0], damping=[0.0, q.caster_damping, 0.0], offset=[0.0] * 3))
        self.caster_plane_y = ground_y

    def _add_sensors(self) -> None:
        """The sensors of ChairModel, the caster force and state, the rear wheels' support force."""
        super()._add_sensors()
        mbs, s = self.mbs, self.sensors
        for name, obj in (("caster_force", self.caster), ("support", self.support)):
            s[name] = mbs.AddSensor(SensorObject(objectNumber=obj, outputVariableType=OVT.Force,
                                                 storeInternal=True, writeToFile=False))
        s["caster_state"] = mbs.AddSensor(SensorNode(nodeNumber=self.caster_state,
                                                     outputVariableType=OVT.Coordinates,
                                                     storeInternal=True, writeToFile=False))

    # ------------------------------------------------------------------ start in equilibrium
    def _settle(self, initial: MinimalState, engaged: bool) -> None:
        """Pitch the start to the caster deflection carrying the t = 0 loads (module docstring)."""
        mbs = self.mbs
        mbs.SetObjectParameter(self.pitch_lock, "activeConnector", True)
        mbs.SetObjectParameter(self.caster, "activeConnector", False)
        mbs.Assemble()
        ss = exu.SimulationSettings()
        ss.timeIntegration.numberOfSteps, ss.timeIntegration.endTime = 1, 1e-5  # (1e-9: ill-conditioned)
        ss.timeIntegration.verboseMode = 0
        ss.solution.file.write = False
        ss.solution.sensors.active = False
        mbs.SolveDynamic(ss, showHints=False)
        moment = -float(np.ravel(mbs.GetObjectOutput(self.pitch_lock, OVT.Force))[0])  # on the chassis
        b = caster_axle(self.params)[0] - self.params.chair.axle_x
        need = moment / b  # caster force that replaces the lock
        k = self.params.pitch.caster_stiffness
        contact = need > 0.0
        self.pitch0 = self._pitch_for_gap(-need / k) if contact else 0.0
        q, qd = self.full_state(initial)
        for i, n in enumerate(BODIES):
            mbs.SetNodeParameter(self.node[n], "initialCoordinates", list(q[3 * i : 3 * i + 3]))
            mbs.SetNodeParameter(self.node[n], "initialVelocities", list(qd[3 * i : 3 * i + 3]))
        mbs.SetObjectParameter(self.pitch_lock, "activeConnector", False)
        mbs.SetObjectParameter(self.caster, "activeConnector", contact)
        mbs.SetNodeParameter(self.caster_state, "initialCoordinates", [float(contact), -np.inf, 0.0])
        mbs.SetNodeParameter(self.clutch_state, "initialCoordinates", clutch_state(engaged))
        mbs.Assemble()
        self.settle_force = need

    def _pitch_for_gap(self, gap: float) -> float:
        """Pitch [rad] about the axle at which the caster gap is ``gap`` [m] (Newton)."""
        c = self.params.chair
        ax, ay = c.axle_x, c.axle_y
        cx, cy = caster_axle(self.params)
        theta = 0.0
        for _ in range(8):
            y = ay + _rotate(theta, cx - ax, cy - ay)[1]
            dy = _rotate(theta, cx - ax, cy - ay)[0]
            theta -= (y - self.caster_plane_y - gap) / dy
        return theta

    def stop_beyond(self, limit: float, at_lift: bool = False) -> Callable[[object, float], bool]:
        """A pre-step test that is True (end the simulation) at the first step whose pitch
        exceeds ``limit`` [rad]: the chair has tipped over backwards; ``tipped_at`` [s] records
        when (None if never). With ``at_lift`` it is True already when the casters leave the
        ground (a probe: does the cycle lift them?)."""
        node = self.node["chassis"]
        self.tipped_at = None

        def stop(mbs, t: float) -> bool:
            if at_lift and mbs.systemData.GetDataCoordinates()[CASTER_CONTACT] < 0.5:
                return True
            if mbs.GetNodeOutput(node, OVT.Coordinates)[2] > limit:
                self.tipped_at = t
                return True
            return False

        return stop

    # ------------------------------------------------------------------ states
    def full_state(self, s: MinimalState) -> tuple[np.ndarray, np.ndarray]:
        """Coordinates and velocities of the five bodies at ``s`` (gamma relative to the chassis,
        x the rear axle's travel), the chassis pitched by ``pitch0`` about the axle at rest."""
        q, qd = super().full_state(s)
        cx, cy = self.chassis_com
        q[0:2] += (cx, cy)  # the chassis node sits at its CoM, not at the shoulder
        ax, ay = s.x + self.params.chair.axle_x, self.params.chair.axle_y
        th = self.pitch0
        for i, n in enumerate(BODIES):
            if n == "wheel":
                continue
            k = 3 * i
            rx, ry = _rotate(th, q[k] - ax, q[k + 1] - ay)
            q[k], q[k + 1] = ax + rx, ay + ry
            q[k + 2] += th
            qd[k], qd[k + 1] = _rotate(th, qd[k] - s.x_dot, qd[k + 1])
            qd[k] += s.x_dot  # the axle moves along the ground; the rest turns with the chassis
        return q, qd

    def minimal(self, q: np.ndarray, qd: np.ndarray) -> MinimalState:
        """gamma relative to the chassis, x of the rear axle (arrays of shape (..., 15))."""
        q, qd = np.asarray(q), np.asarray(qd)
        return MinimalState(0.5 * np.pi - (q[..., 14] - q[..., 2]), -(qd[..., 14] - qd[..., 2]),
                            q[..., 3] - self.params.chair.axle_x, qd[..., 3])

    def clutch_slip(self, mbs) -> float:
        """Slip i_r R_w gamma_dot - R_w omega_rel [m/s], rotations relative to the chassis."""
        w, lv, c = (mbs.GetNodeOutput(self.node[n], OVT.Coordinates_t)[2]
                    for n in ("wheel", "lever", "chassis"))
        return self.coupled_speed(c - lv) - self.params.chair.eom_radius * (c - w)

    def minimal_accelerations(self, data: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """gamma_ddot (relative to the chassis) [rad/s^2] and the axle's x_ddot [m/s^2]."""
        return -(data["qdd_lever"][:, 3] - data["qdd_chassis"][:, 3]), data["qdd_wheel"][:, 1]

    def caster_gap(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gap [m] of the caster axle above its contact height and its rate [m/s], per sample."""
        q, qd = np.atleast_2d(q), np.atleast_2d(qd)
        lx, ly = self.caster_local
        rx, ry = _rotate_arrays(q[:, 2], lx, ly)
        return q[:, 1] + ry - self.caster_plane_y, qd[:, 1] + qd[:, 2] * rx

    def extra_series(self, data: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """pitch [rad], caster and rear-wheel normal forces [N] and the caster contact flag."""
        contact = data["caster_state"][:, 1] > 0.5  # the node's first data coordinate
        return {"pitch": data["q_chassis"][:, 3],
                "caster_force": np.where(contact, -data["caster_force"][:, 2], 0.0),
                "rear_force": -data["support"][:, 1],
                "caster_contact": contact}

    def constraint_violation(self, q: np.ndarray) -> np.ndarray:
        """Largest position-level constraint violation [m] per sample: joints, support, rolling."""
        q = np.atleast_2d(q)
        R, c = self.params.chair.eom_radius, self.params.chair
        parts = [np.linalg.norm(a - b, axis=1) for a, b in self.joint_positions(q).values()]
        parts += [np.abs(q[:, 4] - c.axle_y), np.abs(q[:, 3] + R * q[:, 5] + self.rolling_offset)]
        return np.max(np.stack(parts), axis=0)

    def energies(self, q: np.ndarray, qd: np.ndarray,
                 contact: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Kinetic and potential energy [J]: gravity and the caster spring while in ``contact``
        (a flag per sample; default: while compressed)."""
        T, V = super().energies(q, qd)
        gap, _ = self.caster_gap(q, qd)
        on = gap < 0.0 if contact is None else np.asarray(contact, bool)
        return T, V + np.where(on, 0.5 * self.params.pitch.caster_stiffness * gap**2, 0.0)


def _rotate_arrays(theta: np.ndarray, x: float, y: float) -> tuple[np.ndarray, np.ndarray]:
    c, s = np.cos(theta), np.sin(theta)
    return c * x - s * y, s * x + c * y


class HeldChair:
    """The pitch model at rest with the lever held at gamma [rad] and the wheels held by the
    clutch (position-level locks of wheel and lever rotation relative to the chassis), the
    casters a linear spring (both ways), no rolling resistance: Exudyn's static solver gives
    the normal forces on any slope phi [rad]."""

    def __init__(self, p: Params, gear: float, gamma: float, sensors: bool = False):
        self.model = m = PitchChairModel(p, gear, 0.0, initial=MinimalState(gamma, 0.0, 0.0, 0.0),
                                         clutch_engaged=False, sensors=sensors, settle=False)
        mbs = m.mbs
        rows = np.zeros((2, 9))
        rows[0, [REL[0], REL[2]]] = [1.0, -1.0]  # theta_w - theta_c
        rows[1, [REL[1], REL[2]]] = [1.0, -1.0]  # theta_l - theta_c
        q, _ = m.full_state(MinimalState(gamma, 0.0, 0.0, 0.0))
        offset = [q[5] - q[2], q[14] - q[2]]
        mbs.AddObject(ObjectConnectorCoordinateVector(
            markerNumbers=[mbs.AddMarker(MarkerNodeCoordinates(nodeNumber=m.ground)), m.grouped],
            scalingMarker1=rows, offset=offset))
        mbs.SetLoadParameter(m.rolling_load, "loadVector", [0.0, 0.0, 0.0])
        mbs.Assemble()
        self.ss = ss = exu.SimulationSettings()
        ss.staticSolver.verboseMode = 0
        ss.solution.file.write = False
        ss.solution.sensors.active = False
        ss.staticSolver.newton.relativeTolerance = 1e-12

    def forces(self, phi: float) -> tuple[float, float, float]:
        """(caster normal force [N], rear normal force [N], pitch [rad]) on the slope phi [rad]."""
        m = self.model
        mbs, g = m.mbs, m.params.gravity
        for ld in m.gravity_loads:
            mbs.SetLoadParameter(ld, "loadVector", [-g * math.sin(phi), -g * math.cos(phi), 0.0])
        mbs.Assemble()  # static solves start from the initial (level) state
        if not mbs.SolveStatic(self.ss, showHints=False):
            raise RuntimeError("Exudyn static solve of the held chair failed")
        caster = -float(np.ravel(mbs.GetObjectOutput(m.caster, OVT.Force))[1])
        rear = float(np.ravel(mbs.GetObjectOutput(m.support, OVT.Force))[0])  # the static solver's
        # multipliers have the opposite sign of the dynamic solver's (Exudyn 1.13)
        return caster, rear, float(mbs.GetNodeOutput(m.node["chassis"], OVT.Coordinates)[2])

    def tipping_slope(self, hi: float = 0.6) -> float:
        """Slope [rad] at which the caster force passes zero (Brent's method on static solves)."""
        from scipy.optimize import brentq

        return float(brentq(lambda phi: self.forces(phi)[0], 0.0, hi, xtol=1e-10))
