"""trajectory_publisher: the experiment's reference (cdsm_core.trajectory, section 6.2.1).

The whole trajectory is tabulated at start (every ``period``).  Nothing is published until
every node is up and ready: the hardware's samples arrive, the nodes in ``wait_for_nodes``
are in the graph, joint_reference has ``min_reference_subscribers`` subscribers (the high
level, and a recorder), and tension_setpoint and motor_command have publishers (the controllers
create them only after building their objects).  Then experiment time 0 is set
``start_delay`` ahead, and point k (q_d, q_d', q_d'' at t_k = k period) goes out on
joint_reference stamped t0 + t_k, ``lead_time`` before that time, so the high level always
holds points on both sides of a sample's stamp and interpolates (common.ReferenceBuffer).
end_effector_reference carries the planned pose for the same stamp.  After the end the final
point is held.  ~/state (10 Hz): experiment_time, phase (1 running, 2 holding the end).
"""
from __future__ import annotations

import time

from builtin_interfaces.msg import Duration
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from cdsm_core.robot import load_robot
from cdsm_core.trajectory import load_path

from . import common as c


class TrajectoryPublisher(Node):
    def __init__(self):
        super().__init__('trajectory_publisher')
        robot_path = c.declare_config(self, 'robot_config', 'robot.yaml', 'Nominal robot model')
        experiment_path = c.declare_config(self, 'experiment_config', 'experiment.yaml', 'Experiment path')
        self.period = c.declare(self, 'period', 0.004, 'Spacing of the reference points [s]', 0.0005, 0.1)
        self.lead = c.declare(self, 'lead_time', 0.02, 'Each point is published this long before '
                              'the time it is for [s]', 0.0, 1.0)
        self.start_delay = c.declare(self, 'start_delay', 0.1, 'Experiment time 0 is this long after '
                                     'the graph is ready [s]', 0.0, 10.0)
        self.wait_for = c.declare(self, 'wait_for_nodes', ['hardware_node', 'high_level_controller',
                                                           'low_level_controller'],
                                  'Nodes (names) that must be in the graph before the start')
        self.min_subscribers = c.declare(self, 'min_reference_subscribers', 1, 'Subscribers '
                                         'joint_reference needs before the start (2 with a recorder)',
                                         0, 100)
        self.ready_timeout = c.declare(self, 'ready_timeout', 120.0, 'Give up (exit 3) if the graph '
                                       'is not ready in this time [s]', 1.0, 3600.0)
        frame_id = c.declare(self, 'frame_id', 'base', 'Frame of end_effector_reference')
        diag_period = c.declare(self, 'diagnostics_period', 1.0, '/diagnostics period [s]', 0.1, 60.0)
        robot = load_robot(robot_path)
        trajectory = load_path(experiment_path, robot)
        self.duration = trajectory.duration
        self.table = trajectory.table(self.period)
        self.poses = [robot.end_effector_placement(q) for q in self.table['q']]

        qos = c.qos_profiles()
        self.msg = JointTrajectory(joint_names=list(robot.joint_names))
        self.point = JointTrajectoryPoint()
        self.msg.points = [self.point]
        self.pub = self.create_publisher(JointTrajectory, 'joint_reference', qos['reference'])
        self.pose = PoseStamped()
        self.pose.header.frame_id = frame_id
        self.pose_pub = self.create_publisher(PoseStamped, 'end_effector_reference', qos['stream_pub'])
        self.state_pub = c.StatePublisher(self)
        self.samples = 0
        self.create_subscription(JointState, 'joint_states', self.on_sample, qos['control_sub'])
        self.stats = c.LoopStats(self.period)
        self.diag = c.Diagnostics(self, self.stats, [], diag_period)
        self.t0 = None
        self.k = 0
        self.diag.extra = lambda: ({'phase': 'waiting' if self.t0 is None else 'running',
                                    'experiment_time': self.k * self.period}, 0, '')
        self.get_logger().info(f'trajectory ready: {self.duration:.2f} s, {len(self.poses)} points; '
                               f'waiting for {", ".join(self.wait_for)}')

    def on_sample(self, msg) -> None:
        self.samples += 1

    def missing(self) -> list[str]:
        names = {name for name, _ in self.get_node_names_and_namespaces()}
        missing = [name for name in self.wait_for if name not in names]
        if self.samples == 0:
            missing.append('joint_states samples')
        if self.count_subscribers('joint_reference') < self.min_subscribers:
            missing.append(f'{self.min_subscribers} joint_reference subscribers')
        for topic in ('tension_setpoint', 'motor_command'):
            if self.count_publishers(topic) == 0:
                missing.append(f'a {topic} publisher')
        return missing

    def publish_point(self, k: int) -> None:
        started = time.perf_counter()
        i = min(k, len(self.poses) - 1)
        t = k * self.period
        stamp = self.t0 + round(t * 1e9)
        c.set_stamp(self.msg.header.stamp, stamp)
        p = self.point
        p.positions, p.velocities, p.accelerations = (self.table[key][i].tolist() for key in ('q', 'dq', 'ddq'))
        p.time_from_start = Duration(sec=int(t), nanosec=int(round((t - int(t)) * 1e9)) % 1_000_000_000)
        self.pub.publish(self.msg)
        placement = self.poses[i]
        position, orientation = self.pose.pose.position, self.pose.pose.orientation
        position.x, position.y, position.z = placement.translation.tolist()
        orientation.x, orientation.y, orientation.z, orientation.w = c.quaternion(placement.rotation)
        c.set_stamp(self.pose.header.stamp, stamp)
        self.pose_pub.publish(self.pose)
        if k % 25 == 0:      # 10 Hz is plenty for progress; saves a 250 Hz stream
            self.state_pub.publish(stamp, {'experiment_time': t, 'phase': 1 if k < len(self.poses) else 2})
        self.stats.compute(time.perf_counter() - started)

    def wait_until_ready(self, executor) -> bool:
        start = time.monotonic()
        last_log = start
        while c.running():
            c.spin_until(executor, self, time.monotonic_ns() + 100_000_000)
            missing = self.missing()
            if not missing:
                return True
            now = time.monotonic()
            if now - start > self.ready_timeout:
                self.get_logger().fatal(f'graph not ready after {self.ready_timeout:.0f} s: missing '
                                        f'{", ".join(missing)}')
                return False
            if now - last_log > 2.0:
                last_log = now
                self.get_logger().info(f'waiting for {", ".join(missing)}')
            self.diag.maybe_publish()
        return False

    def run(self, executor) -> None:
        if not self.wait_until_ready(executor):
            raise SystemExit(3)
        clock = c.Clock()
        self.t0 = time.time_ns() + int(self.start_delay * 1e9)
        self.get_logger().info(f'graph ready: experiment time 0 in {self.start_delay:.2f} s')
        while c.running():
            due = clock.mono(self.t0 + round(self.k * self.period * 1e9) - int(self.lead * 1e9))
            c.spin_until(executor, self, due)
            self.stats.tick(time.monotonic_ns())
            self.publish_point(self.k)
            self.k += 1
            self.diag.maybe_publish()


def main(args=None) -> int:
    return c.run_node(TrajectoryPublisher, args)


if __name__ == '__main__':
    raise SystemExit(main())
