"""The robot as a URDF (for /robot_description) and its frames (for /tf), from robot.yaml.

No ROS import.  The URDF is generated from a :class:`cdsm_core.model.robot.Robot`, i.e. from
the same parsed robot.yaml the controllers use:

* links ``base``, ``link_1`` .. ``link_n`` (robot.yaml's link names), each with its mass,
  centre of mass and inertia about the centre of mass (``<inertial>``: URDF's convention,
  the same as the config's), and a thin cylinder from the link frame to the next joint (or
  the tool point) as visual;
* revolute joints ``joint_1`` .. ``joint_n`` with robot.yaml's origin (xyz, rpy: URDF's
  fixed-axis roll-pitch-yaw, as ``pin.rpy.rpyToMatrix``) and axis;
* ``plug``: the tool point (robot.yaml ``end_effector.xyz`` on its link), a fixed joint;
* one fixed frame per cable attachment point, ``<cable>_point_<j>`` on its body.

Each revolute joint's ``<limit>`` carries robot.yaml's joint limits (``links[].joint.limits``:
``lower``, ``upper`` [rad], ``velocity`` [rad/s]; URDF has no acceleration limit) and as
``effort`` what the cables can exert on that joint (:func:`cable_effort`).  Pinocchio's URDF
parser turns a revolute joint about x, y or z into the same RX/RY/RZ joint the Robot builds,
so the URDF's M(q) is the Robot's, and it reads the limits back (test/model/test_urdf.py,
with urdfdom's check_urdf).

TF (:func:`tf_frames`, :func:`transforms`): ``base -> link_1 -> ... -> link_n`` (the joint
placements at q) and ``<end-effector link> -> plug`` (fixed); the attachment-point frames are
static (:func:`static_transforms`).
"""
from __future__ import annotations

import math
from xml.sax.saxutils import quoteattr

import numpy as np
import pinocchio as pin

__all__ = ['BASE', 'PLUG', 'urdf', 'cable_effort', 'tf_frames', 'FrameChain', 'transforms', 'static_transforms',
           'attachment_frames']

BASE = 'base'
PLUG = 'plug'


def _f(x: float) -> str:
    return repr(float(x))


def _v(values) -> str:
    return ' '.join(_f(x) for x in values)


def _rpy(rotation: np.ndarray) -> np.ndarray:
    return np.asarray(pin.rpy.matrixToRpy(np.asarray(rotation, float)), float)


def attachment_frames(robot) -> list[tuple[str, str, np.ndarray]]:
    """(frame name, body name, xyz in the body frame) of every cable attachment point."""
    cables = robot.cables
    bodies = [BASE] + list(robot.link_names)
    out = []
    for i, name in enumerate(cables.names):
        first, count = int(cables.point_start[i]), int(cables.points_per_cable[i])
        for j in range(count):
            k = first + j
            out.append((f'{name}_point_{j + 1}', bodies[int(cables.point_body[k])],
                        np.asarray(cables.point_local[k], float)))
    return out


def _next_point(robot, k: int) -> np.ndarray:
    """Where link k's visual ends: the next joint's origin, or the tool point on the tool's link."""
    if k + 1 < robot.n:
        return np.asarray(robot.links[k + 1].origin_xyz, float)
    if robot.end_effector.link == k + 1:
        return np.asarray(robot.end_effector.xyz, float)
    return np.asarray(robot.links[k].com, float) * 2.0


def _cylinder(a: np.ndarray, b: np.ndarray, radius: float) -> str:
    """A visual cylinder from a to b (link frame)."""
    d = b - a
    length = float(np.linalg.norm(d))
    if length < 1e-9:
        return ''
    z = d / length
    # rotation taking the cylinder's z onto d
    axis = np.cross([0.0, 0.0, 1.0], z)
    s, c = float(np.linalg.norm(axis)), float(z[2])
    if s < 1e-12:
        rotation = np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    else:
        rotation = pin.AngleAxis(math.atan2(s, c), axis / s).matrix()
    mid = 0.5 * (a + b)
    return (f'    <visual>\n      <origin xyz="{_v(mid)}" rpy="{_v(_rpy(rotation))}"/>\n'
            f'      <geometry><cylinder radius="{_f(radius)}" length="{_f(length)}"/></geometry>\n'
            f'      <material name="link"/>\n    </visual>\n')


def cable_effort(robot, q=None) -> np.ndarray:
    """The largest torque [N m] the cables can exert on each joint in both directions, at q
    (default: the middle of the joint limits): with J(q) of (3) (capstan friction included)
    and every input tension within the robot's tension bounds, joint k's torque sum_i J_ki tau0_i
    is largest with tau_max on the cables of positive J_ki and tau_min on the others (and the
    reverse for the other direction); the smaller of the two magnitudes.  Each joint alone:
    it ignores what the other joints' torques need at the same time."""
    q = robot.joint_limits.middle if q is None else np.asarray(q, float)
    J = robot.structure_matrix(q)
    t_min, t_max = robot.cables.tension_min, robot.cables.tension_max
    positive = np.maximum(J * t_max, J * t_min).sum(axis=1)
    negative = np.minimum(J * t_max, J * t_min).sum(axis=1)
    return np.maximum(np.minimum(positive, -negative), 0.0)


def urdf(robot) -> str:
    """The URDF (XML text) of ``robot`` (a cdsm_core.model.robot.Robot)."""
    lines = [f'<?xml version="1.0"?>\n<!-- generated by cdsm_core/model/urdf.py from '
             f'{robot.source or "a robot config"} -->\n<robot name={quoteattr(robot.name)}>\n',
             '  <material name="link"><color rgba="0.6 0.6 0.65 1"/></material>\n',
             '  <material name="plug"><color rgba="0.9 0.5 0.1 1"/></material>\n',
             f'  <link name="{BASE}"/>\n']
    parents = [BASE] + list(robot.link_names)
    limits, effort = robot.joint_limits, cable_effort(robot)
    for k, link in enumerate(robot.links):
        inertia = np.asarray(link.inertia, float)
        lines.append(
            f'  <link name={quoteattr(link.name)}>\n'
            f'    <inertial>\n      <origin xyz="{_v(link.com)}" rpy="0 0 0"/>\n'
            f'      <mass value="{_f(link.mass)}"/>\n'
            f'      <inertia ixx="{_f(inertia[0, 0])}" ixy="{_f(inertia[0, 1])}" ixz="{_f(inertia[0, 2])}" '
            f'iyy="{_f(inertia[1, 1])}" iyz="{_f(inertia[1, 2])}" izz="{_f(inertia[2, 2])}"/>\n'
            f'    </inertial>\n'
            + _cylinder(np.zeros(3), _next_point(robot, k), 0.0125)
            + '  </link>\n')
        axis = {'x': '1 0 0', 'y': '0 1 0', 'z': '0 0 1'}[link.axis]
        lines.append(
            f'  <joint name={quoteattr(robot.joint_names[k])} type="revolute">\n'
            f'    <parent link={quoteattr(parents[k])}/>\n    <child link={quoteattr(link.name)}/>\n'
            f'    <origin xyz="{_v(link.origin_xyz)}" rpy="{_v(link.origin_rpy)}"/>\n'
            f'    <axis xyz="{axis}"/>\n'
            f'    <limit lower="{_f(limits.lower[k])}" upper="{_f(limits.upper[k])}" '
            f'effort="{_f(effort[k])}" velocity="{_f(limits.velocity[k])}"/>\n'
            f'  </joint>\n')
    ee = robot.end_effector
    lines.append(f'  <link name="{PLUG}">\n    <visual>\n      <geometry><sphere radius="0.02"/></geometry>\n'
                 f'      <material name="plug"/>\n    </visual>\n  </link>\n'
                 f'  <joint name="{PLUG}_joint" type="fixed">\n'
                 f'    <parent link={quoteattr(robot.link_names[ee.link - 1])}/>\n    <child link="{PLUG}"/>\n'
                 f'    <origin xyz="{_v(ee.xyz)}" rpy="0 0 0"/>\n  </joint>\n')
    for frame, body, xyz in attachment_frames(robot):
        lines.append(f'  <link name={quoteattr(frame)}/>\n'
                     f'  <joint name={quoteattr(frame + "_joint")} type="fixed">\n'
                     f'    <parent link={quoteattr(body)}/>\n    <child link={quoteattr(frame)}/>\n'
                     f'    <origin xyz="{_v(xyz)}" rpy="0 0 0"/>\n  </joint>\n')
    lines.append('</robot>\n')
    return ''.join(lines)


def tf_frames(robot) -> list[tuple[str, str]]:
    """(parent, child) of every transform on /tf, in the order :func:`transforms` gives them:
    ``base -> link_1``, ..., ``link_(n-1) -> link_n``, then ``<tool link> -> plug``."""
    parents = [BASE] + list(robot.link_names)
    pairs = [(parents[k], robot.link_names[k]) for k in range(robot.n)]
    return pairs + [(robot.link_names[robot.end_effector.link - 1], PLUG)]


class FrameChain:
    """The /tf transforms of one robot, precomputed: each joint's fixed origin as a translation
    and a quaternion, its axis; :meth:`transforms` composes them with the joint rotations in
    closed form (quaternion products, ~20 us a configuration instead of matrix conversions)."""

    def __init__(self, robot):
        from cdsm_core.model.rotations import rotation_to_quaternion

        self.pairs = tf_frames(robot)
        self.n = robot.n
        self.origin_xyz = np.array([np.asarray(link.origin_xyz, float) for link in robot.links]).reshape(self.n, 3)
        R0 = np.array([pin.rpy.rpyToMatrix(*[float(a) for a in link.origin_rpy]) for link in robot.links])
        self.origin_quat = rotation_to_quaternion(R0.reshape(self.n, 3, 3))        # (n, 4) x y z w
        self.axis = np.zeros((self.n, 3))
        for k, link in enumerate(robot.links):
            self.axis[k, {'x': 0, 'y': 1, 'z': 2}[link.axis]] = 1.0
        self.tool = np.concatenate([np.asarray(robot.end_effector.xyz, float), [0.0, 0.0, 0.0, 1.0]])
        self._links = [(tuple(self.origin_xyz[k].tolist()), tuple(self.origin_quat[k].tolist()),
                        int(np.argmax(self.axis[k]))) for k in range(self.n)]
        self._tool = tuple(self.tool.tolist())

    def one(self, q) -> list[tuple[float, ...]]:
        """:meth:`transforms` of one configuration as plain tuples (the live path: no numpy)."""
        out = []
        for (xyz, (x0, y0, z0, w0), a), angle in zip(self._links, q):
            s, wa = math.sin(0.5 * float(angle)), math.cos(0.5 * float(angle))
            va = [0.0, 0.0, 0.0]
            va[a] = s
            ax, ay, az = va
            w = w0 * wa - (x0 * ax + y0 * ay + z0 * az)
            x = w0 * ax + wa * x0 + (y0 * az - z0 * ay)
            y = w0 * ay + wa * y0 + (z0 * ax - x0 * az)
            z = w0 * az + wa * z0 + (x0 * ay - y0 * ax)
            if w < 0.0:
                x, y, z, w = -x, -y, -z, -w
            out.append(xyz + (x, y, z, w))
        out.append(self._tool)
        return out

    def transforms(self, Q) -> np.ndarray:
        """(N, n + 1, 7): (x, y, z, qx, qy, qz, qw) of each pair of :func:`tf_frames`, child in parent."""
        Q = np.atleast_2d(np.asarray(Q, float))
        N, n = Q.shape[0], self.n
        out = np.empty((N, n + 1, 7))
        half = 0.5 * Q                                    # (N, n)
        va = np.sin(half)[:, :, None] * self.axis[None]   # (N, n, 3): rotation q about the axis
        wa = np.cos(half)[:, :, None]
        v0 = np.broadcast_to(self.origin_quat[None, :, :3], va.shape)
        w0 = self.origin_quat[None, :, 3:4]
        w = w0 * wa - np.sum(v0 * va, axis=2, keepdims=True)
        v = w0 * va + wa * v0 + np.cross(v0, va)
        quat = np.concatenate([v, w], axis=2)
        quat[quat[:, :, 3] < 0.0] *= -1.0
        out[:, :n, :3] = self.origin_xyz[None]
        out[:, :n, 3:] = quat
        out[:, n] = self.tool
        return out


def transforms(robot, Q) -> np.ndarray:
    """Every /tf transform for each configuration: (N, n + 1, 7) rows of
    (x, y, z, qx, qy, qz, qw), child in parent, in the order of :func:`tf_frames`.

    Joint k's transform is its fixed origin (robot.yaml) times the rotation q_k about its axis."""
    return FrameChain(robot).transforms(Q)


def static_transforms(robot) -> list[tuple[str, str, np.ndarray]]:
    """(parent, child, (x, y, z, qx, qy, qz, qw)) of the fixed attachment-point frames (/tf_static)."""
    return [(body, frame, np.concatenate([xyz, [0.0, 0.0, 0.0, 1.0]]))
            for frame, body, xyz in attachment_frames(robot)]
