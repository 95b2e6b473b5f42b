"""Fixed-layout CDR templates: a message shape's constant bytes plus its float64 slots.

A JointState, one-point JointTrajectory or PoseStamped whose names, array lengths and frame
id stay the same from message to message serializes to the same bytes but for its stamp and
its floats.  A template is built once by serializing a prototype with rosbags' own
serializer whose float arrays hold marker values, then locating each marker; filling the
slots reproduces ``typestore().serialize_cdr`` byte for byte (test/io/test_bag.py checks it
against rosbags for any names, lengths, stamps and floats).

Three users: the control path's pre-serialized publishing (``cdsm_ros/messages.py``
FixedPublisher and StatePublisher, via :func:`cdr_serializer`), the bag writer
(:mod:`cdsm_core.io.bag_writer`, a whole run's rows at once with :meth:`CdrTemplate.many`)
and the bag reader's vectorized decode (:meth:`CdrTemplate.decode`).  What they gain over
rosbags' serializer: ``bench/bag.py``.
"""
from __future__ import annotations

import struct
from collections.abc import Sequence

import numpy as np

from cdsm_core.io.bag_format import BagError, ns_to_stamp, typestore
from cdsm_core.io.topics import JOINT_STATE, JOINT_TRAJECTORY, POSE_STAMPED, TF_MESSAGE

__all__ = ['CdrTemplate', 'cdr_serializer', 'joint_state_template', 'trajectory_template',
           'pose_template', 'TfTemplate', 'tf_template']

_STAMP = struct.Struct('<iI')
_STAMP_OFFSET = 4            # CDR encapsulation header, then Header.stamp (first field)


class CdrTemplate:
    """Fixed-layout CDR of one message shape: constant bytes plus float64 slots."""

    def __init__(self, proto: bytes, slots: list[tuple[int, int]]):
        self.proto = proto
        self.slots = slots            # (byte offset, count) per float array
        self.size = len(proto)

    @classmethod
    def build(cls, msgtype: str, make, lengths: Sequence[int]) -> 'CdrTemplate':
        """Serialize ``make(*markers)`` with rosbags and locate each marker array."""
        markers = [np.random.default_rng(1000 + i).uniform(1.0, 2.0, k) + 10.0 * (i + 1)
                   for i, k in enumerate(lengths)]
        data = bytes(typestore().serialize_cdr(make(*markers), msgtype))
        slots = []
        for marker in markers:
            if marker.size == 0:
                slots.append((0, 0))
                continue
            raw = marker.astype('<f8').tobytes()
            offset = data.find(raw)
            if offset < 0 or data.find(raw, offset + 1) >= 0:     # pragma: no cover (markers unique)
                raise BagError(f'cannot build a CDR template for {msgtype}')
            slots.append((offset, marker.size))
        return cls(data, slots)

    def one(self, ns: int, arrays: Sequence[np.ndarray]) -> bytes:
        """One serialized message stamped ``ns``; ``arrays`` are float64 of the slots' lengths."""
        buf = bytearray(self.proto)
        _STAMP.pack_into(buf, _STAMP_OFFSET, *ns_to_stamp(ns))
        for (offset, count), arr in zip(self.slots, arrays):
            if count:
                buf[offset:offset + 8 * count] = arr.tobytes()
        return bytes(buf)

    def many(self, ns: np.ndarray, arrays: Sequence[np.ndarray]) -> np.ndarray:
        """(N, size) uint8 rows, one serialized message each."""
        n = ns.shape[0]
        rows = np.empty((n, self.size), dtype=np.uint8)
        rows[:] = np.frombuffer(self.proto, dtype=np.uint8)
        sec, nsec = np.divmod(ns, 1_000_000_000)
        if n and (sec.min() < -2**31 or sec.max() >= 2**31):
            raise ValueError('a stamp is outside builtin_interfaces/Time (int32 seconds)')
        rows[:, 4:8] = sec.astype('<i4').view(np.uint8).reshape(n, 4)
        rows[:, 8:12] = nsec.astype('<u4').view(np.uint8).reshape(n, 4)
        for (offset, count), arr in zip(self.slots, arrays):
            if count:
                rows[:, offset:offset + 8 * count] = arr.astype('<f8').view(np.uint8).reshape(n, 8 * count)
        return rows

    def decode(self, rows: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]] | None:
        """Stamps [ns] and float arrays of (N, size) rows, or None if any row's constant
        bytes (names, lengths, frame id, padding) differ from the template."""
        if rows.ndim != 2 or rows.shape[1] != self.size:
            return None
        proto = np.frombuffer(self.proto, dtype=np.uint8)
        keep = np.ones(self.size, dtype=bool)
        keep[4:12] = False
        for offset, count in self.slots:
            keep[offset:offset + 8 * count] = False
        if not (rows[:, keep] == proto[keep]).all():
            return None
        sec = np.ascontiguousarray(rows[:, 4:8]).view('<i4')[:, 0].astype(np.int64)
        nsec = np.ascontiguousarray(rows[:, 8:12]).view('<u4')[:, 0].astype(np.int64)
        arrays = [np.ascontiguousarray(rows[:, o:o + 8 * c]).view('<f8').astype(np.float64)
                  if c else np.zeros((rows.shape[0], 0)) for o, c in self.slots]
        return sec * 1_000_000_000 + nsec, arrays


_TEMPLATES: dict[tuple, CdrTemplate] = {}


def _types():
    ts = typestore()
    return ts.types, ts.types['std_msgs/msg/Header'], ts.types['builtin_interfaces/msg/Time']


def _cached(key: tuple, msgtype: str, make, lengths) -> CdrTemplate:
    tpl = _TEMPLATES.get(key)
    if tpl is None:
        tpl = _TEMPLATES[key] = CdrTemplate.build(msgtype, make, lengths)
    return tpl


def joint_state_template(names: tuple, lengths: tuple, frame_id: str) -> CdrTemplate:
    """sensor_msgs/JointState; ``lengths`` of position, velocity, effort."""
    types, Header, Time = _types()

    def make(p, v, e):
        return types[JOINT_STATE](header=Header(stamp=Time(sec=0, nanosec=0), frame_id=frame_id),
                                  name=list(names), position=p, velocity=v, effort=e)
    return _cached((JOINT_STATE, names, lengths, frame_id), JOINT_STATE, make, lengths)


def trajectory_template(names: tuple, lengths: tuple, frame_id: str, tfs: int) -> CdrTemplate:
    """trajectory_msgs/JointTrajectory with one point; ``lengths`` of positions, velocities,
    accelerations, effort; ``tfs`` the point's time_from_start [ns]."""
    types, Header, Time = _types()
    sec, nsec = ns_to_stamp(tfs)

    def make(p, v, a, e):
        point = types['trajectory_msgs/msg/JointTrajectoryPoint'](
            positions=p, velocities=v, accelerations=a, effort=e,
            time_from_start=types['builtin_interfaces/msg/Duration'](sec=sec, nanosec=nsec))
        return types[JOINT_TRAJECTORY](header=Header(stamp=Time(sec=0, nanosec=0), frame_id=frame_id),
                                       joint_names=list(names), points=[point])
    return _cached((JOINT_TRAJECTORY, names, lengths, frame_id, tfs), JOINT_TRAJECTORY, make, lengths)


def pose_template(frame_id: str) -> CdrTemplate:
    """geometry_msgs/PoseStamped: Point and Quaternion are consecutive float64 fields, one
    7-slot block (x y z qx qy qz qw)."""
    types, Header, Time = _types()

    def make(b):
        return types[POSE_STAMPED](
            header=Header(stamp=Time(sec=0, nanosec=0), frame_id=frame_id),
            pose=types['geometry_msgs/msg/Pose'](
                position=types['geometry_msgs/msg/Point'](x=b[0], y=b[1], z=b[2]),
                orientation=types['geometry_msgs/msg/Quaternion'](x=b[3], y=b[4], z=b[5], w=b[6])))
    return _cached((POSE_STAMPED, frame_id), POSE_STAMPED, make, (7,))


def cdr_serializer(msgtype: str, names: Sequence[str], lengths: Sequence[int], frame_id: str = '') -> CdrTemplate:
    """A fixed-layout CDR serializer of a sensor_msgs/JointState (lengths: position, velocity,
    effort) or a one-point trajectory_msgs/JointTrajectory (positions, velocities,
    accelerations, effort; time_from_start 0): ``.one(stamp_ns, arrays) -> bytes``, a few
    microseconds, which rclpy publishes as is (no Python message to convert)."""
    if msgtype == JOINT_STATE:
        return joint_state_template(tuple(names), tuple(lengths), frame_id)
    if msgtype == JOINT_TRAJECTORY:
        return trajectory_template(tuple(names), tuple(lengths), frame_id, 0)
    raise ValueError(f'no CDR serializer for {msgtype}')


class TfTemplate:
    """Fixed-layout CDR of a tf2_msgs/TFMessage with a fixed list of (parent, child) frames:
    one stamp per transform (all the same here) and a 7-slot block each (translation x y z,
    rotation x y z w, consecutive float64 fields).  Byte-identical to rosbags' serializer
    (test/io/test_bag_frames.py)."""

    def __init__(self, pairs: Sequence[tuple[str, str]]):
        types, Header, Time = _types()
        self.pairs = tuple((str(p), str(c)) for p, c in pairs)
        k = len(self.pairs)
        stamps = [(1_000_000 + 7 * i, 123_456_789 - 11 * i) for i in range(k)]
        blocks = np.random.default_rng(77).uniform(1.0, 2.0, (k, 7)) + 10.0 * np.arange(1, k + 1)[:, None]
        items = [types['geometry_msgs/msg/TransformStamped'](
            header=Header(stamp=Time(sec=sec, nanosec=nsec), frame_id=parent), child_frame_id=child,
            transform=types['geometry_msgs/msg/Transform'](
                translation=types['geometry_msgs/msg/Vector3'](x=b[0], y=b[1], z=b[2]),
                rotation=types['geometry_msgs/msg/Quaternion'](x=b[3], y=b[4], z=b[5], w=b[6])))
            for (parent, child), (sec, nsec), b in zip(self.pairs, stamps, blocks)]
        data = bytes(typestore().serialize_cdr(types[TF_MESSAGE](transforms=items), TF_MESSAGE))
        self.stamp_offsets, self.block_offsets = [], []
        for (sec, nsec), b in zip(stamps, blocks):
            for raw, into in ((_STAMP.pack(sec, nsec), self.stamp_offsets), (b.astype('<f8').tobytes(), self.block_offsets)):
                offset = data.find(raw)
                if offset < 0 or data.find(raw, offset + 1) >= 0:     # pragma: no cover (markers unique)
                    raise BagError('cannot build a CDR template for tf2_msgs/msg/TFMessage')
                into.append(offset)
        self.proto = data
        self._block = struct.Struct('<7d')

    def one(self, ns: int, rows) -> bytes:
        """One message stamped ``ns``; ``rows``: one (x, y, z, qx, qy, qz, qw) per pair."""
        buf = bytearray(self.proto)
        stamp = ns_to_stamp(ns)
        for s_off, b_off, row in zip(self.stamp_offsets, self.block_offsets, rows):
            _STAMP.pack_into(buf, s_off, *stamp)
            self._block.pack_into(buf, b_off, *row)
        return bytes(buf)


_TF_TEMPLATES: dict[tuple, TfTemplate] = {}


def tf_template(pairs: Sequence[tuple[str, str]]) -> TfTemplate:
    key = tuple((str(p), str(c)) for p, c in pairs)
    tpl = _TF_TEMPLATES.get(key)
    if tpl is None:
        tpl = _TF_TEMPLATES[key] = TfTemplate(key)
    return tpl
