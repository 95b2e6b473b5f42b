"""Reading run bags: a rosbag2 directory into arrays per topic, with rosbags.

No ROS import.  ::

    from cdsm_core.io.bag_reader import read_bag
    from cdsm_core.io import topics as T
    data = read_bag('bags/theorem1')           # dict topic -> TopicData
    js = data[T.JOINT_STATES]; js.stamp, js.position, js.names
    state = data[T.HIGH_STATE].named()          # {'pi_hat': (N, 13), 'zeta_hat': (N,)...}

A topic whose messages all share one layout (names, lengths, frame id) is decoded at once
through its CDR template (:mod:`cdsm_core.io.cdr`); any other through rosbags' deserializer.
A bag whose writer was killed has no metadata.yaml: reading it raises :class:`BagError`
pointing at :func:`cdsm_core.io.bag_recovery.recover_bag` (``cdsm recover``).
"""
from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cdsm_core.io.bag_format import BagError, typestore
from cdsm_core.io.cdr import joint_state_template, pose_template, trajectory_template
from cdsm_core.io.topics import JOINT_STATE, JOINT_TRAJECTORY, POSE_STAMPED

__all__ = ['TopicData', 'read_bag', 'bag_info', 'open_reader', 'unflatten_named_values']

_INDEXED = re.compile(r'^(.*)\.(\d+)$')


def unflatten_named_values(names: Sequence[str], values: np.ndarray) -> dict[str, np.ndarray]:
    """Inverse of :func:`cdsm_core.runtime.named_values.flatten_state` along the last axis of ``values``.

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
                           f'run `cdsm recover {p}` (cdsm_core.io.bag_recovery.recover_bag) to rebuild it '
                           'from its complete chunks')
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
        tpl = joint_state_template(names, (len(first.position), len(first.velocity),
                                            len(first.effort)), frame_id)
    elif msgtype == JOINT_TRAJECTORY:
        if len(first.points) != 1 or len(set(first.joint_names)) != len(first.joint_names):
            return None
        pt = first.points[0]
        names = tuple(first.joint_names)
        tfs = pt.time_from_start.sec * 1_000_000_000 + pt.time_from_start.nanosec
        tpl = trajectory_template(names, (len(pt.positions), len(pt.velocities),
                                           len(pt.accelerations), len(pt.effort)), frame_id, tfs)
    else:
        names = ()
        tpl = pose_template(frame_id)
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
