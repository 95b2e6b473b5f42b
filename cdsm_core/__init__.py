"""cdsm_core: the ROS-free science of cable-driven serial manipulators (Lou et al., Sensors 2021).

    from cdsm_core import load_robot
    robot = load_robot('config/robot.yaml')
    M = robot.mass_matrix(q); J = robot.structure_matrix(q)
"""
from cdsm_core.config import ConfigError
from cdsm_core.model.generated import generated_config, generated_robot
from cdsm_core.model.robot import Robot
from cdsm_core.model.robot_file import load_robot, robot_from_dict

__all__ = ['ConfigError', 'Robot', 'load_robot', 'robot_from_dict', 'generated_robot',
           'generated_config']
