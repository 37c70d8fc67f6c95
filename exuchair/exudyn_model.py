"""Redundant-coordinate 2D Exudyn model of the lever wheelchair (paper Sec. 2.1, Fig. 1).

Five planar rigid bodies, each with its own absolute coordinates (x, y, theta) of a
NodeRigidBody2D placed at the body's centre of mass, local x axis along the link:

    chassis      trunk + chair frame, node at the shoulder; held on the ground line (y = 0,
                 theta = 0 by coordinate constraints), free to move in x
    wheel        both rear wheels, node at the axle (revolute joint to the chassis), rolling
                 without slip: x_wheel + R_w theta_wheel = const
    upper_arm    shoulder -> elbow      (revolute joints at shoulder and elbow)
    forearm      elbow -> grip on lever (revolute joint at the hand)
    lever        pivot -> grip          (revolute joint at the pivot on the chassis); its mass
                 and inertia include the part lumped at the grip (Lever.rigid_body)

The one-way clutch (exuchair.clutch) is a velocity-level coordinate constraint
omega_wheel = i_r * omega_lever (Eq. 1; both angular velocities counter-clockwise positive,
so the lever's clockwise gamma_dot drives the wheel's clockwise forward roll), switched on
and off by the physics; its state is the data coordinates of a NodeGenericData.

Frame and loads follow exuchair.dynamics: x forward along the ground, y up, origin at the
shoulder at x = 0; on a slope phi (> 0 uphill) gravity is tilted, g = -g (sin phi, cos phi);
rolling resistance is the constant force -F_r on the chassis; the EMA torque
a_ago tau_ago_max + a_ant tau_ant_max (Eqs. 10-11) acts on the lever, clockwise positive.
Masses and inertias are both sides lumped (SPEC); Table 1's lever inertia is about the pivot,
so the body gets I_pivot - m c^2 about its CoM. The wheel rolls with the radius of the
equations of motion (Wheelchair.eom_radius, = wheel_radius unless wheel_radius_eom is set), so
each phase of this model has the same physics as exuchair.dynamics.

Signs of the recorded joint forces [N], chair frame: ``hand`` is the force of the hand on the
lever, ``elbow`` the force of the upper arm on the forearm, ``shoulder`` the force of the trunk
on the upper arm, ``pivot`` the force of the chassis on the lever.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import exudyn as exu
import numpy as np
from exudyn.itemInterface import (
    LoadForceVector,
    LoadMassProportional,
    LoadTorqueVector,
    MarkerBodyMass,
    MarkerBodyPosition,
    MarkerBodyRigid,
    MarkerNodeCoordinate,
    NodeGenericData,
    NodePointGround,
    NodeRigidBody2D,
    ObjectConnectorCoordinate,
    ObjectJointRevolute2D,
    ObjectRigidBody2D,
    SensorNode,
    SensorObject,
)

from exuchair.kinematics import fourbar
from exuchair.params import Params

BODIES = ("chassis", "wheel", "upper_arm", "forearm", "lever")
JOINTS = ("shoulder", "elbow", "hand", "pivot", "axle")
# Data coordinates of the clutch state node: engaged (1) or free (0); the end time [s] of the
# step of the last switch and its estimated time [s] (-inf and 0 before the first switch).
CLUTCH_ENGAGED = 0  # (offsets of the other two: exuchair.switching)

OVT = exu.OutputVariableType

TorqueFunction = Callable[[float, float, float], float]
"""tau(t [s], gamma [rad], gamma_dot [rad/s]) -> net lever torque [N m], clockwise positive."""


def clutch_state(engaged: bool) -> list[float]:
    """Initial data coordinates of the clutch state node: no switch yet."""
    return [1.0 if engaged else 0.0, -np.inf, 0.0]


def lever_theta(gamma):
    """Rotation theta [rad] of the lever body (from the x axis, counter-clockwise) at the lever
    angle gamma [rad] (from the upward vertical, clockwise); omega_lever = -gamma_dot."""
    return 0.5 * np.pi - gamma


def lever_gamma(theta):
    """Lever angle gamma [rad] of the lever body's rotation theta [rad]; inverse of lever_theta."""
    return 0.5 * np.pi - theta


@dataclass(frozen=True)
class MinimalState:
    """The OCP's coordinates: lever angle [rad] and speed [rad/s], chair position [m], speed [m/s]."""

    gamma: float
    gamma_dot: float
    x: float
    x_dot: float


@dataclass(frozen=True)
class BodyData:
    """Mass [kg], inertia about the CoM [kg m^2] and joint positions in body coordinates [m]."""

    mass: float
    inertia: float
    proximal: tuple[float, float]
    distal: tuple[float, float]


class ChairModel:
    """The Exudyn multibody system of one parameter set, gear ratio i_r [-] and slope phi [rad].

    ``torque`` gives the net EMA torque on the lever; it can be replaced at any time (e.g. by a
    test) and is called from Exudyn's load user function with the current lever state.
    exuchair.pitch_model.PitchChairModel overrides the support, clutch and torque steps.
    """

    ACCELERATIONS = ("lever", "chassis")  # bodies whose accelerations the sensors store

    def __init__(
        self,
        p: Params,
        gear: float,
        phi: float = 0.0,
        torque: TorqueFunction | None = None,
        initial: MinimalState | None = None,
        clutch_engaged: bool = True,
        sensors: bool = False,
    ):
        self.params, self.gear, self.phi = p, float(gear), float(phi)
        self.torque: TorqueFunction = torque or (lambda t, g, gd: 0.0)
        self.fourbar = fourbar(p)
        self.body = self._body_data()
        self.sc = exu.SystemContainer()
        self.mbs = self.sc.AddSystem()
        self.sensors: dict[str, int] = {}
        if initial is None:
            initial = self._reference_state()
        elif clutch_engaged:
            initial = self.engaged(initial)
        self._build(initial, clutch_engaged, sensors)

    # ------------------------------------------------------------------ construction
    def _body_data(self) -> dict[str, BodyData]:
        p, g = self.params, self.fourbar.geometry
        u, c = p.user, p.chair
        lever_mass, lever_com, lever_inertia = p.lever.rigid_body()
        # A massless lever (A0) is fine: the pivot and hand joints fix all three of its coordinates.
        return {
            # chassis: node at the shoulder; y and theta are held, so its inertia is immaterial
            "chassis": BodyData(p.carried_mass, 1.0, (0.0, 0.0), (c.axle_x, c.axle_y)),
            "wheel": BodyData(c.wheel_mass, c.wheel_inertia, (0.0, 0.0), (0.0, 0.0)),
            "upper_arm": BodyData(
                u.upper_arm.mass,
                u.upper_arm.inertia,
                (-g.upper_arm_com, 0.0),
                (g.upper_arm - g.upper_arm_com, 0.0),
            ),
            "forearm": BodyData(
                u.forearm.mass, u.forearm.inertia, (-g.forearm_com, 0.0), (g.forearm - g.forearm_com, 0.0)
            ),
            "lever": BodyData(lever_mass, lever_inertia, (-lever_com, 0.0), (g.hand - lever_com, 0.0)),
        }

    def coupled_speed(self, gamma_dot):
        """Chair speed [m/s] that the lever speed gamma_dot [rad/s] drives through the engaged
        clutch: x_dot = i_r R_w gamma_dot (Eq. 1)."""
        return self.gear * self.params.chair.eom_radius * gamma_dot

    def engaged(self, s: MinimalState) -> MinimalState:
        """``s`` with x_dot := i_r R_w gamma_dot (Eq. 1), consistent with the engaged clutch."""
        return MinimalState(s.gamma, s.gamma_dot, s.x, self.coupled_speed(s.gamma_dot))

    def _build(self, initial: MinimalState, clutch_engaged: bool, sensors: bool) -> None:
        """Exudyn's order (as in its TestModels): nodes and bodies, markers and joints, the
        clutch, loads, sensors, Assemble."""
        q0, qd0 = self.full_state(initial)
        self._add_bodies(q0, qd0)
        self._add_joints(q0)
        self._add_clutch(clutch_engaged)
        self._add_loads()
        if sensors:
            self._add_sensors()
        self.mbs.Assemble()
        self.index = {n: self.mbs.GetNodeODE2Index(self.node[n]) for n in BODIES}  # first coordinate

    def _add_bodies(self, q0: np.ndarray, qd0: np.ndarray) -> None:
        """The ground node, one NodeRigidBody2D per body at its CoM (initial state q0, qd0),
        then the rigid bodies."""
        mbs = self.mbs
        self.ground = mbs.AddNode(NodePointGround())
        self.node = {
            name: mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[0.0, 0.0, 0.0],
                                              initialCoordinates=list(q0[3 * i : 3 * i + 3]),
                                              initialVelocities=list(qd0[3 * i : 3 * i + 3])))
            for i, name in enumerate(BODIES)
        }
        self.obj = {
            name: mbs.AddObject(ObjectRigidBody2D(nodeNumber=self.node[name], mass=self.body[name].mass,
                                                  inertia=self.body[name].inertia))
            for name in BODIES
        }

    def _position_marker(self, body: str, local: tuple[float, float]) -> int:
        return self.mbs.AddMarker(MarkerBodyPosition(bodyNumber=self.obj[body], localPosition=[*local, 0.0]))

    def _coordinate_marker(self, node: int, k: int) -> int:
        return self.mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=node, coordinate=k))

    def chassis_point(self, point: tuple[float, float]) -> tuple[float, float]:
        """A chair-frame point [m] (shoulder at the origin) in the chassis body's coordinates."""
        sx, sy = self.body["chassis"].proximal  # the shoulder in body coordinates
        return (point[0] + sx, point[1] + sy)

    def _add_joints(self, q0: np.ndarray) -> None:
        """The constraints that always hold: revolute joints at shoulder, elbow, hand, pivot and
        axle; then the support on the ground."""
        mbs, B, geo = self.mbs, self.body, self.fourbar.geometry
        # Joint marker pairs [m0, m1]: Exudyn's joint force acts on body m0 (see module docstring).
        self.joint_points = {
            "shoulder": (("upper_arm", B["upper_arm"].proximal), ("chassis", B["chassis"].proximal)),
            "elbow": (("forearm", B["forearm"].proximal), ("upper_arm", B["upper_arm"].distal)),
            "hand": (("lever", B["lever"].distal), ("forearm", B["forearm"].distal)),
            "pivot": (("lever", B["lever"].proximal), ("chassis", self.chassis_point(geo.pivot))),
            "axle": (("wheel", (0.0, 0.0)), ("chassis", B["chassis"].distal)),
        }
        self.joint = {
            name: mbs.AddObject(ObjectJointRevolute2D(markerNumbers=[self._position_marker(*a),
                                                                     self._position_marker(*b)]))
            for name, (a, b) in self.joint_points.items()
        }
        self._add_support(q0)

    def _add_support(self, q0: np.ndarray) -> None:
        """The chassis on the ground line (y = 0, theta = 0); the wheel rolling without slip."""
        mbs = self.mbs
        g0 = self._coordinate_marker(self.ground, 0)
        self.ground_constraints = [
            mbs.AddObject(ObjectConnectorCoordinate(
                markerNumbers=[g0, self._coordinate_marker(self.node["chassis"], k)]))
            for k in (1, 2)
        ]
        self._add_rolling(q0)

    def _add_rolling(self, q0: np.ndarray) -> None:
        """The wheel rolling without slip: x_w + R_w theta_w = const (R_w of the equations)."""
        R = self.params.chair.eom_radius
        self.rolling_offset = -(q0[3] + R * q0[5])
        wheel = self.node["wheel"]
        # as  (-R_w) theta_w - x_w - offset = 0
        self.rolling = self.mbs.AddObject(ObjectConnectorCoordinate(
            markerNumbers=[self._coordinate_marker(wheel, 0), self._coordinate_marker(wheel, 2)],
            factor1=-R, offset=self.rolling_offset))

    def _add_clutch(self, engaged: bool) -> None:
        """The one-way clutch, velocity level: i_r omega_lever - omega_wheel = 0 (Eq. 1), and the
        node holding its state; exuchair.clutch switches both."""
        state = clutch_state(engaged)
        self.clutch_state = self.mbs.AddNode(NodeGenericData(initialCoordinates=state,
                                                             numberOfDataCoordinates=len(state)))
        wheel, lever = self.node["wheel"], self.node["lever"]
        markers = [self._coordinate_marker(wheel, 2), self._coordinate_marker(lever, 2)]
        self.clutch = self.mbs.AddObject(ObjectConnectorCoordinate(
            markerNumbers=markers, factor1=self.gear, velocityLevel=True, activeConnector=bool(engaged)))

    def _add_loads(self) -> None:
        """Tilted gravity on every body, rolling resistance on the chassis (``rolling_point``),
        the EMA torque on the lever (a user function calling ``self.torque``)."""
        mbs, p = self.mbs, self.params
        gvec = [-p.gravity * np.sin(self.phi), -p.gravity * np.cos(self.phi), 0.0]
        self.gravity_loads = [
            mbs.AddLoad(LoadMassProportional(markerNumber=mbs.AddMarker(MarkerBodyMass(bodyNumber=self.obj[n])),
                                             loadVector=gvec))
            for n in BODIES
        ]
        self.gravity_vector = np.array(gvec[:2])
        rolling = [-p.chair.rolling_resistance, 0.0, 0.0]
        self.rolling_load = mbs.AddLoad(LoadForceVector(
            markerNumber=self._position_marker(*self.rolling_point()), loadVector=rolling))
        self._add_lever_torque()

    def rolling_point(self) -> tuple[str, tuple[float, float]]:
        """Body and local point [m] where the rolling resistance acts (the shoulder)."""
        return "chassis", (0.0, 0.0)

    def _add_lever_torque(self) -> None:
        """The EMA torque on the lever, clockwise positive; with the chassis held, its reaction
        on the trunk is taken by the ground line."""
        mbs = self.mbs
        n_lever = self.node["lever"]

        def lever_torque(mbs_, t, load_vector):
            th = float(mbs_.GetNodeOutput(n_lever, OVT.Coordinates)[2])  # floats: numpy scalars are slow here
            om = float(mbs_.GetNodeOutput(n_lever, OVT.Coordinates_t)[2])
            return [0.0, 0.0, -self.torque(t, lever_gamma(th), -om)]  # clockwise tau is -tau about z

        self.torque_load = mbs.AddLoad(LoadTorqueVector(
            markerNumber=mbs.AddMarker(MarkerBodyRigid(bodyNumber=self.obj["lever"])),
            loadVector=[0.0, 0.0, 0.0], loadVectorUserFunction=lever_torque))

    def _reference_state(self) -> MinimalState:
        lo, hi = self.fourbar.feasible_interval()
        return MinimalState(0.5 * (lo + hi), 0.0, 0.0, 0.0)

    # ------------------------------------------------------------------ sensors
    def _add_sensors(self) -> None:
        """Internally stored sensors of every node (coordinates, velocities; accelerations of
        lever and chassis), every joint force and the clutch multiplier (the lever torque is
        recomputed afterwards: a load sensor would call the Python user function once more)."""
        mbs, s = self.mbs, self.sensors
        for n in BODIES:
            kinds = [(OVT.Coordinates, "q"), (OVT.Coordinates_t, "qd")]
            if n in self.ACCELERATIONS:
                kinds.append((OVT.Coordinates_tt, "qdd"))
            for ovt, tag in kinds:
                s[f"{tag}_{n}"] = mbs.AddSensor(SensorNode(nodeNumber=self.node[n], outputVariableType=ovt,
                                                           storeInternal=True, writeToFile=False))
        for j in JOINTS:
            s[f"force_{j}"] = mbs.AddSensor(SensorObject(objectNumber=self.joint[j],
                                                         outputVariableType=OVT.Force,
                                                         storeInternal=True, writeToFile=False))
        s["clutch"] = mbs.AddSensor(SensorObject(objectNumber=self.clutch, outputVariableType=OVT.Force,
                                                 storeInternal=True, writeToFile=False))
        s["clutch_state"] = mbs.AddSensor(SensorNode(nodeNumber=self.clutch_state,
                                                     outputVariableType=OVT.Coordinates,
                                                     storeInternal=True, writeToFile=False))

    # ------------------------------------------------------------------ clutch and series
    def clutch_slip(self, mbs) -> float:
        """Slip i_r R_w gamma_dot - x_dot [m/s] of the current state (Eq. 1)."""
        gamma_dot = -mbs.GetNodeOutput(self.node["lever"], OVT.Coordinates_t)[2]
        x_dot = mbs.GetNodeOutput(self.node["chassis"], OVT.Coordinates_t)[0]
        return self.coupled_speed(gamma_dot) - x_dot

    def clutch_drive_torque(self, mbs) -> float:
        """Forward drive torque T_w [N m] that the engaged clutch applies to the wheel."""
        return -float(np.ravel(mbs.GetObjectOutput(self.clutch, OVT.Force))[0])

    def minimal_accelerations(self, data: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """gamma_ddot [rad/s^2] and x_ddot [m/s^2] from the stored sensor data (time in column 0)."""
        return -data["qdd_lever"][:, 3], data["qdd_chassis"][:, 1]  # omega_lever = -gamma_dot

    def extra_series(self, data: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Model-specific time series from the stored sensor data (none here)."""
        return {}

    # ------------------------------------------------------------------ states
    def full_state(self, s: MinimalState) -> tuple[np.ndarray, np.ndarray]:
        """Absolute coordinates and velocities of the five bodies (order BODIES, (x, y, theta)
        each; m, rad, m/s, rad/s) consistent with every joint, rolling and the clutch at the
        minimal state ``s`` (the chair at x, the chain closed at gamma)."""
        g, p = self.fourbar.geometry, self.params
        al, be, da, db = self.fourbar.at(float(s.gamma))
        gm, gd, x, xd = s.gamma, s.gamma_dot, s.x, s.x_dot
        R = p.chair.eom_radius
        cu, lu, cf = g.upper_arm_com, g.upper_arm, g.forearm_com
        cl = p.lever.rigid_body()[1]  # the lever body's CoM, grip part included
        ad, fd = da * gd, (da + db) * gd  # angular speeds of arm and forearm
        fa = al + be
        px, py = g.pivot
        q = np.array([
            x, 0.0, 0.0,  # chassis
            x + p.chair.axle_x, p.chair.axle_y, -x / R,  # wheel, rolling without slip
            x + cu * np.sin(al), -cu * np.cos(al), al - 0.5 * np.pi,  # upper arm
            x + lu * np.sin(al) + cf * np.sin(fa), -lu * np.cos(al) - cf * np.cos(fa), fa - 0.5 * np.pi,
            x + px + cl * np.sin(gm), py + cl * np.cos(gm), lever_theta(gm),  # lever
        ])
        qd = np.array([
            xd, 0.0, 0.0,
            xd, 0.0, -xd / R,
            xd + cu * np.cos(al) * ad, cu * np.sin(al) * ad, ad,
            xd + lu * np.cos(al) * ad + cf * np.cos(fa) * fd, lu * np.sin(al) * ad + cf * np.sin(fa) * fd, fd,
            xd + cl * np.cos(gm) * gd, -cl * np.sin(gm) * gd, -gd,
        ])
        return q, qd

    def minimal(self, q: np.ndarray, qd: np.ndarray) -> MinimalState:
        """The OCP's coordinates read from full coordinates/velocities (arrays of shape (..., 15))."""
        q, qd = np.asarray(q), np.asarray(qd)
        return MinimalState(lever_gamma(q[..., 14]), -qd[..., 14], q[..., 0], qd[..., 0])

    def set_initial_state(self, s: MinimalState, clutch_engaged: bool) -> None:
        """Start a simulation from ``s``; every velocity is made consistent with all constraints,
        including the clutch when it starts engaged (x_dot := i_r R_w gamma_dot)."""
        if clutch_engaged:
            s = self.engaged(s)
        q, qd = self.full_state(s)
        mbs = self.mbs
        for i, n in enumerate(BODIES):
            mbs.SetNodeParameter(self.node[n], "initialCoordinates", list(q[3 * i : 3 * i + 3]))
            mbs.SetNodeParameter(self.node[n], "initialVelocities", list(qd[3 * i : 3 * i + 3]))
        self.rolling_offset = -(q[3] + self.params.chair.eom_radius * q[5])
        mbs.SetObjectParameter(self.rolling, "offset", self.rolling_offset)
        mbs.SetObjectParameter(self.clutch, "activeConnector", bool(clutch_engaged))
        mbs.SetNodeParameter(self.clutch_state, "initialCoordinates", clutch_state(clutch_engaged))
        mbs.Assemble()

    # ------------------------------------------------------------------ post-processing
    def joint_positions(self, q: np.ndarray) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Both bodies' points [m] of each revolute joint from coordinates of shape (n, 15)."""
        q = np.atleast_2d(q)
        out = {}
        for j, ((b0, l0), (b1, l1)) in self.joint_points.items():
            out[j] = (self._point(q, b0, l0), self._point(q, b1, l1))
        return out

    def _point(self, q: np.ndarray, body: str, local: tuple[float, float]) -> np.ndarray:
        i = 3 * BODIES.index(body)
        c, s = np.cos(q[:, i + 2]), np.sin(q[:, i + 2])
        return np.stack(
            [q[:, i] + c * local[0] - s * local[1], q[:, i + 1] + s * local[0] + c * local[1]], axis=1
        )

    def constraint_violation(self, q: np.ndarray) -> np.ndarray:
        """Largest position-level constraint violation [m] per sample: joints, ground line and
        rolling (angles of the chassis are weighted by the wheel radius)."""
        q = np.atleast_2d(q)
        R = self.params.chair.eom_radius
        parts = [np.linalg.norm(a - b, axis=1) for a, b in self.joint_positions(q).values()]
        parts += [np.abs(q[:, 1]), R * np.abs(q[:, 2]), np.abs(q[:, 3] + R * q[:, 5] + self.rolling_offset)]
        return np.max(np.stack(parts), axis=0)

    def energies(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Kinetic and potential energy [J] of all bodies for samples of shape (n, 15)."""
        q, qd = np.atleast_2d(q), np.atleast_2d(qd)
        T = np.zeros(q.shape[0])
        V = np.zeros(q.shape[0])
        for i, n in enumerate(BODIES):
            b = self.body[n]
            v = qd[:, 3 * i : 3 * i + 3]
            T += 0.5 * b.mass * (v[:, 0] ** 2 + v[:, 1] ** 2) + 0.5 * b.inertia * v[:, 2] ** 2
            V -= b.mass * (self.gravity_vector[0] * q[:, 3 * i] + self.gravity_vector[1] * q[:, 3 * i + 1])
        return T, V
