"""ros2 launch cdsm_ros cdsm.launch.py [law:=theorem1] -- for colcon users with an apt ROS 2.

The graph `cdsm run` starts, as launch_ros nodes: the managed hardware node and controllers
(started unconfigured, then each configured, and activated once it is inactive: a controller
active before the drives only waits for samples), the robot-state node, the recorder (bag in
bags/run_<date>) and, last, the trajectory publisher.  Parameters from the installed
config/nodes.yaml.  (This machine has no `launch` package: the file is compiled by a test
and checked for the executables and parameters it names, not run.)
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, RegisterEventHandler
from launch.events import matches_action
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import LifecycleNode, Node
from launch_ros.event_handlers import OnStateTransition
from launch_ros.events.lifecycle import ChangeState
from lifecycle_msgs.msg import Transition

MANAGED = ('hardware_node', 'low_level_controller', 'high_level_controller')


def generate_launch_description():
    params = os.path.join(get_package_share_directory('cdsm_ros'), 'config', 'nodes.yaml')
    law = LaunchConfiguration('law')
    managed = {name: LifecycleNode(package='cdsm_ros', executable=name, name=name, namespace='',
                                   parameters=[params, {'autostart': False}]
                                   + ([{'law': law}] if name == 'high_level_controller' else []),
                                   output='screen') for name in MANAGED}
    actions = [DeclareLaunchArgument('law', default_value='theorem1', description='high-level law'),
               *managed.values()]
    for name, node in managed.items():
        actions.append(EmitEvent(event=ChangeState(lifecycle_node_matcher=matches_action(node),
                                                   transition_id=Transition.TRANSITION_CONFIGURE)))
    for node in managed.values():        # each activates once configured (inactive)
        activate = EmitEvent(event=ChangeState(lifecycle_node_matcher=matches_action(node),
                                               transition_id=Transition.TRANSITION_ACTIVATE))
        actions.append(RegisterEventHandler(OnStateTransition(target_lifecycle_node=node, goal_state='inactive',
                                                              entities=[activate])))
    actions += [Node(package='cdsm_ros', executable='robot_state_node', parameters=[params], output='screen'),
                Node(package='cdsm_ros', executable='recorder', output='screen'),
                Node(package='cdsm_ros', executable='trajectory_publisher', parameters=[params], output='screen')]
    return LaunchDescription(actions)
