"""The high-level controller node alone, with this test as its hardware: holding, resuming and
refusing trajectories through the node (cdsm_core.control.resume, trajectory_acceptance).

The test publishes what the hardware node would -- joint_states of an arm that stands where
the test puts it, and hardware_node/state with the drives' state -- and the paper's
trajectory as the trajectory publisher sends it.  It judges from what the node publishes
(joint_reference, ~/state, /diagnostics), against truths of its own: the pose it reported,
the drive states it sent, the limits of robot.yaml.

Function, not timing: the samples come every 8 ms from a normal-priority process (the law
takes the measured dt), and every wait is for what the test needs (the node's counters, a
number of references), never a fixed window.  Not a real-time test: it runs on any machine
(test/ros/capacity_gate.py gates the graph's)."""
import time
from collections import defaultdict

import numpy as np
import pytest
import yaml

from node_harness import SAMPLE_NS, NodeHarness, serve
from test_graph import ROOT, log_tail, start

RUNNING, ESTOP = 1.0, 3.0
HELD, REENTRY, FOLLOWING = 3, 4, 1


class Hardware(NodeHarness):
    """This test as the hardware node: samples, drive state, and a trajectory publisher."""

    def __init__(self, domain: int):
        super().__init__(domain, 'high_level_controller')
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from trajectory_msgs.msg import JointTrajectory

        from cdsm_core.control.trajectory import load_path
        from cdsm_core.model.robot_file import load_robot
        self.JointState = JointState
        self.robot = load_robot(ROOT / 'config' / 'robot.yaml')
        self.path = load_path(ROOT / 'config' / 'experiment.yaml', self.robot)
        best_effort = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.samples = self.node.create_publisher(JointState, 'joint_states', best_effort)
        self.drives = self.node.create_publisher(JointState, 'hardware_node/state', best_effort)
        self.trajectories = self.node.create_publisher(
            JointTrajectory, 'joint_trajectory',
            QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.rx = defaultdict(list)
        reader = QoSProfile(depth=500, reliability=ReliabilityPolicy.BEST_EFFORT)
        for topic, kind in (('joint_reference', JointTrajectory), ('high_level_controller/state', JointState)):
            self.node.create_subscription(kind, topic, self._keep(topic), reader)
        self.q = np.array(self.path.table(0.004)['q'][0], float)   # where the arm is
        self.dq = np.zeros(self.robot.n)                            # and how it moves
        self.sent_q = {}                                            # stamp -> the q sent
        self.state = RUNNING
        self.sent = 0

    def _keep(self, topic):
        def callback(msg):
            self.rx[topic].append((msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec, msg))
        return callback


    def publish_sample(self) -> None:
        stamp = time.time_ns()
        sec, nanosec = divmod(stamp, 10**9)
        self.q = self.q + self.dq * (SAMPLE_NS * 1e-9)
        self.sent_q[stamp] = self.q.copy()
        msg = self.JointState(name=list(self.robot.joint_names), position=self.q.tolist(),
                              velocity=self.dq.tolist())
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        self.samples.publish(msg)
        self.publish_state(self.state, stamp)
        self.sent += 1

    def publish_state(self, code: float, stamp: int) -> None:
        state = self.JointState(name=['state', 'guard_hold'], position=[code, 0.0])
        state.header.stamp.sec, state.header.stamp.nanosec = divmod(stamp, 10**9)
        self.drives.publish(state)

    def send_trajectory(self, start_in: float, edit=None) -> None:
        from cdsm_ros.trajectory_publisher import trajectory_message
        table = {k: np.array(v, float) for k, v in self.path.table(0.004).items()}
        if edit is not None:
            edit(table)
        self.trajectories.publish(trajectory_message(self.robot.joint_names, table,
                                                     time.time_ns() + int(start_in * 1e9)))

    def states(self) -> list[dict]:
        """The high level's ~/state, one dict per sample, in arrival order."""
        return [{'stamp': stamp, **dict(zip(msg.name, msg.position))}
                for stamp, msg in self.rx['high_level_controller/state']]

    def references(self) -> dict:
        """stamp -> (q_d, dq_d, ddq_d) of joint_reference."""
        return {stamp: tuple(np.array(getattr(msg.points[0], f), float)
                             for f in ('positions', 'velocities', 'accelerations'))
                for stamp, msg in self.rx['joint_reference']}



@pytest.fixture(scope='module')
def high_level(module_ros_domain, tmp_path_factory):
    log = tmp_path_factory.mktemp('high_level_hold') / 'high_level_controller.log'
    proc = start('high_level_controller', module_ros_domain, '-p', 'law:=theorem1',
                 '-p', 'trajectory_source:=[test_probe]',
                 '-p', 'hardware_source:=test_probe', '-p', 'diagnostics_period:=0.2', log=log)
    hw = Hardware(module_ros_domain)
    yield from serve(hw, proc, log, (hw.samples, hw.drives), 'high level')


def test_a_hold_freezes_clock_and_adaptation_holds_the_measured_pose_and_the_resume_starts_there(high_level):
    hw = high_level
    hw.send_trajectory(start_in=0.3)
    assert hw.run(120, lambda: hw.counter('trajectories_loaded') == 1), (hw.report(), log_tail(hw.log))
    # following: the reference moves on with the trajectory (the arm stands still: the law works)
    assert hw.run(60, lambda: sum(s.get('phase') == FOLLOWING for s in hw.states()) >= 100), log_tail(hw.log)
    following = [s for s in hw.states() if s.get('phase') == FOLLOWING]
    assert following[-1]['experiment_time'] > following[0]['experiment_time'] + 0.3
    pi_names = [k for k in following[-1] if k.startswith('pi_hat')]
    assert pi_names, following[-1].keys()
    assert max(abs(following[-1][k] - following[0][k]) for k in pi_names) > 0   # it adapts

    # e-stop: the drives do not apply; the arm is then moved by hand while held (a tracking
    # error the law would integrate: sigma_q = dq, not 0)
    hw.state = ESTOP
    assert hw.run(30, lambda: hw.counter('holds') == 1), (hw.report(), log_tail(hw.log))
    hw.dq = np.array([0.02, -0.015, 0.01])
    pushed_ns = time.time_ns()                           # samples stamped from now on move

    def held_after_push():
        return [s for s in hw.states() if s.get('phase') == HELD and s['stamp'] >= pushed_ns]
    assert hw.run(60, lambda: len(held_after_push()) >= 150)
    held = held_after_push()
    # the reference clock stands still and nothing integrates, for 150 samples (1.2 s)
    assert max(s['experiment_time'] for s in held) == min(s['experiment_time'] for s in held)
    assert all(held[-1][k] == held[0][k] for k in pi_names), 'pi_hat moved while the drives held'
    refs = hw.references()
    held_refs = [(s['stamp'], refs[s['stamp']]) for s in held if s['stamp'] in refs]
    assert len(held_refs) >= 100
    for stamp, (q_d, dq_d, ddq_d) in held_refs:   # the measured pose of that sample, at rest
        assert np.allclose(q_d, hw.sent_q[stamp], atol=1e-12) and not np.any(dq_d) and not np.any(ddq_d)
    frozen_t = held[-1]['experiment_time']
    hw.dq = np.zeros(hw.robot.n)                   # let go
    pushed = hw.q.copy()

    # reset: the arm re-enters from where it stands, within the re-entry bounds
    hw.state = RUNNING
    count = len(hw.states())
    assert hw.run(60, lambda: hw.counter('resumes') == 1), (hw.report(), log_tail(hw.log))
    assert hw.run(60, lambda: sum(s.get('phase') == REENTRY for s in hw.states()[count:]) >= 20)
    after = [s for s in hw.states()[count:] if s.get('phase') in (REENTRY, FOLLOWING)]
    first = after[0]
    assert first['phase'] == REENTRY
    # the clock goes on from where it stopped, not from the wall clock (1.2 s and more later)
    assert frozen_t <= first['experiment_time'] < frozen_t + 0.1
    refs = hw.references()
    entry = [refs[s['stamp']] for s in after if s['phase'] == REENTRY and s['stamp'] in refs]
    # where the arm was let go (a sample or two in flight moved it by at most 0.02 rad/s x 16 ms)
    assert np.allclose(entry[0][0], pushed, atol=1e-3), (entry[0][0], pushed)
    settings = yaml.safe_load((ROOT / 'config' / 'nodes.yaml').read_text())['high_level_controller']['ros__parameters']
    trajectory = {k: np.array(v, float) for k, v in hw.path.table(0.004).items()}
    top_speed = np.maximum(settings['reentry_velocity'], np.abs(trajectory['dq']).max(0))
    top_accel = np.maximum(settings['reentry_acceleration'], np.abs(trajectory['ddq']).max(0))
    for q_d, dq_d, ddq_d in entry:
        assert np.all(np.abs(dq_d) <= top_speed + 1e-9) and np.all(np.abs(ddq_d) <= top_accel + 1e-9)
    limits = hw.robot.joint_limits
    assert all(np.all(q_d >= limits.lower) and np.all(q_d <= limits.upper) for q_d, _, _ in entry)
    line = [ln for ln in hw.log.read_text().splitlines() if 're-entering the trajectory' in ln]
    assert line, log_tail(hw.log)


def test_a_trajectory_past_a_joint_limit_or_far_ahead_is_refused_naming_it_and_the_held_one_goes_on(high_level):
    hw = high_level
    loaded = hw.counter('trajectories_loaded')
    assert loaded >= 1      # the first test's trajectory is held (run alone: it sends one)
    upper = hw.robot.joint_limits.upper

    def past_the_limit(table):
        table['q'][1200:, 1] = upper[1] + 0.05      # from point 1200 on: past joint 2's upper limit
    before = hw.report().get('rejected.joint_trajectory.limit')
    count = len(hw.states())
    hw.send_trajectory(start_in=0.3, edit=past_the_limit)
    assert hw.run(120, lambda: hw.counter('rejected.joint_trajectory.limit') == 1), (hw.report(), before)
    text = hw.log.read_text()
    assert 'trajectory refused (limit)' in text and 'points[1200]' in text, log_tail(hw.log, 4000)
    hw.send_trajectory(start_in=3600.0)             # an hour ahead: a clock mistake, not a plan
    assert hw.run(60, lambda: hw.counter('rejected.joint_trajectory.stamp') == 1), hw.report()
    assert hw.counter('trajectories_loaded') == loaded
    # the held trajectory went on: its clock moved on through both refusals
    assert hw.run(30, lambda: len(hw.states()) > count + 50)
    later = [s for s in hw.states()[count:] if s.get('phase') in (REENTRY, FOLLOWING, 2)]
    assert later and later[-1]['experiment_time'] > later[0]['experiment_time']


def test_a_drive_state_out_of_range_or_stamped_ahead_is_refused_and_never_acted_on(high_level):
    """One state with a code no drive has, and one e-stop stamped 2 s ahead of the node's clock
    (then the genuine states go on): both refused and counted; the e-stop ahead neither holds
    the arm nor becomes the reference for the order of the genuine states after it."""
    hw = high_level
    holds = hw.counter('holds')
    accepted = hw.counter('accepted.hardware_state')
    hw.publish_state(7.0, time.time_ns())
    assert hw.run(30, lambda: hw.counter('rejected.hardware_state.range') == 1), hw.report()
    hw.publish_state(ESTOP, time.time_ns() + 2_000_000_000)
    assert hw.run(30, lambda: hw.counter('rejected.hardware_state.future') == 1), hw.report()
    # the genuine states after it are taken (a trusted future stamp would refuse them as old)
    assert hw.run(30, lambda: hw.counter('accepted.hardware_state') > accepted + 100), hw.report()
    refusals = {k: v for k, v in hw.report().items() if k.startswith('rejected.hardware_state.')}
    assert refusals['rejected.hardware_state.range'] == '1' and refusals['rejected.hardware_state.future'] == '1', \
        refusals
    assert hw.counter('holds') == holds and hw.report()['drive_state'] == 'applying'


def test_a_second_publisher_of_the_drive_state_makes_the_arm_hold_until_it_leaves(high_level):
    """A rogue on hardware_node/state: its messages and the genuine ones cannot be told apart
    (no message info; cdsm_core/runtime/source_guard.py), so all are refused, counted and the
    rogue named -- and a drive state nobody can trust is taken as "not applying": the arm is
    held where it is.  Once the rogue leaves, the genuine state is taken again and the arm
    resumes from where it is."""
    from sensor_msgs.msg import JointState
    hw = high_level
    holds, resumes = hw.counter('holds'), hw.counter('resumes')
    rogue, pub = hw.rogue(JointState, 'hardware_node/state')
    try:
        def rogue_running():
            msg = JointState(name=['state', 'guard_hold'], position=[RUNNING, 0.0])
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(time.time_ns(), 10**9)
            pub.publish(msg)
            return hw.counter('rejected.hardware_state.second_publisher') > 20 and hw.counter('holds') > holds
        assert hw.run(60, rogue_running), hw.report()
        report = hw.report()
        assert '/rogue' in report['source.hardware_node/state'], report
        assert report['drive_state'] == 'not applying', report
    finally:
        hw.drop_rogue(rogue, pub)
    assert hw.run(60, lambda: hw.counter('resumes') > resumes
                  and hw.report().get('source.hardware_node/state', '').startswith('only')), hw.report()
