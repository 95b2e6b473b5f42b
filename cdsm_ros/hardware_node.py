"""hardware_node: the drives, encoders and load cells behind one interface, with their safety.

The drives are a backend (cdsm_core.runtime.hardware_interface.HardwareInterface) named by the
``hardware_backend`` parameter, ``package.module:ClassName``; the default is the simulated
POWERLINK drives, encoders and load cells (cdsm_core.sim.plant_backend.PlantBackend, the
Plant of cdsm_core/sim/plant.py).  A real arm's driver is one such class and this parameter:
the supervisor, the receipts, the counters and the topics stay.

Every ``period`` (4 ms) on an absolute-deadline schedule (an rclpy timer skips ticks), from
start, commanded or not, one tick: the supervisor decides from the latest sample what the
drives do -- ``write`` the most recent motor command (running) or ``hold`` (waiting, safe,
e-stop) -- then ``read`` gives the tick's sample (the plant backend integrates over the
period: zero-order hold, as the headless loop does), and joint_states, motor_states and,
last, cable_tensions go out, all stamped with the tick's scheduled time.  The robot-state
node (cdsm_ros/robot_state_node.py) turns joint_states and cable_tensions into end_effector
and robot_markers, for this node or any other driver.

Safety (cdsm_ros.common.Supervisor): watchdog, torque and tension limits, ~/estop and ~/reset
(std_srvs/Trigger).  ~/state carries the supervisor state and the command latency.  Every
change of the supervisor's state (a trip, the e-stop, a reset, entering or leaving the
stale-command hold) is logged the moment it happens and /diagnostics goes out at once.

The e-stop has three ways in, one latch (the supervisor's ``estop``; a reset only ever goes
to ``waiting``, holding until a fresh motor command):

* the local control socket (cdsm_core/runtime/local_control.py: ``cdsm estop`` / ``cdsm
  reset`` on this machine, no DDS discovery), polled without blocking at the start of every
  tick (every 50 ms before the drives' cycle runs): a request acts on that tick's decision
  and is answered after the tick with the drives' state;
* ~/estop and ~/reset (std_srvs/Trigger), for remote callers;
* the backend's hardware e-stop (``estop_input()``, read every tick after the sample: a
  wired e-stop chain): while it gives a reason the drives stay in ``estop`` with it, and a
  reset is refused until the chain is closed again.

Safety settings (``changes: inactive``, cdsm_core/node_parameters.py) change only while the
node is inactive, only inside what the robot config allows (SupervisorSettings.check_bounds:
the tension limit between the planning maximum and the cables' breaking load over its safety
factor, the torque limit between what that maximum needs and the rated torque, the stale
timeout below the watchdog), and are taken by the backend (``set_limits``) and the
supervisor together, or refused with the reason, changing nothing.

~/command_receipts, every tick: the motor commands that reached the drives since the
previous tick, as the drives saw them -- one entry per command: position = latency [s]
(arrival here - its sample's stamp), velocity = age of its sample at this tick [s] (one
period: the command arrived in time, before the next tick).  Coverage and latency are
measured from these, where the system feels them, not at a probe.

~/truth and ~/truth_tensions, every tick after the sample, only when the backend offers the
simulation's truth (an optional ``truth()``, cdsm_core.runtime.hardware_interface.Truth; the
plant backend does, a real driver does not): the exact q, q' (joint_1..n: position, velocity)
and input tensions (cable_1..m: effort), stamped like the sample.  For analysis only: the
recorder records them, no controller subscribes (test/ros/test_truth.py).
"""
from __future__ import annotations

import os
import time

import numpy as np
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from cdsm_core.config import ConfigError, load_yaml
from cdsm_core.io import topics as T
from cdsm_core.control.trajectory import load_path
from cdsm_core.model.robot_file import robot_from_dict
from cdsm_core.node_parameters import HardwareParameters
from cdsm_core.runtime.device_status import DeviceMonitor
from cdsm_core.runtime.hardware_interface import (BackendError, CommandRejected, HardwareError, LimitsRefused,
                                                  estop_input_of, load_backend, motor_names, offers_truth,
                                                  set_limits_of)
from cdsm_core.runtime.local_control import LocalControlError, LocalControlServer

from . import common as c
from .command_guard import CommandGuard
from .managed import ManagedNode



class HardwareNode(ManagedNode):
    """Managed (cdsm_ros/managed.py): configure loads the models and configures the backend;
    activate starts the drives' cycle (the first time: the backend's activate, holding q(0))
    or, after a deactivate, lets commands through again; deactivate puts the drives in the
    quick-stop hold (supervisor state ``inactive``: asked for, not a trip) while the cycle
    and its samples go on; cleanup switches the drives off (the backend's deactivate)."""

    Parameters = HardwareParameters

    def __init__(self):
        super().__init__('hardware_node')
        p = self.p
        self.period = p.period
        if p.hardware_config and not os.path.isfile(p.hardware_config):
            raise c.ParameterError(f'{self.get_fully_qualified_name()}: parameter \'hardware_config\': '
                                   f'no such file {p.hardware_config}')
        where = f'{self.get_fully_qualified_name()}: parameter \'hardware_backend\''
        try:
            self.backend_class = load_backend(p.hardware_backend)
        except BackendError as exc:
            raise c.ParameterError(f'{where}: {exc}') from None
        self.backend = self.supervisor = None
        self.ticking = False        # the drives' cycle runs: from the first activate to cleanup
        self.estop_input = lambda: None     # the backend's hardware e-stop (configure)
        self.hardware_estop = None          # its reason while the wired chain is open
        self.local_answers = []             # local-control requests acted on, answered after the tick
        try:
            self.local = LocalControlServer(self.get_fully_qualified_name(), self.context.get_domain_id())
        except LocalControlError as exc:
            raise c.ParameterError(f'{self.get_fully_qualified_name()}: {exc}') from None

    def configure(self) -> None:
        p = self.p
        robot_data = load_yaml(p.robot_config)
        self.robot = robot_from_dict(robot_data, p.robot_config)
        trajectory = load_path(p.experiment_config, self.robot)
        self.q0 = trajectory.q0 + np.asarray(trajectory.spec.initial_offset, float)
        p.check_bounds(self.robot, f'{self.get_fully_qualified_name()} parameters')
        torque_limits, tension_limit = p.limits(self.robot)
        self.backend_name = p.hardware_backend
        self.backend = self.backend_class()
        self.backend.configure(self.robot, self.period, {
            'robot_config': p.robot_config, 'hardware_config': p.hardware_config, 'plant_config': p.plant_config,
            'seed': None if p.seed < 0 else p.seed, 'torque_limit': torque_limits,
            'tension_limit': tension_limit, 'hold_stiffness': p.hold_stiffness, 'hold_damping': p.hold_damping})
        self.estop_input = estop_input_of(self.backend)
        self.joints = list(self.robot.joint_names)
        self.motors = list(motor_names(self.robot))
        self.cables = list(self.robot.cable_names)

        qos = c.qos_profiles()
        n, m_ = self.robot.n, self.robot.m
        self.pubs = {name: c.FixedPublisher(self, JointState, name, names, lengths, qos['stream_pub'])
                     for name, names, lengths in (
                         (T.relative(T.JOINT_STATES), self.joints, (n, n, 0)),
                         (T.relative(T.MOTOR_STATES), self.motors, (m_, m_, m_)),
                         (T.relative(T.CABLE_TENSIONS), self.cables, (m_, m_, m_)))}
        # the simulation's truth, for analysis only (published after everything the cycle uses)
        self.truth_pubs = None
        if offers_truth(self.backend):
            self.truth_pubs = (c.FixedPublisher(self, JointState, T.private(T.TRUTH), self.joints, (n, n, 0),
                                                qos['stream_pub']),
                               c.FixedPublisher(self, JointState, T.private(T.TRUTH_TENSIONS), self.cables,
                                                (0, 0, m_), qos['stream_pub']))
        self.state_pub = c.StatePublisher(self)
        # a command stamped ahead of the drives' clock is refused: it would never look stale
        self.guard = c.InputGuard('motor_command', self.get_logger(), max_ahead=p.max_stamp_ahead,
                                  clock=lambda: self.clock.now())
        self.command_guard = CommandGuard(self, self.resolve_topic_name(T.relative(T.MOTOR_COMMAND)),
                                          p.command_source, self.get_namespace())
        self.guard_reported = ''
        self.stats = c.LoopStats(self.period)
        self.diag = c.Diagnostics(self, self.stats, [self.guard], p.diagnostics_period)
        self.diag.extra = self.diag_values
        self.device_monitor = DeviceMonitor(self.robot, self.robot.name, self.period, torque_limits)
        self.robot.cable_terms(self.q0)     # cable_tensions' length and rate: compiled now, not in the loop
        self.diag.devices = lambda: self.device_monitor.statuses(self.clock.wall(time.monotonic_ns()))
        self.create_subscription(JointState, T.relative(T.MOTOR_COMMAND), self.on_command, qos['control_sub'])
        self.create_service(Trigger, '~/estop', self.on_estop)
        self.create_service(Trigger, '~/reset', self.on_reset)
        self.tick_ns = 0            # stamp of the current tick (wall ns)
        self.sample_ns = 0          # stamp of the last published sample
        # Coverage, counted here where the drives feel it: samples published while running,
        # samples that got a command carrying their stamp (at any time), and in time (before
        # the next tick).  Recent sample stamps not yet commanded:
        self.published = 0          # samples published in all
        self.first_commanded = None  # index of the first sample that got a command
        self.commanded = 0
        self.in_time = 0
        self.pending: dict[int, int] = {}   # stamp -> index, the last 64 samples not yet commanded
        self.publish_delay = []
        self.clock = c.Clock()      # stamps: wall time at start + monotonic time since
        self.latency = 0.0          # of the newest command: its arrival here - its sample's stamp
        self.receipts: list[tuple[float, int]] = []    # (latency s, sample stamp) since the last tick
        self.receipt_msg = JointState()
        self.receipt_pub = self.create_publisher(JointState, T.private(T.COMMAND_RECEIPTS), qos['stream_pub'])
        self.receipt_names = [f'command_{i + 1}' for i in range(64)]
        self.events = c.EventLog(self.get_logger())
        self.backend_errors = 0     # ticks without a sample: the backend's read failed
        self.slack_seen = 0         # slack-cable faults logged (the supervisor counts them)
        self.parts = c.Sections()
        self.loop_parts = c.Sections()
        self.get_logger().info(f'hardware configured ({self.backend_name}): q(0) = {np.round(self.q0, 4).tolist()} '
                               f'rad, {1 / self.period:.0f} Hz, watchdog {p.watchdog_timeout * 1e3:.0f} ms')

    def activate(self) -> None:
        if self.supervisor is None:
            # the drives come up holding q(0) (the plant backend compiles its kernels here)
            self.measurement = self.aligned(self.backend.activate(self.q0))
            meas = self.measurement
            # the supervisor decides when the drives hold; the backend's hold() does the holding
            # (the hold torque the supervisor computes then only counts in torque_clipped)
            self.supervisor = self.p.supervisor(self.robot, meas.motor_position, meas.cable_tension)
            self.last_state = (self.supervisor.state, self.supervisor.stale)
            self.ticking = True
            self.get_logger().info('hardware ready: drives holding q(0), waiting for the first motor command')
        else:
            self.supervisor.activate()
            self.state_changed(self.tick_ns)

    def deactivate(self) -> None:
        if self.supervisor is not None:
            m = self.measurement
            self.supervisor.deactivate(m.motor_position, m.cable_tension)
            self.state_changed(self.tick_ns)

    def guard_changed(self) -> None:
        """Log the guard's findings when they change, and publish /diagnostics at once."""
        now = self.command_guard.describe() or ('foreign command sequence' if self.command_guard.holding else '')
        if now != self.guard_reported:
            self.guard_reported = now
            if now:
                self.get_logger().error(f'command guard: {now}: commands refused, drives holding')
            else:
                self.get_logger().warning('command guard: one publisher again; commands accepted')
            self.diag.publish()

    def take_safety(self, settings) -> str | None:
        """New safety settings while inactive: checked against the robot config
        (SupervisorSettings.check_bounds), then the backend's limits (``set_limits``) and the
        supervisor's, together -- or refused, changing nothing.  The refusal's reason, or None
        (taken).  Unconfigured: only the ranges are checked now, the bounds at configure."""
        if self.backend is not None:
            try:
                settings.check_bounds(self.robot)
            except ConfigError as exc:
                return f'{exc.field}: {exc.message}'
            torque, tension = settings.limits(self.robot)
            old_torque, old_tension = self.p.limits(self.robot)
            if tension != old_tension or not np.array_equal(torque, old_torque):
                try:
                    set_limits_of(self.backend, torque, tension)
                except LimitsRefused as exc:
                    return f'the hardware backend ({self.backend_name}) refused the new limits: {exc}'
            if self.supervisor is not None:
                settings.apply(self.supervisor, self.robot)
            self.device_monitor.torque_limit = np.array(torque, float)
        self.p = settings
        self.get_logger().info(f'safety settings now: watchdog {settings.watchdog_timeout * 1e3:.0f} ms, '
                               f'stale {settings.stale_timeout * 1e3:.0f} ms, torque limit {settings.torque_limit} N m, '
                               f'tension limit {settings.tension_limit} N (backend and supervisor)')
        return None

    def backend_limits(self):
        """(torque limit per motor [N m], tension limit [N]) the backend holds now, where it
        says (the plant backend does): what a test compares with the supervisor's."""
        torque = getattr(self.backend, 'torque_limit', None)
        tension = getattr(self.backend, 'tension_limit', None)
        return (None if torque is None else np.asarray(torque, float).tolist(),
                None if tension is None else float(tension))

    def cleanup(self) -> None:
        """Drives off (the backend's deactivate): the cycle stops."""
        self.ticking = False
        backend, self.backend, self.supervisor = self.backend, None, None
        if backend is not None:
            try:
                backend.deactivate()
            except Exception as exc:     # noqa: BLE001 -- reported; the node still goes
                self.get_logger().error(f'hardware backend deactivate failed: {exc!r}')

    def aligned(self, measurement):
        """A backend's sample with every vector in the robot config's name order."""
        return measurement.aligned(self.joints, self.motors, self.cables)

    # ------------------------------------------------------------------ inputs
    def on_command(self, msg: JointState, info=None) -> None:
        if not self.active:             # configured, not active: the drives take no command
            self.guard.reject(c.Rejected('inactive', 'the hardware node is not active'))
            return
        refused = self.command_guard.check(info)
        if refused is not None:         # not from the one expected publisher: never applied
            self.guard.reject(c.Rejected(refused, f'motor_command refused ({refused}): '
                                                  f'{self.command_guard.describe() or "not the expected writer"}'))
            self.guard_changed()
            return
        stamp, names, fields = c.joint_state_fields(msg)
        parsed = self.guard(c.parse_joint_state, stamp, names, fields, self.motors, ('effort',))
        if parsed is None:
            return
        if self.supervisor.command_received(parsed['effort'], self.tick_ns, stamp):
            index = self.pending.pop(stamp, None)
            if index is not None:
                if self.first_commanded is None:
                    self.first_commanded = index
                self.commanded += 1
                self.in_time += stamp == self.sample_ns
            # sample -> command on the drive's own time base (a VM stall can step the wall
            # clock against the monotonic one: measured 298 ms once), like the stamps
            self.latency = (self.clock.wall(time.monotonic_ns()) - stamp) * 1e-9
            self.stats.extra.append(self.latency)
            self.receipts.append((self.latency, stamp))

    def drive_command(self, command: str, who: str) -> tuple[str, str, str]:
        """``estop``, ``reset`` or ``state`` from ``who`` (the ROS service, a local peer):
        (result 'ok' / 'refused', the drives' state after it, text) -- the local-control
        reply's fields (cdsm_core/runtime/local_control.py), the services' too."""
        sup = self.supervisor
        if sup is None:
            state = 'configured' if self.backend is not None else 'unconfigured'
            if command == 'state':
                return 'ok', state, f'drives {state}: not started'
            return 'refused', state, ('the drives are not active (nothing to stop)' if command == 'estop'
                                      else 'the drives are not active')
        m = self.measurement
        if command == 'estop':
            sup.trip(c.ESTOP, f'e-stop ({who})', m.motor_position, m.cable_tension)
            return 'ok', sup.state, f'drives {sup.state} (quick stop and hold)'
        if command == 'reset':
            pressed = self.estop_input()
            if pressed and sup.state == c.ESTOP:
                message = f'the hardware e-stop is still pressed ({pressed}): reset refused, drives holding'
                self.get_logger().warning(message)
                return 'refused', sup.state, message
            ok, message = sup.reset()
            if not ok:
                self.get_logger().warning(message)
            return ('ok' if ok else 'refused'), sup.state, f'drives {sup.state}: {message}'
        return 'ok', sup.state, f'drives {sup.state}: {sup.reason}'

    def on_estop(self, request, response):
        result, state, text = self.drive_command('estop', 'e-stop service')
        response.success, response.message = result == 'ok', text
        return response

    def on_reset(self, request, response):
        result, state, text = self.drive_command('reset', 'reset service')
        response.success, response.message = result == 'ok', text
        return response

    def local_control(self) -> None:
        """The local control socket, polled without blocking (one accept: a few us): each
        request acts now; it is answered by :meth:`answer_local` after the tick."""
        for request in self.local.poll():
            self.local_answers.append((request, self.drive_command(request.command,
                                                                   f'local control, {request.who}')))

    def answer_local(self) -> None:
        """Answer the requests acted on, with the drives' state now (after the tick held)."""
        answers, self.local_answers = self.local_answers, []
        for request, (result, _, text) in answers:
            state = self.supervisor.state if self.supervisor is not None else (
                'configured' if self.backend is not None else 'unconfigured')
            request.answer(result, state, text)

    # ------------------------------------------------------------------ the 4 ms tick
    def tick(self, stamp: int, late_ns: int = 0) -> None:
        """One cycle for the sample stamped ``stamp``; ``late_ns``: how late the loop woke."""
        parts = self.parts
        parts.start()
        self.tick_ns = stamp
        self.local_control()            # a local e-stop acts on this tick's decision
        parts.mark('local_control')
        sup = self.supervisor
        m = self.measurement
        if sup.guard_hold != self.command_guard.holding:
            sup.guard_hold = self.command_guard.holding
            self.guard_changed()
        tau = sup.torque(stamp, m.motor_position, m.motor_velocity, m.cable_tension)
        if sup.slack_events != self.slack_seen:      # a slack-cable fault (slack_reaction warn: only this)
            self.slack_seen = sup.slack_events
            self.events('slack_cable', f'{sup.slack_reason} at sample {stamp * 1e-9:.3f}', 'error')
        parts.mark('supervisor')
        if sup.state == c.RUNNING:
            try:
                self.backend.write(tau)
            except CommandRejected as exc:   # the supervisor's own output: a bug, never hidden
                sup.trip(c.SAFE, f'drives refused the command: {exc}', m.motor_position, m.cable_tension)
                self.backend.hold()
        else:
            self.backend.hold()
        parts.mark('write')
        try:
            m = self.measurement = self.aligned(self.backend.read())
        except (HardwareError, c.Rejected) as exc:   # a device fault, or a sample misnamed
            # no sample this tick: the drives hold, the controllers see none (their own
            # bounded ages act), and it is loud
            self.backend_errors += 1
            self.events('backend_error', f'hardware backend read failed at sample '
                        f'{stamp * 1e-9:.3f}: {exc}', 'error')
            sup.trip(c.SAFE, f'hardware backend: {exc}', m.motor_position, m.cable_tension)
            self.backend.hold()
            if (sup.state, sup.stale) != self.last_state:
                self.state_changed(stamp)
            self.answer_local()
            return
        parts.mark('read')
        pressed = self.estop_input()    # the wired e-stop chain, as the drives reported it
        if pressed != self.hardware_estop:
            self.hardware_estop = pressed
            if pressed:
                self.get_logger().error(f'hardware e-stop: {pressed}')
            else:
                self.get_logger().warning('hardware e-stop released: the drives stay latched until a reset')
        if pressed and sup.state != c.ESTOP:
            sup.trip(c.ESTOP, f'hardware e-stop: {pressed}', m.motor_position, m.cable_tension)
            self.backend.hold()
        parts.mark('estop_input')
        self.device_monitor.sample(stamp, m.joint_position, m.joint_velocity, m.cable_tension, m.motor_torque)
        self.sample_ns = stamp
        self.pending[stamp] = self.published
        self.published += 1
        if len(self.pending) > 64:
            del self.pending[next(iter(self.pending))]
        # cable length l(q) and its rate (dl/dq) q' from this sample's joints (nominal kinematics)
        length, dl_dq, _ = self.robot.cable_terms(m.joint_position)
        for name, arrays in (('joint_states', (m.joint_position, m.joint_velocity)),
                             ('motor_states', (m.motor_position, m.motor_velocity, m.motor_torque)),
                             ('cable_tensions', (length, dl_dq @ m.joint_velocity, m.cable_tension))):   # last: the low level computes on it
            self.pubs[name].publish(stamp, *arrays)
            parts.mark(name)
        self.publish_delay.append((self.clock.wall(time.monotonic_ns()) - stamp) * 1e-9)
        del self.publish_delay[:-2500]
        self.publish_receipts(stamp)
        parts.mark('receipts')
        self.state_pub.publish(stamp, {'state': c.STATE_CODES[sup.state], 'trips': sup.trips,
                                       'torque_clipped': sup.torque_clipped, 'samples': self.samples_since_commanded(),
                                       'commanded': self.commanded, 'in_time': self.in_time,
                                       'stale': int(sup.stale), 'stale_events': sup.stale_events,
                                       'guard_hold': int(sup.guard_hold),
                                       'command_latency': self.latency, 'tick_late': late_ns * 1e-9,
                                       'applied_torque': m.motor_torque})
        parts.mark('state')
        if self.truth_pubs is not None:
            self.publish_truth(stamp)
            parts.mark('truth')
        if self.local_answers:
            self.answer_local()
            parts.mark('local_answers')
        elapsed = parts.total()
        self.stats.compute(elapsed)
        if elapsed > self.period:
            self.events('overrun', f'tick for sample {stamp * 1e-9:.3f} took {elapsed * 1e3:.1f} ms '
                        f'(period {self.period * 1e3:.0f} ms): {parts.done(0.0)}')
        if (sup.state, sup.stale) != self.last_state:
            self.state_changed(stamp)

    def publish_truth(self, stamp: int) -> None:
        truth = self.backend.truth().aligned(self.joints, self.cables)
        joints, tensions = self.truth_pubs
        joints.publish(stamp, truth.joint_position, truth.joint_velocity)
        tensions.publish(stamp, (), (), truth.cable_tension)

    def samples_since_commanded(self) -> int:
        """Samples published from the first one that got a command: the coverage denominator."""
        return 0 if self.first_commanded is None else self.published - self.first_commanded

    def publish_receipts(self, stamp: int) -> None:
        receipts, self.receipts = self.receipts[:len(self.receipt_names)], []
        msg = self.receipt_msg
        if receipts or msg.name:
            msg.name = self.receipt_names[:len(receipts)]
            msg.position = [latency for latency, _ in receipts]
            msg.velocity = [(stamp - sample) * 1e-9 for _, sample in receipts]
        c.set_stamp(msg.header.stamp, stamp)
        self.receipt_pub.publish(msg)

    def state_changed(self, stamp: int) -> None:
        """Log a supervisor transition now and publish /diagnostics at once: loud, not hidden."""
        sup = self.supervisor
        (was, was_stale), self.last_state = self.last_state, (sup.state, sup.stale)
        when = f'sample {stamp * 1e-9:.3f}'
        if sup.state != was:
            if sup.state in (c.SAFE, c.ESTOP):
                self.get_logger().error(f'drives {sup.state.upper()} (quick stop and hold) at {when}: '
                                        f'{sup.reason} [trips: {sup.trips}]')
            else:
                self.get_logger().warning(f'drives {sup.state} at {when}: {sup.reason}')
        elif sup.stale != was_stale and sup.state == c.RUNNING:
            if sup.stale:
                self.events('stale_hold', f'no fresh motor command for {sup.stale_ns * 1e-6:.0f} ms at '
                            f'{when}: drives holding their tensions until one arrives')
            else:
                self.get_logger().info(f'fresh motor commands again at {when}: stale hold ended '
                                       f'after {sup.stale_ticks} held ticks in all')
        self.diag.publish()

    def diag_values(self):
        sup = self.supervisor
        if sup is None:
            return ({'state': 'configured', 'backend': self.backend_name, 'local_control': '@' + self.local.name},
                    0, 'configured: drives not started')
        values = {'state': sup.state, 'reason': sup.reason, 'trips': sup.trips,
                  'torque_clipped': sup.torque_clipped, 'samples': self.samples_since_commanded(),
                  'commanded': self.commanded, 'in_time': self.in_time,
                  'stale_events': sup.stale_events, 'stale_ticks': sup.stale_ticks,
                  'backend': self.backend_name, 'backend_errors': self.backend_errors,
                  'command_source': self.command_guard.expected_name or 'not seen yet',
                  'command_guard': self.command_guard.describe() or 'one publisher',
                  'guard_hold_ticks': sup.guard_ticks, 'slack_events': sup.slack_events,
                  'hardware_estop': self.hardware_estop or 'closed',
                  # the limits in force, the supervisor's and the backend's (they change together)
                  'torque_limit': np.round(sup.torque_limit, 6).tolist(), 'tension_limit': sup.tension_limit,
                  'backend_torque_limit': self.backend_limits()[0] or 'not reported',
                  'backend_tension_limit': self.backend_limits()[1] or 'not reported',
                  'local_control': '@' + self.local.name,
                  'local_requests': self.local.served, 'local_refused_peers': self.local.refused,
                  'note': 'latency_* = sample stamp -> motor_command received here'}
        if self.publish_delay:
            values['publish_delay_p99_ms'] = 1e3 * float(np.percentile(self.publish_delay, 99))
        level = {c.RUNNING: 0, c.WAITING: 0, c.INACTIVE: 0, c.SAFE: 2, c.ESTOP: 2}[sup.state]
        if self.command_guard.holding and level < 2:
            return values, 2, f'{sup.state}, holding: {self.command_guard.describe() or "foreign command sequence"}'
        return values, level, f'{sup.state}: {sup.reason}'

    def destroy_node(self):
        try:
            return super().destroy_node()
        finally:
            self.local.close()

    def run(self, executor) -> None:
        period_ns = int(self.period * 1e9)
        deadline = time.monotonic_ns()
        while c.running():
            if not self.ticking:         # unconfigured, or configured and never activated
                executor.spin_once(timeout_sec=0.05)
                self.local_control()
                self.answer_local()
                deadline = time.monotonic_ns()
                continue
            c.spin_until(executor, self, deadline)
            if not c.running() or not self.ticking:
                continue
            now = time.monotonic_ns()
            if now - deadline > 100 * period_ns:     # stalled > 0.4 s: resynchronise, do not race
                self.get_logger().warning(f'loop stalled {(now - deadline) * 1e-6:.0f} ms: skipping ahead')
                deadline = now
            self.stats.tick(now)
            self.tick(self.clock.wall(deadline), now - deadline)
            deadline += period_ns
            loop = self.loop_parts
            loop.start()
            self.diag.maybe_publish()
            loop.mark('diagnostics')
            slow = loop.done(self.period)
            if slow:
                self.events('slow_loop', f'between ticks: {slow}')


def main(args=None) -> int:
    return c.run_node(HardwareNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
