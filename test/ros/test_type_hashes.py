"""The bags' type hashes against rclpy's: a process publishes every message type the bags
carry (that rclpy can import here) and prints the topic_type_hash rclpy reports for each
publisher; the recorder's bag of those topics and a headless bag (cdsm sim's writer) carry
the same hash in each MCAP channel's metadata (as rosbag2 Jazzy writes it) and in
metadata.yaml.  /rosout is recorded too.  Each test its own ROS_DOMAIN_ID (ros_domain)."""
import json
import signal
import time
from pathlib import Path

import yaml
from mcap.reader import make_reader

from cdsm_core.io import topics as T
from cdsm_core.sim import experiment, recording
from test_recorder_player import Procs, recorder_argv, wait_for_line, wait_for_log

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / 'config'

# every type of the topic contract with a Python module in the wheels (tf2_msgs has none)
TYPES = sorted({t.msgtype for t in T.TOPICS.values()} - {T.TF_MESSAGE})

HASHES = r'''
import importlib, json, sys, time
import rclpy
types = sys.argv[1].split(',')
rclpy.init()
node = rclpy.create_node('hash_probe')
pubs = []
for k, msgtype in enumerate(types):
    package, kind, name = msgtype.split('/')
    cls = getattr(importlib.import_module(f'{package}.{kind}'), name)
    pubs.append((msgtype, f'/probe_{k}', node.create_publisher(cls, f'/probe_{k}', 10), cls))
hashes = {msgtype: str(node.get_publishers_info_by_topic(topic)[0].topic_type_hash) for msgtype, topic, _, _ in pubs}
print('hashes ' + json.dumps(hashes), flush=True)
node.get_logger().info('hash probe publishing')
end = time.monotonic() + 60
while time.monotonic() < end:
    for _, _, pub, cls in pubs:
        pub.publish(cls())
    rclpy.spin_once(node, timeout_sec=0.05)
'''


def _channel_hashes(bag: Path) -> dict[str, tuple[str, str]]:
    """topic -> (schema name, topic_type_hash) of every MCAP channel of the bag."""
    (mcap_file,) = bag.glob('*.mcap')
    with open(mcap_file, 'rb') as f:
        summary = make_reader(f).get_summary()
    return {ch.topic: (summary.schemas[ch.schema_id].name, ch.metadata.get('topic_type_hash', ''))
            for ch in summary.channels.values()}


def _yaml_hashes(bag: Path) -> dict[str, str]:
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    return {t['topic_metadata']['name']: t['topic_metadata']['type_description_hash']
            for t in info['topics_with_message_count']}


def test_recorded_and_headless_bags_carry_the_hashes_rclpy_reports(tmp_path, ros_domain):
    procs = Procs(ros_domain, tmp_path)
    out = tmp_path / 'recorded'
    try:
        probe = procs.start('probe', ['-c', HASHES, ','.join(TYPES)], pipe=True)
        rclpy_hashes = json.loads(wait_for_line(probe, 'hashes ', timeout=60).split(' ', 1)[1])
        rec = procs.start('recorder', recorder_argv(out, 'discovery_period:=0.1'))
        for k in range(len(TYPES)):
            wait_for_log(rec.log_path, f'recording /probe_{k} ', timeout=60)
        wait_for_log(rec.log_path, 'recording /rosout ', timeout=60)
        time.sleep(1.0)
        rec.send_signal(signal.SIGINT)
        assert rec.wait(timeout=20) == 0, rec.log_path.read_text()
    finally:
        procs.stop_all()
    assert set(rclpy_hashes) == set(TYPES)
    assert all(h.startswith('RIHS01_') for h in rclpy_hashes.values()), rclpy_hashes
    channels = _channel_hashes(out)
    in_yaml = _yaml_hashes(out)
    for k, msgtype in enumerate(TYPES):
        schema, digest = channels[f'/probe_{k}']
        assert schema == msgtype
        assert digest == rclpy_hashes[msgtype], (msgtype, digest, rclpy_hashes[msgtype])
        assert in_yaml[f'/probe_{k}'] == rclpy_hashes[msgtype]
    # /rosout is recorded, with rclpy's hash
    assert channels['/rosout'] == (T.LOG, rclpy_hashes[T.LOG])
    meta = yaml.safe_load((out / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['custom_data']['cdsm.source'] == 'graph' and meta['custom_data']['cdsm.commit']

    # a headless bag: the same hash for every type it shares with rclpy
    files = experiment.ExperimentFiles(CONFIG / 'robot.yaml', CONFIG / 'experiment.yaml',
                                       CONFIG / 'controllers.yaml', CONFIG / 'plant.yaml')
    bag = recording.write_bag(experiment.run_law('theorem1', files, duration=0.1), tmp_path / 'headless')
    headless = _channel_hashes(bag)
    checked = 0
    for topic, (schema, digest) in headless.items():
        assert digest.startswith('RIHS01_'), (topic, digest)
        if schema in rclpy_hashes:
            assert digest == rclpy_hashes[schema], (topic, schema)
            checked += 1
    assert checked >= len(headless) - 2        # all but /tf and /tf_static (tf2_msgs: no wheel)
    assert {T.TF, T.TF_STATIC, T.ROBOT_DESCRIPTION} <= set(headless)


def test_recorder_names_the_run_from_the_nodes_parameters(tmp_path, ros_domain):
    """cdsm.law and cdsm.config_sha256 from the high level's and the hardware node's parameters:
    the same digest as a headless run of the same config files."""
    from cdsm_core.control import registry
    from cdsm_core.io.provenance import config_digest

    procs = Procs(ros_domain, tmp_path)
    out = tmp_path / 'named'
    try:
        procs.start('hardware_node', ['-m', 'cdsm_ros.hardware_node'])
        procs.start('high_level_controller', ['-m', 'cdsm_ros.high_level_controller', '--ros-args',
                                              '-p', 'law:=theorem2'])
        rec = procs.start('recorder', recorder_argv(out, 'discovery_period:=0.1', "topics:=['/joint_states']"))
        wait_for_log(rec.log_path, 'custom data: law theorem2', timeout=90)
        rec.send_signal(signal.SIGINT)
        assert rec.wait(timeout=20) == 0, rec.log_path.read_text()
    finally:
        procs.stop_all()
    custom = yaml.safe_load((out / 'metadata.yaml').read_text())['rosbag2_bagfile_information']['custom_data']
    assert custom['cdsm.law'] == 'theorem2' != registry.DEFAULTS[registry.HIGH]
    files = [CONFIG / 'robot.yaml', CONFIG / 'experiment.yaml', CONFIG / 'controllers.yaml', CONFIG / 'plant.yaml']
    assert custom['cdsm.config_sha256'] == config_digest(files)
    assert custom['cdsm.source'] == 'graph' and custom['cdsm.commit']


def test_a_recorded_run_carries_tf_and_the_robot_description(tmp_path, ros_domain):
    """No node publishes /tf here (no tf2_msgs wheel): the recorder writes it from /joint_states,
    and its plug is where the robot-state node's /end_effector says, to 1e-9 m, stamp by stamp.
    The recording runs until the bag itself holds more than 100 stamps with both (read from its
    flushed chunks while it records), however slowly the machine lets the graph start."""
    import numpy as np
    import pinocchio as pin
    from rosbags.highlevel import AnyReader

    from bag_progress import flushed_messages
    from cdsm_core import load_robot
    from cdsm_core.model import urdf as U

    def stamp_ns(header) -> int:
        return header.stamp.sec * 10**9 + header.stamp.nanosec

    def both_so_far() -> int:
        got = flushed_messages(out, {T.TF, T.END_EFFECTOR})
        tf = {stamp_ns(m.transforms[0].header) for m in got.get(T.TF, [])}
        return len(tf & {stamp_ns(m.header) for m in got.get(T.END_EFFECTOR, [])})

    procs = Procs(ros_domain, tmp_path)
    out = tmp_path / 'frames'
    wanted = 150
    try:
        procs.start('hardware_node', ['-m', 'cdsm_ros.hardware_node'])
        procs.start('robot_state_node', ['-m', 'cdsm_ros.robot_state_node'])
        procs.start('high_level_controller', ['-m', 'cdsm_ros.high_level_controller'])
        rec = procs.start('recorder', recorder_argv(
            out, 'discovery_period:=0.1', 'flush_period:=0.25',
            "topics:=['/joint_states','/end_effector','/robot_description']"))
        wait_for_log(rec.log_path, 'custom data: law', timeout=90)
        wait_for_log(rec.log_path, 'recording /end_effector', timeout=60)
        deadline = time.monotonic() + 120
        while (found := both_so_far()) < wanted:
            assert rec.poll() is None, rec.log_path.read_text()
            assert time.monotonic() < deadline, (f'after 120 s the bag holds {found} stamps with both /tf '
                                                 f'and /end_effector', rec.log_path.read_text()[-3000:])
            time.sleep(0.25)
        rec.send_signal(signal.SIGINT)
        assert rec.wait(timeout=20) == 0, rec.log_path.read_text()
    finally:
        procs.stop_all()
    robot = load_robot(CONFIG / 'robot.yaml')
    with AnyReader([out]) as reader:
        by_topic = {}
        for conn, _, raw in reader.messages():
            by_topic.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
    assert [m.data for m in by_topic[T.ROBOT_DESCRIPTION]] == [U.urdf(robot)]   # the node's, recorded
    assert len(by_topic[T.TF_STATIC]) == 1
    poses = {m.header.stamp.sec * 10**9 + m.header.stamp.nanosec: m.pose.position for m in by_topic[T.END_EFFECTOR]}
    compared, worst = 0, 0.0
    for msg in by_topic[T.TF]:
        stamp = msg.transforms[0].header.stamp.sec * 10**9 + msg.transforms[0].header.stamp.nanosec
        if stamp not in poses:
            continue
        by_child = {t.child_frame_id: t for t in msg.transforms}
        frame, chain = U.PLUG, []
        while frame != U.BASE:
            chain.append(by_child[frame])
            frame = by_child[frame].header.frame_id
        placement = pin.SE3.Identity()
        for t in reversed(chain):
            tr, r = t.transform.translation, t.transform.rotation
            placement = placement * pin.SE3(pin.Quaternion(r.w, r.x, r.y, r.z).matrix(), np.array([tr.x, tr.y, tr.z]))
        p = poses[stamp]
        worst = max(worst, float(np.max(np.abs(placement.translation - [p.x, p.y, p.z]))))
        compared += 1
    assert compared > 100, compared
    assert worst < 1e-9, worst
