"""high_level_controller: a high-level law of cdsm_core/control/registry.py (parameter ``law``) + tension distribution (17).

It holds the trajectory (``joint_trajectory``, sent whole ahead of time; cdsm_core.runtime.held_trajectory)
and, on every joint_states sample (stamp s), samples it at s itself, runs ``update`` and
publishes tension_setpoint stamped s (its one point at time_from_start 0: the set-point for
s, per the message's definition).  After that, off the critical path: ~/state,
joint_reference (the point used, stamped s, for observers and the bag) and
end_effector_reference (its pose).

Holding and resuming (cdsm_core.control.resume.HoldResume): the hardware's ``~/state``
says whether the drives apply commands.  While they do not (waiting, safe, e-stop,
inactive, the command guard's hold) -- or while this node is inactive -- the reference clock
stands still, the law's integrals (pi_hat, zeta_hat, the PID integral) stand still and the
reference is the measured pose at rest; once they apply again the arm re-enters the
trajectory from where it is along a bounded re-entry segment (``resume: reenter``) or holds
that pose until a new trajectory arrives (``resume: hold``).  Holds and resumes are logged,
counted in ~/state (``holds``, ``resumes``) and /diagnostics.  The drive state is range-,
order- and stamp-checked (``rejected.hardware_state.*``); until one is heard (a driver
without ``~/state``) the trajectory runs on its own clock, as before the drives first apply.

Every trajectory is checked before it is taken (cdsm_core.control.trajectory_acceptance:
its start, the joint limits of robot.yaml at every point and every 4 ms sample, the
tensions along it within the planning bounds less a margin), in slices of at most
``acceptance_slice`` between samples; one that fails is refused naming its first offending
point (``rejected.joint_trajectory.<reason>``, logged as an error) and the held trajectory
goes on.  Only the nodes of ``trajectory_source`` may send one: while another node's
publisher is listed on joint_trajectory every trajectory is refused
(cdsm_core.runtime.source_guard, ``second_publisher``).

Across gaps: before the trajectory's start (or with no trajectory yet) a sample gets no
set-point and the drives keep holding; past its end the last point is held with zero
velocity and acceleration.  No input is needed from a non-real-time process during the
run: if the trajectory publisher dies, its loss is logged and reported on /diagnostics
and the run goes on.  If joint_states stop, nothing is computed and the hardware's
watchdog acts.  After a gap in the samples the law sees dt = the gap (the laws clamp it;
cdsm_core.control.high_level).  The law runs through the controller interface of
cdsm_core/control/interface.py; ~/state is its typed state() plus this node's entries.
"""
from __future__ import annotations

import time

import numpy as np
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from cdsm_core.control import registry
from cdsm_core.control.interface import JointReference, JointSample
from cdsm_core.control.resume import PHASE_NAMES, HoldResume, ResumeSettings
from cdsm_core.control.trajectory_acceptance import TrajectoryAcceptance
from cdsm_core.config import load_yaml
from cdsm_core.io import topics as T
from cdsm_core.io.cdr import pose_template
from cdsm_core.io.cdr_read import JointStateReader, from_raw
from cdsm_core.model.robot_file import load_robot
from cdsm_core.node_parameters import HighLevelParameters
from cdsm_core.runtime.drive_supervisor import STATE_CODES, WAITING
from cdsm_core.runtime.held_trajectory import HeldTrajectory, parse_trajectory_cdr
from cdsm_core.runtime.input_checks import InputGuard, Rejected, parse_drive_state, parse_joint_state
from cdsm_core.runtime.loop_stats import LoopStats, SampleGaps

from .diagnostics import Diagnostics, EventLog, Sections, end_of_iteration
from .managed import ManagedNode
from .messages import Clock, FixedPublisher, StatePublisher, pose_row
from .qos import qos_profiles
from .source_guards import GuardedInputs
from .spin import run_node, running


class HighLevelController(ManagedNode):
    """Managed (cdsm_ros/managed.py): configure builds the model and the law (and compiles
    its paths); activate starts computing from the next sample (the law reset on it);
    deactivate stops: samples are counted, no set-point goes out (the hardware's watchdog
    acts if its drives are still active)."""

    Parameters = HighLevelParameters

    def __init__(self):
        super().__init__('high_level_controller')
        self.deferred = None

    def configure(self) -> None:
        p = self.p
        self.law, robot_path, gains_path, period = p.law, p.robot_config, p.controller_config, p.period
        frame_id, diag_period = p.frame_id, p.diagnostics_period
        self.defer_ns = int(p.observer_delay * 1e9)
        self.deferred = None
        self.robot = load_robot(robot_path)
        self.ctrl = registry.make(self.law, self.robot, gains_path, registry.HIGH)
        self.declare_gains(self.ctrl)      # gains.<name>: live parameters, and ~/gains
        self.joints = list(self.robot.joint_names)
        zero = np.zeros(self.robot.n)     # warm-up: compile the numba/QP paths before the start
        self.ctrl.reset(0.0, JointSample(zero, zero))
        self.ctrl.update(0.0, period, JointSample(zero, zero), JointReference(zero, zero, zero))
        self.robot.end_effector_placement(zero)
        self.trajectory = HeldTrajectory()
        # every trajectory is checked before it is taken (joint limits, tensions, its start),
        # with a Robot of its own (the law's Pinocchio data is not shared)
        self.acceptance = TrajectoryAcceptance.from_config(load_robot(robot_path), load_yaml(gains_path),
                                                           gains_path, law=self.law, period=period)
        self.job = None              # the trajectory being checked
        self.job_parse_ms = 0.0
        self.slice_s = p.acceptance_slice
        self.last_arrival_ns = None  # monotonic arrival of the last sample: when the next is due
        self.sliced_after = None     # the sample arrival the last slice followed
        self.sliced_ns = 0           # when the last slice ran (monotonic)
        self.trajectory_load_ms = float('nan')   # the last trajectory's parse and load, in the loop
        self.last_ns = None          # stamp of the last computed sample
        self.waiting = 0             # samples before the start (or before any trajectory)
        self.infeasible = 0
        self.publisher_seen = False  # a joint_trajectory publisher was in the graph
        self.publisher_lost = False
        self.last_phase = 0          # the reference's phase at the last sample (cdsm_core.control.resume)

        qos = qos_profiles()
        n, m = self.robot.n, self.robot.m
        self.pub = FixedPublisher(self, JointTrajectory, T.relative(T.TENSION_SETPOINT), self.robot.cable_names,
                                  (m, m, 0, 0), qos['stream_pub'])
        self.ref_pub = FixedPublisher(self, JointTrajectory, T.relative(T.JOINT_REFERENCE), self.joints,
                                      (n, n, n, 0), qos['stream_pub'])
        self.pose = pose_template(frame_id)      # end_effector_reference as pre-serialized CDR
        self.pose_pub = self.create_publisher(PoseStamped, T.relative(T.END_EFFECTOR_REFERENCE), qos['stream_pub'])
        self.state_pub = StatePublisher(self)
        self.events = EventLog(self.get_logger())
        self.clock = Clock()       # samples stamped ahead of it are refused (input_checks)
        self.sample_guard = InputGuard('joint_states', self.get_logger(), max_ahead=p.max_stamp_ahead,
                                       clock=self.clock.now)
        self.trajectory_guard = InputGuard('joint_trajectory', self.get_logger())
        self.controller_guard = InputGuard('controller', self.get_logger())
        self.stats = LoopStats(period)
        self.gaps = SampleGaps(period)     # samples that never reached this node
        self.diag = Diagnostics(self, self.stats, [self.sample_guard, self.trajectory_guard,
                                                   self.controller_guard], diag_period)
        self.diag.extra = self.diag_values
        self.sources = GuardedInputs(self)
        self.create_subscription(
            JointTrajectory, T.relative(T.JOINT_TRAJECTORY_TOPIC),
            self.sources.wrap(T.relative(T.JOINT_TRAJECTORY_TOPIC), tuple(p.trajectory_source),
                              self.trajectory_guard, self.on_trajectory, sequence=False),
            qos['trajectory'], raw=True)
        # Hold and resume: the drives' own state, range-, order- and stamp-checked
        self.gate = HoldResume(ResumeSettings(resume=p.resume, reentry_velocity=p.reentry_velocity,
                                              reentry_acceleration=p.reentry_acceleration),
                               (self.robot.joint_limits.lower, self.robot.joint_limits.upper))
        self.drives_guard = InputGuard('hardware_state', self.get_logger(), max_ahead=p.max_stamp_ahead,
                                       clock=self.clock.now)
        self.diag.guards.append(self.drives_guard)
        self.parse_drives = from_raw(JointStateReader(), parse_drive_state)
        # a state that cannot be trusted (another publisher listed) is taken as "not applying":
        # the arm held where it is, the clock stopped, until the genuine state is heard again
        self.create_subscription(JointState, T.relative(T.HARDWARE_STATE), self.sources.wrap(
            T.relative(T.HARDWARE_STATE), p.hardware_source, self.drives_guard, self.on_drives,
            refused=lambda: self.gate.drive_state(STATE_CODES[WAITING])), qos['control_sub'], raw=True)
        # the sample taken raw and read in its bytes (cdsm_core/io/cdr_read.py)
        self.parse_sample = from_raw(JointStateReader(), parse_joint_state)
        self.create_subscription(JointState, T.relative(T.JOINT_STATES), self.sources.wrap(
            T.relative(T.JOINT_STATES), p.hardware_source, self.sample_guard, self.on_sample),
            qos['control_sub'], raw=True)
        self.inactive_samples = 0    # samples that came while configured but not active
        self.get_logger().info(f'high level configured: law {self.law}')

    def activate(self) -> None:
        self.last_ns = None          # the law starts afresh on the next sample (reset)
        self.gaps.restart()
        self.gate.restart()          # a resume: re-entered from where the arm is
        self.get_logger().info(f'high level ready: law {self.law}')

    def deactivate(self) -> None:
        if self.deferred is not None:
            self.publish_observers()
        self.gate.interrupt()        # the reference clock stops with the law

    def on_drives(self, raw: bytes) -> None:
        """The hardware's ~/state: whether the drives apply commands (the reference clock, the freeze)."""
        state = self.drives_guard(self.parse_drives, raw)
        if state is not None:
            self.gate.drive_state(state['state'], state['guard_hold'])

    def on_trajectory(self, raw: bytes) -> None:
        # raw: the serialized message, parsed in its bytes -- rclpy's message objects for a
        # 2501-point trajectory took 23 ms and their checks 16 ms inside this 4 ms loop
        # (cdsm_core.runtime.held_trajectory.parse_trajectory_cdr: 5 ms)
        started = time.perf_counter()
        try:
            parsed = parse_trajectory_cdr(raw, self.joints)
        except Rejected as error:
            self.trajectory_guard.reject(error)
            return
        if self.job is not None:
            self.get_logger().warning('a new trajectory arrived before the last one was checked: '
                                      'the new one is checked, the last one dropped')
        # checked against the joint limits and the cables before it is taken, in slices
        # between samples (run)
        self.job = self.acceptance.start(parsed, self.clock.now(), self.trajectory)
        self.job_parse_ms = (time.perf_counter() - started) * 1e3

    def take_trajectory(self, parsed: dict) -> None:
        """An accepted trajectory: held from now on (replacing or extending the held one)."""
        how = self.trajectory.load(self.trajectory_guard.accept(parsed))
        if how == 'replaced':
            self.gate.replaced()     # joined from where the arm is, once it has moved
        job, self.job = self.job, None
        self.trajectory_load_ms = self.job_parse_ms + job.work_s * 1e3
        self.get_logger().info(f'trajectory {how}: {len(parsed["time_from_start"])} points, '
                               f'{self.trajectory.duration:.2f} s, start in '
                               f'{(parsed["stamp"] - self.clock.now()) * 1e-9:+.2f} s (checked in '
                               f'{job.slices} slices, {job.work_s * 1e3:.1f} ms of work, worst slice '
                               f'{job.worst_slice_s * 1e3:.2f} ms)')

    def check_trajectory(self, budget: float) -> None:
        """One slice of the pending trajectory's check; its verdict taken or refused, loud."""
        try:
            parsed = self.job.advance(budget)
        except Rejected as error:
            self.job = None
            self.trajectory_guard.reject(error)
            self.get_logger().error(f'trajectory refused ({error.reason}): {error}; '
                                    + ('the held trajectory goes on' if self.trajectory.start_ns else
                                       'no trajectory held'))
            self.diag.publish()
            return
        if parsed is not None:
            self.take_trajectory(parsed)

    def on_sample(self, raw: bytes) -> None:
        if not self.active:
            self.inactive_samples += 1
            return
        started = time.perf_counter()
        arrived = time.time_ns()
        self.last_arrival_ns = time.monotonic_ns()
        s = self.sample_guard(self.parse_sample, raw, self.joints, ('position', 'velocity'))
        if s is None:
            return
        stamp = s['stamp']
        self.gaps.see(stamp)
        if self.deferred is not None:     # the previous sample's, before this one is computed
            self.publish_observers()
        reference = self.gate.reference(stamp, s['position'], self.trajectory.at)
        self.report_gate()
        if reference is None:           # not started: the drives hold the initial pose
            self.waiting += 1
            return
        phase, t, q_d, dq_d, ddq_d = (reference.phase, reference.t, reference.q_d, reference.dq_d,
                                      reference.ddq_d)
        self.ctrl.integrating = reference.integrate    # frozen while the drives do not apply
        self.last_phase = phase
        self.stats.tick(time.monotonic_ns())
        sample = JointSample(s['position'], s['velocity'])
        if self.last_ns is None:
            self.ctrl.reset(t, sample)
            dt = self.stats.nominal
        else:
            dt = (stamp - self.last_ns) * 1e-9
        try:
            out = self.ctrl.update(t, dt, sample, JointReference(q_d, dq_d, ddq_d))
        except ValueError as exc:          # a bad input the message checks did not catch
            self.controller_guard.reject(Rejected('controller', str(exc)))
            return
        self.last_ns = stamp
        self.pub.publish(stamp, out.tau0_d, out.dtau0_d)
        compute = time.perf_counter() - started
        self.stats.compute(compute)
        # the rest is for observers: done once the cascade has had its turn (see run)
        self.deferred = (time.monotonic_ns() + self.defer_ns, stamp, out, self.ctrl.state(), t, phase,
                         q_d, dq_d, ddq_d, (arrived - stamp) * 1e-9, compute)

    def slice_budget(self) -> float:
        """The time for a slice of the trajectory check: up to ``acceptance_slice``, ending half
        a millisecond before the next sample is due (the sample's work comes first)."""
        if self.last_arrival_ns is None:
            return self.slice_s
        due = self.last_arrival_ns + int(self.stats.nominal * 1e9) - 500_000 - time.monotonic_ns()
        if due <= 0:           # the next sample is due (or late): a short slice, it is served first
            return min(self.slice_s, 0.0002)
        return min(self.slice_s, due * 1e-9)

    def report_gate(self) -> None:
        """Holds and resumes, logged as they happen, with /diagnostics at once."""
        if not self.gate.events:
            return
        for kind, stamp, what in self.gate.events:
            self.get_logger().warning(f'{kind} at sample {stamp * 1e-9:.3f}: {what}')
        self.gate.events.clear()
        self.diag.publish()

    def publish_observers(self) -> None:
        """~/state, joint_reference and end_effector_reference of the last computed sample."""
        _, stamp, out, state, t, phase, q_d, dq_d, ddq_d, input_latency, compute = self.deferred
        self.deferred = None
        if int(out.status) != 0:
            self.infeasible += 1
            self.events('infeasible', f'tension distribution infeasible at t = {t:.3f} s '
                        f'(status {int(out.status)}): tensions clipped to the bounds')
        # the stage's share of the cycle: sample stamp -> this callback, and its own work
        self.state_pub.publish(stamp, {**state.as_dict(), 'experiment_time': t, 'phase': phase,
                                       'input_latency': input_latency, 'compute_time': compute,
                                       'samples_missed': float(self.gaps.missed),
                                       'holds': float(self.gate.holds), 'resumes': float(self.gate.resumes)})
        self.ref_pub.publish(stamp, q_d, dq_d, ddq_d)
        placement = self.robot.end_effector_placement(q_d)
        self.pose_pub.publish(self.pose.one(stamp, [pose_row(placement)]))

    def diag_values(self):
        publishers = self.count_publishers('joint_trajectory')
        if publishers:
            self.publisher_seen, self.publisher_lost = True, False
        elif self.publisher_seen and not self.publisher_lost:
            self.publisher_lost = True
            held = 'running on the held trajectory' if self.trajectory.start_ns else 'no trajectory held'
            self.events('trajectory_publisher_lost', f'the trajectory publisher left the graph: {held}', 'error')
        status = 'lost' if self.publisher_lost else ('present' if publishers else 'not seen')
        values = {'law': self.law, 'waiting_samples': self.waiting, 'infeasible': self.infeasible,
                  'samples_missed': self.gaps.missed, 'trajectory_load_ms': self.trajectory_load_ms,
                  'trajectory_publisher': status, 'trajectories_loaded': self.trajectory.loaded,
                  'trajectories_checking': int(self.job is not None),
                  'drive_state': 'applying' if self.gate.applying else (
                      'not applying' if self.drives_guard.accepted else 'not heard'),
                  'holds': self.gate.holds, 'resumes': self.gate.resumes,
                  'reference': PHASE_NAMES.get(self.last_phase, ''),
                  'last_reentry_s': self.gate.last_duration, 'resume_policy': self.gate.settings.resume,
                  **self.sources.diagnostics()}
        level, message = 0, ''
        if self.publisher_lost:
            level, message = 1, 'trajectory publisher lost; running on the held trajectory'
        if self.infeasible:
            level, message = 1, f'{self.infeasible} infeasible tension-distribution cycles'
        return values, level, message

    def run(self, executor) -> None:
        """Spin; the observers' topics of a sample go out ``observer_delay`` after its set-point
        (or at once when the next sample comes first), so this node's extra work does not
        compete with the low level and the hardware for the 2 cores while they finish the
        cycle."""
        parts = Sections()
        while running():
            if not self.configured:
                executor.spin_once(timeout_sec=0.05)
                continue
            if self.deferred is None:
                timeout = self.stats.nominal if self.job is not None else 0.05
            else:
                timeout = max(0.0, (self.deferred[0] - time.monotonic_ns()) * 1e-9)
            parts.start()
            executor.spin_once(timeout_sec=timeout)
            parts.mark('spin_once')
            if self.deferred is not None and time.monotonic_ns() >= self.deferred[0]:
                self.publish_observers()
            parts.mark('observers')
            # one slice per sample (or per period without samples): more would starve the low
            # level, which runs below this node's priority, while a trajectory is checked
            if self.job is not None and self.deferred is None and (
                    self.last_arrival_ns != self.sliced_after
                    or time.monotonic_ns() - self.sliced_ns > int(self.stats.nominal * 1e9)):
                self.sliced_after, self.sliced_ns = self.last_arrival_ns, time.monotonic_ns()
                self.check_trajectory(self.slice_budget())
                parts.mark('trajectory check')
            end_of_iteration(self, parts, timeout)


def main(args=None) -> int:
    return run_node(HighLevelController, args)


if __name__ == '__main__':
    raise SystemExit(main())
