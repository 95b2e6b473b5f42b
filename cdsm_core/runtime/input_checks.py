"""Validation of incoming samples and commands: reject and count, never pass on.

ROS-free (the nodes hand in message fields; hypothesis fuzzes these directly): a sample
of the wrong length, with non-finite values, wrong names, or a stamp that does not
advance raises :class:`Rejected` with a reason; :class:`InputGuard` counts the reasons
and rate-limits the log line.

Order and the receiver's clock: a sample must be newer than the last one *accepted*, and
(given ``max_ahead``) not stamped further ahead of the receiver's clock than that.  A sample
stamped ahead is refused before it can become the reference for the order of later ones:
were it accepted, every genuine sample until its stamp would look old (one message stamped
2 s ahead refused 502 genuine samples and the watchdog tripped the drives).  What one
message stamped just inside the tolerance can still cost is bounded by it: at most
``max_ahead`` of genuine samples.
"""
from __future__ import annotations

import math
import time

import numpy as np


def stamp_ns(stamp) -> int:
    """A builtin_interfaces/Time (or anything with sec, nanosec) in integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


class Rejected(ValueError):
    """An input message that must not reach a controller or a motor; ``reason`` says why."""

    def __init__(self, reason: str, detail: str):
        self.reason = reason  # short key counted in /diagnostics: length, nonfinite, stamp, names
        super().__init__(detail)


def check_stamp(ns: int, last_ns: int | None) -> int:
    """A sample's stamp must be set and strictly newer than the last accepted one."""
    if ns <= 0:
        raise Rejected('stamp', 'header.stamp is zero (unstamped)')
    if last_ns is not None and ns <= last_ns:
        raise Rejected('stamp', f'stamp goes backwards: {ns} ns after {last_ns} ns '
                                f'({(ns - last_ns) * 1e-6:+.3f} ms)')
    return ns


def check_vector(values, length: int, name: str, optional: bool = False) -> np.ndarray | None:
    """``values`` as a new float array of exactly ``length`` finite entries (None if ``optional``
    and empty), or :class:`Rejected` whose message starts with ``name:``.

    The one vector check of cdsm: message fields in the nodes and the controllers' inputs
    (cdsm_core/control/interface.py) alike."""
    try:
        count = len(values)
    except TypeError:
        raise Rejected('type', f'{name}: not a vector: {values!r}') from None
    if optional and count == 0:
        return None
    try:
        array = np.array(values, dtype=float)
    except OverflowError:
        raise Rejected('nonfinite', f'{name}: an entry overflows a float: {values!r}') from None
    except (TypeError, ValueError):
        raise Rejected('type', f'{name}: not a numeric vector: {values!r}') from None
    if array.shape != (length,):
        what = f'{array.size} entries' if array.ndim == 1 else f'shape {array.shape}'
        raise Rejected('length', f'{name}: {what}, expected {length}')
    # Fast path (this runs on every input of every cycle): a finite sum means finite
    # entries; only a non-finite sum (NaN, inf, or an overflow) needs the element check.
    if not math.isfinite(sum(array.tolist())) and not np.isfinite(array).all():
        bad = int(np.flatnonzero(~np.isfinite(array))[0])
        raise Rejected('nonfinite', f'{name}: entry [{bad}] is {array[bad]}')
    return array


def check_scalar(value, name: str, nonnegative: bool = False) -> float:
    """``value`` as a finite float (>= 0 if ``nonnegative``), or :class:`Rejected` starting ``name:``."""
    try:
        number = float(value)
    except OverflowError:
        raise Rejected('nonfinite', f'{name}: overflows a float: {value!r}') from None
    except (TypeError, ValueError):
        raise Rejected('type', f'{name}: not a number: {value!r}') from None
    if not math.isfinite(number):
        raise Rejected('nonfinite', f'{name}: must be finite, got {number}')
    if nonnegative and number < 0.0:
        raise Rejected('range', f'{name}: must be >= 0, got {number}')
    return number


def check_names(names, expected: list[str], what: str) -> None:
    """Names may be left empty (order as documented) but, if given, must match exactly."""
    if len(names) and list(names) != expected:
        raise Rejected('names', f'{what} names {list(names)[:8]} != expected {expected}')


def parse_joint_state(ns: int, names, fields: dict, expected: list[str], required: tuple,
                      last_ns: int | None, optional: tuple = ()) -> dict:
    """Validate a JointState's stamp, names and the listed fields (position/velocity/effort)."""
    check_stamp(ns, last_ns)
    check_names(names, expected, 'joint')
    out = {'stamp': ns}
    for key in required:
        out[key] = check_vector(fields[key], len(expected), key)
    for key in optional:
        out[key] = check_vector(fields[key], len(expected), key, optional=True)
    return out


def parse_trajectory_point(ns: int, names, points: list, expected: list[str], required: tuple,
                           last_ns: int | None) -> dict:
    """Validate a one-point JointTrajectory: stamp, joint names, the point's listed fields."""
    check_stamp(ns, last_ns)
    if list(names) != expected:
        raise Rejected('names', f'joint_names {list(names)[:8]} != expected {expected}')
    if len(points) != 1:
        raise Rejected('length', f'{len(points)} points, expected exactly 1')
    point = points[0]
    out = {'stamp': ns, 'time_from_start': stamp_ns(point.time_from_start) * 1e-9}
    if not math.isfinite(out['time_from_start']):
        raise Rejected('nonfinite', 'time_from_start is not finite')
    for key in required:
        out[key] = check_vector(getattr(point, key), len(expected), key)
    return out


def parse_tension_setpoint(ns: int, names, points: list, expected: list[str], lower: float, upper: float,
                           last_ns: int | None) -> dict:
    """A tension set-point (one-point JointTrajectory: positions tau0_d [N], velocities its rate):
    ``stamp`` is the time it is for (header.stamp + time_from_start, which must lie in
    [0, 1] s), and every tau0_d within the planning bounds [lower, upper] -- what the tension
    distribution (17) can send; anything else is not a set-point of this stack."""
    out = parse_trajectory_point(ns, names, points, expected, ('positions', 'velocities'), last_ns)
    if not 0.0 <= out['time_from_start'] <= 1.0:
        raise Rejected('range', f'time_from_start {out["time_from_start"]:.3f} s: a set-point is for '
                                'its sample, 0 to 1 s after its stamp')
    out['stamp'] = ns + round(out['time_from_start'] * 1e9)
    tau0_d = out['positions']
    slack = 1e-9 * max(abs(upper), 1.0)
    if min(tau0_d.tolist()) < lower - slack or max(tau0_d.tolist()) > upper + slack:
        bad = int(np.flatnonzero((tau0_d < lower - slack) | (tau0_d > upper + slack))[0])
        raise Rejected('range', f'positions[{bad}] = {tau0_d[bad]:.6g} N outside the tension bounds '
                                f'[{lower:g}, {upper:g}] N')
    if last_ns is not None and out['stamp'] <= last_ns:
        raise Rejected('stamp', f'set-point time goes backwards: {out["stamp"]} ns after {last_ns} ns')
    return out


def parse_drive_state(ns: int, names, fields: dict, last_ns: int | None) -> dict:
    """The hardware's ~/state (named values in ``fields['position']``, a JointState's as
    :func:`joint_state_fields` or cdsm_core.io.cdr_read gives them): the drives' ``state``
    code (cdsm_core.runtime.drive_supervisor.STATE_CODES) and ``guard_hold`` flag, both
    required."""
    from cdsm_core.runtime.drive_supervisor import STATE_CODES
    check_stamp(ns, last_ns)
    names = list(names)
    values = fields['position']
    out = {'stamp': ns}
    for key in ('state', 'guard_hold'):
        if key not in names or names.index(key) >= len(values):
            raise Rejected('names', f'no {key!r} among the drive state names')
        out[key] = check_scalar(values[names.index(key)], key)
    if out['state'] not in STATE_CODES.values():
        raise Rejected('range', f'state {out["state"]}: not a drive state code {sorted(STATE_CODES.values())}')
    return out


def joint_state_fields(msg) -> tuple[int, list, dict]:
    """(stamp ns, names, {position, velocity, effort}) of a sensor_msgs/JointState."""
    return (stamp_ns(msg.header.stamp), msg.name,
            {'position': msg.position, 'velocity': msg.velocity, 'effort': msg.effort})


def check_not_ahead(ns: int, now_ns: int, max_ahead_ns: int) -> int:
    """A sample may not be stamped more than ``max_ahead_ns`` ahead of the receiver's clock."""
    if ns - now_ns > max_ahead_ns:
        raise Rejected('future', f'stamped {(ns - now_ns) * 1e-3:.0f} us ahead of this clock '
                                 f'(at most {max_ahead_ns * 1e-6:.0f} ms): never taken as the newest')
    return ns


class InputGuard:
    """Counts rejected messages of one topic by reason and logs why, at most once a second.

    ``max_ahead`` [s] (None: no check): a parsed message stamped further ahead of ``clock()``
    (ns, the stamps' time base) is rejected ('future') and does not move the order reference
    ``last_ns`` (module docstring)."""

    def __init__(self, topic: str, logger=None, log_period: float = 1.0, max_ahead: float | None = None,
                 clock=time.time_ns):
        self.topic = topic
        self.logger = logger
        self.log_period = log_period
        self.max_ahead_ns = None if max_ahead is None else int(round(max_ahead * 1e9))
        self.clock = clock
        self.accepted = 0
        self.rejected: dict[str, int] = {}
        self.last_ns: int | None = None
        self._last_log = -math.inf

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())

    def reject(self, error: Rejected) -> None:
        self.rejected[error.reason] = self.rejected.get(error.reason, 0) + 1
        now = time.monotonic()
        if self.logger is not None and now - self._last_log >= self.log_period:
            self._last_log = now
            self.logger.warning(f'rejected a message on {self.topic} ({error.reason}): {error} '
                                f'[{self.rejected_total} rejected so far]')

    def accept(self, parsed: dict) -> dict:
        self.accepted += 1
        self.last_ns = parsed['stamp']
        return parsed

    def __call__(self, parse, *args, **kwargs) -> dict | None:
        """parse(*args, last_ns=..., **kwargs) -> dict, counting and logging a Rejected."""
        try:
            parsed = parse(*args, last_ns=self.last_ns, **kwargs)
            if self.max_ahead_ns is not None:
                check_not_ahead(parsed['stamp'], self.clock(), self.max_ahead_ns)
            return self.accept(parsed)
        except Rejected as error:
            self.reject(error)
            return None
