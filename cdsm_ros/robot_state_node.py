"""robot_state_node: end_effector and robot_markers from joint_states and cable_tensions.

Any driver's samples become the robot's picture here, so a real arm's driver needs to
publish only joint_states and cable_tensions: every ``joint_states`` sample gives one
``end_effector`` (geometry_msgs/PoseStamped, the plug pose through the nominal kinematics,
Robot.end_effector_placement) stamped with the sample's own stamp, published in the
callback; ``robot_markers`` (visualization_msgs/MarkerArray, cdsm_ros/markers.py: links and
cable segments coloured by tension) goes out at ``marker_rate`` from the newest joints and
tensions.  Inputs are matched by joint / cable *name*, in any order (a message without names
is taken in the robot config's order); a sample with a missing, unknown or repeated name,
the wrong length, a non-finite value or a stamp that does not advance is rejected and
counted in /diagnostics.

Nothing in the 4 ms cycle reads these topics (the analysis computes the plug pose from
joint_states itself, cdsm_core/io/analysis/tracking.py), so this node runs on the normal scheduler
(the bring-up starts it so): a starved viewer cannot stall the control loop or spoil a
metric.

``/robot_description`` (std_msgs/String, reliable, transient local, depth 1, as
robot_state_publisher offers it): the URDF generated from ``robot_config``
(cdsm_core/model/urdf.py), published once at start.  ``/tf`` (base -> link_1 .. link_n ->
plug, one TFMessage per joint_states sample with its stamp) and ``/tf_static`` (the cable
attachment frames, transient local) go out only where ``tf2_msgs`` imports: the PyPI wheels
have no tf2_msgs (docs/INTERFACES.md says why it is not built here); the bags carry /tf in
any case (the recorder records it when published, cdsm sim writes it).
"""
from __future__ import annotations

import math
import time

import numpy as np
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState
from visualization_msgs.msg import MarkerArray

from cdsm_core.io.cdr import pose_template
from cdsm_core.io.cdr_read import JointStateReader, from_raw
from cdsm_core.model import urdf as U
from cdsm_core.model.robot_file import load_robot
from cdsm_core.runtime.hardware_interface import name_order
from cdsm_core.node_parameters import RobotStateParameters
from cdsm_core.runtime.input_checks import InputGuard, Rejected, check_stamp, check_vector
from cdsm_core.runtime.loop_stats import LoopStats

from .diagnostics import Diagnostics
from .markers import MarkerBuilder
from .messages import pose_row, set_stamp
from .parameters import declare_parameters
from .qos import qos_profiles
from .spin import run_node, running, wait_and_take


def parse_named(ns: int, names, fields: dict, expected: list[str], key: str, last_ns: int | None) -> dict:
    """A JointState's ``key`` field in the order of ``expected``, matched by name (empty names:
    already in that order); stamp, names, length and finiteness checked (Rejected if not)."""
    check_stamp(ns, last_ns)
    values = check_vector(fields[key], len(expected), key)
    if len(names):
        if len(names) != len(values):
            raise Rejected('length', f'{len(names)} names for {len(values)} {key} values')
        order = name_order(names, expected, key)
        if order is not None:
            values = values[order]
    return {'stamp': ns, key: values}


class RobotStateNode(Node):
    def __init__(self):
        super().__init__('robot_state_node')
        p = declare_parameters(self, RobotStateParameters)
        robot_path, self.frame_id, marker_rate = p.robot_config, p.frame_id, p.marker_rate
        period, diag_period = p.period, p.diagnostics_period
        self.take_period = p.take_period
        self.robot = load_robot(robot_path)
        self.joints = list(self.robot.joint_names)
        self.cables = list(self.robot.cable_names)
        self.q = None               # newest joint positions, config order
        self.q_ns = 0
        self.tension = None         # newest cable tensions, config order
        self.markers = MarkerBuilder(self.robot, self.frame_id) if marker_rate > 0 else None
        zero = np.zeros(self.robot.n)
        if self.markers is not None:   # compiles the cable-geometry path now, not in the loop
            self.markers.build(0, zero, np.zeros(self.robot.m))
        self.robot.end_effector_placement(zero)
        self.marker_period_ns = int(1e9 / marker_rate) if marker_rate > 0 else 0

        qos = qos_profiles()
        self.pose_template = pose_template(self.frame_id)     # end_effector as pre-serialized CDR
        self.pose_pub = self.create_publisher(PoseStamped, 'end_effector', qos['stream_pub'])
        self.marker_pub = self.create_publisher(MarkerArray, 'robot_markers', 1)
        self.inputs = {topic: InputGuard(topic, self.get_logger())
                       for topic in ('joint_states', 'cable_tensions')}
        self.stats = LoopStats(period)
        self.diag = Diagnostics(self, self.stats, list(self.inputs.values()), diag_period)
        self.publish_description(qos)
        # raw inputs read in their bytes (cdsm_core/io/cdr_read.py); a queue deep enough for
        # the samples of one take_period and some
        self.handled = 0
        depth = max(10, 4 * int(math.ceil(self.take_period / period)))
        sub_qos = qos['control_sub']
        sub_qos.depth = max(sub_qos.depth, depth)
        self.parse_joints = from_raw(JointStateReader(), parse_named)
        self.parse_tensions = from_raw(JointStateReader(), parse_named)
        self.create_subscription(JointState, 'joint_states', self.on_joints, sub_qos, raw=True)
        self.create_subscription(JointState, 'cable_tensions', self.on_tensions, sub_qos, raw=True)
        self.get_logger().info(f'robot state ready: end_effector per joint_states sample, markers '
                               f'{marker_rate:g} Hz, frame {self.frame_id!r}')

    def on_joints(self, raw: bytes) -> None:
        self.handled += 1
        parsed = self.inputs['joint_states'](self.parse_joints, raw, self.joints, 'position')
        if parsed is None:
            return
        started = time.perf_counter()
        self.stats.tick(time.monotonic_ns())
        stamp = parsed['stamp']
        self.q, self.q_ns = parsed['position'], stamp
        placement = self.robot.end_effector_placement(self.q)
        self.pose_pub.publish(self.pose_template.one(stamp, [pose_row(placement)]))
        if self.tf_pub is not None:
            self.publish_tf(stamp, self.q)
        self.stats.compute(time.perf_counter() - started)

    def publish_description(self, qos) -> None:
        """/robot_description once (latched); /tf_static once and the /tf publisher if tf2_msgs imports."""
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import String

        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.description_pub = self.create_publisher(String, 'robot_description', latched)
        self.description_pub.publish(String(data=U.urdf(self.robot)))
        self.tf_pub = None
        try:
            from tf2_msgs.msg import TFMessage
        except ImportError:
            self.get_logger().info('tf2_msgs is not installed: no live /tf (the bags carry it)')
            return
        from geometry_msgs.msg import TransformStamped
        self._tf_msg_class, self._transform_class = TFMessage, TransformStamped
        self.chain = U.FrameChain(self.robot)
        # reliable, keep last 100: what tf2_ros's TransformBroadcaster offers and its listeners ask for
        self.tf_pub = self.create_publisher(TFMessage, 'tf', QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
        static_pub = self.create_publisher(TFMessage, 'tf_static', latched)
        self._static_pub = static_pub
        items = U.static_transforms(self.robot)
        static_pub.publish(self._tf_message(time.time_ns(), [(p, ch) for p, ch, _ in items],
                                            [row for _, _, row in items]))

    def _tf_message(self, stamp: int, pairs, rows):
        msg = self._tf_msg_class()
        for (parent, child), row in zip(pairs, rows):
            t = self._transform_class()
            set_stamp(t.header.stamp, stamp)
            t.header.frame_id, t.child_frame_id = parent, child
            tr, rot = t.transform.translation, t.transform.rotation
            tr.x, tr.y, tr.z, rot.x, rot.y, rot.z, rot.w = (float(v) for v in row)
            msg.transforms.append(t)
        return msg

    def publish_tf(self, stamp: int, q) -> None:
        self.tf_pub.publish(self._tf_message(stamp, self.chain.pairs, self.chain.one(q)))

    def on_tensions(self, raw: bytes) -> None:
        self.handled += 1
        parsed = self.inputs['cable_tensions'](self.parse_tensions, raw, self.cables, 'effort')
        if parsed is not None:
            self.tension = parsed['effort']

    def run(self, executor) -> None:
        next_marker = time.monotonic_ns()
        while running():
            wait_and_take(executor, self.take_period, lambda: self.handled, 0.05)
            now = time.monotonic_ns()
            if (self.markers is not None and now >= next_marker and self.q is not None
                    and self.tension is not None):
                next_marker = now + self.marker_period_ns
                self.marker_pub.publish(self.markers.build(self.q_ns, self.q, self.tension))
            self.diag.maybe_publish()


def main(args=None) -> int:
    return run_node(RobotStateNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
