"""low_level_controller: a low-level law of cdsm_core/control/registry.py (parameter ``law``;
Theorem 3, cdsm_core.control.low_level.TensionController) on every hardware sample.

A sample is cable_tensions (stamp s; the hardware publishes it last in its tick) with the
newest joint_states and motor_states (for the cable rate J^T q' and the motor velocity of
the active slider damping).  It is computed as soon as the tension_setpoint carrying stamp s
is in, or ``setpoint_wait`` after the sample with the newest set-point extrapolated to s
(counted as setpoint_late): either way motor_command carries stamp s.  A set-point is for
the time header.stamp + time_from_start of its one point (the high level sends
time_from_start 0: the sample's own time).

Bounded ages: the newest set-point is extrapolated for at most ``setpoint_max_age``
(50 ms) past its time, and joint_states / motor_states may be at most as old; beyond that
the sample gets no command (counted as setpoint_stale / aux_stale and logged at once), so a
dead or stalled high level makes the hardware's watchdog trip -- and only then.  After a gap
in the samples Theorem 3 sees dt = the gap (it clamps it; cdsm_core.control.low_level).

Where samples go (in /diagnostics and, cumulative, in every ~/state): ``samples_missed``,
samples of the hardware's grid that never arrived here (after a stall the hardware catches
up with a burst, and this best-effort keep-last-5 subscription keeps the newest 20 ms of it,
the stale hold's age: an older sample's command would only be held), and
``samples_dropped``, samples that arrived and got no command (the bounded ages above, or a
refusal by the law).  Every sample the hardware counts as uncommanded is one of the two,
or a command lost on its way (test/ros/test_graph.py).

Holds and sources: the hardware's ``~/state`` (range-, order- and stamp-checked) says whether
the drives apply commands; until they do, the law restarts bumpless on every sample, and
after a hold the set-point it tracks is slewed from the held tensions at
``setpoint_slew_rate`` (cdsm_core.control.low_level.DriveHoldBridge).  Every input comes
from its expected node only (``hardware_source``, ``setpoint_source``;
cdsm_core/runtime/source_guard.py): while another node's publisher is listed on a topic,
every message on it is refused and counted (``rejected.<topic>.second_publisher``), the
publishers named on /diagnostics (``source.<topic>``); a drive state that cannot be trusted
is taken as "not applying".
"""
from __future__ import annotations

import time

import numpy as np
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from cdsm_core.control import registry
from cdsm_core.control.interface import CableSample, TensionSetpoint
from cdsm_core.control.low_level import DriveHoldBridge
from cdsm_core.io import topics as T
from cdsm_core.io.cdr_read import JointStateReader, TrajectoryPointReader, from_raw
from cdsm_core.model.robot_file import load_robot
from cdsm_core.node_parameters import LowLevelParameters
from cdsm_core.runtime.input_checks import (InputGuard, Rejected, parse_drive_state, parse_joint_state,
                                            parse_tension_setpoint)
from cdsm_core.runtime.drive_supervisor import STATE_CODES, WAITING
from cdsm_core.runtime.loop_stats import LoopStats, SampleGaps
from cdsm_core.runtime.sample_pairing import SamplePairer

from .diagnostics import Diagnostics, EventLog, Sections, end_of_iteration
from .managed import ManagedNode
from .messages import Clock, FixedPublisher, StatePublisher
from .qos import qos_profiles
from .source_guards import GuardedInputs
from .spin import run_node, running


class LowLevelController(ManagedNode):
    """Managed (cdsm_ros/managed.py): configure builds the model and Theorem 3 (and compiles
    its paths); activate starts computing from the next sample (the law reset on it);
    deactivate stops sending motor commands (the hardware's watchdog acts if its drives are
    still active)."""

    Parameters = LowLevelParameters

    def __init__(self):
        super().__init__('low_level_controller')

    def configure(self) -> None:
        p = self.p
        self.law, robot_path, gains_path, period = p.law, p.robot_config, p.controller_config, p.period
        diag_period, max_age = p.diagnostics_period, p.setpoint_max_age
        self.robot = load_robot(robot_path)
        self.ctrl = registry.make(self.law, self.robot, gains_path, registry.LOW)
        self.declare_gains(self.ctrl)      # gains.<name>: live parameters, and ~/gains
        self.pairer = SamplePairer(p.setpoint_wait, max_age)
        m, zero = self.robot.m, np.zeros(self.robot.n)   # warm-up: compile the numba paths now
        self.ctrl.reset(0.0, CableSample(np.full(m, 100.0), np.zeros(m)))
        self.ctrl.update(0.0, period, CableSample(np.full(m, 100.0), np.zeros(m), self.robot.cable_rate(zero, zero)),
                         TensionSetpoint(np.full(m, 100.0), np.zeros(m)))
        self.latest = {'joint_states': None, 'motor_states': None}
        self.last_ns = None
        self.first_ns = None
        self.max_age_ns = int(max_age * 1e9)
        self.aux_stale = 0
        self.aux_dropped = 0
        self.stale_reported = 0
        self.motors = [f'motor_{i + 1}' for i in range(self.robot.m)]
        self.cables = list(self.robot.cable_names)

        qos = qos_profiles()
        self.pub = FixedPublisher(self, JointState, T.relative(T.MOTOR_COMMAND), self.motors, (0, 0, m),
                                  qos['stream_pub'])
        self.state_pub = StatePublisher(self)
        # samples and set-points stamped ahead of this clock are refused (cdsm_core.runtime.input_checks)
        self.clock = Clock()
        self.inputs = {name: InputGuard(name, self.get_logger(), max_ahead=p.max_stamp_ahead, clock=self.clock.now)
                       for name in ('cable_tensions', 'joint_states', 'motor_states', 'tension_setpoint',
                                    'hardware_state')}
        self.inputs['controller'] = InputGuard('controller', self.get_logger())
        self.stats = LoopStats(period)
        self.gaps = SampleGaps(period)     # samples that never reached this node
        self.diag = Diagnostics(self, self.stats, list(self.inputs.values()), diag_period)
        self.events = EventLog(self.get_logger())
        self.diag.extra = lambda: ({'setpoint_late': self.pairer.late, 'setpoint_stale': self.pairer.stale,
                                    'aux_stale': self.aux_stale, 'aux_too_old': self.aux_dropped,
                                    'samples_missed': self.gaps.missed, 'samples_dropped': self.samples_dropped(),
                                    'drive_holds_bridged': self.bridge.holds,
                                    'law_restarts': self.bridge.restarts, 'setpoint_slews': self.bridge.slews,
                                    **self.sources.diagnostics()},
                                   1 if self.pairer.stale or self.aux_dropped else 0,
                                   'samples left without a command (stale inputs)'
                                   if self.pairer.stale or self.aux_dropped else '')
        spec = {T.relative(T.JOINT_STATES): (self.robot.joint_names, ('position', 'velocity')),
                T.relative(T.MOTOR_STATES): (self.motors, ('position', 'velocity'))}
        # every per-sample input is taken raw and read in its bytes (cdsm_core/io/cdr_read.py),
        # from its expected publisher only (cdsm_core/runtime/source_guard.py): while another
        # node's publisher is listed, every message on the topic is refused
        self.sources = GuardedInputs(self)
        hardware = p.hardware_source
        for topic, (names, fields) in spec.items():
            self.create_subscription(JointState, topic, self.sources.wrap(
                topic, hardware, self.inputs[topic], self._aux_callback(topic, list(names), fields)),
                qos['control_sub'], raw=True)
        self.parse_setpoint = from_raw(TrajectoryPointReader(), parse_tension_setpoint)
        self.parse_tensions = from_raw(JointStateReader(), parse_joint_state)
        self.create_subscription(JointTrajectory, T.relative(T.TENSION_SETPOINT), self.sources.wrap(
            T.relative(T.TENSION_SETPOINT), p.setpoint_source, self.inputs['tension_setpoint'], self.on_setpoint),
            qos['control_sub'], raw=True)
        self.create_subscription(JointState, T.relative(T.CABLE_TENSIONS), self.sources.wrap(
            T.relative(T.CABLE_TENSIONS), hardware, self.inputs['cable_tensions'], self.on_tensions),
            qos['control_sub'], raw=True)
        # The drives' own state: until they apply what this law sends (running, no guard
        # hold) its integrators must not wind up against a tension they do not
        # control -- while they wait for a first command too, which a restarted low level's
        # first commands may not reach at once: the law restarts, bumpless, on every sample
        # until then (cdsm_core.control.low_level.DriveHoldBridge).  After a hold the set-point
        # is slewed from the held tensions (setpoint_slew_rate).  The state is range-, order-
        # and stamp-checked like every input (rejected.hardware_state.*).
        self.bridge = DriveHoldBridge(p.setpoint_slew_rate)
        self.parse_drives = from_raw(JointStateReader(), parse_drive_state)
        # a state that cannot be trusted (another publisher listed) is taken as "not applying":
        # the law holds the measured tensions, bumpless, until the genuine state is heard again
        self.create_subscription(JointState, T.relative(T.HARDWARE_STATE), self.sources.wrap(
            T.relative(T.HARDWARE_STATE), hardware, self.inputs['hardware_state'], self.on_drives,
            refused=lambda: self.bridge.drive_state(STATE_CODES[WAITING])),
            qos['control_sub'], raw=True)
        self.get_logger().info('low level configured')

    def activate(self) -> None:
        self.last_ns = self.first_ns = None     # the law starts afresh on the next sample (reset)
        self.bridge.start()
        self.gaps.restart()
        self.get_logger().info('low level ready')

    def _aux_callback(self, topic, names, fields):
        parse = from_raw(JointStateReader(), parse_joint_state)

        def callback(raw: bytes):
            parsed = self.inputs[topic](parse, raw, names, fields)
            if parsed is not None:
                self.latest[topic] = parsed
        return callback

    def on_drives(self, raw: bytes) -> None:
        state = self.inputs['hardware_state'](self.parse_drives, raw)
        if state is not None:
            self.bridge.drive_state(state['state'], state['guard_hold'])

    def on_setpoint(self, raw: bytes) -> None:
        # stamp: the time the set-point is for; every tau0_d within the planning bounds
        cables = self.robot.cables
        p = self.inputs['tension_setpoint'](self.parse_setpoint, raw, self.cables,
                                            cables.tension_min, cables.tension_max)
        if p is not None:
            self.compute(self.pairer.add_setpoint(p))

    def on_tensions(self, raw: bytes) -> None:
        if not self.active:          # configured, not active: nothing accepted, nothing sent
            return
        s = self.inputs['cable_tensions'](self.parse_tensions, raw, self.cables, ('effort',))
        if s is None:
            return
        stamp = s['stamp']
        self.gaps.see(stamp)
        if None not in self.latest.values():
            self.compute(self.pairer.add_sample(stamp, s['effort'], time.monotonic_ns()))

    def compute(self, ready: list) -> None:
        if not self.active:          # deactivated with samples still paired: none goes out
            return
        for item in ready:
            self.compute_one(*item)
        if self.pairer.stale != self.stale_reported:      # counted inside the pairer's calls
            self.stale_reported = self.pairer.stale
            self.events('setpoint_stale', 'no tension set-point younger than '
                        f'{self.max_age_ns * 1e-6:.0f} ms: sample left without a command '
                        '(the watchdog acts if this lasts)', 'error')

    def compute_one(self, sample, setpoint, matched) -> None:
        started = time.perf_counter()
        self.computing_ns = time.time_ns()
        stamp, arrival, tau0 = sample
        joints, motors = self.latest['joint_states'], self.latest['motor_states']
        self.aux_stale += joints['stamp'] != stamp or motors['stamp'] != stamp
        if stamp - min(joints['stamp'], motors['stamp']) > self.max_age_ns:
            self.aux_dropped += 1
            self.events('aux_too_old', 'joint_states/motor_states older than '
                        f'{self.max_age_ns * 1e-6:.0f} ms: sample left without a command', 'error')
            return
        if self.first_ns is None:
            self.first_ns = stamp
        t = (stamp - self.first_ns) * 1e-9
        self.stats.tick(arrival)
        try:
            rate = self.robot.cable_rate(joints['position'], joints['velocity'])
            measured = CableSample(tau0, motors['velocity'], rate)
            dt = self.stats.nominal if self.last_ns is None else (stamp - self.last_ns) * 1e-9
            tau_m = self.bridge.update(self.ctrl, t, dt, measured,     # bumpless from the held tension
                                       TensionSetpoint(setpoint['positions'], setpoint['velocities'])).tau_m
        except ValueError as exc:
            self.inputs['controller'].reject(Rejected('controller', str(exc)))
            return
        self.last_ns = stamp
        self.pub.publish(stamp, (), (), tau_m)
        compute = time.perf_counter() - started
        self.stats.compute(compute)
        # the stage's share of the cycle: sample stamp -> computing it (the later of the
        # sample's and its set-point's arrival), and its own work
        self.state_pub.publish(stamp, {**self.ctrl.state().as_dict(), 'setpoint_matched': float(matched),
                                       'input_latency': (self.computing_ns - stamp) * 1e-9,
                                       'compute_time': compute, 'samples_missed': float(self.gaps.missed),
                                       'samples_dropped': float(self.samples_dropped())})

    def samples_dropped(self) -> int:
        """Samples that arrived and got no command: stale set-point or joint/motor states,
        or refused by the law."""
        return self.pairer.stale + self.aux_dropped + self.inputs['controller'].rejected_total

    def run(self, executor) -> None:
        parts = Sections()
        while running():
            if not self.configured:
                executor.spin_once(timeout_sec=0.05)
                continue
            deadline = self.pairer.deadline()
            timeout = 0.05 if deadline is None else max(0.0, (deadline - time.monotonic_ns()) * 1e-9)
            parts.start()
            executor.spin_once(timeout_sec=timeout)
            parts.mark('spin_once')
            if deadline is not None:
                self.compute(self.pairer.flush(time.monotonic_ns()))
            parts.mark('late samples')
            end_of_iteration(self, parts, timeout)


def main(args=None) -> int:
    return run_node(LowLevelController, args)


if __name__ == '__main__':
    raise SystemExit(main())
