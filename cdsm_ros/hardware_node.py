"""hardware_node: the drives, encoders and load cells behind one interface, with their safety.

The drives are a backend (cdsm_core.runtime.hardware_interface.HardwareInterface) named by the
``hardware_backend`` parameter, ``package.module:ClassName``; the default is the simulated
POWERLINK drives, encoders and load cells (cdsm_core.sim.plant_backend.PlantBackend, the
Plant of cdsm_core/sim/plant.py).  A real arm's driver is one such class and this parameter:
the supervisor, the receipts, the counters and the topics stay.

Every ``period`` (4 ms) on an absolute-deadline schedule (an rclpy timer skips ticks), from
start, commanded or not, one tick of the drives' cycle (cdsm_core.runtime.drive_cycle, the
one the headless loop ticks too): the supervisor decides from the latest sample what the
drives do -- ``write`` the most recent motor command (running) or ``hold`` (waiting, safe,
e-stop) -- then ``read`` gives the tick's sample (the plant backend integrates over the
period: zero-order hold), and joint_states, motor_states and, last, cable_tensions go out, all stamped with the tick's scheduled time.  The robot-state
node (cdsm_ros/robot_state_node.py) turns joint_states and cable_tensions into end_effector
and robot_markers, for this node or any other driver.

Safety (cdsm_core.runtime.drive_supervisor): watchdog, torque and tension limits, ~/estop and ~/reset
(std_srvs/Trigger).  ~/state carries the supervisor state and the command latency.  Every
change of the supervisor's state (a trip, the e-stop, a reset, entering or leaving the
stale-command hold) is logged the moment it happens and /diagnostics goes out at once.

The e-stop and reset (cdsm_ros/operator_commands.py): the local control socket (``cdsm
estop`` / ``cdsm reset``, no DDS discovery, polled at the start of every tick), ~/estop and
~/reset (std_srvs/Trigger) for remote callers, and the backend's wired e-stop input; one
latch, and a reset only ever goes to ``waiting``.

Safety settings (``changes: inactive``, cdsm_core/node_parameters.py) change only while the
node is inactive, inside the robot config's bounds (SupervisorSettings.check_bounds), taken
by the backend (``set_limits``) and the supervisor together or refused, changing nothing.

~/command_receipts (every tick: the commands that reached the drives since the previous one,
their latency and age, where the system feels them) and, when the backend offers the
simulation's truth (``truth()``; a real driver does not), ~/truth and ~/truth_tensions for
analysis only: docs/INTERFACES.md.
"""
from __future__ import annotations

import os
import time

import numpy as np
from sensor_msgs.msg import JointState

from cdsm_core.config import ConfigError, load_yaml
from cdsm_core.io import topics as T
from cdsm_core.control.trajectory import load_path
from cdsm_core.model.robot_file import robot_from_dict
from cdsm_core.node_parameters import HardwareParameters
from cdsm_core.runtime.device_status import DeviceMonitor
from cdsm_core.runtime.drive_cycle import DriveCycle, backend_settings
from cdsm_core.runtime.hardware_interface import (BackendError, LimitsRefused, load_backend, motor_names,
                                                  offers_truth, set_limits_of)
from cdsm_core.runtime.drive_supervisor import ESTOP, INACTIVE, RUNNING, SAFE, WAITING
from cdsm_core.runtime.input_checks import InputGuard, Rejected, joint_state_fields, parse_joint_state
from cdsm_core.runtime.local_control import LocalControlError
from cdsm_core.runtime.loop_stats import LoopStats

from .command_guard import CommandGuard
from .diagnostics import Diagnostics, EventLog, Sections
from .managed import ManagedNode
from .messages import Clock, FixedPublisher, StatePublisher, set_stamp
from .operator_commands import OperatorCommands
from .parameters import ParameterError
from .qos import qos_profiles
from .spin import run_node, running, spin_until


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
            raise ParameterError(f'{self.get_fully_qualified_name()}: parameter \'hardware_config\': '
                                   f'no such file {p.hardware_config}')
        where = f'{self.get_fully_qualified_name()}: parameter \'hardware_backend\''
        try:
            self.backend_class = load_backend(p.hardware_backend)
        except BackendError as exc:
            raise ParameterError(f'{where}: {exc}') from None
        self.backend = self.cycle = None
        self.ticking = False        # the drives' cycle runs: from the first activate to cleanup
        try:
            self.operator = OperatorCommands(self)     # e-stop and reset: the local socket, the services
        except LocalControlError as exc:
            raise ParameterError(f'{self.get_fully_qualified_name()}: {exc}') from None

    def configure(self) -> None:
        p = self.p
        robot_data = load_yaml(p.robot_config)
        self.robot = robot_from_dict(robot_data, p.robot_config)
        trajectory = load_path(p.experiment_config, self.robot)
        self.q0 = trajectory.q0 + np.asarray(trajectory.spec.initial_offset, float)
        p.check_bounds(self.robot, f'{self.get_fully_qualified_name()} parameters')
        torque_limits = p.limits(self.robot)[0]      # the device monitor's; the backend's below
        self.backend_name = p.hardware_backend
        self.backend = self.backend_class()
        self.backend.configure(self.robot, self.period, backend_settings(
            p, self.robot, p.robot_config, p.plant_config, p.hardware_config, None if p.seed < 0 else p.seed))
        self.joints = list(self.robot.joint_names)
        self.motors = list(motor_names(self.robot))
        self.cables = list(self.robot.cable_names)

        qos = qos_profiles()
        n, m_ = self.robot.n, self.robot.m
        self.pubs = {name: FixedPublisher(self, JointState, name, names, lengths, qos['stream_pub'])
                     for name, names, lengths in (
                         (T.relative(T.JOINT_STATES), self.joints, (n, n, 0)),
                         (T.relative(T.MOTOR_STATES), self.motors, (m_, m_, m_)),
                         (T.relative(T.CABLE_TENSIONS), self.cables, (m_, m_, m_)))}
        # the simulation's truth, for analysis only (published after everything the cycle uses)
        self.truth_pubs = None
        if offers_truth(self.backend):
            self.truth_pubs = (FixedPublisher(self, JointState, T.private(T.TRUTH), self.joints, (n, n, 0),
                                                qos['stream_pub']),
                               FixedPublisher(self, JointState, T.private(T.TRUTH_TENSIONS), self.cables,
                                                (0, 0, m_), qos['stream_pub']))
        self.state_pub = StatePublisher(self)
        # a command stamped ahead of the drives' clock is refused: it would never look stale
        self.guard = InputGuard('motor_command', self.get_logger(), max_ahead=p.max_stamp_ahead,
                                  clock=lambda: self.clock.now())
        self.command_guard = CommandGuard(self, self.resolve_topic_name(T.relative(T.MOTOR_COMMAND)),
                                          p.command_source, self.get_namespace())
        self.guard_reported = ''
        self.stats = LoopStats(self.period)
        self.diag = Diagnostics(self, self.stats, [self.guard], p.diagnostics_period)
        self.diag.extra = self.diag_values
        self.device_monitor = DeviceMonitor(self.robot, self.robot.name, self.period, torque_limits)
        self.robot.cable_terms(self.q0)     # cable_tensions' length and rate: compiled now, not in the loop
        self.diag.devices = lambda: self.device_monitor.statuses(self.clock.wall(time.monotonic_ns()))
        self.create_subscription(JointState, T.relative(T.MOTOR_COMMAND), self.on_command, qos['control_sub'])
        self.operator.create_services()
        self.tick_ns = 0            # stamp of the current tick (wall ns)
        self.publish_delay = []
        self.clock = Clock()      # stamps: wall time at start + monotonic time since
        self.receipt_msg = JointState()
        self.receipt_pub = self.create_publisher(JointState, T.private(T.COMMAND_RECEIPTS), qos['stream_pub'])
        self.receipt_names = [f'command_{i + 1}' for i in range(64)]
        self.events = EventLog(self.get_logger())
        # the drives' cycle: supervisor, receipts and coverage counters (the headless loop's too)
        self.cycle = DriveCycle(self.backend, self.robot, self.period, self.p, self.cycle_event)
        self.parts = Sections()
        self.loop_parts = Sections()
        self.get_logger().info(f'hardware configured ({self.backend_name}): q(0) = {np.round(self.q0, 4).tolist()} '
                               f'rad, {1 / self.period:.0f} Hz, watchdog {p.watchdog_timeout * 1e3:.0f} ms')

    @property
    def supervisor(self):
        """The drives' supervisor (None until the first activate, and after cleanup)."""
        return None if self.cycle is None else self.cycle.supervisor

    def cycle_event(self, kind: str, text: str, level: str) -> None:
        """What the drives' cycle reports, logged at once (a slack cable, a failed read counted
        as events too); one call site per severity: rclpy refuses a second from one site."""
        if kind == 'hardware_estop' and level == 'error':
            self.get_logger().error(text)
        elif kind == 'hardware_estop':
            self.get_logger().warning(text)
        else:
            self.events(kind, text, level)

    def activate(self) -> None:
        if self.supervisor is None:     # the drives come up holding q(0) (kernels compile here)
            self.cycle.activate(self.q0, self.clock.now())
            self.last_state = (self.supervisor.state, self.supervisor.stale)
            self.ticking = True
            self.get_logger().info('hardware ready: drives holding q(0), waiting for the first motor command')
        else:
            self.cycle.activate(self.q0)
            self.state_changed(self.tick_ns)

    def deactivate(self) -> None:
        if self.supervisor is not None:
            self.cycle.deactivate()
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
            self.cycle.settings = settings
        self.p = settings
        self.get_logger().info(f'safety settings now: watchdog {settings.watchdog_timeout * 1e3:.0f} ms, '
                               f'stale {settings.stale_timeout * 1e3:.0f} ms, torque limit {settings.torque_limit} N m, '
                               f'tension limit {settings.tension_limit} N (backend and supervisor)')
        return None

    def cleanup(self) -> None:
        """Drives off (the backend's deactivate): the cycle stops."""
        self.ticking = False
        backend, self.backend, self.cycle = self.backend, None, None
        if backend is not None:
            try:
                backend.deactivate()
            except Exception as exc:     # noqa: BLE001 -- reported; the node still goes
                self.get_logger().error(f'hardware backend deactivate failed: {exc!r}')

    # ------------------------------------------------------------------ inputs
    def on_command(self, msg: JointState, info=None) -> None:
        if not self.active:             # configured, not active: the drives take no command
            self.guard.reject(Rejected('inactive', 'the hardware node is not active'))
            return
        refused = self.command_guard.check(info)
        if refused is not None:         # not from the one expected publisher: never applied
            self.guard.reject(Rejected(refused, f'motor_command refused ({refused}): '
                                                  f'{self.command_guard.describe() or "not the expected writer"}'))
            self.guard_changed()
            return
        stamp, names, fields = joint_state_fields(msg)
        parsed = self.guard(parse_joint_state, stamp, names, fields, self.motors, ('effort',))
        if parsed is None:
            return
        # arrival on the drive's own time base (a VM stall can step the wall clock against
        # the monotonic one: measured 298 ms once), like the stamps
        if self.cycle.command(parsed['effort'], stamp, self.clock.wall(time.monotonic_ns())):
            self.stats.extra.append(self.cycle.latency)

    # ------------------------------------------------------------------ the 4 ms tick
    def tick(self, stamp: int, late_ns: int = 0) -> None:
        """One cycle for the sample stamped ``stamp``; ``late_ns``: how late the loop woke."""
        parts = self.parts
        parts.start()
        self.tick_ns = stamp
        self.operator.poll()            # a local e-stop acts on this tick's decision
        parts.mark('local_control')
        sup = self.supervisor
        if sup.guard_hold != self.command_guard.holding:
            sup.guard_hold = self.command_guard.holding
            self.guard_changed()
        m = self.cycle.tick(stamp)      # judge, write or hold, read, count (drive_cycle.py)
        parts.mark('drive_cycle')
        if m is None:                   # the backend's read failed: no sample, the drives hold
            if (sup.state, sup.stale) != self.last_state:
                self.state_changed(stamp)
            self.operator.answer()
            return
        self.device_monitor.sample(stamp, m.joint_position, m.joint_velocity, m.cable_tension, m.motor_torque)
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
        self.state_pub.publish(stamp, self.cycle.state_values(late_ns * 1e-9))
        parts.mark('state')
        if self.truth_pubs is not None:
            self.publish_truth(stamp)
            parts.mark('truth')
        if self.operator.answers:
            self.operator.answer()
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

    def publish_receipts(self, stamp: int) -> None:
        receipts = self.cycle.take_receipts()[:len(self.receipt_names)]
        msg = self.receipt_msg
        if receipts or msg.name:
            msg.name = self.receipt_names[:len(receipts)]
            msg.position = [(arrival - sample) * 1e-9 for sample, arrival in receipts]
            msg.velocity = [(stamp - sample) * 1e-9 for sample, _ in receipts]
        set_stamp(msg.header.stamp, stamp)
        self.receipt_pub.publish(msg)

    def state_changed(self, stamp: int) -> None:
        """Log a supervisor transition now and publish /diagnostics at once: loud, not hidden."""
        sup = self.supervisor
        (was, was_stale), self.last_state = self.last_state, (sup.state, sup.stale)
        when = f'sample {stamp * 1e-9:.3f}'
        if sup.state != was:
            if sup.state in (SAFE, ESTOP):
                self.get_logger().error(f'drives {sup.state.upper()} (quick stop and hold) at {when}: '
                                        f'{sup.reason} [trips: {sup.trips}]')
            else:
                self.get_logger().warning(f'drives {sup.state} at {when}: {sup.reason}')
        elif sup.stale != was_stale and sup.state == RUNNING:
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
            return ({'state': 'configured', 'backend': self.backend_name, **self.operator.values()},
                    0, 'configured: drives not started')
        values = {**self.cycle.report(), 'backend': self.backend_name,
                  'command_source': self.command_guard.expected_name or 'not seen yet',
                  'command_guard': self.command_guard.describe() or 'one publisher',
                  # the backend's limits beside the supervisor's (they change together)
                  'backend_torque_limit': self.cycle.backend_limits()[0] or 'not reported',
                  'backend_tension_limit': self.cycle.backend_limits()[1] or 'not reported',
                  **self.operator.values(),
                  'note': 'latency_* = sample stamp -> motor_command received here'}
        if self.publish_delay:
            values['publish_delay_p99_ms'] = 1e3 * float(np.percentile(self.publish_delay, 99))
        level = {RUNNING: 0, WAITING: 0, INACTIVE: 0, SAFE: 2, ESTOP: 2}[sup.state]
        if self.command_guard.holding and level < 2:
            return values, 2, f'{sup.state}, holding: {self.command_guard.describe() or "foreign command sequence"}'
        return values, level, f'{sup.state}: {sup.reason}'

    def destroy_node(self):
        try:
            return super().destroy_node()
        finally:
            self.operator.close()

    def run(self, executor) -> None:
        period_ns = int(self.period * 1e9)
        deadline = time.monotonic_ns()
        while running():
            if not self.ticking:         # unconfigured, or configured and never activated
                executor.spin_once(timeout_sec=0.05)
                self.operator.poll()
                self.operator.answer()
                deadline = time.monotonic_ns()
                continue
            spin_until(executor, self, deadline)
            if not running() or not self.ticking:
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
    return run_node(HardwareNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
