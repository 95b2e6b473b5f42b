"""The rigid-body model of a CDSM: links and joints -> Pinocchio, dynamics, regressor.

Follows Pinocchio's split: :class:`Robot` holds the constant description (the
``pin.Model``, the cable routing, the drives); the one ``pin.Data`` it owns is
scratch space reused every call, so a ``Robot`` is not meant to be shared
between threads.  robot.yaml's schema and the Robot built from it are in
cdsm_core/model/robot_file.py.

Equation numbers refer to Lou et al., Sensors 2021, 21, 1623.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from cdsm_core.model._cable_kernel import chain_arrays, frame_placements
from cdsm_core.model.ball_screw import BallScrewDrive
from cdsm_core.config import ConfigError
from cdsm_core.model.cables import CableModel
from cdsm_core.model.rotations import rotation_to_quaternion

AXES = {'x': np.array([1.0, 0.0, 0.0]), 'y': np.array([0.0, 1.0, 0.0]),
        'z': np.array([0.0, 0.0, 1.0])}
# Pinocchio's dynamic parameters per body: [m, mc_x, mc_y, mc_z, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]
# (inertia about the joint frame origin).  For a joint about `axis`, the paper's
# Appendix B keeps m, m r_b, m r_c, I_aa with (a, b, c) cyclic: y -> (m, m r_z, m r_x, I_yy).
PLANAR_COLUMNS = {'x': (0, 2, 3, 4), 'y': (0, 3, 1, 6), 'z': (0, 1, 2, 9)}
PLANAR_NAMES = {'x': ('m', 'm_r_y', 'm_r_z', 'I_xx'), 'y': ('m', 'm_r_z', 'm_r_x', 'I_yy'),
                'z': ('m', 'm_r_x', 'm_r_y', 'I_zz')}


@dataclass(frozen=True)
class LinkSpec:
    """One link and the revolute joint that carries it (joint k sits at frame O_{k-1})."""

    name: str
    axis: str                 # 'x', 'y' or 'z' of the joint frame
    origin_xyz: np.ndarray    # joint frame in the parent link frame [m]
    origin_rpy: np.ndarray    # constant offset rotation (the paper's alpha_k1, alpha_k2) [rad]
    mass: float               # [kg]
    com: np.ndarray           # r_{k,C_k}^k [m]
    inertia: np.ndarray       # 3x3 about the centre of mass, link frame [kg m^2]


@dataclass(frozen=True)
class EndEffector:
    link: int                 # 1-based link index
    xyz: np.ndarray           # tool point in the link frame
    approach_axis: np.ndarray  # unit vector of the plug's central axis in the link frame


@dataclass(frozen=True)
class JointLimits:
    """Every joint's limits as arrays (n,), in joint order: ``Robot.joint_limits``."""

    lower: np.ndarray         # [rad]
    upper: np.ndarray         # [rad]
    velocity: np.ndarray      # |q'| bound [rad/s]
    acceleration: np.ndarray  # |q''| bound [rad/s^2]

    def __post_init__(self):
        for name in ('lower', 'upper', 'velocity', 'acceleration'):
            array = np.array(getattr(self, name), dtype=float)
            array.setflags(write=False)
            object.__setattr__(self, name, array)
        if not (self.lower.shape == self.upper.shape == self.velocity.shape == self.acceleration.shape
                and self.lower.ndim == 1):
            raise ValueError('joint limits need one lower, upper, velocity and acceleration per joint')
        if np.any(self.upper <= self.lower) or np.any(self.velocity <= 0) or np.any(self.acceleration <= 0):
            raise ValueError('joint limits need lower < upper and positive velocity and acceleration')

    @property
    def middle(self) -> np.ndarray:
        """The middle of every joint's range [rad]."""
        return 0.5 * (self.lower + self.upper)


def _rotation_from_rpy(rpy: np.ndarray) -> np.ndarray:
    return pin.rpy.rpyToMatrix(float(rpy[0]), float(rpy[1]), float(rpy[2]))


class Robot:
    """An n-DOF, m-cable CDSM: rigid-body dynamics (1), cables (3)-(5), drives (8)-(9), and
    the joint limits its config states (:attr:`joint_limits`, :class:`JointLimits`)."""

    def __init__(self, links: list[LinkSpec], gravity: np.ndarray, viscous_friction: np.ndarray,
                 friction_parameters: str, cables: CableModel, drive: BallScrewDrive,
                 end_effector: EndEffector, name: str = 'cdsm', source: str | None = None, *,
                 joint_limits: JointLimits):
        self.name = name
        self.source = source
        self.links = list(links)
        self.n = len(links)
        self.link_names = [link.name for link in links]
        self.joint_names = [f'joint_{k + 1}' for k in range(self.n)]
        self.viscous_friction = np.asarray(viscous_friction, dtype=float).copy()
        self.friction_parameters = friction_parameters
        self.cables = cables
        self.m = cables.m
        self.cable_names = cables.names
        self.drive = drive
        self.end_effector = end_effector
        if joint_limits.lower.shape != (self.n,):
            raise ValueError(f'joint limits for {joint_limits.lower.shape[0]} joints, the robot has {self.n}')
        self.joint_limits = joint_limits

        model = pin.Model()
        model.name = name
        model.gravity = pin.Motion(np.asarray(gravity, dtype=float), np.zeros(3))
        parent = 0
        joint_models = {'x': pin.JointModelRX, 'y': pin.JointModelRY, 'z': pin.JointModelRZ}
        for k, link in enumerate(links):
            placement = pin.SE3(_rotation_from_rpy(link.origin_rpy), np.asarray(link.origin_xyz, float))
            joint_id = model.addJoint(parent, joint_models[link.axis](), placement, self.joint_names[k])
            model.appendBodyToJoint(joint_id, pin.Inertia(link.mass, np.asarray(link.com, float),
                                                          np.asarray(link.inertia, float)), pin.SE3.Identity())
            model.addBodyFrame(link.name, joint_id, pin.SE3.Identity(), 0)
            parent = joint_id
        ee = end_effector
        self._ee_frame = model.addFrame(pin.Frame('end_effector', ee.link, model.getFrameId(self.link_names[ee.link - 1]),
                                                  pin.SE3(np.eye(3), np.asarray(ee.xyz, float)),
                                                  pin.FrameType.OP_FRAME))
        # Armature stays zero: the drives are modelled separately, through (8)-(9).
        self.model = model
        self.data = model.createData()
        self._lower = np.tril_indices(self.n, -1)
        self._chain = None
        self.cables.bind(model)

        self._planar_axis = self._common_axis()
        if self._planar_axis is None:
            raise ConfigError('robot.links', 'the Appendix B parameter vector needs parallel joint axes', source)
        columns = PLANAR_COLUMNS[self._planar_axis]
        self._regressor_columns = np.array([10 * k + c for k in range(self.n) for c in columns])
        self._pi_inertial = np.concatenate([self._link_parameters(link) for link in links])
        self.check_planar_regressor()

    # ------------------------------------------------------------------ construction
    def _common_axis(self) -> str | None:
        """The joint axis if all joint axes are parallel in the base frame, else None."""
        pin.forwardKinematics(self.model, self.data, pin.neutral(self.model))
        axis_name = self.links[0].axis
        reference = None
        for k, link in enumerate(self.links):
            if link.axis != axis_name:
                return None
            world_axis = self.data.oMi[k + 1].rotation @ AXES[link.axis]
            if reference is None:
                reference = world_axis
            elif abs(abs(float(world_axis @ reference)) - 1.0) > 1e-9:
                return None
        return axis_name

    def _link_parameters(self, link: LinkSpec) -> np.ndarray:
        """Appendix B (A5) entries of one link: m, m r_b, m r_c, I_aa + m (r_b^2 + r_c^2)."""
        full = pin.Inertia(link.mass, np.asarray(link.com, float),
                           np.asarray(link.inertia, float)).toDynamicParameters()
        return full[list(PLANAR_COLUMNS[link.axis])]

    def check_planar_regressor(self, samples: int = 3, seed: int = 0) -> None:
        """The reduced regressor is exact only if the dropped columns never act.

        For parallel joint axes they cannot; this catches a config whose axes or
        offsets break that assumption."""
        rng = np.random.default_rng(seed)
        dropped = np.setdiff1d(np.arange(10 * self.n), self._regressor_columns)
        for _ in range(samples):
            q, v, a = (rng.uniform(-np.pi, np.pi, self.n) for _ in range(3))
            full = pin.computeJointTorqueRegressor(self.model, self.data, q, v, a).reshape(self.n, -1)
            if np.max(np.abs(full[:, dropped])) > 1e-9:
                raise ConfigError('robot.links', 'joint axes are not parallel: the planar '
                                  'parameter vector of Appendix B does not apply', self.source)

    # ------------------------------------------------------------------ dynamics (1), (6)
    def mass_matrix(self, q) -> np.ndarray:
        """M(q) of (1), symmetric positive definite (Property 1)."""
        # crba fills the upper triangle only.
        M = pin.crba(self.model, self.data, np.asarray(q, float)).reshape(self.n, self.n).copy()
        M[self._lower] = M.T[self._lower]
        return M

    def coriolis_matrix(self, q, dq) -> np.ndarray:
        """C(q, q') of (1) in the Christoffel form, so M' - 2C is skew (Property 3)."""
        return pin.computeCoriolisMatrix(self.model, self.data, np.asarray(q, float),
                                         np.asarray(dq, float)).copy()

    def gravity(self, q) -> np.ndarray:
        """g(q) of (1)."""
        return pin.computeGeneralizedGravity(self.model, self.data, np.asarray(q, float)).copy()

    def friction_matrix(self) -> np.ndarray:
        """F of (1): the diagonal viscous friction matrix [N m s/rad]."""
        return np.diag(self.viscous_friction)

    def inverse_dynamics(self, q, dq, ddq) -> np.ndarray:
        """M q'' + C q' + F q' + g: the joint torque mu of (6)."""
        tau = pin.rnea(self.model, self.data, np.asarray(q, float), np.asarray(dq, float),
                       np.asarray(ddq, float))
        return tau + self.viscous_friction * np.asarray(dq, float)

    def forward_dynamics(self, q, dq, tau) -> np.ndarray:
        """q'' from (1) for the joint torque tau (= J tau0 for cables)."""
        dq = np.asarray(dq, float)
        return pin.aba(self.model, self.data, np.asarray(q, float), dq,
                       np.asarray(tau, float) - self.viscous_friction * dq).copy()

    def kinetic_energy(self, q, dq) -> float:
        return float(pin.computeKineticEnergy(self.model, self.data, np.asarray(q, float),
                                              np.asarray(dq, float)))

    def potential_energy(self, q) -> float:
        return float(pin.computePotentialEnergy(self.model, self.data, np.asarray(q, float)))

    # ------------------------------------------------------------------ regressor (15), Appendix B
    @property
    def n_parameters(self) -> int:
        return len(self._pi_inertial) + (1 if self.friction_parameters == 'shared' else self.n)

    def parameter_names(self) -> list[str]:
        names = [f'{label}_{k + 1}' for k in range(self.n) for label in PLANAR_NAMES[self._planar_axis]]
        if self.friction_parameters == 'shared':
            return names + ['F']
        return names + [f'F_{k + 1}' for k in range(self.n)]

    def parameters(self) -> np.ndarray:
        """pi of (A5): per link m, m r_z, m r_x, I_yy + m (r_z^2 + r_x^2), then viscous friction.

        With ``friction_parameters: shared`` (the paper's choice, pi_13 = F_ii) one
        coefficient serves every joint: 4n + 1 entries, 13 for the prototype."""
        if self.friction_parameters == 'shared':
            return np.concatenate([self._pi_inertial, self.viscous_friction[:1]])
        return np.concatenate([self._pi_inertial, self.viscous_friction])

    def regressor(self, q, dq, dq_r, ddq_r) -> np.ndarray:
        """Slotine-Li regressor Phi(q, q', q_r', q_r'') of (15).

        Phi pi = M q_r'' + C(q, q') q_r' + F q_r' + g.  Pinocchio's C(q, v) w is
        symmetric bilinear in (v, w), so with h(v) = C(q, v) v the polarisation
        C(q, v) w = (h(v + w) - h(v - w)) / 4 gives Phi exactly from three calls of
        computeJointTorqueRegressor (gravity cancels in the difference)."""
        q = np.asarray(q, float)
        dq = np.asarray(dq, float)
        dq_r = np.asarray(dq_r, float)
        zero = np.zeros(self.n)
        model, data, cols = self.model, self.data, self._regressor_columns
        n = self.n
        # eigenpy hands back a 1-D array when n = 1, hence the reshapes.
        inertial_gravity = pin.computeJointTorqueRegressor(model, data, q, zero, ddq_r).reshape(n, -1)
        plus = pin.computeJointTorqueRegressor(model, data, q, dq + dq_r, zero).reshape(n, -1)
        minus = pin.computeJointTorqueRegressor(model, data, q, dq - dq_r, zero).reshape(n, -1)
        Phi = np.empty((n, self.n_parameters))
        k = len(cols)
        Phi[:, :k] = (inertial_gravity + 0.25 * (plus - minus))[:, cols]
        if self.friction_parameters == 'shared':
            Phi[:, k] = dq_r
        else:
            Phi[:, k:] = np.diag(dq_r)
        return Phi

    def identifiability(self, samples: int = 200, seed: int = 0, tol: float = 1e-8) -> dict:
        """Rank of the stacked regressor over random states and the unidentifiable directions.

        Returns rank, number of parameters, and a basis of the null space (parameter
        combinations that never change any joint torque)."""
        rng = np.random.default_rng(seed)
        rows = [self.regressor(*(rng.uniform(-np.pi, np.pi, self.n) for _ in range(4)))
                for _ in range(samples)]
        stacked = np.vstack(rows)
        singular_values = np.linalg.svd(stacked, compute_uv=False)
        rank = int(np.sum(singular_values > tol * singular_values[0]))
        _, _, vt = np.linalg.svd(stacked)
        null_space = vt[rank:].T
        return {'rank': rank, 'n_parameters': self.n_parameters, 'null_space': null_space,
                'names': self.parameter_names()}

    # ------------------------------------------------------------------ cables (3)-(5)
    def cable_lengths(self, q) -> np.ndarray:
        """l(q): the length of every cable from its first to its last attachment point [m]."""
        return self.cables.lengths(self.model, self.data, np.asarray(q, float))

    def structure_matrix(self, q, mu: float | None = None) -> np.ndarray:
        """J(q) = -(V W)^T L of (3), n x m: input tensions tau0 -> joint torques.

        ``mu`` overrides the capstan friction coefficient of the config (A4)."""
        return self.cables.structure_matrix(self.model, self.data, np.asarray(q, float), mu)

    def structure_matrices(self, Q, mu: float | None = None, out: np.ndarray | None = None) -> np.ndarray:
        """:meth:`structure_matrix` of every row of Q (N, n) in one compiled call: (N, n, m)."""
        return self.cables.structure_matrices(Q, mu, out)

    def cable_terms(self, q, mu: float | None = None):
        """(l(q), dl/dq, J(q)) in one pass: lengths (m,), their Jacobian (m x n) and J (n x m).

        With mu = 0, J = -(dl/dq)^T (virtual work)."""
        return self.cables.cable_terms(q, mu)

    def cable_rate(self, q, dq) -> np.ndarray:
        """J(q; mu = 0)^T q' = -l' [m/s]: how fast the arm pulls each cable out of its drive.

        The low level damps the slider against it (cdsm_core/control/low_level.py); dl/dq does
        not depend on mu, so this reuses the cycle's cable terms at q."""
        return -(self.cables.cable_terms(q)[1] @ np.asarray(dq, float))

    def cable_geometry(self, q, mu: float | None = None):
        """All per-configuration cable quantities (segment vectors, V, W, L, angles, J)."""
        return self.cables.geometry(self.model, self.data, np.asarray(q, float), mu)

    # ------------------------------------------------------------------ kinematics
    def end_effector_placement(self, q) -> pin.SE3:
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, float))
        return self.data.oMf[self._ee_frame].copy()

    def end_effector_poses(self, Q) -> np.ndarray:
        """Plug poses for many configurations at once: rows (x, y, z, qx, qy, qz, qw).

        One compiled forward-kinematics pass per row (for recording whole runs); equal to
        :meth:`end_effector_placement` (tested)."""
        Q = np.ascontiguousarray(np.atleast_2d(np.asarray(Q, dtype=float)))
        if self._chain is None:
            self._chain = chain_arrays(self.model)
        local = np.eye(4)
        local[:3, 3] = self.end_effector.xyz
        out = np.empty((Q.shape[0], 4, 4))
        frame_placements(Q, *self._chain, self.end_effector.link, local, out)
        return np.hstack([out[:, :3, 3], rotation_to_quaternion(out[:, :3, :3])])

    def end_effector_planar(self, q) -> np.ndarray:
        """(x, z, phi): tool point in the plane of motion and the plug axis angle to horizontal.

        phi = atan2(a_z, a_x) of the approach axis a in the base frame (section 6.2.1)."""
        placement = self.end_effector_placement(q)
        axis = placement.rotation @ self.end_effector.approach_axis
        b, c = self.plane_axes
        return np.array([placement.translation[b], placement.translation[c],
                         math.atan2(axis[c], axis[b])])

    @property
    def plane_axes(self) -> tuple[int, int]:
        """Indices of the base-frame axes spanning the plane of motion (horizontal, vertical)."""
        return {'y': (0, 2), 'z': (0, 1), 'x': (1, 2)}[self._planar_axis]

    def end_effector_planar_jacobian(self, q) -> np.ndarray:
        """d(x, z, phi)/dq, 3 x n."""
        q = np.asarray(q, float)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        J6 = pin.getFrameJacobian(self.model, self.data, self._ee_frame, pin.LOCAL_WORLD_ALIGNED)
        b, c = self.plane_axes
        a = {'y': 1, 'z': 2, 'x': 0}[self._planar_axis]
        # phi = atan2(axis_c, axis_b) turns with the rotation about the plane normal;
        # for axis y, turning +y rotates z towards x, i.e. phi decreases.
        sign = -1.0 if self._planar_axis == 'y' else 1.0
        return np.vstack([J6[b], J6[c], sign * J6[3 + a]])
