"""Node start-up and pieces that need no running graph: parameter files, markers, the safe hold."""
import copy
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
NODES = ('trajectory_publisher', 'high_level_controller', 'low_level_controller', 'hardware_node',
         'robot_state_node')


def run_node(name, params: dict, domain: int, timeout: float = 60.0):
    path = Path(os.environ.get('TMPDIR', '/tmp')) / f'cdsm_params_{name}_{domain}.yaml'
    path.write_text(yaml.safe_dump(params))
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, '-m', f'cdsm_ros.{name}', '--ros-args', '--params-file', str(path)],
                          env=env, cwd=ROOT, capture_output=True, text=True, timeout=timeout)
    path.unlink()
    return proc


def test_nodes_yaml_lists_every_node_in_the_standard_form():
    data = yaml.safe_load((ROOT / 'config' / 'nodes.yaml').read_text())
    assert set(data) == set(NODES)
    for name in NODES:
        assert isinstance(data[name]['ros__parameters'], dict)
    assert data['high_level_controller']['ros__parameters']['law'] in ('theorem1', 'theorem2', 'pid')
    assert data['hardware_node']['ros__parameters']['watchdog_timeout'] == 0.1


@pytest.mark.parametrize('node, key, value, words', [
    ('hardware_node', 'watchdog_timeout', 'fast', ['watchdog_timeout', 'wrong type']),
    ('hardware_node', 'period', 5.0, ['period', 'out of range']),
    ('hardware_node', 'watchdog_timeout', 1, ['watchdog_timeout', 'wrong type']),   # int for a double
    ('high_level_controller', 'law', 'theorem7', ['law', 'theorem1']),
    ('low_level_controller', 'controller_config', '/nonexistent.yaml', ['controller_config', 'no such file']),
    ('trajectory_publisher', 'start_delay', -1.0, ['start_delay', 'out of range']),
    ('hardware_node', 'hardware_backend', 'no_such_package.driver:Driver', ['hardware_backend', 'does not import']),
    ('hardware_node', 'hardware_backend', 'cdsm_core.sim.plant:Plant', ['hardware_backend', 'does not implement']),
    ('hardware_node', 'hardware_config', '/nonexistent.yaml', ['hardware_config', 'no such file']),
    ('robot_state_node', 'marker_rate', 100.0, ['marker_rate', 'out of range']),
])
def test_malformed_parameter_file_fails_before_any_motion_naming_the_parameter(node, key, value, words, ros_domain):
    data = yaml.safe_load((ROOT / 'config' / 'nodes.yaml').read_text())
    params = copy.deepcopy(data)
    params[node]['ros__parameters'][key] = value
    proc = run_node(node, {node: params[node]}, domain=ros_domain)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    message = proc.stderr
    for word in words:
        assert word in message, message
    assert 'ready' not in proc.stdout + proc.stderr      # never got as far as building / publishing


def test_markers_colour_cables_by_tension():
    from visualization_msgs.msg import Marker

    from cdsm_core.model.robot_file import load_robot
    from cdsm_core.control.trajectory import load_path
    from cdsm_ros.markers import MarkerBuilder, tension_colour
    robot = load_robot(ROOT / 'config' / 'robot.yaml')
    q = load_path(ROOT / 'config' / 'experiment.yaml', robot).q0
    low, high = robot.cables.tension_min, robot.cables.tension_max
    array = MarkerBuilder(robot, 'base').build(123, q, np.array([low, high, low, high, 0.5 * (low + high), high]))
    links, joints, cables = array.markers
    assert links.type == Marker.LINE_STRIP and len(links.points) == robot.n + 2
    assert cables.type == Marker.LINE_LIST and len(cables.points) == 2 * robot.cables.n_segments
    assert len(cables.colors) == len(cables.points)
    first = cables.colors[0]                  # cable 1 leaves its drive at tau_min: blue
    assert (first.r, first.g, first.b) == pytest.approx((0.0, 0.0, 1.0))
    tip = robot.end_effector_placement(q).translation
    assert (links.points[-1].x, links.points[-1].z) == pytest.approx((tip[0], tip[2]))
    assert all(m.header.stamp.nanosec == 123 for m in array.markers)
    colours = tension_colour(np.array([low, high, 1e9, -5.0]), low, high)
    assert np.allclose(colours[:, :3], [[0, 0, 1], [1, 0, 0], [1, 0, 0], [0, 0, 1]])


def test_quick_stop_hold_keeps_the_plant_still():
    """The safe state on the real plant model: from static balance the hold keeps q within
    1 mrad and every cable taut for 1 s; an arm moving at 0.3 rad/s per joint stops within
    0.1 rad and comes to rest (a cable may go slack for a moment during that abrupt stop)."""
    from cdsm_core.config import load_yaml
    from cdsm_core.sim.plant import Plant
    from cdsm_core.model.robot_file import robot_from_dict
    from cdsm_core.control.trajectory import load_path
    from cdsm_core.runtime.drive_supervisor import Supervisor
    data = load_yaml(ROOT / 'config' / 'robot.yaml')
    robot = robot_from_dict(data)
    q0 = load_path(ROOT / 'config' / 'experiment.yaml', robot).q0
    plant = Plant.from_config(data, load_yaml(ROOT / 'config' / 'plant.yaml'))
    for dq0, tolerance in ((np.zeros(3), 1e-3), (np.array([0.3, -0.3, 0.3]), 0.1)):
        plant.reset(q0, dq0)
        m = plant.measure()
        sup = Supervisor(0.1, robot.drive.torque_limit, 1000.0, robot.drive.lead, 0.05, 5e-3,
                           m.motor_position, m.cable_tension)
        q = []
        for _ in range(250):
            m = plant.measure()
            plant.step(sup.torque(0, m.motor_position, m.motor_velocity, m.cable_tension), 0.004)
            q.append(plant.state.q)
            assert plant.state.tau0.max() < 1000.0
            if not dq0.any():
                assert plant.state.tau0.min() > 0.0
        assert np.ptp(np.array(q), axis=0).max() < tolerance
        assert np.abs(plant.state.dq).max() < 0.05 and plant.state.tau0.min() > 0.0


def test_a_kernel_compiled_after_the_warm_up_is_reported_once():
    """compiled_in_loop compares each numba kernel's signatures with the warm-up's."""
    from cdsm_core.runtime.loop_stats import numba_kernels
    from cdsm_ros.diagnostics import compiled_in_loop
    import cdsm_core.sim.plant  # noqa: F401 -- loads the kernels

    class Node:
        def __init__(self):
            self.errors = []

        def get_logger(self):
            return type('L', (), {'error': lambda _, text: self.errors.append(text)})()
    kernels = numba_kernels()
    assert 'cdsm_core.sim.plant_kernels._integrate' in kernels
    node = Node()
    node._kernels = {name: (kernel, len(kernel.signatures)) for name, kernel in kernels.items()}
    assert compiled_in_loop(node) == []
    kernel, count = node._kernels['cdsm_core.sim.plant_kernels._sensor_kernel']
    node._kernels['cdsm_core.sim.plant_kernels._sensor_kernel'] = (kernel, count - 1)   # as if it compiled since
    assert compiled_in_loop(node) == ['cdsm_core.sim.plant_kernels._sensor_kernel']
    compiled_in_loop(node)
    assert len(node.errors) == 1 and 'compiled inside the loop' in node.errors[0]


@pytest.mark.parametrize('kind', ['JointState', 'JointTrajectory'])
def test_pre_serialized_messages_are_what_rclpy_reads(kind):
    """The nodes' FixedPublisher bytes deserialize, with rclpy itself, to the same message."""
    import rclpy
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory
    from cdsm_ros.messages import FixedPublisher
    rclpy.init(args=[])
    node = rclpy.create_node('serializer_check')
    try:
        rng = np.random.default_rng(3)
        names = ['a', 'b', 'c']
        arrays = [rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)]
        sent = []
        msg_class = JointState if kind == 'JointState' else JointTrajectory
        pub = FixedPublisher(node, msg_class, 'check', names, (3, 3, 3), 10)
        pub.pub.publish = sent.append
        pub.publish(1_797_000_000_123_456_789, *arrays)
        msg = deserialize_message(sent[0], msg_class)
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1_797_000_000, 123_456_789)
        if kind == 'JointState':
            assert list(msg.name) == names
            got = [msg.position, msg.velocity, msg.effort]
        else:
            assert list(msg.joint_names) == names and len(msg.points) == 1
            point = msg.points[0]
            assert (point.time_from_start.sec, point.time_from_start.nanosec) == (0, 0)
            got = [point.positions, point.velocities, point.accelerations]
        for a, b in zip(got, arrays):
            assert np.array_equal(np.array(a), b)
        with pytest.raises(ValueError, match='expected 3'):
            pub.publish(1, np.zeros(2), np.zeros(3), np.zeros(3))
    finally:
        node.destroy_node()
        rclpy.shutdown()


def test_middleware_environment_leaves_shared_memory_out_and_keeps_the_discovery_range():
    from cdsm_ros.transport import UDP_LOOPBACK_PROFILE, middleware_environment
    # any range but LOCALHOST: Fast DDS's builtin transports, UDPv4 only
    assert middleware_environment({}) == {'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4'}
    assert middleware_environment({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}) == {
        'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4'}
    # LOCALHOST (rmw_fastrtps would add shared memory): loopback UDP by profile, peers kept
    for env in ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'ROS_STATIC_PEERS': '10.0.0.2'},
                {'ROS_LOCALHOST_ONLY': '1', 'ROS_STATIC_PEERS': '10.0.0.2'}):
        got = middleware_environment(env)
        assert got['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET' and got['ROS_LOCALHOST_ONLY'] is None
        assert got['ROS_STATIC_PEERS'] == '10.0.0.2;127.0.0.1'
        profile = Path(got['FASTRTPS_DEFAULT_PROFILES_FILE'])
        assert profile.name == UDP_LOOPBACK_PROFILE and profile.is_file()
        text = profile.read_text()
        assert '<address>127.0.0.1</address>' in text and 'SHM' not in text
        assert '<useBuiltinTransports>false</useBuiltinTransports>' in text
    # the user's own choice wins
    for name in ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE', 'FASTDDS_BUILTIN_TRANSPORTS'):
        assert middleware_environment({name: 'x', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}) == {}


def test_robot_state_node_matches_inputs_by_name_in_any_order():
    """end_effector from a joint_states sample whose joints come in another order (matched by
    name, stamped with the sample), the markers' tensions likewise; a sample naming an
    unknown joint is rejected and counted, and publishes nothing."""
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import JointState
    from cdsm_core.model.robot_file import load_robot
    from cdsm_ros.robot_state_node import RobotStateNode
    robot = load_robot(ROOT / 'config' / 'robot.yaml')
    rclpy.init(args=[])
    node = RobotStateNode()
    try:
        sent = []
        def published(raw):             # the node publishes pre-serialized CDR: read it as rclpy does
            msg = deserialize_message(raw, PoseStamped)
            sent.append((msg.header.stamp.sec, msg.header.stamp.nanosec, msg.pose.position.x, msg.pose.position.z))
        node.pose_pub.publish = published
        q = np.array([0.4, -0.9, -0.7])
        order = [2, 0, 1]
        msg = JointState(name=[robot.joint_names[i] for i in order], position=q[order].tolist(),
                         velocity=[0.0] * 3)
        msg.header.stamp.sec, msg.header.stamp.nanosec = 1_797_000_000, 4_000_000
        node.on_joints(serialize_message(msg))
        tip = robot.end_effector_placement(q).translation
        assert sent == [(1_797_000_000, 4_000_000, pytest.approx(tip[0], abs=1e-12),
                         pytest.approx(tip[2], abs=1e-12))]
        assert np.array_equal(node.q, q)
        tension = np.arange(1.0, robot.m + 1)
        cables = JointState(name=list(robot.cable_names)[::-1], effort=tension[::-1].tolist())
        cables.header.stamp.sec = 1_797_000_000
        cables.header.stamp.nanosec = 4_000_000
        node.on_tensions(serialize_message(cables))
        assert np.array_equal(node.tension, tension)
        bad = JointState(name=['joint_1', 'joint_2', 'elbow'], position=[0.0] * 3)
        bad.header.stamp.sec, bad.header.stamp.nanosec = 1_797_000_000, 8_000_000
        node.on_joints(serialize_message(bad))
        assert len(sent) == 1 and node.inputs['joint_states'].rejected == {'names': 1}
    finally:
        node.destroy_node()
        rclpy.shutdown()


def test_one_quaternion_convention_for_the_graph_and_the_headless_bags():
    """The nodes' single pose (cdsm_ros.messages.quaternion) and the headless loop's batch
    (Robot.end_effector_poses) give the same four numbers, w >= 0, for rotations whose
    Pinocchio quaternion has w < 0 too (both signs are the same rotation)."""
    import pinocchio as pin
    from cdsm_core.model.robot_file import load_robot
    from cdsm_ros.messages import quaternion
    robot = load_robot(ROOT / 'config' / 'robot.yaml')
    rng = np.random.default_rng(7)
    negative = 0
    for _ in range(200):
        axis = rng.normal(size=3)
        R = pin.exp3(axis / np.linalg.norm(axis) * rng.uniform(0.0, 2 * np.pi))
        mine = np.array(quaternion(R))
        pin_q = pin.Quaternion(R)
        negative += pin_q.w < 0
        assert mine[3] >= 0.0
        assert np.allclose(pin.Quaternion(mine[3], *mine[:3]).toRotationMatrix(), R, atol=1e-12)
    assert negative > 0            # the case exists: Pinocchio's own sign would differ
    Q = rng.uniform(-0.5, 0.5, size=(20, robot.n))
    rows = robot.end_effector_poses(Q)
    for q, row in zip(Q, rows):
        assert np.allclose(quaternion(robot.end_effector_placement(q).rotation), row[3:], atol=1e-12)
