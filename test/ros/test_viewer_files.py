"""The viewer files in share/cdsm_ros (Foxglove layout, RViz config) name only topics the graph
publishes, and what the viewers read is there: the hardware node and the robot-state node run
(their own ROS_DOMAIN_ID, ros_domain), a probe lists the graph's topics and takes one
/robot_description, /diagnostics with the per-device statuses, and cable_tensions with length
and rate.  Every process is stopped by its PID."""
import json
import re
from pathlib import Path

import numpy as np
import yaml

from cdsm_core import load_robot
from cdsm_core.io import topics as T
from cdsm_core.model import urdf as U
from test_recorder_player import Procs, wait_for_line

ROOT = Path(__file__).resolve().parents[2]
SHARE = ROOT / 'share' / 'cdsm_ros'


def _topic(path: str) -> str:
    return re.match(r'^(/[A-Za-z0-9_/]+?)(\.|$)', path).group(1)


def layout_topics() -> set[str]:
    """Every topic the Foxglove layout names (topic, topicPath, topicToRender, plot paths,
    the 3D panel's topic keys)."""
    found = set()

    def walk(node, key=None):
        if isinstance(node, dict):
            for k, v in node.items():
                if k == 'topics' and isinstance(v, dict):
                    found.update(_topic(t) for t in v)
                walk(v, k)
        elif isinstance(node, list):
            for v in node:
                walk(v, key)
        elif isinstance(node, str) and key in ('topic', 'topicPath', 'topicToRender', 'value'):
            found.add(_topic(node))
    walk(json.loads((SHARE / 'foxglove_layout.json').read_text()))
    return found


def rviz_topics() -> set[str]:
    found = set()

    def walk(node):
        if isinstance(node, dict):
            for k, v in node.items():
                if 'Topic' in k and isinstance(v, dict) and 'Value' in v:
                    found.add(v['Value'])
                walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)
    walk(yaml.safe_load((SHARE / 'cdsm.rviz').read_text()))
    return found


PROBE = r'''
import json, sys, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_msgs.msg import String
wanted = set(sys.argv[1].split(','))
rclpy.init()
node = rclpy.create_node('viewer_probe')
got = {'devices': {}, 'joints': {}, 'cables': {}}
def on_diag(msg):
    for s in msg.status:
        got['devices'][s.hardware_id] = [s.name, int.from_bytes(s.level, 'little') if isinstance(s.level, bytes) else int(s.level), s.message]
def on_js(msg):
    got['joints'][msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec] = [list(msg.position), list(msg.velocity)]
def on_ct(msg):
    got['cables'][msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec] = [list(msg.position), list(msg.velocity), list(msg.effort)]
def on_desc(msg):
    got['description'] = msg.data
be = QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT)
node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, QoSProfile(depth=50))
node.create_subscription(JointState, '/joint_states', on_js, be)
node.create_subscription(JointState, '/cable_tensions', on_ct, be)
node.create_subscription(String, '/robot_description', on_desc,
                         QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
deadline = time.monotonic() + 90
while time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.05)
    topics = dict(node.get_topic_names_and_types())
    common = set(got['joints']) & set(got['cables'])
    if (wanted <= set(topics) and 'description' in got and len(got['devices']) > 12 and len(common) > 5):
        break
got['topics'] = {k: v for k, v in topics.items()}
got['joints'] = {str(k): v for k, v in got['joints'].items()}
got['cables'] = {str(k): v for k, v in got['cables'].items()}
print('result ' + json.dumps(got), flush=True)
'''


def test_viewer_files_name_only_topics_the_graph_publishes(tmp_path, ros_domain):
    named = layout_topics() | rviz_topics()
    assert {T.ROBOT_DESCRIPTION, T.ROBOT_MARKERS, T.END_EFFECTOR} <= named
    assert named <= set(T.TOPICS), sorted(named - set(T.TOPICS))
    procs = Procs(ros_domain, tmp_path)
    try:
        procs.start('hardware_node', ['-m', 'cdsm_ros.hardware_node'])
        procs.start('robot_state_node', ['-m', 'cdsm_ros.robot_state_node'])
        probe = procs.start('probe', ['-c', PROBE, ','.join(sorted(named))], pipe=True)
        got = json.loads(wait_for_line(probe, 'result ', timeout=120).split(' ', 1)[1])
    finally:
        procs.stop_all()
    topics = got['topics']
    missing = named - set(topics)
    assert not missing, (sorted(missing), (tmp_path / 'hardware_node.log').read_text()[-2000:])
    for name in named:                                  # with the contract's type
        assert topics[name] == [T.TOPICS[name].msgtype], (name, topics[name])

    robot = load_robot(ROOT / 'config' / 'robot.yaml')
    assert got['description'] == U.urdf(robot)
    # one status per drive, load cell and encoder, each its own hardware_id, a source that runs
    devices = {k: v for k, v in got['devices'].items() if ':' in k}
    expected = ({f'drive:motor_{i + 1}' for i in range(robot.m)} | {f'load_cell:{c}' for c in robot.cable_names}
                | {f'encoder:{j}' for j in robot.joint_names})
    assert set(devices) == expected, sorted(devices)
    assert all(level != 3 for _, level, _ in devices.values()), devices      # not STALE: publishing
    assert got['devices']['/hardware_node'][0] == '/hardware_node: loop'
    # cable_tensions: length l(q) and its rate from the same sample's joints
    common = sorted(set(got['joints']) & set(got['cables']))
    assert len(common) > 5
    for stamp in common:
        (q, dq), (length, rate, effort) = got['joints'][stamp], got['cables'][stamp]
        lengths, dl_dq, _ = robot.cable_terms(np.asarray(q))
        np.testing.assert_allclose(length, lengths, atol=1e-12)
        np.testing.assert_allclose(rate, dl_dq @ np.asarray(dq), atol=1e-12)
        assert len(effort) == robot.m


LIVE_TF = r'''
import json, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from geometry_msgs.msg import PoseStamped
from tf2_msgs.msg import TFMessage
rclpy.init()
node = rclpy.create_node('tf_probe')
tfs, poses = {}, {}
def stamp(h):
    return h.stamp.sec * 10**9 + h.stamp.nanosec
def on_tf(msg):
    tfs[stamp(msg.transforms[0].header)] = [[t.header.frame_id, t.child_frame_id,
        [t.transform.translation.x, t.transform.translation.y, t.transform.translation.z,
         t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z, t.transform.rotation.w]]
        for t in msg.transforms]
def on_pose(msg):
    p = msg.pose.position
    poses[stamp(msg.header)] = [p.x, p.y, p.z]
be = QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT)
node.create_subscription(TFMessage, '/tf', on_tf, be)
node.create_subscription(PoseStamped, '/end_effector', on_pose, be)
deadline = time.monotonic() + 60
while time.monotonic() < deadline and len(set(tfs) & set(poses)) < 50:
    rclpy.spin_once(node, timeout_sec=0.05)
common = sorted(set(tfs) & set(poses))
print('result ' + json.dumps({'tf': [tfs[s] for s in common], 'pose': [poses[s] for s in common]}), flush=True)
'''


def test_live_tf_places_the_plug_where_end_effector_says(tmp_path, ros_domain):
    """Only where tf2_msgs imports (not with the PyPI wheels: docs/INTERFACES.md)."""
    import pytest
    pytest.importorskip('tf2_msgs', reason='no tf2_msgs here: the robot-state node publishes no live /tf')
    import pinocchio as pin

    procs = Procs(ros_domain, tmp_path)
    try:
        procs.start('hardware_node', ['-m', 'cdsm_ros.hardware_node'])
        procs.start('robot_state_node', ['-m', 'cdsm_ros.robot_state_node'])
        probe = procs.start('probe', ['-c', LIVE_TF], pipe=True)
        got = json.loads(wait_for_line(probe, 'result ', timeout=90).split(' ', 1)[1])
    finally:
        procs.stop_all()
    assert len(got['tf']) >= 50
    for transforms, position in zip(got['tf'], got['pose']):
        by_child = {child: (parent, row) for parent, child, row in transforms}
        frame, chain = U.PLUG, []
        while frame != U.BASE:
            parent, row = by_child[frame]
            chain.append(row)
            frame = parent
        placement = pin.SE3.Identity()
        for x, y, z, qx, qy, qz, qw in reversed(chain):
            placement = placement * pin.SE3(pin.Quaternion(qw, qx, qy, qz).matrix(), np.array([x, y, z]))
        assert np.max(np.abs(placement.translation - position)) < 1e-9


def test_the_live_tf_message_is_filled_from_the_frame_chain():
    """The robot-state node's /tf message, built without tf2_msgs (a stand-in with its one
    field): frames, stamp and values are the FrameChain's."""
    from types import SimpleNamespace

    from geometry_msgs.msg import TransformStamped

    from cdsm_ros.robot_state_node import RobotStateNode

    class TFMessage:                      # tf2_msgs/TFMessage: transforms[] only
        def __init__(self):
            self.transforms = []

    robot = load_robot(ROOT / 'config' / 'robot.yaml')
    chain = U.FrameChain(robot)
    fake = SimpleNamespace(_tf_msg_class=TFMessage, _transform_class=TransformStamped)
    q = np.array([0.4, -1.1, 0.7])
    msg = RobotStateNode._tf_message(fake, 1_234_567_890_123, chain.pairs, chain.one(q))
    assert [(t.header.frame_id, t.child_frame_id) for t in msg.transforms] == chain.pairs
    assert all((t.header.stamp.sec, t.header.stamp.nanosec) == (1234, 567_890_123) for t in msg.transforms)
    rows = [[t.transform.translation.x, t.transform.translation.y, t.transform.translation.z,
             t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z, t.transform.rotation.w]
            for t in msg.transforms]
    np.testing.assert_allclose(rows, chain.transforms(q)[0], atol=1e-15)
