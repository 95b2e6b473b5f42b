"""The topic contract of a run: every topic's name, message type and field layout, in one place.

The nodes (``cdsm_ros``) publish and subscribe under these names, the headless writer
(:func:`cdsm_core.sim.recording.write_bag`) writes them, the recorder checks what it
records against them, and the analysis (:mod:`cdsm_core.io.analysis`) reads them.  README
("Topics") is the human-readable table of the same contract; ``test/io/test_topics.py``
keeps the two in step and checks the headless and the recorded reference bags against it.

Names are given as a node in the root namespace resolves them (``/joint_states``), the way
a bag stores them.  A node passes rclpy :func:`relative` names (``joint_states``), resolved
in its namespace, or :func:`private` ones (``~/command_receipts``) for the topics under its
own name; every node's named values go out on :data:`STATE` (``~/state`` -> ``/<node>/state``).
A namespaced run (``/robot1/joint_states``) is found by the analysis by suffix.

No ROS import: message types are the rosbags/ROS 2 names (``sensor_msgs/msg/JointState``).
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

__all__ = [
    'JOINT_STATE', 'JOINT_TRAJECTORY', 'POSE_STAMPED', 'DIAGNOSTIC_ARRAY', 'MARKER_ARRAY',
    'JOINT_STATES', 'CABLE_TENSIONS', 'MOTOR_STATES', 'END_EFFECTOR', 'JOINT_TRAJECTORY_TOPIC',
    'JOINT_REFERENCE', 'END_EFFECTOR_REFERENCE', 'TENSION_SETPOINT', 'MOTOR_COMMAND',
    'COMMAND_RECEIPTS', 'TRUTH', 'TRUTH_TENSIONS', 'ANALYSIS_ONLY', 'ROBOT_MARKERS', 'HARDWARE_STATE', 'HIGH_STATE', 'LOW_STATE', 'HIGH_GAINS', 'LOW_GAINS',
    'TRAJECTORY_STATE', 'DIAGNOSTICS', 'TF_MESSAGE', 'STRING', 'LOG', 'TF', 'TF_STATIC', 'ROBOT_DESCRIPTION',
    'ROSOUT', 'STATE', 'GAINS', 'Topic', 'TOPICS', 'relative', 'private',
    'layout_problems',
]

# ----------------------------------------------------------------------------- message types
JOINT_STATE = 'sensor_msgs/msg/JointState'
JOINT_TRAJECTORY = 'trajectory_msgs/msg/JointTrajectory'
POSE_STAMPED = 'geometry_msgs/msg/PoseStamped'
DIAGNOSTIC_ARRAY = 'diagnostic_msgs/msg/DiagnosticArray'
MARKER_ARRAY = 'visualization_msgs/msg/MarkerArray'
TF_MESSAGE = 'tf2_msgs/msg/TFMessage'
STRING = 'std_msgs/msg/String'
LOG = 'rcl_interfaces/msg/Log'

# ----------------------------------------------------------------------------- topic names
JOINT_STATES = '/joint_states'
CABLE_TENSIONS = '/cable_tensions'
MOTOR_STATES = '/motor_states'
END_EFFECTOR = '/end_effector'
JOINT_TRAJECTORY_TOPIC = '/joint_trajectory'    # the name JOINT_TRAJECTORY is the message type
JOINT_REFERENCE = '/joint_reference'
END_EFFECTOR_REFERENCE = '/end_effector_reference'
TENSION_SETPOINT = '/tension_setpoint'
MOTOR_COMMAND = '/motor_command'
COMMAND_RECEIPTS = '/hardware_node/command_receipts'
# The simulation's exact state (a backend with truth(), e.g. the plant's): for analysis only.
# Two messages, because a JointState's filled arrays each have one entry per name and the
# robot has n joints but m cables: joints on TRUTH, input tensions on TRUTH_TENSIONS.
TRUTH = '/hardware_node/truth'
TRUTH_TENSIONS = '/hardware_node/truth_tensions'
#: topics no controller may subscribe to (test/ros/test_truth.py checks the sources and the graph)
ANALYSIS_ONLY = (TRUTH, TRUTH_TENSIONS)
ROBOT_MARKERS = '/robot_markers'
HARDWARE_STATE = '/hardware_node/state'
HIGH_STATE = '/high_level_controller/state'
LOW_STATE = '/low_level_controller/state'
HIGH_GAINS = '/high_level_controller/gains'   # the law's live gains: at activation and each accepted change
LOW_GAINS = '/low_level_controller/gains'
TRAJECTORY_STATE = '/trajectory_publisher/state'
DIAGNOSTICS = '/diagnostics'
TF = '/tf'
TF_STATIC = '/tf_static'
ROBOT_DESCRIPTION = '/robot_description'
ROSOUT = '/rosout'

#: The private name of every node's named values (resolves to /<node>/state).
STATE = '~/state'
GAINS = '~/gains'


@dataclass(frozen=True)
class Topic:
    """One topic of the contract.

    ``fields``: the message's array fields that carry data, with what they carry (SI units);
    every array field not listed is left empty.  For a JointState that is ``position``,
    ``velocity``, ``effort``; for a one-point JointTrajectory the point's ``positions``,
    ``velocities``, ``accelerations``, ``effort``; for a PoseStamped ``position`` and
    ``orientation``.  Each filled array has one entry per name."""
    name: str
    msgtype: str
    publisher: str                      # the node that publishes it ('every node': /diagnostics)
    names: str = ''                     # what name[] / joint_names[] hold
    fields: Mapping[str, str] = field(default_factory=dict)


_NAMED = {'position': 'the value of each name'}

#: Every topic of a run, by its root-namespace name.
TOPICS: dict[str, Topic] = {t.name: t for t in (
    Topic(JOINT_STATES, JOINT_STATE, 'hardware_node', 'joint_1..n',
          {'position': 'q [rad]', 'velocity': "q' [rad/s]"}),
    Topic(CABLE_TENSIONS, JOINT_STATE, 'hardware_node', 'cable_1..m',
          {'position': 'cable length l(q) from the measured joints (nominal kinematics) [m]',
           'velocity': "its rate l' = (dl/dq) q' [m/s]",
           'effort': 'measured input tension tau0 [N]'}),
    Topic(MOTOR_STATES, JOINT_STATE, 'hardware_node', 'motor_1..m',
          {'position': 'motor angle [rad]', 'velocity': 'motor speed [rad/s]',
           'effort': 'applied torque [N m]'}),
    Topic(END_EFFECTOR, POSE_STAMPED, 'robot_state_node', '',
          {'position': 'plug position from the measured joints [m]',
           'orientation': 'quaternion x, y, z, w'}),
    Topic(JOINT_TRAJECTORY_TOPIC, JOINT_TRAJECTORY, 'trajectory_publisher', 'joint_1..n',
          {'positions': 'q_d [rad]', 'velocities': "q_d' [rad/s]", 'accelerations': "q_d'' [rad/s^2]"}),
    Topic(JOINT_REFERENCE, JOINT_TRAJECTORY, 'high_level_controller', 'joint_1..n',
          {'positions': 'q_d [rad]', 'velocities': "q_d' [rad/s]", 'accelerations': "q_d'' [rad/s^2]"}),
    Topic(END_EFFECTOR_REFERENCE, POSE_STAMPED, 'high_level_controller', '',
          {'position': 'planned plug position [m]', 'orientation': 'quaternion x, y, z, w'}),
    Topic(TENSION_SETPOINT, JOINT_TRAJECTORY, 'high_level_controller', 'cable_1..m',
          {'positions': 'tau0_d [N]', 'velocities': "tau0_d' [N/s]"}),
    Topic(MOTOR_COMMAND, JOINT_STATE, 'low_level_controller', 'motor_1..m',
          {'effort': 'tau_m [N m]'}),
    Topic(COMMAND_RECEIPTS, JOINT_STATE, 'hardware_node', 'command_1..k (k varies, may be 0)',
          {'position': 'latency: arrival - its sample stamp [s]',
           'velocity': "age: this tick's stamp - its sample stamp [s]"}),
    Topic(TRUTH, JOINT_STATE, 'hardware_node', 'joint_1..n',
          {'position': 'true q of the simulation [rad]', 'velocity': "true q' [rad/s]"}),
    Topic(TRUTH_TENSIONS, JOINT_STATE, 'hardware_node', 'cable_1..m',
          {'effort': 'true input tension tau0 of the simulation [N]'}),
    Topic(ROBOT_MARKERS, MARKER_ARRAY, 'robot_state_node'),
    Topic(TF, TF_MESSAGE, 'robot_state_node', 'frames base, link_1..n, plug (cdsm_core/model/urdf.py)'),
    Topic(TF_STATIC, TF_MESSAGE, 'robot_state_node', 'the cable attachment frames <cable>_point_<j>'),
    Topic(ROBOT_DESCRIPTION, STRING, 'robot_state_node', 'the URDF (cdsm_core/model/urdf.py)'),
    Topic(ROSOUT, LOG, 'every node'),
    Topic(HARDWARE_STATE, JOINT_STATE, 'hardware_node', 'named values', _NAMED),
    Topic(HIGH_STATE, JOINT_STATE, 'high_level_controller', 'named values', _NAMED),
    Topic(LOW_STATE, JOINT_STATE, 'low_level_controller', 'named values', _NAMED),
    Topic(TRAJECTORY_STATE, JOINT_STATE, 'trajectory_publisher', 'named values', _NAMED),
    Topic(HIGH_GAINS, JOINT_STATE, 'high_level_controller', 'named values (K_D.1, rho, ...)', _NAMED),
    Topic(LOW_GAINS, JOINT_STATE, 'low_level_controller', 'named values (K_s.1, ...)', _NAMED),
    Topic(DIAGNOSTICS, DIAGNOSTIC_ARRAY, 'every node'),
)}


def relative(name: str) -> str:
    """'/joint_states' -> 'joint_states': the name a node gives rclpy (resolved in its namespace)."""
    if name not in TOPICS:
        raise KeyError(f'{name!r} is not a topic of the contract (cdsm_core/io/topics.py)')
    return name[1:]


def private(name: str) -> str:
    """'/hardware_node/command_receipts' -> '~/command_receipts': the name the publishing node
    gives rclpy for a topic under its own name."""
    topic = TOPICS.get(name)
    prefix = f'/{topic.publisher}/' if topic is not None else ''
    if topic is None or not name.startswith(prefix):
        raise KeyError(f'{name!r} is not a private topic of the contract (cdsm_core/io/topics.py)')
    return '~/' + name[len(prefix):]


# TopicData attribute that holds each contract field (the reader names the trajectory point's
# arrays like the JointState's)
_ATTRIBUTE = {'position': 'position', 'velocity': 'velocity', 'effort': 'effort',
              'positions': 'position', 'velocities': 'velocity', 'accelerations': 'acceleration',
              'orientation': 'orientation'}
_ARRAYS = {JOINT_STATE: ('position', 'velocity', 'effort'),
           JOINT_TRAJECTORY: ('positions', 'velocities', 'accelerations', 'effort'),
           POSE_STAMPED: ('position', 'orientation')}


def layout_problems(data: Mapping[str, object]) -> list[str]:
    """What in ``data`` (topic -> :class:`cdsm_core.io.bag_reader.TopicData`, as ``read_bag``
    returns it) breaks the contract: a contract topic of another type, an array field the
    contract fills left empty (unless the topic has no names at all, as a tick without command
    receipts), or one it leaves empty filled.  Topics outside the contract are not judged."""
    problems = []
    for name, got in data.items():
        topic = TOPICS.get(name)
        if topic is None:
            continue
        if got.msgtype != topic.msgtype:
            problems.append(f'{name}: type {got.msgtype}, the contract says {topic.msgtype}')
            continue
        for array in _ARRAYS.get(topic.msgtype, ()):
            filled = getattr(got, _ATTRIBUTE[array]) is not None
            if array in topic.fields and not filled and (got.names or topic.msgtype == POSE_STAMPED):
                problems.append(f'{name}: {array} is empty, the contract fills it ({topic.fields[array]})')
            elif array not in topic.fields and filled:
                problems.append(f'{name}: {array} is filled, the contract leaves it empty')
    return problems
