"""Writing run bags: rosbag2 directories (metadata.yaml + MCAP, version 9) with rosbags.

No ROS import: messages are serialized with the rosbags Jazzy typestore (through the CDR
templates of :mod:`cdsm_core.io.cdr`), so the headless simulation, the analyzer and the tests
share one format with the ROS graph's recorder (``cdsm_ros/recorder.py``).  Foxglove,
PlotJuggler and ``ros2 bag`` open every run.  ::

    from cdsm_core.io.bag_writer import BagWriter
    from cdsm_core.io import topics as T
    with BagWriter('bags/theorem1') as bag:
        bag.joint_state(T.JOINT_STATES, t, robot.joint_names, position=q, velocity=dq)
        bag.joint_trajectory(T.JOINT_REFERENCE, t, robot.joint_names, q_d, dq_d, ddq_d)
        bag.pose(T.END_EFFECTOR, t, xyz, quat_xyzw)
        bag.named_values(T.HIGH_STATE, t, out.state)   # 'pi_hat.3', ...

Each call stamps the header with the simulated sample time ``t`` [s] and, unless
``log_time`` [ns] is given, uses the same instant as the bag's receive time.  The batch
forms (``joint_states``, ``joint_trajectories``, ``poses``, ``named_values_batch``) take a
whole run at once.  Messages of one topic with the same names and lengths share a CDR
template, so a message costs a few microseconds (byte-identical to ``serialize_cdr``).
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from io import BytesIO
from pathlib import Path

import numpy as np
from rosbags.interfaces import Qos
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

from cdsm_core.io.bag_format import DEFAULT_QOS, BagError, ns_to_stamp, qos_profile, stamp_to_ns, typestore
from cdsm_core.io.cdr import joint_state_template, pose_template, tf_template, trajectory_template
from cdsm_core.io.topics import (DIAGNOSTIC_ARRAY, DIAGNOSTICS, JOINT_STATE, JOINT_TRAJECTORY, POSE_STAMPED,
                                  ROBOT_DESCRIPTION, STRING, TF, TF_MESSAGE, TF_STATIC)
from cdsm_core.runtime.named_values import flatten_state

__all__ = ['BagWriter', 'flush_writer', 'write_type_hashes', 'LATCHED_QOS', 'TF_QOS']

#: /robot_description and /tf_static: reliable, keep last 1, transient local (as
#: robot_state_publisher offers them)
LATCHED_QOS = qos_profile('reliable', 1, 'transient_local')
#: /tf: reliable, keep last 100 (as tf2_ros's TransformBroadcaster offers it)
TF_QOS = qos_profile('reliable', 100)


def _ns_array(t) -> np.ndarray:
    return np.rint(np.asarray(t, dtype=np.float64) * 1e9).astype(np.int64)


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


def flush_writer(writer: Writer) -> None:
    """Close the pending MCAP chunk of a rosbags ``Writer`` and flush it to the OS.

    rosbags keeps up to 1 MiB of messages in memory before writing a chunk, and the file
    summary and metadata.yaml only at ``close()``: a process killed before then leaves
    nothing readable.  After this call every message written so far sits in a complete
    chunk in the file, which :func:`cdsm_core.io.bag_recovery.recover_bag` reads back after
    a SIGKILL.  (Uses the rosbags 0.11 MCAP writer's ``chunk``/``close_chunk``/``bio``;
    checked on use.)"""
    storage = writer.storage
    if storage is None:
        return
    if not all(hasattr(storage, a) for a in ('chunk', 'close_chunk', 'bio')):
        raise BagError(f'flush_writer needs the rosbags MCAP storage writer, got {type(storage).__name__}')
    if storage.chunk.bio.tell():
        storage.close_chunk()
    storage.bio.flush()


def write_type_hashes(writer: Writer) -> None:
    """Make an open rosbags ``Writer`` store each channel's ``topic_type_hash`` in the MCAP
    channel metadata, beside ``offered_qos_profiles``, as rosbag2 Jazzy's MCAP storage does.

    rosbags 0.11 writes the hash (the connection's ``digest``, RIHS01) into metadata.yaml
    (``type_description_hash``) but only the QoS into the channel record; this replaces the
    storage's ``add_connection`` by one that writes both.  (Uses the rosbags 0.11 MCAP
    writer's ``channels``/``channel_stats``/``chunk`` and its record helpers; checked on use.)"""
    from rosbags.rosbag2 import storage_mcap as sm

    storage = writer.storage
    needed = ('channels', 'channel_stats', 'chunk', 'schemas')
    if storage is None or not all(hasattr(storage, a) for a in needed) or not hasattr(sm, 'Channel'):
        raise BagError(f'write_type_hashes needs the rosbags MCAP storage writer, got {type(storage).__name__}')

    def add_connection(connection, offered_qos_profiles: str) -> None:
        metadata = BytesIO()
        for key, value in (('offered_qos_profiles', offered_qos_profiles),
                           ('topic_type_hash', str(connection.digest))):
            sm.write_string(metadata, key)
            sm.write_string(metadata, value)
        storage.channels.append(sm.Channel(connection.id, connection.msgtype, connection.topic,
                                           connection.ext.serialization_format, metadata.getvalue()))
        storage.channel_stats[connection.id] = 0
        sm.write_channel(storage.chunk.bio, storage.channels[-1], storage.schemas)

    storage.add_connection = add_connection


class BagWriter:
    """Context manager writing a rosbag2 bag directory (metadata.yaml + MCAP, version 9).

    ``path`` must not exist yet.  ``qos`` maps topic -> offered QoS stored with that
    connection (default: rclpy's default publisher profile, reliable keep-last 10);
    ``compress`` zstd-compresses the MCAP chunks (the headless 10 s run: 8.0 MB -> 2.6 MB;
    for small reference bags).  Topics are registered on first use with the type their
    helper writes; :meth:`add_topic` registers one explicitly."""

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
        self._open = False

    # -- life cycle
    def open(self) -> 'BagWriter':
        self._writer.open()
        write_type_hashes(self._writer)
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

    # -- sensor_msgs/JointState
    def joint_state(self, topic: str, t: float, names: Sequence[str], position=None, velocity=None,
                    effort=None, *, frame_id: str = '', log_time: int | None = None) -> None:
        """One sensor_msgs/JointState stamped ``t`` [s]; each array has one entry per name or none."""
        names = tuple(names)
        arrays = [_vector(position, 'position', len(names)), _vector(velocity, 'velocity', len(names)),
                  _vector(effort, 'effort', len(names))]
        tpl = joint_state_template(names, tuple(a.size for a in arrays), frame_id)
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
        tpl = joint_state_template(names, tuple(a.shape[1] for a in arrays), frame_id)
        self._write_rows(topic, JOINT_STATE, ns, log_time, tpl.many(ns, arrays))

    def named_values(self, topic: str, t: float, values: Mapping[str, object], *,
                     log_time: int | None = None) -> None:
        """A controller's internals as a JointState of named values (value in position), named
        as the nodes name them (cdsm_core.runtime.named_values.flatten_state)."""
        names, vec = flatten_state(dict(values))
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
        tpl = trajectory_template(names, tuple(a.size for a in arrays), frame_id,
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
        tpl = trajectory_template(names, tuple(a.shape[1] for a in arrays), frame_id,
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
                       pose_template(frame_id).one(ns, [block]))

    def poses(self, topic: str, t, position, orientation=None, *, frame_id: str = 'base_link',
              log_time=None) -> None:
        """Batch form of :meth:`pose`: position (N, 3), orientation (N, 4) or None (identity)."""
        ns = _ns_array(t)
        n = ns.shape[0]
        position = _matrix(position, 'position', n, 3)
        orientation = (np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)) if orientation is None
                       else _matrix(orientation, 'orientation', n, 4))
        self._write_rows(topic, POSE_STAMPED, ns, log_time,
                         pose_template(frame_id).many(ns, [np.hstack([position, orientation])]))

    # -- diagnostic_msgs/DiagnosticArray
    def diagnostics(self, t: float, statuses: Sequence[Mapping[str, object]], *,
                    topic: str = DIAGNOSTICS, log_time: int | None = None) -> None:
        """One DiagnosticArray; each status is a mapping with 'name', optional 'level' (0 OK,
        1 WARN, 2 ERROR, 3 STALE), 'message', 'hardware_id' and 'values' (key -> value, any
        value is written with ``str``, a float with ``repr``)."""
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
                                values=[KeyValue(key=str(k), value=repr(v) if isinstance(v, float) else str(v))
                                        for k, v in values.items()]))
        ns = stamp_to_ns(t)
        sec, nsec = ns_to_stamp(ns)
        msg = Array(header=Header(stamp=Time(sec=sec, nanosec=nsec), frame_id=''), status=items)
        self.write_raw(topic, DIAGNOSTIC_ARRAY, ns if log_time is None else log_time,
                       ts.serialize_cdr(msg, DIAGNOSTIC_ARRAY))

    # -- tf2_msgs/TFMessage, std_msgs/String
    def transforms(self, t, pairs: Sequence[tuple[str, str]], rows, *, topic: str = TF, log_time=None) -> None:
        """One tf2_msgs/TFMessage per stamp ``t`` (N,), each with one TransformStamped per
        (parent, child) of ``pairs``; ``rows`` (N, len(pairs), 7): x, y, z, qx, qy, qz, qw
        (cdsm_core.model.urdf.transforms)."""
        ns = _ns_array(t)
        rows = np.asarray(rows, dtype=np.float64)
        if rows.shape != (ns.size, len(pairs), 7):
            raise ValueError(f'rows must have shape ({ns.size}, {len(pairs)}, 7), got {rows.shape}')
        logs = ns if log_time is None else np.asarray(log_time, dtype=np.int64)
        tpl = tf_template(pairs)
        if topic == TF:
            self.add_topic(TF, TF_MESSAGE, TF_QOS)
        for stamp, log, block in zip(ns.tolist(), logs.tolist(), rows.tolist()):
            self.write_raw(topic, TF_MESSAGE, int(log), tpl.one(stamp, block))

    def static_transforms(self, t: float, items: Sequence[tuple[str, str, object]]) -> None:
        """/tf_static (transient local): one TFMessage of the fixed frames, (parent, child, row 7)."""
        if not items:
            return
        self.add_topic(TF_STATIC, TF_MESSAGE, LATCHED_QOS)
        self.transforms([t], [(p, c) for p, c, _ in items], np.asarray([[r for _, _, r in items]]),
                        topic=TF_STATIC)

    def robot_description(self, t: float, text: str) -> None:
        """/robot_description (std_msgs/String, transient local): the URDF, once."""
        ts = typestore()
        self.add_topic(ROBOT_DESCRIPTION, STRING, LATCHED_QOS)
        self.write_raw(ROBOT_DESCRIPTION, STRING, stamp_to_ns(t),
                       ts.serialize_cdr(ts.types[STRING](data=str(text)), STRING))
