"""Shared utilities of the cdsm_ros nodes: parameters, QoS, diagnostics, the spin loop.

The ROS-free logic the nodes run (input validation, the held trajectory, the low level's
sample pairing, the drives' safety supervisor, loop statistics) lives in cdsm_core
(input_checks, held_trajectory, sample_pairing, drive_supervisor, loop_stats) and is
re-exported here; what stays is what every node would otherwise repeat around rclpy.

Time: every stamp is wall-clock (system) time in integer nanoseconds, the clock of
``builtin_interfaces/Time``; loops schedule on ``time.monotonic_ns`` and convert.
"""
from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cdsm_core.config import PACKAGE, config_candidates, config_file
# The ROS-free logic of the nodes, re-exported so node code reads `c.Supervisor` etc.
from cdsm_core.runtime.drive_supervisor import ESTOP, INACTIVE, RUNNING, SAFE, STATE_CODES, WAITING, Supervisor  # noqa: F401
from cdsm_core.runtime.input_checks import (InputGuard, Rejected, joint_state_fields,  # noqa: F401
                                    parse_drive_state, parse_joint_state, parse_trajectory_point, stamp_ns)
from cdsm_core.runtime.loop_stats import LoopStats, SampleGaps, numba_kernels  # noqa: F401
from cdsm_core.runtime.named_values import flatten_state, state_values  # one flattening for bags and nodes
from cdsm_core.runtime.held_trajectory import HeldTrajectory, parse_trajectory_cdr  # noqa: F401
from cdsm_core.runtime.sample_pairing import SamplePairer  # noqa: F401
from cdsm_core.io import topics



# ---------------------------------------------------------------------- config files
def config_path(name: str) -> str:
    """``config/<name>``: of the checkout this code runs from, if it runs from one; else of
    the package the ament index finds; else of this environment's prefix (a pip install into
    a venv puts it there, and the PyPI wheels do not set AMENT_PREFIX_PATH).  The one
    resolver of cdsm_core.config plus the ament index, which only the ROS layer has."""
    candidates = config_candidates(name)
    try:                 # the package the ament index finds, after a checkout, before the prefix
        from ament_index_python.packages import get_package_share_directory
        share = Path(get_package_share_directory(PACKAGE)) / 'config' / name
        candidates.insert(len(candidates) - 1, share)
    except Exception:  # PackageNotFoundError, or no ament index at all
        pass
    return str(config_file(name, candidates))


# ---------------------------------------------------------------------- time (stamp_ns: cdsm_core.runtime.input_checks)
def set_stamp(stamp, ns: int) -> None:
    stamp.sec, stamp.nanosec = divmod(int(ns), 1_000_000_000)


def pose_row(placement) -> np.ndarray:
    """(x, y, z, qx, qy, qz, qw) of a pinocchio SE3: one row of cdsm_core.io.cdr.pose_template."""
    return np.concatenate((placement.translation, quaternion(placement.rotation)))


def quaternion(rotation) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation matrix, w >= 0: the convention of the bags the headless
    loop writes (cdsm_core.model.robot.rotation_to_quaternion), so a pose the graph
    publishes and the same pose recorded headless carry the same four numbers."""
    import pinocchio as pin
    # per sample: Pinocchio takes 3 us here, the batch form 150 us for one matrix
    quat = pin.Quaternion(np.asarray(rotation, float))
    sign = -1.0 if quat.w < 0.0 else 1.0
    return sign * float(quat.x), sign * float(quat.y), sign * float(quat.z), sign * float(quat.w)


# ---------------------------------------------------------------------- ROS side
class ParameterError(ValueError):
    """A node parameter is missing, of the wrong type or out of range; names the parameter."""


def qos_profiles():
    """QoS per role (see README "Topics").

    * ``stream_pub``: every 4 ms stream is published best effort, keep-last 10, volatile --
      the sensor-data convention, and the one that keeps the control loop free of its
      observers: a reliable writer whose oldest sample a reliable reader (the recorder, a
      ``ros2 topic echo``) has not acknowledged makes ``publish`` wait, up to the middleware's
      max_blocking_time; measured here as a 101 ms high-level cycle that tripped the
      watchdog under load.  Subscribers (the recorder too) then get best effort: a sample
      the reader cannot take in time is dropped, never waited for.
    * ``control_sub``: controllers and the hardware subscribe best effort, keep-last 5:
      no retransmission delays behind a stall (measured: reliable 3-hop p99 9-13 ms),
      a short queue so a descheduled reader still sees every sample it can catch up on.
    * ``trajectory``: joint_trajectory reliable, transient local, keep-last 1: the whole
      trajectory, sent once ahead of time, reaches a subscriber that joins later too.
    * ``status``: diagnostics, reliable keep-last 10 (1 Hz: a reader has 10 s to acknowledge).
    * ``status_sub``: a reader of /diagnostics on the normal scheduler (the bring-up, the
      trajectory publisher) subscribes best effort, keep-last 50: a starved reader never
      makes a node's diagnostics writer wait for its acknowledgement."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    def keep_last(depth: int, reliability, durability=DurabilityPolicy.VOLATILE) -> QoSProfile:
        return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST, reliability=reliability,
                          durability=durability)
    return {
        'stream_pub': keep_last(10, ReliabilityPolicy.BEST_EFFORT),
        'control_sub': keep_last(5, ReliabilityPolicy.BEST_EFFORT),
        'trajectory': keep_last(1, ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL),
        'status': keep_last(10, ReliabilityPolicy.RELIABLE),
        'status_sub': keep_last(50, ReliabilityPolicy.BEST_EFFORT),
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


def _config_file(node, name: str, path: str, filename: str) -> str:
    """A config-file parameter's value: '' means share/cdsm_ros/config/<filename> of the
    installed package, else the source tree's config/<filename>; the file must exist."""
    path = path or config_path(filename)
    if not os.path.isfile(path):
        raise ParameterError(f'{node.get_fully_qualified_name()}: parameter {name!r}: no such file {path}')
    return path


def declare_parameters(node, schema):
    """Declare every parameter of ``schema`` (one of cdsm_core/node_parameters.py's, the source
    of config/nodes.yaml) with its description and range; return the values as the schema's
    typed object, config-file paths resolved ('' = the package's config/<file>)."""
    from cdsm_core.config import default_of, settings
    from cdsm_core.node_parameters import explain
    values = {}
    for f, spec in settings(schema):
        value = declare(node, f.name, default_of(f), explain(spec), spec.lo, spec.hi, spec.choices,
                        read_only=spec.changes == 'start')
        values[f.name] = _config_file(node, f.name, value, spec.config_file) if spec.config_file else value
    return schema(**values)


class Diagnostics:
    """Publishes this node's DiagnosticStatus, and its devices' (``devices``), on /diagnostics
    every ``period`` s.

    :meth:`maybe_publish` (the loops, between ticks) sends the node's status and, on its next
    call, the devices' in a second message: the hardware's whole report (its loop statistics
    and 15 device statuses) took 4-6 ms to build and send, over a 4 ms period, so one tick a
    second was late; each half fits in a period.  Readers take statuses by name from every
    message.  :meth:`publish` (a state change) sends both at once."""

    def __init__(self, node, stats: LoopStats, guards: list[InputGuard], period: float = 1.0):
        from diagnostic_msgs.msg import DiagnosticArray
        self.node = node
        self.stats = stats
        self.guards = guards
        self.period_ns = int(period * 1e9)
        self.next_ns = time.monotonic_ns() + self.period_ns
        self.pub = node.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos_profiles()['status'])
        self.extra = lambda: ({}, 0, '')  # () -> (values, level, message) from the node
        self.devices = lambda: []         # () -> per-device statuses (cdsm_core/runtime/device_status.py)
        self.parts = Sections()
        self._devices_due = False         # the second half of the report goes out on the next call

    def maybe_publish(self, now_ns: int | None = None) -> None:
        if self._devices_due:
            self._devices_due = False
            self.parts.start()
            self._send(self._device_statuses())
            return
        now_ns = time.monotonic_ns() if now_ns is None else now_ns
        if now_ns < self.next_ns:
            return
        self.next_ns = now_ns + self.period_ns
        self.parts.start()
        self._send([self._loop_status()])
        self._devices_due = True

    def publish(self) -> None:
        self.parts.start()
        self._send([self._loop_status()] + self._device_statuses())
        self._devices_due = False

    def _loop_status(self):
        from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
        parts = self.parts
        values = self.stats.values()
        parts.mark('statistics')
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
        parts.mark('node values')
        compiled = compiled_in_loop(self.node)
        if compiled:
            values['compiled_in_loop'] = ', '.join(compiled)
        if level == 0 and rejected:
            level, message = 1, f'{rejected} input messages rejected'
        status = DiagnosticStatus(level=bytes([level]), name=f'{self.node.get_fully_qualified_name()}: loop',
                                  message=message or 'ok', hardware_id=self.node.get_fully_qualified_name())
        status.values = [KeyValue(key=k, value=(f'{v:.4g}' if isinstance(v, float) else str(v)))
                         for k, v in values.items()]
        parts.mark('node status')
        return status

    def _device_statuses(self) -> list:
        from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
        devices = [DiagnosticStatus(level=bytes([d.level]), name=d.name, message=d.message, hardware_id=d.hardware_id,
                                    values=[KeyValue(key=k, value=str(v)) for k, v in d.values.items()])
                   for d in self.devices()]
        self.parts.mark('device statuses')
        return devices

    def _send(self, statuses: list) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        if not statuses:
            return
        parts = self.parts
        array = DiagnosticArray(status=statuses)
        array.header.stamp = self.node.get_clock().now().to_msg()
        parts.mark('message')
        self.pub.publish(array)
        parts.mark('publish')
        slow = parts.done(0.02)
        if slow:
            self.node.get_logger().warning(f'diagnostics took {parts.total() * 1e3:.0f} ms: {slow}')


class EventLog:
    """Health events of a node: counted by key, logged the moment the first one happens,
    then at most once per ``period`` with the count (a stall can repeat one 250 times a second)."""

    def __init__(self, logger, period: float = 1.0):
        self.logger = logger
        self.period_ns = int(period * 1e9)
        self.counts: dict[str, int] = {}
        self._last: dict[str, int] = {}

    def __call__(self, key: str, message: str, level: str = 'warning') -> None:
        count = self.counts[key] = self.counts.get(key, 0) + 1
        now = time.monotonic_ns()
        if count == 1 or now - self._last.get(key, 0) >= self.period_ns:
            self._last[key] = now
            text = f'{message} [{key}: {count} so far]'
            # one call site per severity: rclpy refuses a call site whose severity changes
            # ("Logger severity cannot be changed between calls") -- it killed a low level
            if level == 'error':
                self.logger.error(text)
            elif level == 'info':
                self.logger.info(text)
            else:
                self.logger.warning(text)


def compiled_in_loop(node) -> list[str]:
    """numba kernels that gained a signature since the node's warm-up (logged once each)."""
    grown = [name for name, (kernel, count) in getattr(node, '_kernels', {}).items()
             if len(kernel.signatures) > count]
    reported = node.__dict__.setdefault('_compiled_reported', set())
    for name in set(grown) - reported:
        reported.add(name)
        node.get_logger().error(f'numba kernel {name} compiled inside the loop (after the warm-up): '
                                'a tick of up to hundreds of ms')
    return grown


class Sections:
    """Where a slow cycle went: ``mark(name)`` after each part of a cycle (a perf_counter read,
    ~0.1 us); ``done(limit)`` returns ``'name 1.2 ms, name 310.4 ms, ...'`` when the cycle
    took longer than ``limit`` seconds, else ''.  A stall inside rclpy or the middleware
    then names the call it happened in."""

    def __init__(self):
        self.t = [time.perf_counter()]
        self.names: list[str] = []

    def start(self) -> None:
        self.t[:] = [time.perf_counter()]
        self.names.clear()

    def mark(self, name: str) -> None:
        self.t.append(time.perf_counter())
        self.names.append(name)

    def total(self) -> float:
        return self.t[-1] - self.t[0]

    def done(self, limit: float) -> str:
        if self.total() <= limit:
            return ''
        return ', '.join(f'{name} {(b - a) * 1e3:.1f} ms' for name, a, b in zip(self.names, self.t, self.t[1:]))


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


def parse_cpus(text: str) -> set[int]:
    """'1' or '0,1' or '0-1' -> {cpus}; '' -> set() (no affinity change)."""
    cpus: set[int] = set()
    for part in str(text).replace(' ', '').split(','):
        if not part:
            continue
        lo, _, hi = part.partition('-')
        cpus.update(range(int(lo), int(hi or lo) + 1))
    return cpus


def apply_realtime(priority: int, cpus: set[int], logger=None, this_thread_only: bool = False) -> str:
    """SCHED_FIFO at ``priority`` (0: leave the policy alone) and CPU affinity ``cpus``
    (empty: leave it) for *every thread* of this process -- the scheduler works per thread,
    and the DDS receive threads wake the executor -- and, by inheritance, for threads made
    later.  Without permission (not root, no CAP_SYS_NICE, RT throttled in a container) it
    warns and carries on with the normal scheduler.  Returns a one-line summary."""
    done = []
    if this_thread_only:      # several nodes in one process (cdsm_ros.composed): one thread each
        import threading
        tids = [threading.get_native_id()]
    else:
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
        held = hold_cpu_latency(logger)
        if held:
            done.append(held)
        try:
            for tid in tids:
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
            done.append(f'SCHED_FIFO {priority}')
        except (OSError, AttributeError) as exc:
            if logger is not None:
                logger.warning(f'real-time priority SCHED_FIFO {priority} not permitted ({exc}); '
                               'running with the normal scheduler: expect more latency')
    return ', '.join(done) or 'normal scheduler'


CPU_DMA_LATENCY = '/dev/cpu_dma_latency'
_CPU_LATENCY: list[int] = []       # the open request's file descriptor, held for the process's life


def hold_cpu_latency(logger=None, path: str = CPU_DMA_LATENCY) -> str:
    """Ask the kernel to keep every CPU out of idle states for as long as this process lives:
    a PM QoS request of 0 us on /dev/cpu_dma_latency, what cyclictest makes while it
    measures.  Why (docs/ARCHITECTURE.md, "Wake-ups"): on these VMs a CPU that went idle
    between two 4 ms ticks runs the next tick's first work several times slower.  The
    kernel drops the request when the file closes, so a killed node leaves nothing behind.
    Without permission: a warning, and the CPUs idle as before.  Returns a summary ('' if
    not held)."""
    import struct
    if _CPU_LATENCY:
        return 'CPU idle states off'
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CLOEXEC)
    except OSError as exc:
        if logger is not None:
            logger.warning(f'CPU idle states left on: cannot open {path} ({exc.strerror})')
        return ''
    try:
        os.write(fd, struct.pack('i', 0))
    except OSError as exc:
        os.close(fd)
        if logger is not None:
            logger.warning(f'CPU idle states left on: {path} refused the request ({exc.strerror})')
        return ''
    _CPU_LATENCY.append(fd)
    return 'CPU idle states off'


def declare_realtime(node) -> tuple[int, set[int]]:
    """The two scheduling parameters every node has (the bring-up sets them; default off):
    read if the node's schema declared them (declare_parameters), else declared here."""
    if node.has_parameter('realtime_priority'):
        priority = node.get_parameter('realtime_priority').value
        cpus = node.get_parameter('cpu_affinity').value
    else:
        from cdsm_core.node_parameters import Scheduling
        scheduling = declare_parameters(node, Scheduling)
        priority, cpus = scheduling.realtime_priority, scheduling.cpu_affinity
    try:
        return priority, parse_cpus(cpus)
    except ValueError:
        raise ParameterError(f'{node.get_fully_qualified_name()}: parameter \'cpu_affinity\': '
                             f'{cpus!r} is not a CPU list like 1 or 0,1 or 0-1') from None


def mark_warm(node) -> None:
    """What is compiled now is the warm-up: a kernel compiled after this is reported
    (compiled_in_loop); the objects built so far are frozen out of the collector."""
    import gc
    node._kernels = {name: (kernel, len(kernel.signatures)) for name, kernel in numba_kernels().items()}
    gc.collect()
    gc.freeze()


def prepare_loop(node, this_thread_only: bool = False) -> None:
    """Right before a node's loop: scheduling (its parameters), then ``gc.freeze()`` so the
    objects built at start (models, compiled kernels, messages) never get scanned again by
    a full garbage collection in the middle of a cycle."""
    priority, cpus = declare_realtime(node)
    summary = apply_realtime(priority, cpus, node.get_logger(), this_thread_only=this_thread_only)
    mark_warm(node)
    watch_collections(node.get_logger())
    node.get_logger().info(f'scheduling: {summary}')


def watch_collections(logger, limit: float = 0.005) -> None:
    """Log every garbage collection that takes longer than ``limit`` seconds (a pause of the
    whole node): named, not guessed at, when a cycle stalls."""
    import gc
    started = {}

    def callback(phase, info):
        if phase == 'start':
            started['t'] = time.perf_counter()
        elif 't' in started:
            took = time.perf_counter() - started.pop('t')
            if took > limit:
                logger.warning(f'garbage collection of generation {info.get("generation")} took '
                               f'{took * 1e3:.1f} ms ({info.get("collected")} collected)')
    gc.callbacks.append(callback)


# Fast DDS's shared-memory transport blocks a publish when it first reaches a new reader
# process: opening that reader's port runs a health check that sleeps a third of a second
# (healthy_check_timeout_ms / 3) while any of the port's listener threads has not ticked
# since the middleware's watchdog last looked -- an idle listener ticks only every 333 ms.
# Measured here: 248-666 ms hardware ticks and controller cycles, watchdog trips at
# t = 0.2 s, whenever a node first sent to a process it had not sent to before (the
# recorder, the bring-up, the hardware once the first motor command went out), and it
# would hit any `ros2 topic echo` started on a live graph.  A UDP send on the loopback
# never waits for a reader, so every cdsm process leaves shared memory out:
# * automatic discovery range LOCALHOST (or ROS_LOCALHOST_ONLY=1): rmw_fastrtps then
#   always adds shared memory to its own loopback UDP, so the same range is rebuilt by
#   hand: range SUBNET over one UDPv4 transport whitelisted to 127.0.0.1
#   (config/fastdds_udp_loopback.xml) with 127.0.0.1 as a static peer -- nothing leaves
#   the machine, as before;
# * any other range: Fast DDS's builtin transports set to UDPv4 only.
# Other processes (ros2cli, a viewer) keep their defaults and reach the nodes over UDP.
# A profiles file or FASTDDS_BUILTIN_TRANSPORTS set by the user is left alone.
# docs/INTERFACES.md.
UDP_LOOPBACK_PROFILE = 'fastdds_udp_loopback.xml'


def middleware_environment(environ=None) -> dict:
    """The environment variables init_rclpy sets for the middleware (see above; None:
    unset), computed from ``environ`` (default: this process's)."""
    env = os.environ if environ is None else environ
    if any(env.get(name) for name in ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE',
                                      'FASTDDS_BUILTIN_TRANSPORTS')):
        return {}
    localhost = (env.get('ROS_AUTOMATIC_DISCOVERY_RANGE', '').upper() == 'LOCALHOST'
                 or (not env.get('ROS_AUTOMATIC_DISCOVERY_RANGE') and env.get('ROS_LOCALHOST_ONLY') == '1'))
    if not localhost:
        return {'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4'}
    peers = [p for p in env.get('ROS_STATIC_PEERS', '').split(';') if p]
    return {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET', 'ROS_LOCALHOST_ONLY': None,   # None: unset
            'ROS_STATIC_PEERS': ';'.join(peers + ['127.0.0.1']),
            'FASTRTPS_DEFAULT_PROFILES_FILE': config_path(UDP_LOOPBACK_PROFILE)}


def apply_middleware_environment() -> None:
    """Set (or unset) this process's variables as :func:`middleware_environment` says;
    before rclpy.init, which reads them."""
    for name, value in middleware_environment().items():
        if value is None:
            os.environ.pop(name, None)
        else:
            os.environ[name] = value


def init_rclpy(args=None) -> None:
    """rclpy.init with the middleware settings above and without rclpy's signal handlers
    (the callers install their own: a signal only sets a flag the loops check)."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    apply_middleware_environment()
    rclpy.init(args=args if args is not None else sys.argv, signal_handler_options=SignalHandlerOptions.NO)


def init_with_stop_flag(args=None) -> list[int]:
    """rclpy.init (init_rclpy); SIGINT/SIGTERM only append to the returned
    list, which the node's loop checks (an exception raised inside a write could corrupt
    a bag chunk or leave a message half sent)."""
    import signal
    init_rclpy(args)
    stop: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: stop.append(signum))
    return stop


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

    import signal
    # SIGINT/SIGTERM only set the stop flag the loops check (c.running()): a signal never
    # lands inside a callback halfway through a cycle or a publish.
    init_rclpy(args)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: _STOP.append(signum))
    node = None
    code = 0
    try:
        node = make_node()
        if getattr(node, 'p', None) is not None and getattr(node.p, 'autostart', False):
            node.start()                 # a managed node: configure + activate now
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


def wait_and_take(executor, take_period: float, progress, timeout: float) -> None:
    """One iteration of a loop outside the cycle: with a ``take_period``, sleep it and then
    take what has queued (take_queued); without, wait up to ``timeout`` for one event."""
    if take_period:
        time.sleep(take_period)
        take_queued(executor, progress)
    else:
        executor.spin_once(timeout_sec=timeout)


def take_queued(executor, progress, limit: int = 100_000) -> None:
    """Handle what has queued, without waiting: spin_once(0) until a call moves ``progress()``
    (a count the node's callbacks raise) no further, or ``limit`` calls.  An event that
    counts nothing (a timer, a service reply) ends the take; what is behind it waits for the
    next one.  For nodes outside the cycle that wake every period rather than per message."""
    for _ in range(limit):
        before = progress()
        executor.spin_once(timeout_sec=0.0)
        if progress() == before:
            return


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
