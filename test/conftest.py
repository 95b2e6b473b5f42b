"""Fixtures shared across the test folders: the prototype robot (config/robot.yaml) and the
pose its experiment starts from (q(0) = q_d(0) + initial_offset).  A test module that needs
another robot defines its own ``robot`` fixture, which takes precedence."""
from pathlib import Path

import numpy as np
import pytest

from cdsm_core.config import load_yaml
from cdsm_core.control.trajectory import load_path
from cdsm_core.model.robot_file import robot_from_dict

CONFIG = Path(__file__).resolve().parents[1] / 'config'


@pytest.fixture(scope='module')
def robot():
    return robot_from_dict(load_yaml(CONFIG / 'robot.yaml'), CONFIG / 'robot.yaml')


@pytest.fixture(scope='module')
def q0(robot):
    trajectory = load_path(CONFIG / 'experiment.yaml', robot)
    return trajectory.q0 + np.asarray(trajectory.spec.initial_offset, float)
