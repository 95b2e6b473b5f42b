"""The drives' safety settings against the robot config's physical bounds (ROS-free):
SupervisorSettings.check_bounds refuses each setting outside what the config allows, naming
the field and the bound; apply takes nothing when refused; and the cables' breaking load is
a required, checked field of the robot config."""
import copy
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from cdsm_core.config import ConfigError, load_yaml
from cdsm_core.model.robot_file import robot_from_dict
from cdsm_core.node_parameters import HardwareParameters
from cdsm_core.runtime.drive_supervisor import BREAKING_LOAD_FACTOR, SupervisorSettings

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / 'config'


@pytest.fixture(scope='module')
def robot():
    return robot_from_dict(load_yaml(CONFIG / 'robot.yaml'), CONFIG / 'robot.yaml')


def test_the_defaults_are_inside_the_bounds_of_every_shipped_robot():
    from cdsm_core.model.generated import generated_robot
    for robot in (robot_from_dict(load_yaml(CONFIG / 'robot.yaml')),
                  robot_from_dict(load_yaml(CONFIG / 'planar2' / 'robot.yaml')), generated_robot(3)):
        SupervisorSettings().check_bounds(robot)
        HardwareParameters().check_bounds(robot)
        assert robot.cables.breaking_load / BREAKING_LOAD_FACTOR >= 1.25 * robot.cables.tension_max


@pytest.mark.parametrize('changes, field, words', [
    ({'tension_limit': 1e5}, 'tension_limit', 'cables.breaking_load / 2 = 2000 / 2 = 1000 N'),
    ({'tension_limit': 1000.5}, 'tension_limit', 'above cables.breaking_load'),
    ({'tension_limit': 800.0}, 'tension_limit', 'not above the planning maximum cables.tension_bounds.max = 800 N'),
    ({'tension_limit': 100.0}, 'tension_limit', 'planning maximum'),
    ({'torque_limit': 5.0}, 'torque_limit', "above the drive's rated torque drive.torque_limit = 1.27 N m"),
    ({'torque_limit': 1.2701}, 'torque_limit', 'rated torque'),
    ({'torque_limit': 0.5}, 'torque_limit', 'below drive.lead x cables.tension_bounds.max = 0.5093 N m'),
    ({'stale_timeout': 0.1}, 'stale_timeout', 'not below watchdog_timeout = 0.1 s'),
    ({'watchdog_timeout': 0.01}, 'stale_timeout', 'not below watchdog_timeout = 0.01 s'),
])
def test_each_setting_out_of_bounds_is_refused_naming_field_and_bound(robot, changes, field, words):
    settings = dataclasses.replace(HardwareParameters(), **changes)
    with pytest.raises(ConfigError) as info:
        settings.check_bounds(robot, 'hardware_node parameters')
    assert info.value.field == field and words in info.value.message, info.value
    assert str(info.value).startswith('hardware_node parameters: ' + field)


@pytest.mark.parametrize('changes', [{'tension_limit': 1000.0}, {'tension_limit': 800.001},
                                     {'torque_limit': 1.27}, {'torque_limit': 0.6366e-3 * 800},
                                     {'stale_timeout': 0.05, 'watchdog_timeout': 0.06}])
def test_settings_at_the_bounds_are_accepted(robot, changes):
    dataclasses.replace(HardwareParameters(), **changes).check_bounds(robot)


def test_apply_refused_changes_nothing_and_accepted_changes_the_supervisor(robot):
    motor = np.zeros(robot.m)
    tension = np.full(robot.m, 100.0)
    supervisor = SupervisorSettings().supervisor(robot, motor, tension)
    before = (supervisor.tension_limit, supervisor.torque_limit.copy(), supervisor.watchdog_ns)
    with pytest.raises(ConfigError, match='tension_limit'):
        SupervisorSettings(tension_limit=1e5, watchdog_timeout=0.2).apply(supervisor, robot)
    assert (supervisor.tension_limit, supervisor.watchdog_ns) == (before[0], before[2])
    assert np.array_equal(supervisor.torque_limit, before[1])
    SupervisorSettings(tension_limit=900.0, torque_limit=1.0).apply(supervisor, robot)
    assert supervisor.tension_limit == 900.0 and np.allclose(supervisor.torque_limit, 1.0)
    assert np.allclose(supervisor.upper, np.minimum(1.0, robot.drive.lead * 900.0))


def test_the_breaking_load_is_required_and_above_the_planning_maximum():
    data = load_yaml(CONFIG / 'robot.yaml')
    missing = copy.deepcopy(data)
    del missing['cables']['breaking_load']
    with pytest.raises(ConfigError) as info:
        robot_from_dict(missing, 'robot.yaml')
    assert info.value.field == 'cables.breaking_load' and 'missing' in info.value.message
    low = copy.deepcopy(data)
    low['cables']['breaking_load'] = 800.0
    with pytest.raises(ConfigError) as info:
        robot_from_dict(low, 'robot.yaml')
    assert info.value.field == 'cables.breaking_load' and 'tension_bounds.max (800.0 N)' in info.value.message
