"""The low-level controller node alone, with this test as its hardware and its high level:
after a hold the set-point it tracks is slewed from the tensions the drives held toward the
high level's, at ``setpoint_slew_rate`` (cdsm_core.control.low_level.DriveHoldBridge); a
set-point from another node than ``setpoint_source`` never reaches the law.

The test publishes a still arm (joint_states, motor_states, cable_tensions at fixed held
tensions), the drives' state and a constant set-point 120 N above the held tension on one
cable.  The tracked set-point is read back from the node's ~/state as tau0_tilde + tau0
(Theorem 3's error (53) plus the tension the test sent): after the resume it must start at
the held tension and move toward the set-point by at most slew_rate x dt per sample.

Function, not timing: samples every 8 ms from a normal-priority process, every wait for the
node's own counters.  Runs on any machine."""
import time

import numpy as np
import pytest

from node_harness import NodeHarness, serve
from test_graph import ROOT, log_tail, start

RUNNING, ESTOP = 1.0, 3.0
SLEW = 500.0         # [N/s] not the default (1000): the node must take the parameter
STEP = 120.0         # [N] the set-point above the held tension, on the first cable


class Drives(NodeHarness):
    """This test as the hardware node and the high level."""

    def __init__(self, domain: int):
        super().__init__(domain, 'low_level_controller')
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

        from cdsm_core.model.robot_file import load_robot
        self.JointState, self.JointTrajectory, self.Point = JointState, JointTrajectory, JointTrajectoryPoint
        self.robot = load_robot(ROOT / 'config' / 'robot.yaml')
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.pubs = {topic: self.node.create_publisher(kind, topic, qos) for topic, kind in (
            ('joint_states', JointState), ('motor_states', JointState), ('cable_tensions', JointState),
            ('hardware_node/state', JointState), ('tension_setpoint', JointTrajectory))}
        self.rx = []
        self.node.create_subscription(JointState, 'low_level_controller/state', self._state,
                                      QoSProfile(depth=500, reliability=ReliabilityPolicy.BEST_EFFORT))
        m = self.robot.m
        self.held = np.full(m, 150.0)            # the tensions the drives hold [N]
        self.setpoint = self.held.copy()
        self.setpoint[0] += STEP
        self.state = RUNNING

    def _state(self, msg):
        self.rx.append((msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec,
                        dict(zip(msg.name, msg.position))))

    def _joint_state(self, stamp, names, position, velocity, effort=()):
        msg = self.JointState(name=list(names), position=list(position), velocity=list(velocity),
                              effort=list(effort))
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 10**9)
        return msg

    def publish_sample(self) -> None:
        stamp = time.time_ns()
        n, m = self.robot.n, self.robot.m
        zero_n, zero_m = [0.0] * n, [0.0] * m
        self.pubs['joint_states'].publish(self._joint_state(stamp, self.robot.joint_names, zero_n, zero_n))
        self.pubs['motor_states'].publish(self._joint_state(stamp, [f'motor_{i + 1}' for i in range(m)],
                                                            zero_m, zero_m, zero_m))
        self.pubs['cable_tensions'].publish(self._joint_state(stamp, self.robot.cable_names, zero_m, zero_m,
                                                              self.held.tolist()))
        self.pubs['hardware_node/state'].publish(self._joint_state(stamp, ['state', 'guard_hold'],
                                                                   [self.state, 0.0], ()))
        point = self.Point(positions=self.setpoint.tolist(), velocities=zero_m)
        msg = self.JointTrajectory(joint_names=list(self.robot.cable_names), points=[point])
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 10**9)
        self.pubs['tension_setpoint'].publish(msg)

    def tracked(self, since_ns: int) -> list[tuple[int, np.ndarray]]:
        """(stamp, the set-point Theorem 3 tracked: tau0_tilde + tau0) of the samples after ``since_ns``."""
        m = self.robot.m
        return [(stamp, np.array([s[f'tau0_tilde.{i + 1}'] for i in range(m)]) + self.held)
                for stamp, s in self.rx if stamp >= since_ns]



@pytest.fixture(scope='module')
def low_level(module_ros_domain, tmp_path_factory):
    log = tmp_path_factory.mktemp('low_level_resume') / 'low_level_controller.log'
    proc = start('low_level_controller', module_ros_domain, '-p', f'setpoint_slew_rate:={SLEW}',
                 '-p', 'hardware_source:=test_probe', '-p', 'setpoint_source:=test_probe',
                 '-p', 'diagnostics_period:=0.2', log=log)
    drives = Drives(module_ros_domain)
    yield from serve(drives, proc, log, drives.pubs.values(), 'low level')


def test_after_a_hold_the_setpoint_is_slewed_from_the_held_tensions_at_the_set_rate(low_level):
    d = low_level
    # running: the law tracks the high level's set-point
    assert d.run(60, lambda: len(d.rx) >= 50), (d.report(), log_tail(d.log))
    assert np.allclose(d.tracked(0)[-1][1], d.setpoint, atol=1e-9)
    d.state = ESTOP
    estop_ns = time.time_ns()
    assert d.run(30, lambda: d.counter('drive_holds_bridged') == 1), d.report()
    d.run(0.3, lambda: False)                    # held a while (any length will do)
    d.state = RUNNING
    resumed_ns = time.time_ns()
    assert d.run(60, lambda: d.counter('setpoint_slews') == 1), d.report()
    # until the slew has had time to cover STEP at SLEW, and a second more
    assert d.run(60, lambda: d.tracked(resumed_ns) and d.tracked(resumed_ns)[-1][0]
                 > resumed_ns + int((STEP / SLEW + 1.0) * 1e9))
    after = d.tracked(estop_ns)
    # held: the law tracks the held tensions; after the resume a ramp from them, never faster than SLEW
    at_held = [i for i, (_, tau0_d) in enumerate(after) if abs(tau0_d[0] - d.held[0]) < 1e-9]
    assert at_held and after[at_held[-1]][0] < resumed_ns + 100_000_000, 'no sample tracked the held tension'
    ramp = after[at_held[-1]:]
    for (t0, a), (t1, b) in zip(ramp, ramp[1:]):
        assert abs(b[0] - a[0]) <= SLEW * (t1 - t0) * 1e-9 + 1e-6, (a[0], b[0], (t1 - t0) * 1e-9)
        assert np.allclose(b[1:], d.setpoint[1:], atol=1e-9)     # the other cables: no difference to slew
    assert np.allclose(ramp[-1][1], d.setpoint, atol=1e-9)       # caught up
    rising = [(t, tau0_d[0]) for t, tau0_d in ramp if d.held[0] + 1e-9 < tau0_d[0] < d.setpoint[0] - 1e-9]
    took = (rising[-1][0] - ramp[0][0]) * 1e-9
    assert took >= 0.8 * STEP / SLEW, took       # a ramp of ~0.24 s, not a step


def test_a_setpoint_from_another_node_never_reaches_the_law(low_level):
    """A rogue node publishes 600 N set-points beside the genuine ones: every set-point is
    refused while it is listed (they cannot be told apart without message info), counted,
    and the rogue named; the law never tracks 600 N; once it leaves, the genuine set-point is
    tracked again."""
    d = low_level
    rogue, pub = d.rogue(d.JointTrajectory, 'tension_setpoint')
    began = time.time_ns()
    try:
        def rogue_sends():
            m = d.robot.m
            msg = d.JointTrajectory(joint_names=list(d.robot.cable_names),
                                    points=[d.Point(positions=[600.0] * m, velocities=[0.0] * m)])
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(time.time_ns(), 10**9)
            pub.publish(msg)
            return d.counter('rejected.tension_setpoint.second_publisher') > 50
        assert d.run(60, rogue_sends), d.report()
        assert '/rogue' in d.report()['source.tension_setpoint'], d.report()
    finally:
        d.drop_rogue(rogue, pub)
    left = time.time_ns()
    assert d.run(60, lambda: d.report().get('source.tension_setpoint', '').startswith('only')
                 and any(stamp > left and np.allclose(t, d.setpoint, atol=1e-9) for stamp, t in d.tracked(left))), \
        d.report()
    assert all(np.max(t) < 600.0 - 1e-6 for _, t in d.tracked(began)), 'a rogue set-point reached the law'
