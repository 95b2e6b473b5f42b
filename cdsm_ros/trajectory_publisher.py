"""trajectory_publisher: hands the experiment's reference (cdsm_core.control.trajectory, section 6.2.1)
to the high level ahead of time, as joint_trajectory_controller receives its trajectories.

The whole trajectory is tabulated at start (a point every ``period``).  Nothing is sent
until the graph is up and ready: the hardware's samples arrive, the nodes in
``wait_for_nodes`` are in the graph, joint_trajectory has ``min_subscribers`` subscribers
(the high level, and a recorder), tension_setpoint and motor_command have publishers
(the controllers create them only after building their objects), the nodes of
``wait_for_inputs`` report samples accepted on their inputs (their /diagnostics), and the
recorder has subscribed to ``wait_for_recorded_topics``.  Then experiment time 0
is set ``start_delay`` ahead and the trajectory goes out once on ``joint_trajectory``
(trajectory_msgs/JointTrajectory as the message defines it: header.stamp = the start
time, time_from_start per point; reliable, transient local, so a late subscriber still
gets it).  The high level holds it and samples it at each hardware sample's stamp
(cdsm_core.runtime.held_trajectory): this node is not in the 4 ms cycle, and if it stalls or dies
after sending, the run goes on.

Afterwards it only reports: ~/state at 10 Hz (experiment_time, phase 0 waiting,
1 running, 2 past the end) and /diagnostics.
"""
from __future__ import annotations

import time

from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from cdsm_core.model.robot_file import load_robot
from cdsm_core.control.trajectory import load_path
from cdsm_core.io import topics as T
from cdsm_core.node_parameters import TrajectoryPublisherParameters
from cdsm_core.runtime.loop_stats import LoopStats

from .diagnostics import Diagnostics
from .messages import StatePublisher, set_stamp
from .parameters import declare_parameters
from .qos import qos_profiles
from .spin import run_node, running, spin_until


def trajectory_message(joint_names, table: dict, start_ns: int) -> JointTrajectory:
    """The tabulated trajectory as one JointTrajectory starting at ``start_ns``."""
    msg = JointTrajectory(joint_names=list(joint_names))
    set_stamp(msg.header.stamp, start_ns)
    points = []
    for t, q, dq, ddq in zip(table['t'], table['q'], table['dq'], table['ddq']):
        sec, nanosec = divmod(round(float(t) * 1e9), 1_000_000_000)
        points.append(JointTrajectoryPoint(positions=q.tolist(), velocities=dq.tolist(),
                                           accelerations=ddq.tolist(),
                                           time_from_start=Duration(sec=sec, nanosec=nanosec)))
    msg.points = points
    return msg


class TrajectoryPublisher(Node):
    def __init__(self):
        super().__init__('trajectory_publisher')
        p = declare_parameters(self, TrajectoryPublisherParameters)
        robot_path, experiment_path, diag_period = p.robot_config, p.experiment_config, p.diagnostics_period
        self.period, self.start_delay, self.wait_for = p.period, p.start_delay, p.wait_for_nodes
        self.min_subscribers, self.ready_timeout = p.min_subscribers, p.ready_timeout
        self.recorded = [t for t in p.wait_for_recorded_topics if t]
        # A node in the graph is not yet a matched reader: each listed node must report samples
        # accepted on its input (its /diagnostics 'accepted.<topic>') before the start.
        self.wait_for_inputs = [x for x in p.wait_for_inputs if x]
        self.accepted: dict[str, int] = {}
        robot = load_robot(robot_path)
        trajectory = load_path(experiment_path, robot)
        self.duration = trajectory.duration
        self.joint_names = list(robot.joint_names)
        self.table = trajectory.table(self.period)

        self.pub = self.create_publisher(JointTrajectory, T.relative(T.JOINT_TRAJECTORY_TOPIC),
                                         qos_profiles()['trajectory'])
        self.state_pub = StatePublisher(self)
        self.samples = 0
        self.sample_sub = self.create_subscription(JointState, T.relative(T.JOINT_STATES), self.on_sample,
                                                   qos_profiles()['control_sub'])
        if self.wait_for_inputs:
            self.diag_sub = self.create_subscription(DiagnosticArray, T.DIAGNOSTICS, self.on_diagnostics,
                                                     qos_profiles()['status_sub'])
        self.stats = LoopStats(0.1)
        self.diag = Diagnostics(self, self.stats, [], diag_period)
        self.t0 = None
        self.diag.extra = lambda: ({'phase': self.phase()[1], 'experiment_time': self.experiment_time()}, 0, '')
        self.get_logger().info(f'trajectory ready: {self.duration:.2f} s, {len(self.table["t"])} points; '
                               f'waiting for {", ".join(self.wait_for)}')

    def on_sample(self, msg) -> None:
        self.samples += 1

    def on_diagnostics(self, msg) -> None:
        for status in msg.status:
            node = status.name.split(':', 1)[0].lstrip('/')
            for kv in status.values:
                if kv.key.startswith('accepted.'):
                    try:
                        self.accepted[f'{node}:{kv.key[len("accepted."):]}'] = int(float(kv.value))
                    except ValueError:
                        pass

    def experiment_time(self) -> float:
        return float('nan') if self.t0 is None else (time.time_ns() - self.t0) * 1e-9

    def phase(self) -> tuple[int, str]:
        t = self.experiment_time()
        if self.t0 is None or t < 0.0:
            return 0, 'waiting'
        return (1, 'running') if t <= self.duration else (2, 'past the end')

    def missing(self) -> list[str]:
        names = {name for name, _ in self.get_node_names_and_namespaces()}
        missing = [name for name in self.wait_for if name not in names]
        if self.samples == 0:
            missing.append('joint_states samples')
        if self.count_subscribers(T.relative(T.JOINT_TRAJECTORY_TOPIC)) < self.min_subscribers:
            missing.append(f'{self.min_subscribers} joint_trajectory subscribers')
        for pair in self.wait_for_inputs:
            if self.accepted.get(pair, 0) <= 0:
                node, _, topic = pair.partition(':')
                missing.append(f'{node} receiving {topic}')
        for topic in (T.relative(T.TENSION_SETPOINT), T.relative(T.MOTOR_COMMAND)):
            if self.count_publishers(topic) == 0:
                missing.append(f'a {topic} publisher')
        unrecorded = [topic for topic in self.recorded if not any(
            info.node_name == 'recorder' for info in self.get_subscriptions_info_by_topic(
                self.resolve_topic_name(topic)))]
        if unrecorded:
            missing.append(f'the recorder on {", ".join(unrecorded)}')
        return missing

    def wait_until_ready(self, executor) -> bool:
        start = time.monotonic()
        last_log = start
        while running():
            spin_until(executor, self, time.monotonic_ns() + 100_000_000)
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
        # The samples were only a sign of life: as a 250 Hz reader on the normal scheduler
        # this process would only take CPU from the loop's neighbours.
        self.destroy_subscription(self.sample_sub)
        if self.wait_for_inputs:
            self.destroy_subscription(self.diag_sub)
        started = time.perf_counter()
        msg = trajectory_message(self.joint_names, self.table, 0)     # built first: ~0.1 s of Python
        self.t0 = time.time_ns() + int(self.start_delay * 1e9)
        set_stamp(msg.header.stamp, self.t0)
        self.pub.publish(msg)
        self.stats.compute(time.perf_counter() - started)
        self.get_logger().info(f'graph ready: trajectory sent ({len(self.table["t"])} points, built and '
                               f'sent in {(time.perf_counter() - started) * 1e3:.0f} ms); experiment '
                               f'time 0 in {self.start_delay:.2f} s')
        while running():
            spin_until(executor, self, time.monotonic_ns() + 100_000_000)
            self.stats.tick(time.monotonic_ns())
            code, _ = self.phase()
            self.state_pub.publish(time.time_ns(), {'experiment_time': self.experiment_time(), 'phase': code})
            self.diag.maybe_publish()


def main(args=None) -> int:
    return run_node(TrajectoryPublisher, args)


if __name__ == '__main__':
    raise SystemExit(main())
