"""high_level_controller: Theorem 1 | Theorem 2 | PID (cdsm_core.high_level) + tension distribution (17).

On every joint_states sample (stamp s) it evaluates the reference at s from its buffer of
joint_reference points (published ahead of time, stamped with the time their q_d is for;
Hermite interpolation, see common.ReferenceBuffer), runs ``update`` and publishes
tension_setpoint stamped s (point.time_from_start = experiment time) and ~/state.
Samples older than the first reference point (the experiment has not started) get no
set-point: the hardware holds its initial pose until the cascade starts.
"""
from __future__ import annotations

import time

import numpy as np
from builtin_interfaces.msg import Duration
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from cdsm_core.high_level import LAWS, load_gains, make_high_level
from cdsm_core.robot import load_robot

from . import common as c


class HighLevelController(Node):
    def __init__(self):
        super().__init__('high_level_controller')
        self.law = c.declare(self, 'law', 'theorem1', 'High-level law', choices=LAWS)
        robot_path = c.declare_config(self, 'robot_config', 'robot.yaml', 'Nominal robot model')
        gains_path = c.declare_config(self, 'controller_config', 'controllers.yaml', 'Controller gains')
        period = c.declare(self, 'period', 0.004, 'Nominal sample period [s] (statistics only; '
                           'the law uses the measured dt)', 0.0005, 0.1)
        horizon = c.declare(self, 'max_extrapolation', 0.05, 'Longest extrapolation past the newest '
                            'reference point [s]; beyond it a sample gets no set-point', 0.0, 1.0)
        diag_period = c.declare(self, 'diagnostics_period', 1.0, '/diagnostics period [s]', 0.1, 60.0)
        self.robot = load_robot(robot_path)
        self.ctrl = make_high_level(self.law, self.robot, load_gains(gains_path, self.law), gains_path)
        self.joints = list(self.robot.joint_names)
        zero = np.zeros(self.robot.n)     # warm-up: compile the numba/QP paths before the start
        self.ctrl.reset(0.0, zero, zero)
        self.ctrl.update(0.0, period, zero, zero, zero, zero, zero)
        self.reference = c.ReferenceBuffer(capacity=256, max_extrapolation=horizon)
        self.last_ns = None          # stamp of the last computed sample
        self.no_reference = 0
        self.infeasible = 0

        qos = c.qos_profiles()
        self.msg = JointTrajectory(joint_names=list(self.robot.cable_names))
        self.point = JointTrajectoryPoint()
        self.msg.points = [self.point]
        self.pub = self.create_publisher(JointTrajectory, 'tension_setpoint', qos['stream_pub'])
        self.state_pub = c.StatePublisher(self)
        self.sample_guard = c.InputGuard('joint_states', self.get_logger())
        self.ref_guard = c.InputGuard('joint_reference', self.get_logger())
        self.controller_guard = c.InputGuard('controller', self.get_logger())
        self.stats = c.LoopStats(period)
        self.diag = c.Diagnostics(self, self.stats, [self.sample_guard, self.ref_guard,
                                                     self.controller_guard], diag_period)
        self.diag.extra = lambda: ({'law': self.law, 'no_reference': self.no_reference,
                                    'extrapolated': self.reference.extrapolated,
                                    'infeasible': self.infeasible},
                                   1 if self.infeasible else 0, '')
        # Reference first: a sample must never find a buffer missing points already sent.
        self.create_subscription(JointTrajectory, 'joint_reference', self.on_reference, qos['reference'])
        self.create_subscription(JointState, 'joint_states', self.on_sample, qos['control_sub'])
        self.get_logger().info(f'high level ready: law {self.law}')

    def on_reference(self, msg: JointTrajectory) -> None:
        p = self.ref_guard(c.parse_trajectory_point, c.stamp_ns(msg.header.stamp), msg.joint_names,
                           msg.points, self.joints, ('positions', 'velocities', 'accelerations'))
        if p is not None:
            self.reference.add(p['stamp'], p['time_from_start'], p['positions'], p['velocities'],
                               p['accelerations'])

    def on_sample(self, msg: JointState) -> None:
        started = time.perf_counter()
        stamp, names, fields = c.joint_state_fields(msg)
        s = self.sample_guard(c.parse_joint_state, stamp, names, fields, self.joints,
                              ('position', 'velocity'))
        if s is None:
            return
        reference = self.reference.at(stamp)
        if reference is None:
            self.no_reference += self.last_ns is not None   # before the start it is expected
            return
        t, q_d, dq_d, ddq_d = reference
        self.stats.tick(time.monotonic_ns())
        if self.last_ns is None:
            self.ctrl.reset(t, s['position'], s['velocity'])
            dt = self.stats.nominal
        else:
            dt = (stamp - self.last_ns) * 1e-9
        try:
            out = self.ctrl.update(t, dt, s['position'], s['velocity'], q_d, dq_d, ddq_d)
        except ValueError as exc:          # a bad input the message checks did not catch
            self.controller_guard.reject(c.Rejected('controller', str(exc)))
            return
        self.last_ns = stamp
        self.infeasible += int(out.status) != 0
        c.set_stamp(self.msg.header.stamp, stamp)
        self.point.positions = out.tau0_d.tolist()
        self.point.velocities = out.dtau0_d.tolist()
        self.point.time_from_start = Duration(sec=int(t // 1), nanosec=int((t % 1) * 1e9))
        self.pub.publish(self.msg)
        self.stats.compute(time.perf_counter() - started)
        self.state_pub.publish(stamp, {**out.state, 'status': int(out.status)})

    def run(self, executor) -> None:
        while c.running():
            executor.spin_once(timeout_sec=0.05)
            self.diag.maybe_publish()


def main(args=None) -> int:
    return c.run_node(HighLevelController, args)


if __name__ == '__main__':
    raise SystemExit(main())
