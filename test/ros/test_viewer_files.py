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
