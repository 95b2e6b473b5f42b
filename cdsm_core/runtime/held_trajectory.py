"""The trajectory the high level holds and samples at each sample's stamp (ROS-free).

As ros2_controllers' joint_trajectory_controller does, the reference reaches the high
level ahead of time, whole or in chunks (trajectory_msgs/JointTrajectory as the message
defines it: ``header.stamp`` = the trajectory's start time, ``time_from_start`` per point),
and the high level evaluates it itself at the stamp of every hardware sample.  No process
that is not real-time sits inside the 4 ms cycle, and a trajectory publisher that dies
after sending the trajectory does not stop the run.

Evaluation at stamp s, with t = s - start:

* t < 0 (before the start): None -- the caller sends no set-point, the drives keep
  holding the initial pose;
* between two points: cubic Hermite on (q_d, q_d'), linear on q_d'' (exact for a cubic);
* t past the last point: the last point's q_d, with q_d' = q_d'' = 0 (hold the end).
"""
from __future__ import annotations

import math
import struct

import numpy as np

from cdsm_core.runtime.input_checks import Rejected, check_names, check_vector, stamp_ns

#: phases of HeldTrajectory.at
BEFORE, RUNNING, HOLDING = 0, 1, 2


def parse_trajectory(ns: int, names, points, expected: list[str], last_ns: int | None = None) -> dict:
    """Validate a JointTrajectory with any number of points (positions, velocities and
    accelerations per point, all finite, times strictly increasing) into arrays.

    ``last_ns`` is accepted for InputGuard and not used: a new trajectory may restart at
    any start time (it replaces the held one) or continue it (a chunk, same start)."""
    _check_header(ns, names, expected)
    if len(points) == 0:
        raise Rejected('length', 'a trajectory needs at least one point')
    n = len(expected)
    times = np.empty(len(points))
    arrays = {key: np.empty((len(points), n)) for key in ('positions', 'velocities', 'accelerations')}
    for i, point in enumerate(points):
        times[i] = stamp_ns(point.time_from_start) * 1e-9
        for key, out in arrays.items():
            out[i] = check_vector(getattr(point, key), n, f'points[{i}].{key}')
    return {'stamp': ns, **_checked_times(times), **arrays}


_U32 = struct.Struct('<I')
_TIME = struct.Struct('<iI')        # builtin_interfaces/Time: int32 sec, uint32 nanosec
_FIELDS = ('positions', 'velocities', 'accelerations')


def parse_trajectory_cdr(raw: bytes, expected: list[str], last_ns: int | None = None) -> dict:
    """:func:`parse_trajectory` of a serialized trajectory_msgs/JointTrajectory (what a raw
    subscription hands over: little-endian CDR after its 4-byte encapsulation header): the
    same checks, Rejected reasons and messages, the same result (for a message with one fault;
    with several, a wrong length anywhere is reported before a non-finite entry).

    Why: the high level takes trajectories inside its 4 ms loop, and a whole 10 s trajectory
    (2501 points) cost it 38 ms this way round -- rclpy building 2501 point objects (23 ms)
    and checking each point's vectors (16 ms) -- and 82 ms once beside the other nodes: 16
    samples missed while it loaded, and mid-run the low level's set-points would have gone
    stale.  Here the points are walked in the bytes and their floats gathered in one numpy
    read.  The layout is CDR's: every primitive aligned to its size from the body's start,
    a sequence as a uint32 count then its elements, a string's count including its NUL."""
    buf = bytes(raw)
    if len(buf) < 12 or buf[0] != 0 or buf[1] != 1:      # CDR_LE
        raise Rejected('type', f'not a little-endian CDR JointTrajectory ({len(buf)} bytes)')
    u32 = _U32.unpack_from
    body = 4
    try:
        sec, nanosec = _TIME.unpack_from(buf, body)
        r = 8
        r += 4 + u32(buf, body + r)[0]                           # header.frame_id
        r += -r % 4
        count = u32(buf, body + r)[0]
        r += 4
        if 4 * count > len(buf):                                 # a count no buffer this size holds
            raise struct.error
        names = []
        for _ in range(count):
            r += -r % 4
            size = u32(buf, body + r)[0]
            r += 4
            names.append(buf[body + r:body + r + max(size - 1, 0)].decode('utf-8', 'replace'))
            r += size
        ns = int(sec) * 1_000_000_000 + int(nanosec)
        _check_header(ns, names, expected)
        r += -r % 4
        points = u32(buf, body + r)[0]
        r += 4
        if points == 0:
            raise Rejected('length', 'a trajectory needs at least one point')
        if 24 * points > len(buf):                               # 4 counts and a time at least
            raise struct.error
        n = len(expected)
        starts = np.empty((points, len(_FIELDS)), np.intp)
        times = np.empty(points, np.int64)
        for i in range(points):
            for f, key in enumerate(_FIELDS):
                r += -r % 4
                size = u32(buf, body + r)[0]
                r += 4
                if size != n:
                    raise Rejected('length', f'points[{i}].{key}: {size} entries, expected {n}')
                r += -r % 8
                starts[i, f] = r
                r += 8 * size
            r += -r % 4                                          # effort: any length, unused
            size = u32(buf, body + r)[0]
            r += 4
            if size:
                r += -r % 8 + 8 * size
            r += -r % 4
            sec, nanosec = _TIME.unpack_from(buf, body + r)
            r += 8
            times[i] = int(sec) * 1_000_000_000 + int(nanosec)
    except struct.error:
        raise Rejected('type', f'truncated JointTrajectory ({len(buf)} bytes)') from None
    if body + r > len(buf):
        raise Rejected('type', f'truncated JointTrajectory ({len(buf)} bytes, {body + r} needed)')
    floats = np.frombuffer(buf, '<f8', count=(len(buf) - body) // 8, offset=body)
    values = floats[starts[:, :, None] // 8 + np.arange(n)]      # (points, fields, n)
    bad = ~np.isfinite(values)
    if bad.any():
        i, f, j = (int(v) for v in np.argwhere(bad)[0])          # the first, in message order
        raise Rejected('nonfinite', f'points[{i}].{_FIELDS[f]}: entry [{j}] is {values[i, f, j]}')
    return {'stamp': ns, **_checked_times(times * 1e-9),
            **{key: values[:, f].copy() for f, key in enumerate(_FIELDS)}}


def _check_header(ns: int, names, expected: list[str]) -> None:
    if ns <= 0:
        raise Rejected('stamp', 'header.stamp (the trajectory start) is zero')
    check_names(names, expected, 'joint')
    if not names:
        raise Rejected('names', 'joint_names is empty')


def _checked_times(times: np.ndarray) -> dict:
    if not np.all(np.isfinite(times)) or np.any(np.diff(times) <= 0.0) or times[0] < 0.0:
        raise Rejected('stamp', 'points[].time_from_start must be >= 0 and strictly increasing')
    return {'time_from_start': times}


class HeldTrajectory:
    """The held reference: ``load`` a parsed trajectory (or chunk), ``at(stamp)`` samples it."""

    def __init__(self):
        self.start_ns: int | None = None
        self.t = np.zeros(0)
        self.q = self.dq = self.ddq = None
        self.loaded = 0          # messages taken (a chunk counts as one)

    @property
    def duration(self) -> float:
        return float(self.t[-1]) if len(self.t) else math.nan

    def load(self, parsed: dict) -> str:
        """Take a parsed trajectory: a continuation (same start, first point after the held
        end) is appended; anything else replaces what is held.  Returns 'appended' or 'replaced'."""
        t = parsed['time_from_start']
        arrays = parsed['positions'], parsed['velocities'], parsed['accelerations']
        self.loaded += 1
        if self.start_ns == parsed['stamp'] and len(self.t) and t[0] > self.t[-1]:
            self.t = np.concatenate([self.t, t])
            self.q, self.dq, self.ddq = (np.vstack([old, new]) for old, new in
                                         zip((self.q, self.dq, self.ddq), arrays))
            return 'appended'
        self.start_ns = int(parsed['stamp'])
        self.t = np.array(t, float)
        self.q, self.dq, self.ddq = (np.array(a, float) for a in arrays)
        return 'replaced'

    def at(self, ns: int):
        """(phase, t, q_d, q_d', q_d'') at stamp ``ns``; None before the start or with nothing held."""
        if self.start_ns is None or ns < self.start_ns + round(self.t[0] * 1e9):
            return None
        t = (ns - self.start_ns) * 1e-9
        times = self.t
        if t >= times[-1]:
            zero = np.zeros_like(self.q[-1])
            return HOLDING, t, self.q[-1].copy(), zero, zero.copy()
        k = int(np.searchsorted(times, t, side='right')) - 1
        t0, t1 = times[k], times[k + 1]
        h = t1 - t0
        s = (t - t0) / h
        q0, q1, v0, v1 = self.q[k], self.q[k + 1], self.dq[k], self.dq[k + 1]
        h00, h10, h01, h11 = (2 * s ** 3 - 3 * s ** 2 + 1, s ** 3 - 2 * s ** 2 + s,
                              -2 * s ** 3 + 3 * s ** 2, s ** 3 - s ** 2)
        q = h00 * q0 + h10 * h * v0 + h01 * q1 + h11 * h * v1
        dq = ((6 * s ** 2 - 6 * s) * q0 + (3 * s ** 2 - 4 * s + 1) * h * v0
              + (-6 * s ** 2 + 6 * s) * q1 + (3 * s ** 2 - 2 * s) * h * v1) / h
        ddq = self.ddq[k] + s * (self.ddq[k + 1] - self.ddq[k])
        return RUNNING, t, q, dq, ddq
