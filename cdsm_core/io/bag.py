"""Run bags: rosbag2 directories (metadata.yaml + MCAP) written and read with rosbags.

No ROS import: messages are built and (de)serialized with the rosbags Jazzy typestore, so
the headless simulation, the analyzer and the tests share one format with the ROS graph's
recorder (``cdsm_ros/recorder.py``).  Foxglove, PlotJuggler and ``ros2 bag`` open every run.

Writing::

    from cdsm_core.io.bag import BagWriter
    with BagWriter('bags/theorem1') as bag:
        bag.joint_state('/joint_states', t, robot.joint_names, position=q, velocity=dq)
        bag.joint_trajectory('/joint_reference', t, robot.joint_names, q_d, dq_d, ddq_d)
        bag.pose('/end_effector', t, xyz, quat_xyzw)
        bag.named_values('/high_level_controller/state', t, out.state)   # 'pi_hat.3', ...

Each call stamps the header with the simulated sample time ``t`` [s] and, unless
``log_time`` [ns] is given, uses the same instant as the bag's receive time.  The batch
forms (``joint_states``, ``joint_trajectories``, ``poses``, ``named_values_batch``) take a
whole run at once.  Messages of one topic with the same names and lengths share a CDR
template, so a message costs a few microseconds (byte-identical to ``serialize_cdr``).

Reading::

    from cdsm_core.io.bag import read_bag
    data = read_bag('bags/theorem1')           # dict topic -> TopicData
    js = data['/joint_states']; js.stamp, js.position, js.names
    state = data['/high_level_controller/state'].named()   # {'pi_hat': (N, 13), 'zeta_hat': (N,)...}

A bag whose writer was killed (SIGKILL, power loss) has no metadata.yaml and an MCAP file
without its summary: ``recover_bag(path)`` rebuilds a complete bag from every complete
chunk (what ``ros2 bag reindex`` does for rosbag2's own writer).
"""
from __future__ import annotations

import re
import shutil
import struct
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

__all__ = [
    'BagError', 'BagWriter', 'TopicData', 'read_bag', 'bag_info', 'recover_bag', 'flush_writer',
    'qos_profile', 'DEFAULT_QOS', 'TOPIC_TYPES', 'JOINT_STATE', 'JOINT_TRAJECTORY', 'POSE_STAMPED',
    'DIAGNOSTIC_ARRAY', 'flatten_named_values', 'unflatten_named_values', 'typestore',
    'stamp_to_ns', 'ns_to_stamp', 'wait_closed', 'open_reader',
]

JOINT_STATE = 'sensor_msgs/msg/JointState'
JOINT_TRAJECTORY = 'trajectory_msgs/msg/JointTrajectory'
POSE_STAMPED = 'geometry_msgs/msg/PoseStamped'
DIAGNOSTIC_ARRAY = 'diagnostic_msgs/msg/DiagnosticArray'

#: Topics of a run (README, "Topics"), as a node in the root namespace names them.
TOPIC_TYPES: dict[str, str] = {
    '/joint_states': JOINT_STATE,
    '/cable_tensions': JOINT_STATE,
    '/motor_states': JOINT_STATE,
    '/joint_reference': JOINT_TRAJECTORY,
    '/tension_setpoint': JOINT_TRAJECTORY,
    '/motor_command': JOINT_STATE,
    '/end_effector': POSE_STAMPED,
    '/end_effector_reference': POSE_STAMPED,
    '/diagnostics': DIAGNOSTIC_ARRAY,
    '/high_level_controller/state': JOINT_STATE,
    '/low_level_controller/state': JOINT_STATE,
}

_TYPESTORE = None


def typestore():
    """The shared rosbags typestore for ROS 2 Jazzy (built once)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


class BagError(RuntimeError):
    """A bag cannot be written, read or recovered; the message says which file and why."""


# ----------------------------------------------------------------------------- QoS

_ZERO = QosTime(0, 0)
# rmw's "infinite" duration as rosbag2 writes it in metadata.yaml
_INFINITE = QosTime(9223372036, 854775807)


def qos_profile(reliability: str = 'reliable', depth: int = 10, durability: str = 'volatile',
                history: str = 'keep_last') -> Qos:
    """A rosbags Qos (the offered QoS stored with a connection) from readable names.

    The enum values coincide with rclpy's, so ``Qos`` converts to ``QoSProfile`` by value."""
    try:
        return Qos(QosHistory[history.upper()], int(depth), QosReliability[reliability.upper()],
                   QosDurability[durability.upper()], _INFINITE, _INFINITE,
                   QosLiveliness.AUTOMATIC, _INFINITE, False)
    except KeyError as err:
        raise ValueError(f'unknown QoS policy value {err.args[0]!r}') from None


#: rclpy's default publisher profile (reliable, keep last 10, volatile).
DEFAULT_QOS = qos_profile()


# ----------------------------------------------------------------------------- stamps

def stamp_to_ns(t: float) -> int:
    """Seconds (float) -> integer nanoseconds, rounded to the nearest ns."""
    return int(round(float(t) * 1e9))


def ns_to_stamp(ns: int) -> tuple[int, int]:
    """Integer nanoseconds -> (sec, nanosec) of builtin_interfaces/Time."""
    sec, nsec = divmod(int(ns), 1_000_000_000)
    if not -2**31 <= sec < 2**31:
        raise ValueError(f'stamp {ns} ns is outside builtin_interfaces/Time (int32 seconds)')
    return sec, nsec


def _ns_array(t) -> np.ndarray:
    return np.rint(np.asarray(t, dtype=np.float64) * 1e9).astype(np.int64)


# ----------------------------------------------------------------------------- named values

def flatten_named_values(values: Mapping[str, object]) -> tuple[list[str], np.ndarray]:
    """{'sigma_q': [a, b, c], 'zeta_hat': z} -> (['sigma_q.1', 'sigma_q.2', 'sigma_q.3',
    'zeta_hat'], array) — the ``~/state`` convention (1-based index after a dot; a scalar keeps
    its key; enums and bools become floats)."""
    names: list[str] = []
    parts: list[np.ndarray] = []
    for key, value in values.items():
        arr = np.asarray(value.value if hasattr(value, 'value') and not isinstance(value, np.ndarray)
                         else value, dtype=np.float64)
        if arr.ndim == 0:
            names.append(str(key))
            parts.append(arr.reshape(1))
        elif arr.ndim == 1:
            names.extend(f'{key}.{i + 1}' for i in range(arr.size))
            parts.append(arr)
        else:
            raise ValueError(f'named value {key!r} must be a scalar or a vector, got shape {arr.shape}')
    return names, (np.concatenate(parts) if parts else np.zeros(0))


_INDEXED = re.compile(r'^(.*)\.(\d+)$')


def unflatten_named_values(names: Sequence[str], values: np.ndarray) -> dict[str, np.ndarray]:
    """Inverse of :func:`flatten_named_values` along the last axis of ``values``.

    ``values`` is (k,) or (N, k); an indexed key becomes (..., count) ordered by index, a
    scalar key (...,)."""
    values = np.asarray(values, dtype=np.float64)
    groups: dict[str, list[tuple[int, int]]] = {}
    scalars: dict[str, int] = {}
    for col, name in enumerate(names):
        match = _INDEXED.match(name)
        if match:
            groups.setdefault(match.group(1), []).append((int(match.group(2)), col))
        else:
            scalars[name] = col
    out: dict[str, np.ndarray] = {}
    for name, col in scalars.items():
        out[name] = values[..., col]
    for key, cols in groups.items():
        cols.sort()
        out[key] = values[..., [c for _, c in cols]]
    return out


# ----------------------------------------------------------------------------- CDR templates

_STAMP = struct.Struct('<iI')
_STAMP_OFFSET = 4            # CDR encapsulation header, then Header.stamp (first field)


class _Template:
    """Fixed-layout CDR of one message shape: constant bytes plus float64 slots.

    Built by serializing a prototype with rosbags whose float arrays hold marker values,
    then locating each marker; filling the slots reproduces ``serialize_cdr`` exactly."""

    def __init__(self, proto: bytes, slots: list[tuple[int, int]]):
        self.proto = proto
        self.slots = slots            # (byte offset, count) per float array
        self.size = len(proto)

    @classmethod
    def build(cls, msgtype: str, make, lengths: Sequence[int]) -> '_Template':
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
        buf = bytearray(self.proto)
        _STAMP.pack_into(buf, _STAMP_OFFSET, *ns_to_stamp(ns))
        for (offset, count), arr in zip(self.slots, arrays):
            if count:
                buf[offset:offset + 8 * count] = arr.tobytes()
        return bytes(buf)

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


_TEMPLATES: dict[tuple, _Template] = {}


def _types():
    ts = typestore()
    return ts.types, ts.types['std_msgs/msg/Header'], ts.types['builtin_interfaces/msg/Time']


def _cached(key: tuple, msgtype: str, make, lengths) -> _Template:
    tpl = _TEMPLATES.get(key)
    if tpl is None:
        tpl = _TEMPLATES[key] = _Template.build(msgtype, make, lengths)
    return tpl


def _joint_state_template(names: tuple, lengths: tuple, frame_id: str) -> _Template:
    types, Header, Time = _types()

    def make(p, v, e):
        return types[JOINT_STATE](header=Header(stamp=Time(sec=0, nanosec=0), frame_id=frame_id),
                                  name=list(names), position=p, velocity=v, effort=e)
    return _cached((JOINT_STATE, names, lengths, frame_id), JOINT_STATE, make, lengths)


def _trajectory_template(names: tuple, lengths: tuple, frame_id: str, tfs: int) -> _Template:
    types, Header, Time = _types()
    sec, nsec = ns_to_stamp(tfs)

    def make(p, v, a, e):
        point = types['trajectory_msgs/msg/JointTrajectoryPoint'](
            positions=p, velocities=v, accelerations=a, effort=e,
            time_from_start=types['builtin_interfaces/msg/Duration'](sec=sec, nanosec=nsec))
        return types[JOINT_TRAJECTORY](header=Header(stamp=Time(sec=0, nanosec=0), frame_id=frame_id),
                                       joint_names=list(names), points=[point])
    return _cached((JOINT_TRAJECTORY, names, lengths, frame_id, tfs), JOINT_TRAJECTORY, make, lengths)


def cdr_serializer(msgtype: str, names: Sequence[str], lengths: Sequence[int], frame_id: str = '') -> _Template:
    """A fixed-layout CDR serializer of a sensor_msgs/JointState (lengths: position, velocity,
    effort) or a one-point trajectory_msgs/JointTrajectory (positions, velocities,
    accelerations, effort; time_from_start 0): ``.one(stamp_ns, arrays) -> bytes``, a few
    microseconds, which rclpy publishes as is (no Python message to convert)."""
    if msgtype == JOINT_STATE:
        return _joint_state_template(tuple(names), tuple(lengths), frame_id)
    if msgtype == JOINT_TRAJECTORY:
        return _trajectory_template(tuple(names), tuple(lengths), frame_id, 0)
    raise ValueError(f'no CDR serializer for {msgtype}')


def _pose_template(frame_id: str) -> _Template:
    """Point and Quaternion are consecutive float64 fields: one 7-slot block (x y z qx qy qz qw)."""
    types, Header, Time = _types()

    def make(b):
        return types[POSE_STAMPED](
            header=Header(stamp=Time(sec=0, nanosec=0), frame_id=frame_id),
            pose=types['geometry_msgs/msg/Pose'](
                position=types['geometry_msgs/msg/Point'](x=b[0], y=b[1], z=b[2]),
                orientation=types['geometry_msgs/msg/Quaternion'](x=b[3], y=b[4], z=b[5], w=b[6])))
    return _cached((POSE_STAMPED, frame_id), POSE_STAMPED, make, (7,))


def _vector(value, name: str, length: int | None = None) -> np.ndarray:
    arr = np.ascontiguousarray(value if value is not None else (), dtype='<f8')
    if arr.ndim != 1:
        raise ValueError(f'{name} must be a vector, got shape {arr.shape}')
    if length is not None and arr.size not in (0, length):
        raise ValueError(f'{name} has {arr.size} entries, expected {length} (one per name) or none')
    return arr


def _matrix(value, name: str, n: int, length: int) -> np.ndarray:
    if value is None:
        return np.zeros((n, 0))
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 1 and length == 1:
        arr = arr[:, None]
    if arr.shape != (n, length) and not (arr.ndim == 2 and arr.shape == (n, 0)):
        raise ValueError(f'{name} must have shape ({n}, {length}), got {arr.shape}')
    return arr


# ----------------------------------------------------------------------------- writer

def flush_writer(writer: Writer) -> None:
    """Close the pending MCAP chunk of a rosbags ``Writer`` and flush it to the OS.

    rosbags keeps up to 1 MiB of messages in memory before writing a chunk, and the file
    summary and metadata.yaml only at ``close()``: a process killed before then leaves
    nothing readable.  After this call every message written so far sits in a complete
    chunk in the file, which :func:`recover_bag` reads back after a SIGKILL.  (Uses the
    rosbags 0.11 MCAP writer's ``chunk``/``close_chunk``/``bio``; checked on use.)"""
    storage = writer.storage
    if storage is None:
        return
    if not all(hasattr(storage, a) for a in ('chunk', 'close_chunk', 'bio')):
        raise BagError(f'flush_writer needs the rosbags MCAP storage writer, got {type(storage).__name__}')
    if storage.chunk.bio.tell():
        storage.close_chunk()
    storage.bio.flush()


class BagWriter:
    """Context manager writing a rosbag2 bag directory (metadata.yaml + MCAP, version 9).

    ``path`` must not exist yet.  ``qos`` maps topic -> offered QoS stored with that
    connection (default :data:`DEFAULT_QOS`); ``compress`` zstd-compresses the MCAP chunks
    (the headless 10 s run: 8.0 MB -> 2.6 MB; for small reference bags).  Topics are
    registered on first use with the type their helper writes; :meth:`add_topic` registers
    one explicitly."""

    def __init__(self, path: str | Path, qos: Mapping[str, Qos] | None = None,
                 custom_data: Mapping[str, str] | None = None, compress: bool = False):
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f'{self.path} exists already; a bag is never overwritten')
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        if compress:     # MCAP's own zstd chunk compression: every MCAP reader handles it
            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self._qos = dict(qos or {})
        self._custom = dict(custom_data or {})
        self._connections: dict[str, tuple[object, str]] = {}
        self.message_count = 0
        self._open = False

    # -- life cycle
    def open(self) -> 'BagWriter':
        self._writer.open()
        for key, value in self._custom.items():
            self._writer.set_custom_data(str(key), str(value))
        self._open = True
        return self

    def close(self) -> None:
        """Write the MCAP summary and metadata.yaml (the bag is complete only after this)."""
        if self._open:
            self._writer.close()
            self._open = False

    def __enter__(self) -> 'BagWriter':
        return self.open()

    def __exit__(self, exc_type, exc, tb) -> bool:
        self.close()      # a bag cut short by an exception is still closed and readable
        return False

    def flush(self) -> None:
        """Put every message written so far into a complete chunk on disk (see flush_writer)."""
        flush_writer(self._writer)

    def set_custom_data(self, key: str, value: str) -> None:
        """Store a key/value string in metadata.yaml's custom_data (e.g. 'cdsm.law')."""
        self._writer.set_custom_data(str(key), str(value))

    # -- connections
    def add_topic(self, topic: str, msgtype: str, qos: Qos | Sequence[Qos] | None = None):
        """Register ``topic`` with ``msgtype`` and its offered QoS; returns the connection."""
        if not self._open:
            raise BagError(f'{self.path}: the bag is not open (use it as a context manager)')
        if topic in self._connections:
            conn, known = self._connections[topic]
            if known != msgtype:
                raise BagError(f'topic {topic!r} is {known}, cannot also write {msgtype}')
            return conn
        if qos is None:
            qos = self._qos.get(topic, DEFAULT_QOS)
        profiles = [qos] if isinstance(qos, Qos) else list(qos)
        conn = self._writer.add_connection(topic, msgtype, typestore=typestore(),
                                           offered_qos_profiles=profiles)
        self._connections[topic] = (conn, msgtype)
        return conn

    def write_raw(self, topic: str, msgtype: str, log_time: int, data: bytes) -> None:
        """Write one already serialized CDR message received at ``log_time`` [ns]."""
        conn = self.add_topic(topic, msgtype)
        self._writer.write(conn, int(log_time), data)
        self.message_count += 1

    def write_message(self, topic: str, msgtype: str, t: float, msg, log_time: int | None = None) -> None:
        """Serialize a rosbags message object and write it (any type of the Jazzy typestore)."""
        data = typestore().serialize_cdr(msg, msgtype)
        self.write_raw(topic, msgtype, stamp_to_ns(t) if log_time is None else log_time, data)

    def _write_rows(self, topic: str, msgtype: str, ns: np.ndarray, log_time, rows: np.ndarray) -> None:
        conn = self.add_topic(topic, msgtype)
        logs = ns if log_time is None else np.asarray(log_time, dtype=np.int64)
        if logs.shape != ns.shape:
            raise ValueError(f'log_time must have one entry per message ({ns.shape[0]}), got {logs.shape}')
        write = self._writer.write
        flat = memoryview(rows.reshape(-1))
        size = rows.shape[1] if rows.ndim == 2 else 0
        for i, stamp in enumerate(logs.tolist()):
            write(conn, stamp, flat[i * size:(i + 1) * size])
        self.message_count += ns.shape[0]

    def joint_state(self, topic: str, t: float, names: Sequence[str], position=None, velocity=None,
                    effort=None, *, frame_id: str = '', log_time: int | None = None) -> None:
        """One sensor_msgs/JointState stamped ``t`` [s]; each array has one entry per name or none."""
        names = tuple(names)
        arrays = [_vector(position, 'position', len(names)), _vector(velocity, 'velocity', len(names)),
                  _vector(effort, 'effort', len(names))]
        tpl = _joint_state_template(names, tuple(a.size for a in arrays), frame_id)
        ns = stamp_to_ns(t)
        self.write_raw(topic, JOINT_STATE, ns if log_time is None else log_time, tpl.one(ns, arrays))

    def joint_states(self, topic: str, t, names: Sequence[str], position=None, velocity=None,
                     effort=None, *, frame_id: str = '', log_time=None) -> None:
        """Many JointState messages at stamps ``t`` (N,); arrays are (N, len(names)) or None."""
        names = tuple(names)
        ns = _ns_array(t)
        n, k = ns.shape[0], len(names)
        arrays = [_matrix(position, 'position', n, k), _matrix(velocity, 'velocity', n, k),
                  _matrix(effort, 'effort', n, k)]
        tpl = _joint_state_template(names, tuple(a.shape[1] for a in arrays), frame_id)
        self._write_rows(topic, JOINT_STATE, ns, log_time, tpl.many(ns, arrays))

    def named_values(self, topic: str, t: float, values: Mapping[str, object], *,
                     log_time: int | None = None) -> None:
        """A controller's internals as a JointState of named values (value in position)."""
        names, vec = flatten_named_values(values)
        self.joint_state(topic, t, names, position=vec, log_time=log_time)

    def named_values_batch(self, topic: str, t, values: Mapping[str, object], *, log_time=None) -> None:
        """Batch form of :meth:`named_values`: each value is (N,) or (N, k)."""
        ns = _ns_array(t)
        names: list[str] = []
        cols: list[np.ndarray] = []
        for key, value in values.items():
            arr = np.asarray(value, dtype=np.float64)
            if arr.shape[:1] != ns.shape:
                raise ValueError(f'named value {key!r} needs {ns.shape[0]} rows, got shape {arr.shape}')
            if arr.ndim == 1:
                names.append(str(key))
                cols.append(arr[:, None])
            elif arr.ndim == 2:
                names.extend(f'{key}.{i + 1}' for i in range(arr.shape[1]))
                cols.append(arr)
            else:
                raise ValueError(f'named value {key!r} must be (N,) or (N, k), got {arr.shape}')
        self.joint_states(topic, t, names, position=np.hstack(cols) if cols else np.zeros((ns.size, 0)),
                          log_time=log_time)

    # -- trajectory_msgs/JointTrajectory (one point)
    def joint_trajectory(self, topic: str, t: float, names: Sequence[str], positions, velocities=None,
                         accelerations=None, effort=None, *, time_from_start: float = 0.0,
                         frame_id: str = '', log_time: int | None = None) -> None:
        """One trajectory_msgs/JointTrajectory with a single point, stamped ``t`` [s]."""
        names = tuple(names)
        k = len(names)
        arrays = [_vector(positions, 'positions', k), _vector(velocities, 'velocities', k),
                  _vector(accelerations, 'accelerations', k), _vector(effort, 'effort', k)]
        tpl = _trajectory_template(names, tuple(a.size for a in arrays), frame_id,
                                        stamp_to_ns(time_from_start))
        ns = stamp_to_ns(t)
        self.write_raw(topic, JOINT_TRAJECTORY, ns if log_time is None else log_time, tpl.one(ns, arrays))

    def joint_trajectories(self, topic: str, t, names: Sequence[str], positions, velocities=None,
                           accelerations=None, effort=None, *, time_from_start: float = 0.0,
                           frame_id: str = '', log_time=None) -> None:
        """Batch form of :meth:`joint_trajectory`: arrays (N, len(names)) or None."""
        names = tuple(names)
        ns = _ns_array(t)
        n, k = ns.shape[0], len(names)
        arrays = [_matrix(positions, 'positions', n, k), _matrix(velocities, 'velocities', n, k),
                  _matrix(accelerations, 'accelerations', n, k), _matrix(effort, 'effort', n, k)]
        tpl = _trajectory_template(names, tuple(a.shape[1] for a in arrays), frame_id,
                                        stamp_to_ns(time_from_start))
        self._write_rows(topic, JOINT_TRAJECTORY, ns, log_time, tpl.many(ns, arrays))

    # -- geometry_msgs/PoseStamped
    def pose(self, topic: str, t: float, position, orientation=(0.0, 0.0, 0.0, 1.0), *,
             frame_id: str = 'base_link', log_time: int | None = None) -> None:
        """One geometry_msgs/PoseStamped: position (x, y, z) [m], orientation quaternion (x, y, z, w)."""
        block = np.concatenate([_vector(position, 'position'), _vector(orientation, 'orientation')])
        if block.size != 7:
            raise ValueError('pose needs a 3-vector position and a 4-vector quaternion (x, y, z, w)')
        ns = stamp_to_ns(t)
        self.write_raw(topic, POSE_STAMPED, ns if log_time is None else log_time,
                       _pose_template(frame_id).one(ns, [block]))

    def poses(self, topic: str, t, position, orientation=None, *, frame_id: str = 'base_link',
              log_time=None) -> None:
        """Batch form of :meth:`pose`: position (N, 3), orientation (N, 4) or None (identity)."""
        ns = _ns_array(t)
        n = ns.shape[0]
        position = _matrix(position, 'position', n, 3)
        orientation = (np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)) if orientation is None
                       else _matrix(orientation, 'orientation', n, 4))
        self._write_rows(topic, POSE_STAMPED, ns, log_time,
                         _pose_template(frame_id).many(ns, [np.hstack([position, orientation])]))

    # -- spellings used by cdsm_core.sim.experiment (same behaviour)
    def write_joint_state(self, topic: str, t: float, names: Sequence[str], position=(), velocity=(),
                          effort=(), *, frame_id: str = '', log_time: int | None = None) -> None:
        """Alias of :meth:`joint_state`."""
        self.joint_state(topic, t, names, position, velocity, effort, frame_id=frame_id, log_time=log_time)

    def write_joint_trajectory(self, topic: str, t: float, names: Sequence[str], positions, velocities=(),
                               accelerations=(), effort=(), *, log_time: int | None = None) -> None:
        """Alias of :meth:`joint_trajectory`."""
        self.joint_trajectory(topic, t, names, positions, velocities, accelerations, effort, log_time=log_time)

    def write_pose(self, topic: str, t: float, frame_id: str, position, orientation, *,
                   log_time: int | None = None) -> None:
        """:meth:`pose` with the frame id as third argument."""
        self.pose(topic, t, position, orientation, frame_id=frame_id, log_time=log_time)

    # -- diagnostic_msgs/DiagnosticArray
    def diagnostics(self, t: float, statuses: Sequence[Mapping[str, object]], *,
                    topic: str = '/diagnostics', log_time: int | None = None) -> None:
        """One DiagnosticArray; each status is a mapping with 'name', optional 'level' (0 OK,
        1 WARN, 2 ERROR, 3 STALE), 'message', 'hardware_id' and 'values' (key -> value, any
        value is written with ``str``)."""
        ts = typestore()
        Array = ts.types[DIAGNOSTIC_ARRAY]
        Status = ts.types['diagnostic_msgs/msg/DiagnosticStatus']
        KeyValue = ts.types['diagnostic_msgs/msg/KeyValue']
        Header = ts.types['std_msgs/msg/Header']
        Time = ts.types['builtin_interfaces/msg/Time']
        items = []
        for status in statuses:
            if 'name' not in status:
                raise ValueError(f'a diagnostic status needs a name: {status!r}')
            values = status.get('values', {}) or {}
            level = int(status.get('level', 0))
            if not 0 <= level <= 255:
                raise ValueError(f'diagnostic level must be a byte, got {level}')
            items.append(Status(level=level,
                                name=str(status['name']), message=str(status.get('message', '')),
                                hardware_id=str(status.get('hardware_id', '')),
                                values=[KeyValue(key=str(k), value=_diag_value(v))
                                        for k, v in values.items()]))
        ns = stamp_to_ns(t)
        sec, nsec = ns_to_stamp(ns)
        msg = Array(header=Header(stamp=Time(sec=sec, nanosec=nsec), frame_id=''), status=items)
        self.write_message(topic, DIAGNOSTIC_ARRAY, t, msg, log_time=ns if log_time is None else log_time)


def _diag_value(value) -> str:
    if isinstance(value, float):
        return repr(value)
    return str(value)


# ----------------------------------------------------------------------------- reader

@dataclass
class TopicData:
    """All messages of one topic as arrays (row i = message i, in receive-time order).

    - ``log_time`` (N,) int64 ns: the bag's receive time; ``stamp_ns`` (N,) int64 and
      ``stamp`` (N,) float s: the header stamp.
    - JointState: ``names``, ``position``/``velocity``/``effort`` (N, len(names)); a field a
      message left empty (or a name it lacked) is NaN.
    - JointTrajectory (first point): ``names`` = joint_names, ``position``, ``velocity``,
      ``acceleration``, ``effort``.
    - PoseStamped: ``position`` (N, 3), ``orientation`` (N, 4) quaternion x, y, z, w.
    - Any other type (DiagnosticArray, ...): the deserialized rosbags objects in ``messages``.
    """
    topic: str
    msgtype: str
    qos: list = field(default_factory=list)
    log_time: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    stamp_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    names: list = field(default_factory=list)
    position: np.ndarray | None = None
    velocity: np.ndarray | None = None
    effort: np.ndarray | None = None
    acceleration: np.ndarray | None = None
    orientation: np.ndarray | None = None
    messages: list = field(default_factory=list)

    @property
    def stamp(self) -> np.ndarray:
        """Header stamps in seconds (float64)."""
        return self.stamp_ns.astype(np.float64) * 1e-9

    def __len__(self) -> int:
        return int(self.log_time.shape[0])

    def column(self, name: str, field_name: str = 'position') -> np.ndarray:
        """The (N,) column of ``field_name`` for joint/cable/value ``name``."""
        try:
            col = self.names.index(name)
        except ValueError:
            raise KeyError(f'{self.topic} has no name {name!r} (names: {self.names})') from None
        return getattr(self, field_name)[:, col]

    def named(self) -> dict[str, np.ndarray]:
        """Named values of a ``~/state`` topic: {'pi_hat': (N, 13), 'zeta_hat': (N,), ...}."""
        if self.position is None:
            raise BagError(f'{self.topic} ({self.msgtype}) carries no named values')
        return unflatten_named_values(self.names, self.position)


def _resolve_bag_dir(path: str | Path) -> Path:
    p = Path(path)
    if not p.exists():
        raise BagError(f'{p}: no such bag (expected a rosbag2 directory with metadata.yaml)')
    if p.is_file():
        if p.suffix == '.mcap' and (p.parent / 'metadata.yaml').exists():
            return p.parent
        raise BagError(f'{p} is not a rosbag2 bag: give the bag directory (with metadata.yaml)')
    if not (p / 'metadata.yaml').exists():
        if list(p.glob('*.mcap')):
            raise BagError(f'{p} was not closed (no metadata.yaml; the recorder was killed?): '
                           f'run cdsm_core.io.bag.recover_bag({str(p)!r}) to rebuild it from its '
                           'complete chunks')
        raise BagError(f'{p} is not a rosbag2 bag (no metadata.yaml)')
    return p


def _open_reader(path: Path):
    from rosbags.highlevel import AnyReader
    try:
        reader = AnyReader([path], default_typestore=typestore())
        reader.open()
    except Exception as err:   # rosbags raises several error classes; name the bag
        raise BagError(f'{path}: cannot open bag: {err}') from err
    return reader


def open_reader(path: str | Path):
    """An opened rosbags AnyReader of a bag directory (close it when done), or BagError
    saying why the path is not a readable bag."""
    return _open_reader(_resolve_bag_dir(path))


def bag_info(path: str | Path) -> dict:
    """Topics (type, count, offered QoS), start/end receive time [ns] and custom_data."""
    import yaml
    path = _resolve_bag_dir(path)
    reader = _open_reader(path)
    try:
        topics = {c.topic: {'msgtype': c.msgtype, 'count': c.msgcount,
                            'qos': list(getattr(c.ext, 'offered_qos_profiles', []))}
                  for c in reader.connections}
        with open(path / 'metadata.yaml', encoding='utf8') as f:
            meta = (yaml.safe_load(f) or {}).get('rosbag2_bagfile_information', {})
        custom = dict(meta.get('custom_data') or {})
        return {'path': str(path), 'topics': topics, 'start_time': reader.start_time,
                'end_time': reader.end_time, 'message_count': reader.message_count,
                'custom_data': custom}
    finally:
        reader.close()


def _name_matrix(rows: list[tuple[list[str], np.ndarray]], names: list[str], n: int) -> np.ndarray | None:
    if all(arr.size == 0 for _, arr in rows):
        return None
    out = np.full((n, len(names)), np.nan)
    index = {name: i for i, name in enumerate(names)}
    fast = None
    for i, (msg_names, arr) in enumerate(rows):
        if arr.size == 0:
            continue
        if msg_names is names or msg_names == names:
            if arr.size == len(names):
                out[i] = arr
                continue
        if fast is not msg_names:
            cols = [index[nm] for nm in msg_names]
            fast = msg_names
        k = min(len(cols), arr.size)
        out[i, cols[:k]] = arr[:k]
    return out


def _collect(topic: str, msgtype: str, qos: list, entries: list) -> TopicData:
    """entries: (log_time, msg) in receive order."""
    n = len(entries)
    data = TopicData(topic=topic, msgtype=msgtype, qos=qos,
                     log_time=np.fromiter((e[0] for e in entries), np.int64, n))
    msgs = [e[1] for e in entries]
    header = msgs and hasattr(msgs[0], 'header')
    if header:
        data.stamp_ns = np.fromiter((m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
                                     for m in msgs), np.int64, n)
    else:
        data.stamp_ns = np.full(n, -1, np.int64)
    if msgtype == JOINT_STATE:
        names: list[str] = []
        seen: set[str] = set()
        name_rows = []
        last_names, last_list = None, None
        for m in msgs:
            if m.name is not last_names and m.name != last_list:
                last_list = list(m.name)
                for nm in last_list:
                    if nm not in seen:
                        seen.add(nm)
                        names.append(nm)
            last_names = m.name
            name_rows.append(last_list)
        data.names = names
        data.position = _name_matrix([(r, m.position) for r, m in zip(name_rows, msgs)], names, n)
        data.velocity = _name_matrix([(r, m.velocity) for r, m in zip(name_rows, msgs)], names, n)
        data.effort = _name_matrix([(r, m.effort) for r, m in zip(name_rows, msgs)], names, n)
    elif msgtype == JOINT_TRAJECTORY:
        names = []
        seen = set()
        for m in msgs:
            for nm in m.joint_names:
                if nm not in seen:
                    seen.add(nm)
                    names.append(nm)
        data.names = names
        empty = np.zeros(0)
        points = [m.points[0] if len(m.points) else None for m in msgs]
        rows = [list(m.joint_names) for m in msgs]
        for attr, src in (('position', 'positions'), ('velocity', 'velocities'),
                          ('acceleration', 'accelerations'), ('effort', 'effort')):
            setattr(data, attr, _name_matrix([(r, getattr(p, src) if p is not None else empty)
                                              for r, p in zip(rows, points)], names, n))
    elif msgtype == POSE_STAMPED:
        data.position = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z]
                                  for m in msgs], dtype=np.float64).reshape(n, 3)
        data.orientation = np.array([[m.pose.orientation.x, m.pose.orientation.y,
                                      m.pose.orientation.z, m.pose.orientation.w] for m in msgs],
                                    dtype=np.float64).reshape(n, 4)
    else:
        data.messages = msgs
    return data


def _fast_collect(topic: str, msgtype: str, qos: list, logs: list[int], raws: list) -> TopicData | None:
    """Vectorized decode when every message of the topic has the first one's layout."""
    if msgtype not in (JOINT_STATE, JOINT_TRAJECTORY, POSE_STAMPED) or not raws:
        return None
    first = typestore().deserialize_cdr(raws[0], msgtype)
    frame_id = first.header.frame_id
    if msgtype == JOINT_STATE:
        names = tuple(first.name)
        if len(set(names)) != len(names):
            return None
        tpl = _joint_state_template(names, (len(first.position), len(first.velocity),
                                            len(first.effort)), frame_id)
    elif msgtype == JOINT_TRAJECTORY:
        if len(first.points) != 1 or len(set(first.joint_names)) != len(first.joint_names):
            return None
        pt = first.points[0]
        names = tuple(first.joint_names)
        tfs = pt.time_from_start.sec * 1_000_000_000 + pt.time_from_start.nanosec
        tpl = _trajectory_template(names, (len(pt.positions), len(pt.velocities),
                                           len(pt.accelerations), len(pt.effort)), frame_id, tfs)
    else:
        names = ()
        tpl = _pose_template(frame_id)
    n = len(raws)
    if any(len(r) != tpl.size for r in raws):
        return None
    decoded = tpl.decode(np.frombuffer(b''.join(raws), dtype=np.uint8).reshape(n, tpl.size))
    if decoded is None:
        return None
    stamps, arrays = decoded
    data = TopicData(topic=topic, msgtype=msgtype, qos=qos, log_time=np.asarray(logs, np.int64),
                     stamp_ns=stamps, names=list(names))

    def full(arr):
        return arr if arr.shape[1] else None
    if msgtype == JOINT_STATE:
        data.position, data.velocity, data.effort = (full(a) for a in arrays)
    elif msgtype == JOINT_TRAJECTORY:
        data.position, data.velocity, data.acceleration, data.effort = (full(a) for a in arrays)
    else:
        data.position, data.orientation = arrays[0][:, :3].copy(), arrays[0][:, 3:].copy()
    return data


def read_bag(path: str | Path, topics: Sequence[str] | None = None) -> dict[str, TopicData]:
    """Read a bag directory into {topic: TopicData} (see :class:`TopicData`).

    ``topics`` restricts the topics read (unknown names are ignored).  A path that is not a
    bag, or a bag left unclosed by a killed writer, raises :class:`BagError` saying so."""
    path = _resolve_bag_dir(path)
    reader = _open_reader(path)
    try:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        raw_by_topic: dict[str, tuple[list, list]] = {c.topic: ([], []) for c in conns}
        info = {c.topic: (c.msgtype, list(getattr(c.ext, 'offered_qos_profiles', []))) for c in conns}
        if conns:
            for conn, log_time, raw in reader.messages(connections=conns):
                logs, raws = raw_by_topic[conn.topic]
                logs.append(log_time)
                raws.append(raw)
        result: dict[str, TopicData] = {}
        for topic, (logs, raws) in raw_by_topic.items():
            msgtype, qos = info[topic]
            data = _fast_collect(topic, msgtype, qos, logs, raws)
            if data is None:
                deserialize = (typestore().deserialize_cdr if msgtype in typestore().fielddefs
                               else reader.deserialize)        # a type defined only in the bag
                data = _collect(topic, msgtype, qos,
                                [(t, deserialize(r, msgtype)) for t, r in zip(logs, raws)])
            result[topic] = data
    except BagError:
        raise
    except Exception as err:
        raise BagError(f'{path}: cannot read bag: {err}') from err
    finally:
        reader.close()
    return result


# ----------------------------------------------------------------------------- recovery

_U16 = struct.Struct('<H')
_U32 = struct.Struct('<I')
_U64 = struct.Struct('<Q')
_MAGIC = b'\x89MCAP0\r\n'


def _string(buf: memoryview, pos: int) -> tuple[str, int]:
    (size,) = _U32.unpack_from(buf, pos)
    return bytes(buf[pos + 4:pos + 4 + size]).decode(), pos + 4 + size


def _scan_records(buf: memoryview, schemas: dict, channels: dict, messages: list) -> None:
    """Parse MCAP records (schema 0x03, channel 0x04, message 0x05, chunk 0x06) from ``buf``;
    stop at the first incomplete record."""
    pos, end = 0, len(buf)
    while pos + 9 <= end:
        op = buf[pos]
        (size,) = _U64.unpack_from(buf, pos + 1)
        body_start = pos + 9
        if body_start + size > end:
            break                                       # truncated record: the kill point
        body = buf[body_start:body_start + size]
        pos = body_start + size
        if op == 0x03:
            (sid,) = _U16.unpack_from(body, 0)
            name, p = _string(body, 2)
            encoding, p = _string(body, p)
            (dsize,) = _U32.unpack_from(body, p)
            schemas[sid] = (name, encoding, bytes(body[p + 4:p + 4 + dsize]).decode())
        elif op == 0x04:
            cid, sid = struct.unpack_from('<HH', body, 0)
            topic, p = _string(body, 4)
            encoding, p = _string(body, p)
            (msize,) = _U32.unpack_from(body, p)
            p += 4
            stop = p + msize
            meta = {}
            while p < stop:
                key, p = _string(body, p)
                value, p = _string(body, p)
                meta[key] = value
            channels[cid] = (topic, sid, encoding, meta)
        elif op == 0x05:
            cid, _seq, log_time, _pub = struct.unpack_from('<HIQQ', body, 0)
            messages.append((cid, log_time, bytes(body[22:])))
        elif op == 0x06:
            _start, _end, usize, _crc = struct.unpack_from('<QQQI', body, 0)
            compression, p = _string(body, 28)
            (csize,) = _U64.unpack_from(body, p)
            records = bytes(body[p + 8:p + 8 + csize])
            if compression == 'zstd':
                from rosbags.rosbag2.storage_mcap import zstd
                records = zstd.decompress(records)
            elif compression == 'lz4':
                from lz4.frame import decompress
                records = decompress(records)
            elif compression:
                raise BagError(f'unsupported MCAP chunk compression {compression!r}')
            if len(records) != usize:
                break
            _scan_records(memoryview(records), schemas, channels, messages)
        elif op in (0x02, 0x0F):                        # footer / data end
            break


def recover_bag(path: str | Path) -> int:
    """Rebuild a bag left unclosed by a killed writer from its complete MCAP chunks.

    The truncated file is kept as ``<name>.mcap.partial``; the directory gets a complete
    MCAP file and metadata.yaml (offered QoS from the channels).  Returns the number of
    messages recovered.  Messages after the last complete chunk are lost; the recorder
    flushes a chunk every ``flush_period`` to bound that loss."""
    path = Path(path)
    if not path.is_dir():
        raise BagError(f'{path}: no such bag directory')
    if (path / 'metadata.yaml').exists():
        raise BagError(f'{path} has a metadata.yaml: it was closed cleanly, nothing to recover')
    files = sorted(path.glob('*.mcap'))
    if len(files) != 1:
        raise BagError(f'{path}: expected exactly one .mcap file to recover, found {len(files)}')
    source = files[0]
    raw = source.read_bytes()
    if len(raw) < len(_MAGIC):
        raise BagError(f'{source} holds no data: the writer died before its first flush')
    if not raw.startswith(_MAGIC):
        raise BagError(f'{source} is not an MCAP file (bad magic)')
    schemas: dict = {}
    channels: dict = {}
    messages: list = []
    _scan_records(memoryview(raw)[len(_MAGIC):], schemas, channels, messages)

    from rosbags.rosbag2.metadata import parse_qos
    tmp_root = path.parent / f'.{path.name}.recovering'
    if tmp_root.exists():
        shutil.rmtree(tmp_root)
    tmp_root.mkdir()
    target = tmp_root / path.name
    ts = typestore()
    writer = Writer(target, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    conns = {}
    for cid, (topic, sid, encoding, meta) in sorted(channels.items()):
        msgtype, _fmt, msgdef = schemas.get(sid, (None, None, None))
        if msgtype is None:
            continue
        qos = parse_qos(meta['offered_qos_profiles']) if meta.get('offered_qos_profiles') else []
        if msgtype in ts.fielddefs:
            conn = writer.add_connection(topic, msgtype, typestore=ts, offered_qos_profiles=qos)
        else:
            conn = writer.add_connection(topic, msgtype, msgdef=msgdef, rihs01='RIHS01_' + '0' * 64,
                                         serialization_format=encoding, offered_qos_profiles=qos)
        conns[cid] = conn
    count = 0
    for cid, log_time, data in messages:
        if cid in conns:
            writer.write(conns[cid], log_time, data)
            count += 1
    writer.set_custom_data('cdsm.recovered_from', source.name)
    writer.close()
    source.rename(source.with_name(source.name + '.partial'))
    for item in target.iterdir():
        item.rename(path / item.name)
    shutil.rmtree(tmp_root)
    return count


def wait_closed(path: str | Path, timeout: float = 5.0) -> bool:
    """True once ``path/metadata.yaml`` exists (a writer in another process closed the bag)."""
    deadline = time.monotonic() + timeout
    meta = Path(path) / 'metadata.yaml'
    while time.monotonic() < deadline:
        if meta.exists():
            return True
        time.sleep(0.02)
    return meta.exists()

