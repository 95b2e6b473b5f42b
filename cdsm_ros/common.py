"""Shared utilities of the cdsm_ros nodes: parameters, QoS, input validation, loop statistics.

The pure parts (validation, the reference buffer, the sample pairing of the low level, the
hardware's safety supervisor, named values) import no rclpy so tests and hypothesis can
drive them directly.  The ROS parts (parameter declaration, diagnostics, the spin loop)
are what every node would otherwise repeat.

Time: every stamp is wall-clock (system) time in integer nanoseconds, the clock of
``builtin_interfaces/Time``; loops schedule on ``time.monotonic_ns`` and convert.
"""
from __future__ import annotations

import math
import os
import sys
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cdsm_core.named_values import flatten_state  # one flattening for bags and nodes

PACKAGE = 'cdsm_ros'
SOURCE_ROOT = Path(__file__).resolve().parent.parent


# ---------------------------------------------------------------------- config files
def config_path(name: str) -> str:
    """``share/cdsm_ros/config/<name>`` of the installed package, else the source tree's."""
    try:
        from ament_index_python.packages import get_package_share_directory
        candidate = Path(get_package_share_directory(PACKAGE)) / 'config' / name
        if candidate.is_file():
            return str(candidate)
    except Exception:  # PackageNotFoundError, or no ament index at all
        pass
    return str(SOURCE_ROOT / 'config' / name)


# ---------------------------------------------------------------------- time
def stamp_ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def set_stamp(stamp, ns: int) -> None:
    stamp.sec, stamp.nanosec = divmod(int(ns), 1_000_000_000)


def fill_joint_state(msg, ns: int, position=(), velocity=(), effort=()) -> None:
    """Reuse one JointState: stamp and the three arrays (numpy or sequences)."""
    set_stamp(msg.header.stamp, ns)
    msg.position = position.tolist() if isinstance(position, np.ndarray) else list(position)
    msg.velocity = velocity.tolist() if isinstance(velocity, np.ndarray) else list(velocity)
    msg.effort = effort.tolist() if isinstance(effort, np.ndarray) else list(effort)


def quaternion(rotation) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation matrix."""
    import pinocchio as pin
    quat = pin.Quaternion(np.asarray(rotation, float))
    return float(quat.x), float(quat.y), float(quat.z), float(quat.w)


# ---------------------------------------------------------------------- validation (pure)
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
    """``values`` as a float array of exactly ``length`` finite entries (or empty if optional)."""
    if optional and len(values) == 0:
        return None
    if len(values) != length:
        raise Rejected('length', f'{name} has {len(values)} entries, expected {length}')
    array = np.array(values, dtype=float)
    if not np.all(np.isfinite(array)):
        bad = int(np.flatnonzero(~np.isfinite(array))[0])
        raise Rejected('nonfinite', f'{name}[{bad}] is {array[bad]}')
    return array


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


def joint_state_fields(msg) -> tuple[int, list, dict]:
    """(stamp ns, names, {position, velocity, effort}) of a sensor_msgs/JointState."""
    return (stamp_ns(msg.header.stamp), msg.name,
            {'position': msg.position, 'velocity': msg.velocity, 'effort': msg.effort})


class InputGuard:
    """Counts rejected messages of one topic by reason and logs why, at most once a second."""

    def __init__(self, topic: str, logger=None, log_period: float = 1.0):
        self.topic = topic
        self.logger = logger
        self.log_period = log_period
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
            return self.accept(parse(*args, last_ns=self.last_ns, **kwargs))
        except Rejected as error:
            self.reject(error)
            return None


# ---------------------------------------------------------------------- reference buffer (pure)
class ReferenceBuffer:
    """Stamped reference points (q_d, q_d', q_d''), evaluated at any sample stamp.

    Between two points: cubic Hermite on (q_d, q_d'), linear on q_d''.  Past the newest
    point: second-order extrapolation for at most ``max_extrapolation`` seconds.  Before
    the oldest point (the experiment has not started) or too far ahead: None."""

    def __init__(self, capacity: int = 256, max_extrapolation: float = 0.05):
        self.points: deque = deque(maxlen=capacity)
        self.max_extrapolation = max_extrapolation
        self.extrapolated = 0

    def add(self, ns: int, t: float, q, dq, ddq) -> None:
        self.points.append((ns, t, np.asarray(q, float), np.asarray(dq, float), np.asarray(ddq, float)))

    def at(self, ns: int):
        """(t, q_d, dq_d, ddq_d) at stamp ns, or None."""
        points = self.points
        if not points or ns < points[0][0]:
            return None
        last = points[-1]
        if ns >= last[0]:
            h = (ns - last[0]) * 1e-9
            if h > self.max_extrapolation:
                return None
            if h > 0:
                self.extrapolated += 1
            _, t, q, dq, ddq = last
            return t + h, q + dq * h + 0.5 * ddq * h * h, dq + ddq * h, ddq
        k = len(points) - 2  # newest points are the likely ones: search backwards
        while points[k][0] > ns:
            k -= 1
        n0, t0, q0, v0, a0 = points[k]
        n1, t1, q1, v1, a1 = points[k + 1]
        h = (n1 - n0) * 1e-9
        s = (ns - n0) / (n1 - n0)
        h00, h10, h01, h11 = (2 * s ** 3 - 3 * s ** 2 + 1, s ** 3 - 2 * s ** 2 + s,
                              -2 * s ** 3 + 3 * s ** 2, s ** 3 - s ** 2)
        q = h00 * q0 + h10 * h * v0 + h01 * q1 + h11 * h * v1
        dq = ((6 * s ** 2 - 6 * s) * q0 + (3 * s ** 2 - 4 * s + 1) * h * v0
              + (-6 * s ** 2 + 6 * s) * q1 + (3 * s ** 2 - 2 * s) * h * v1) / h
        return t0 + s * (t1 - t0), q, dq, a0 + s * (a1 - a0)


# ---------------------------------------------------------------------- low-level pairing (pure)
class SamplePairer:
    """Pairs a hardware sample (cable_tensions) with the tension set-point carrying its stamp.

    The low level computes as soon as both halves of stamp s are in.  If the set-point for
    s is not in ``wait`` seconds after the sample, it computes with the newest set-point,
    extrapolated by its rate to s (counted as ``setpoint_late``), so every sample still gets
    a command carrying its stamp -- unless the newest set-point is more than ``max_age``
    older than the sample (the high level stopped): then the sample is dropped (counted as
    ``stale``), no command goes out, and the hardware's watchdog takes over."""

    def __init__(self, wait: float = 0.002, max_age: float = 0.05):
        self.wait_ns = int(wait * 1e9)
        self.max_age_ns = int(max_age * 1e9)
        self.stale = 0
        self.sample = None           # (stamp, arrival monotonic ns, payload)
        self.setpoint = None         # parsed set-point dict
        self.late = 0

    def add_sample(self, stamp: int, payload, now_ns: int) -> list:
        """Returns the (sample, setpoint, matched) triples ready to compute (0, 1 or 2).

        A still-pending older sample is computed first, with the newest set-point."""
        ready = self.flush(force=True)
        self.sample = (stamp, now_ns, payload)
        if self.setpoint is not None and self.setpoint['stamp'] == stamp:
            ready.append(self._take(True))
        return ready

    def add_setpoint(self, setpoint: dict) -> list:
        self.setpoint = setpoint
        if self.sample is not None and self.sample[0] == setpoint['stamp']:
            return [self._take(True)]
        return []

    def deadline(self) -> int | None:
        """Monotonic ns by which the pending sample is computed without its own set-point;
        None while there is nothing it could be computed with (no set-point yet: before the
        start the low level must block, not spin -- at real-time priority a spin starves
        the core)."""
        if self.sample is None or self.setpoint is None:
            return None
        return self.sample[1] + self.wait_ns

    def flush(self, now_ns: int | None = None, force: bool = False) -> list:
        """The pending sample with the newest set-point, if forced or past its deadline."""
        if self.sample is None or self.setpoint is None:
            return []
        if not (force or now_ns >= self.deadline()):
            return []
        if self.sample[0] - self.setpoint['stamp'] > self.max_age_ns:
            self.sample = None
            self.stale += 1
            return []
        self.late += 1
        return [self._take(False)]

    def _take(self, matched: bool):
        sample, self.sample = self.sample, None
        setpoint = self.setpoint
        if not matched:  # extrapolate the newest set-point to the sample's time
            h = (sample[0] - setpoint['stamp']) * 1e-9
            setpoint = dict(setpoint, positions=setpoint['positions'] + h * setpoint['velocities'])
        return sample, setpoint, matched


def cable_rate(robot, q, dq) -> np.ndarray:
    """r = J(q; mu = 0)^T q' [m/s], the winding speed that keeps each cable's length constant.

    With mu = 0, J = -(dl/dq)^T, so r = -l'; the plant's stretch is l - l0 + D theta_m, and the
    low level's elongation rate D theta_m' - r = D theta_m' + l' is the stretch rate
    (cdsm_core/low_level.py, "active damping")."""
    return robot.structure_matrix(q, mu=0.0).T @ np.asarray(dq, float)


# ---------------------------------------------------------------------- safety (pure)
RUNNING, WAITING, SAFE, ESTOP = 'running', 'waiting', 'safe', 'estop'
STATE_CODES = {WAITING: 0, RUNNING: 1, SAFE: 2, ESTOP: 3}


class Supervisor:
    """The hardware's drive supervisor: watchdog, limits, e-stop.

    States: ``waiting`` (from start, and after a reset) -> ``running`` on the first valid
    motor command; ``running`` -> ``safe`` when no fresh command arrived for longer than
    ``watchdog_timeout`` (counted on the drive's own ticks, so a stall of the whole machine
    that also stops the drive loop is not taken for a lost controller) or a measured
    tension exceeds ``tension_limit``; any state -> ``estop`` on the e-stop service.
    ``safe`` and ``estop`` latch until the reset service; commands are ignored meanwhile.

    Outside ``running`` the drives *quick-stop and hold* (``hold_torque``): each motor holds
    its angle where the hold began, with the static torque of the tension it had then, so
    the sliders stand still and the elastic cables keep the arm where it was, taut.  While
    waiting at start this is the static balance of the initial pose.  Every torque is then
    clipped to +-torque_limit and, upwards, to D tension_limit.

    *Stale commands* (a machine stall shorter than the watchdog): a command is for the sample
    whose stamp it carries and is applied over the following period.  When, at a tick, the
    newest command is for a sample more than ``stale_timeout`` old (default 20 ms: up to four late
    commands -- ordinary jitter -- are bridged by holding the last torque, a stall is not),
    the drives hold the motor angle of that tick with the tension measured then (the same
    servo hold as the quick stop, but not latched and not a trip) until a command for a
    sample younger than ``stale_timeout`` arrives; then they resume it at once.  A torque
    held open-loop over a stall lets the 5-6 Hz slider-cable mode ring up without the low
    level's active damping -- that is what tripped a Theorem 1 run at 20-45 ms of late
    commands.  ``stale_events`` / ``stale_ticks`` count it."""

    def __init__(self, watchdog_timeout: float, torque_limit, tension_limit: float, lead,
                 hold_stiffness: float, hold_damping: float, motor_position, tension,
                 stale_timeout: float = 0.020):
        self.watchdog_ns = int(watchdog_timeout * 1e9)
        self.stale_ns = int(stale_timeout * 1e9)
        self.command_stamp_ns = None
        self.stale = False
        self.stale_hold = None
        self.stale_events = 0
        self.stale_ticks = 0
        self.torque_limit = np.asarray(torque_limit, float)
        self.tension_limit = float(tension_limit)
        self.lead = np.asarray(lead, float)
        self.upper = np.minimum(self.torque_limit, self.lead * self.tension_limit)
        self.hold_stiffness = hold_stiffness
        self.hold_damping = hold_damping
        self.state = WAITING
        self.reason = 'waiting for the first motor command (holding the initial pose)'
        self.command = None
        self.command_tick_ns = None
        self.hold = (np.array(motor_position, float), np.array(tension, float))
        self.trips = 0
        self.torque_clipped = 0

    def command_received(self, tau_m: np.ndarray, tick_ns: int, stamp_ns: int | None = None) -> bool:
        """A validated command for the sample stamped ``stamp_ns`` (None: the current tick's);
        False if ignored (safe or e-stop latched)."""
        if self.state in (SAFE, ESTOP):
            return False
        self.command = tau_m
        self.command_tick_ns = tick_ns
        self.command_stamp_ns = tick_ns if stamp_ns is None else stamp_ns
        if self.state == WAITING:
            self.state, self.reason = RUNNING, 'commanded'
        return True

    def trip(self, state: str, reason: str, motor_position, tension) -> None:
        if self.state == state or (self.state == ESTOP and state == SAFE):
            return
        if self.state == RUNNING:  # hold where the motion stopped
            self.hold = (np.array(motor_position, float), np.array(tension, float))
        self.trips += 1
        self.state, self.reason = state, reason

    def reset(self) -> tuple[bool, str]:
        if self.state not in (SAFE, ESTOP):
            return False, f'nothing to reset (state {self.state})'
        previous = self.reason
        self.state, self.reason = WAITING, 'reset: holding, waiting for a fresh motor command'
        self.command = self.command_tick_ns = self.command_stamp_ns = None
        self.stale = False
        return True, f'reset from {previous!r}; holding until a fresh motor command'

    def torque(self, tick_ns: int, motor_position, motor_velocity, tension) -> np.ndarray:
        """Motor torques to apply from this tick on."""
        if self.state == RUNNING:
            if np.max(tension) > self.tension_limit:
                self.trip(SAFE, f'tension {np.max(tension):.1f} N over the limit '
                                f'{self.tension_limit:.1f} N', motor_position, tension)
            elif tick_ns - self.command_tick_ns > self.watchdog_ns:
                self.trip(SAFE, f'watchdog: no motor command for '
                                f'{(tick_ns - self.command_tick_ns) * 1e-6:.0f} ms',
                          motor_position, tension)
        if self.state == RUNNING:
            if tick_ns - self.command_stamp_ns > self.stale_ns:
                if not self.stale:           # hold from here, where the stall found the arm
                    self.stale, self.stale_events = True, self.stale_events + 1
                    self.stale_hold = (np.array(motor_position, float), np.array(tension, float))
                self.stale_ticks += 1
                raw = self.hold_torque(motor_position, motor_velocity, self.stale_hold)
            else:
                self.stale = False
                raw = self.command
        else:
            raw = self.hold_torque(motor_position, motor_velocity)
        limited = np.clip(raw, -self.torque_limit, self.upper)
        self.torque_clipped += int(np.any(limited != raw))
        return limited

    def hold_torque(self, motor_position, motor_velocity, hold=None) -> np.ndarray:
        angle, tension = self.hold if hold is None else hold
        return (self.lead * tension + self.hold_stiffness * (angle - np.asarray(motor_position))
                - self.hold_damping * np.asarray(motor_velocity))


# ---------------------------------------------------------------------- loop statistics
class LoopStats:
    """Period, compute time and overruns over a sliding window (numbers for /diagnostics)."""

    def __init__(self, period: float, window: int = 2500):
        self.nominal = period
        self.periods = deque(maxlen=window)
        self.computes = deque(maxlen=window)
        self.extra = deque(maxlen=window)   # e.g. latency samples
        self.cycles = 0
        self.overruns = 0
        self._last = None

    def tick(self, now_ns: int) -> None:
        """Start of a cycle (or arrival of the sample that triggers one)."""
        if self._last is not None:
            period = (now_ns - self._last) * 1e-9
            self.periods.append(period)
            self.overruns += period > 1.5 * self.nominal
        self._last = now_ns
        self.cycles += 1

    def compute(self, seconds: float) -> None:
        self.computes.append(seconds)
        self.overruns += seconds > self.nominal

    def values(self) -> dict[str, float]:
        out = {'cycles': self.cycles, 'overruns': self.overruns}
        if self.periods:
            p = np.array(self.periods)
            out.update(period_mean_ms=1e3 * p.mean(), jitter_std_ms=1e3 * p.std(),
                       period_p99_ms=1e3 * np.percentile(p, 99), period_max_ms=1e3 * p.max(),
                       rate_hz=1.0 / p.mean())
        if self.computes:
            c = np.array(self.computes)
            out.update(compute_p50_us=1e6 * np.median(c), compute_p99_us=1e6 * np.percentile(c, 99),
                       compute_max_us=1e6 * c.max())
        if self.extra:
            e = np.array(self.extra)
            out.update(latency_p50_ms=1e3 * np.median(e), latency_p99_ms=1e3 * np.percentile(e, 99),
                       latency_max_ms=1e3 * e.max())
        return out


# ---------------------------------------------------------------------- ROS side
class ParameterError(ValueError):
    """A node parameter is missing, of the wrong type or out of range; names the parameter."""


def qos_profiles():
    """QoS per role (see README "Topics and QoS").

    * ``stream_pub``: every 4 ms stream is published reliable, keep-last 10, volatile:
      a reliable recorder gets every message; the writer never blocks.
    * ``control_sub``: controllers and the hardware subscribe best effort, keep-last 5:
      no retransmission delays behind a stall (measured: reliable 3-hop p99 9-13 ms),
      a short queue so a descheduled reader still sees every sample it can catch up on.
    * ``reference``: joint_reference reliable, keep-last 50 (points arrive ahead of time).
    * ``latched``: diagnostics-like, reliable keep-last 10."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return {
        'stream_pub': QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                                 reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.VOLATILE),
        'control_sub': QoSProfile(depth=5, history=HistoryPolicy.KEEP_LAST,
                                  reliability=ReliabilityPolicy.BEST_EFFORT,
                                  durability=DurabilityPolicy.VOLATILE),
        'reference': QoSProfile(depth=50, history=HistoryPolicy.KEEP_LAST,
                                reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.VOLATILE),
        'status': QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE),
    }


def declare(node, name: str, default, description: str, lo=None, hi=None, choices=None,
            read_only: bool = True):
    """Declare one parameter with a description (and a range or choices); return its value.

    Type errors, out-of-range values (from a --params-file too) raise ParameterError naming
    the node and the parameter, before the node builds anything that moves."""
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
    from rclpy.exceptions import (InvalidParameterTypeException, InvalidParameterValueException,
                                  ParameterException)
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    if choices:
        descriptor.additional_constraints = 'one of: ' + ', '.join(choices)
    if lo is not None:
        if isinstance(default, float):
            descriptor.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
        else:
            descriptor.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
    where = f'{node.get_fully_qualified_name()}: parameter {name!r}'
    try:
        value = node.declare_parameter(name, default, descriptor).value
    except InvalidParameterTypeException as exc:
        raise ParameterError(f'{where}: wrong type ({exc}); expected {type(default).__name__}') from None
    except InvalidParameterValueException:
        raise ParameterError(f'{where}: value out of range [{lo}, {hi}]') from None
    except ParameterException as exc:
        raise ParameterError(f'{where}: {exc}') from None
    if choices and value not in choices:
        raise ParameterError(f'{where}: {value!r} is not one of {", ".join(choices)}')
    if isinstance(value, float) and not math.isfinite(value):
        raise ParameterError(f'{where}: must be finite, got {value}')
    return value


def declare_config(node, name: str, filename: str, what: str) -> str:
    """A config-file parameter; '' (the default) means share/cdsm_ros/config/<filename>."""
    path = declare(node, name, '', f'{what} (YAML file). Empty: share/cdsm_ros/config/{filename} '
                   f'of the installed package, else the source tree\'s config/{filename}')
    path = path or config_path(filename)
    if not os.path.isfile(path):
        raise ParameterError(f'{node.get_fully_qualified_name()}: parameter {name!r}: no such file {path}')
    return path


class Diagnostics:
    """Publishes one DiagnosticStatus for this node on /diagnostics every ``period`` s."""

    def __init__(self, node, stats: LoopStats, guards: list[InputGuard], period: float = 1.0):
        from diagnostic_msgs.msg import DiagnosticArray
        self.node = node
        self.stats = stats
        self.guards = guards
        self.period_ns = int(period * 1e9)
        self.next_ns = time.monotonic_ns() + self.period_ns
        self.pub = node.create_publisher(DiagnosticArray, '/diagnostics', qos_profiles()['status'])
        self.extra = lambda: ({}, 0, '')  # () -> (values, level, message) from the node

    def maybe_publish(self, now_ns: int | None = None) -> None:
        now_ns = time.monotonic_ns() if now_ns is None else now_ns
        if now_ns < self.next_ns:
            return
        self.next_ns = now_ns + self.period_ns
        self.publish()

    def publish(self) -> None:
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
        values = self.stats.values()
        rejected = 0
        for guard in self.guards:
            values[f'accepted.{guard.topic}'] = guard.accepted
            values[f'rejected.{guard.topic}'] = guard.rejected_total
            for reason, count in guard.rejected.items():
                values[f'rejected.{guard.topic}.{reason}'] = count
            rejected += guard.rejected_total
        values['rejected_total'] = rejected
        extra, level, message = self.extra()
        values.update(extra)
        if level == 0 and rejected:
            level, message = 1, f'{rejected} input messages rejected'
        status = DiagnosticStatus(level=bytes([level]), name=f'{self.node.get_fully_qualified_name()}: loop',
                                  message=message or 'ok', hardware_id='cdsm')
        status.values = [KeyValue(key=k, value=(f'{v:.4g}' if isinstance(v, float) else str(v)))
                         for k, v in values.items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.node.get_clock().now().to_msg()
        self.pub.publish(array)


class StatePublisher:
    """~/state: sensor_msgs/JointState used as named values (name[i], value in position[i])."""

    def __init__(self, node):
        from sensor_msgs.msg import JointState
        self.msg = JointState()
        self.pub = node.create_publisher(JointState, '~/state', qos_profiles()['stream_pub'])
        self._names = None

    def publish(self, ns: int, state: dict) -> None:
        names, values = flatten_state(state)
        if names != self._names:
            self._names = names
            self.msg.name = names
        self.msg.position = values
        set_stamp(self.msg.header.stamp, ns)
        self.pub.publish(self.msg)


def parse_cpus(text: str) -> set[int]:
    """'1' or '0,1' or '0-1' -> {cpus}; '' -> set() (no affinity change)."""
    cpus: set[int] = set()
    for part in str(text).replace(' ', '').split(','):
        if not part:
            continue
        lo, _, hi = part.partition('-')
        cpus.update(range(int(lo), int(hi or lo) + 1))
    return cpus


def apply_realtime(priority: int, cpus: set[int], logger=None) -> str:
    """SCHED_FIFO at ``priority`` (0: leave the policy alone) and CPU affinity ``cpus``
    (empty: leave it) for *every thread* of this process -- the scheduler works per thread,
    and the DDS receive threads wake the executor -- and, by inheritance, for threads made
    later.  Without permission (not root, no CAP_SYS_NICE, RT throttled in a container) it
    warns and carries on with the normal scheduler.  Returns a one-line summary."""
    done = []
    tids = [int(t) for t in os.listdir('/proc/self/task')] if os.path.isdir('/proc/self/task') else [0]
    if cpus:
        try:
            valid = cpus & set(range(os.cpu_count() or 1))
            if not valid:
                raise OSError(f'none of cpus {sorted(cpus)} is available')
            for tid in tids:
                os.sched_setaffinity(tid, valid)
            done.append(f'cpus {sorted(valid)}')
        except (OSError, AttributeError) as exc:
            if logger is not None:
                logger.warning(f'cpu affinity {sorted(cpus)} not applied ({exc}); running unpinned')
    if priority > 0:
        try:
            for tid in tids:
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
            done.append(f'SCHED_FIFO {priority}')
        except (OSError, AttributeError) as exc:
            if logger is not None:
                logger.warning(f'real-time priority SCHED_FIFO {priority} not permitted ({exc}); '
                               'running with the normal scheduler: expect more latency')
    return ', '.join(done) or 'normal scheduler'


def declare_realtime(node) -> tuple[int, set[int]]:
    """The two scheduling parameters every node has (the bring-up sets them; default off)."""
    priority = declare(node, 'realtime_priority', 0, 'SCHED_FIFO priority of every thread of this '
                       'node (1-98; 0 = normal scheduler). Needs root or CAP_SYS_NICE; '
                       'falls back with a warning', 0, 98)
    cpus = declare(node, 'cpu_affinity', '', "CPUs this node's threads may run on, e.g. '1' or "
                   "'0-1'; '' = any")
    try:
        return priority, parse_cpus(cpus)
    except ValueError:
        raise ParameterError(f'{node.get_fully_qualified_name()}: parameter \'cpu_affinity\': '
                             f'{cpus!r} is not a CPU list like 1 or 0,1 or 0-1') from None


def prepare_loop(node) -> None:
    """Right before a node's loop: scheduling (its parameters), then ``gc.freeze()`` so the
    objects built at start (models, compiled kernels, messages) never get scanned again by
    a full garbage collection in the middle of a cycle."""
    import gc
    priority, cpus = declare_realtime(node)
    summary = apply_realtime(priority, cpus, node.get_logger())
    gc.collect()
    gc.freeze()
    node.get_logger().info(f'scheduling: {summary}')


def close_node(node) -> None:
    """The end of every node's main(): close what it holds (bag, plant), destroy it, and
    shut rclpy down if still up."""
    import rclpy
    if node is not None:
        close = getattr(node, 'close', None)
        if close is not None:
            close()
        node.destroy_node()
    if rclpy.ok():
        rclpy.shutdown()


def run_node(make_node, args=None) -> int:
    """rclpy.init, build the node (a ParameterError/ConfigError exits 2 before any motion),
    spin it with its own ``run(executor)`` loop, shut down cleanly on SIGINT/SIGTERM."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor
    from cdsm_core.config import ConfigError

    rclpy.init(args=args if args is not None else sys.argv)
    node = None
    code = 0
    try:
        node = make_node()
        executor = EventsExecutor()
        executor.add_node(node)
        prepare_loop(node)
        node.run(executor)
    except (ParameterError, ConfigError) as exc:
        print(f'[FATAL] {exc}', file=sys.stderr, flush=True)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok():
            raise
        # a signal shut the context down in the middle of a cycle (publish on an invalid context)
    finally:
        if node is not None:
            try:
                node.destroy_node()
            except Exception:
                pass
        if rclpy.ok():
            rclpy.shutdown()
    return code


_STOP: list = []


def running() -> bool:
    """False once SIGINT/SIGTERM arrived (or the context was shut down)."""
    import rclpy
    return not _STOP and rclpy.ok()


def spin_until(executor, node, deadline_mono_ns: int) -> None:
    """Handle callbacks until the monotonic deadline (the pattern of every node's loop)."""
    remaining = deadline_mono_ns - time.monotonic_ns()
    if remaining <= 0:  # catching up: still take what has arrived
        executor.spin_once(timeout_sec=0.0)
        return
    while running() and remaining > 0:
        executor.spin_once(timeout_sec=remaining * 1e-9)
        remaining = deadline_mono_ns - time.monotonic_ns()


@dataclass
class Clock:
    """Wall-clock stamps for a monotonic schedule: stamp(t_mono) = wall0 + (t_mono - mono0)."""
    mono0: int = field(default_factory=time.monotonic_ns)
    wall0: int = field(default_factory=time.time_ns)

    def wall(self, mono_ns: int) -> int:
        return self.wall0 + (mono_ns - self.mono0)

    def mono(self, wall_ns: int) -> int:
        return self.mono0 + (wall_ns - self.wall0)
