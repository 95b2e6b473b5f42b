"""What a node puts into its messages: stamps (:func:`set_stamp`, :class:`Clock`), poses
(:func:`pose_row`, :func:`quaternion`) and the per-sample topics published as
pre-serialized CDR (:class:`FixedPublisher`, :class:`StatePublisher`).

Time: every stamp is wall-clock (system) time in integer nanoseconds, the clock of
``builtin_interfaces/Time``; loops schedule on ``time.monotonic_ns`` and convert (a
received stamp is read by cdsm_core.runtime.input_checks.stamp_ns).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from cdsm_core.io import topics
from cdsm_core.runtime.named_values import flatten_state, state_values  # one flattening for bags and nodes

from .qos import qos_profiles


def set_stamp(stamp, ns: int) -> None:
    stamp.sec, stamp.nanosec = divmod(int(ns), 1_000_000_000)


def pose_row(placement) -> np.ndarray:
    """(x, y, z, qx, qy, qz, qw) of a pinocchio SE3: one row of cdsm_core.io.cdr.pose_template."""
    return np.concatenate((placement.translation, quaternion(placement.rotation)))


def quaternion(rotation) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation matrix, w >= 0: the convention of the bags the headless
    loop writes (cdsm_core.model.rotations.rotation_to_quaternion), so a pose the graph
    publishes and the same pose recorded headless carry the same four numbers."""
    import pinocchio as pin
    # per sample: Pinocchio takes 3 us here, the batch form 150 us for one matrix
    quat = pin.Quaternion(np.asarray(rotation, float))
    sign = -1.0 if quat.w < 0.0 else 1.0
    return sign * float(quat.x), sign * float(quat.y), sign * float(quat.z), sign * float(quat.w)


@dataclass
class Clock:
    """Wall-clock stamps for a monotonic schedule: stamp(t_mono) = wall0 + (t_mono - mono0)."""
    mono0: int = field(default_factory=time.monotonic_ns)
    wall0: int = field(default_factory=time.time_ns)

    def wall(self, mono_ns: int) -> int:
        return self.wall0 + (mono_ns - self.mono0)

    def now(self) -> int:
        """This moment on the stamps' time base (what a received stamp is compared with)."""
        return self.wall(time.monotonic_ns())


_EMPTY = np.zeros(0)     # the float array a message field leaves empty


class FixedPublisher:
    """A per-sample topic of fixed shape, published as pre-serialized CDR bytes.

    sensor_msgs/JointState (names; position, velocity, effort lengths) or a one-point
    trajectory_msgs/JointTrajectory (joint names; positions, velocities, accelerations,
    effort lengths; time_from_start 0).  Filling an rclpy message validates every array
    element in Python and converts the message again in C; the template
    (cdsm_core.io.cdr.cdr_serializer) writes the stamp and the floats into fixed bytes instead:
    a few microseconds on the control path.  Subscribers see an ordinary message."""

    def __init__(self, node, msg_class, topic: str, names, lengths, qos):
        from cdsm_core.io.cdr import cdr_serializer
        from cdsm_core.io.topics import JOINT_STATE, JOINT_TRAJECTORY
        kind = JOINT_STATE if msg_class.__name__ == 'JointState' else JOINT_TRAJECTORY
        self.lengths = tuple(lengths) + (0,) * (4 - len(lengths))
        self.template = cdr_serializer(kind, list(names), self.lengths[:3 if kind == JOINT_STATE else 4])
        self.pub = node.create_publisher(msg_class, topic, qos)

    def publish(self, ns: int, *arrays) -> None:
        filled = []
        for a, n in zip(arrays + ((),) * (len(self.template.slots) - len(arrays)), self.lengths):
            a = np.ascontiguousarray(a, dtype=np.float64) if n else _EMPTY
            if a.size != n:          # a wrong length would write a corrupt message
                raise ValueError(f'{self.pub.topic_name}: an array of {a.size} values, expected {n}')
            filled.append(a)
        self.pub.publish(self.template.one(int(ns), filled))


class StatePublisher:
    """~/state: sensor_msgs/JointState used as named values (name[i], value in position[i]).

    The names are fixed by the first state published (cdsm_core.runtime.named_values.flatten_state)
    and the message goes out as pre-serialized CDR (see FixedPublisher); a state with another
    layout rebuilds the template."""

    def __init__(self, node, topic: str = topics.STATE, qos: str = 'stream_pub'):
        from sensor_msgs.msg import JointState
        self.pub = node.create_publisher(JointState, topic, qos_profiles()[qos])
        self.template = None
        self._layout = None

    def publish(self, ns: int, state: dict) -> None:
        from cdsm_core.io.cdr import cdr_serializer
        from cdsm_core.io.topics import JOINT_STATE
        values = state_values(state)
        layout = (tuple(state), values.size)
        if layout != self._layout:
            names, _ = flatten_state(state)
            self.template = cdr_serializer(JOINT_STATE, names, (len(names), 0, 0))
            self._layout = layout
        self.pub.publish(self.template.one(int(ns), (values, _EMPTY, _EMPTY)))
