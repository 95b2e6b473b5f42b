"""Reading per-sample messages from their serialized bytes (what a raw subscription hands over).

Why: every node of the cycle takes several 250 Hz topics, and rclpy turning each into a
Python message (a Header, a Time, a list of name strings and three float lists, all
validated in Python) was the largest single cost of the low level, which takes five of them
per sample.  Here the fields are read from the little-endian CDR in place: the name strings
are decoded only when their bytes differ from the previous message's, and the float arrays
are numpy views of the buffer.  The result has the shape the input checks already take
(:func:`cdsm_core.runtime.input_checks.joint_state_fields`), so every check, Rejected reason
and counter stays as it was.

The layout is CDR's (as in :func:`cdsm_core.runtime.held_trajectory.parse_trajectory_cdr`):
a 4-byte encapsulation header, then every primitive aligned to its size from the body's
start, a sequence as a uint32 count then its elements, a string's count including its NUL.
test/io/test_cdr_read.py checks both readers against rosbags' deserializer.
"""
from __future__ import annotations

import struct

import numpy as np

from cdsm_core.runtime.input_checks import Rejected

__all__ = ['JointStateReader', 'TrajectoryPointReader', 'Stamp', 'Point', 'from_raw']

_U32 = struct.Struct('<I')
_TIME = struct.Struct('<iI')
_BODY = 4
_EMPTY = np.zeros(0)


def _header(buf: bytes, what: str) -> tuple[int, int]:
    """std_msgs/Header: (stamp [ns], position after its frame_id)."""
    if len(buf) < _BODY + 12 or buf[0] != 0 or buf[1] != 1:      # CDR_LE
        raise Rejected('type', f'not a little-endian CDR {what} ({len(buf)} bytes)')
    sec, nanosec = _TIME.unpack_from(buf, _BODY)
    return int(sec) * 1_000_000_000 + int(nanosec), 8 + 4 + _U32.unpack_from(buf, _BODY + 8)[0]


class _Names:
    """The string sequence at a position, decoded again only when its bytes change."""

    def __init__(self):
        self.raw = None
        self.names: list[str] = []

    def read(self, buf: bytes, r: int) -> tuple[list[str], int]:
        start = r
        r += -r % 4
        count = _U32.unpack_from(buf, _BODY + r)[0]
        r += 4
        if 4 * count > len(buf):
            raise struct.error
        for _ in range(count):
            r += -r % 4
            r += 4 + _U32.unpack_from(buf, _BODY + r)[0]
        raw = buf[_BODY + start:_BODY + r]
        if raw != self.raw:
            names, q = [], start + (-start % 4) + 4
            for _ in range(count):
                q += -q % 4
                size = _U32.unpack_from(buf, _BODY + q)[0]
                q += 4
                names.append(buf[_BODY + q:_BODY + q + max(size - 1, 0)].decode('utf-8', 'replace'))
                q += size
            self.raw, self.names = raw, names
        return list(self.names), r


def _floats(buf: bytes, r: int) -> tuple[np.ndarray, int]:
    r += -r % 4
    count = _U32.unpack_from(buf, _BODY + r)[0]
    r += 4
    if not count:
        return _EMPTY, r
    r += -r % 8
    if _BODY + r + 8 * count > len(buf):
        raise struct.error
    return np.frombuffer(buf, '<f8', count, _BODY + r), r + 8 * count


class _Reader:
    """Header, then the names (remembered per subscription: one reader per subscription),
    then the type's own body (``_body``); a message that ends early is Rejected naming
    ``kind``."""

    kind = ''

    def __init__(self):
        self._names = _Names()

    def __call__(self, raw) -> tuple:
        buf = bytes(raw)
        try:
            ns, r = _header(buf, self.kind)
            names, r = self._names.read(buf, r)
            body = self._body(buf, r)
        except struct.error:
            raise Rejected('type', f'truncated {self.kind} ({len(buf)} bytes)') from None
        return ns, names, body

    def _body(self, buf: bytes, r: int):
        raise NotImplementedError


class JointStateReader(_Reader):
    """sensor_msgs/JointState bytes -> (stamp ns, names, {position, velocity, effort})."""

    kind = 'JointState'

    def _body(self, buf: bytes, r: int) -> dict:
        position, r = _floats(buf, r)
        velocity, r = _floats(buf, r)
        effort, r = _floats(buf, r)
        return {'position': position, 'velocity': velocity, 'effort': effort}


class Stamp:
    """builtin_interfaces/Time's two fields, as the input checks read them."""
    __slots__ = ('sec', 'nanosec')

    def __init__(self, sec: int, nanosec: int):
        self.sec, self.nanosec = sec, nanosec


class Point:
    """One trajectory_msgs/JointTrajectoryPoint's fields, as the input checks read them."""
    __slots__ = ('positions', 'velocities', 'accelerations', 'effort', 'time_from_start')


class TrajectoryPointReader(_Reader):
    """trajectory_msgs/JointTrajectory bytes -> (stamp ns, joint names, [Point, ...]) for the
    few-point messages of the cycle (set-points, references); a whole trajectory has its own
    reader (:func:`cdsm_core.runtime.held_trajectory.parse_trajectory_cdr`)."""

    kind = 'JointTrajectory'
    MAX_POINTS = 16

    def _body(self, buf: bytes, r: int) -> list:
        r += -r % 4
        count = _U32.unpack_from(buf, _BODY + r)[0]
        r += 4
        if count > self.MAX_POINTS:
            raise Rejected('length', f'{count} points, at most {self.MAX_POINTS} here')
        points = []
        for _ in range(count):
            p = Point()
            p.positions, r = _floats(buf, r)
            p.velocities, r = _floats(buf, r)
            p.accelerations, r = _floats(buf, r)
            p.effort, r = _floats(buf, r)
            r += -r % 4
            p.time_from_start = Stamp(*_TIME.unpack_from(buf, _BODY + r))
            r += 8
            points.append(p)
        return points


def from_raw(reader, parse):
    """``parse`` (an input check taking (stamp, names, fields or points, ...)) of a raw
    message: for :class:`cdsm_core.runtime.input_checks.InputGuard`, which counts a
    Rejected from either step."""
    def parse_raw(raw, *args, last_ns=None, **kwargs):
        return parse(*reader(raw), *args, last_ns=last_ns, **kwargs)
    return parse_raw
