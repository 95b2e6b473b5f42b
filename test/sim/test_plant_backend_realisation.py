"""The plant backend on a realisation of the uncertainty set (hardware_config: uncertainty_config,
realisation, held_out): the same plant the campaign builds for that seed, its truth, and the
malformed settings it refuses at configure, naming the file and the field."""
from pathlib import Path

import numpy as np
import pytest
import yaml

from cdsm_core.config import ConfigError, load_yaml
from cdsm_core.control.trajectory import load_path
from cdsm_core.model.robot_file import robot_from_dict
from cdsm_core.runtime.hardware_interface import Truth, offers_truth
from cdsm_core.sim.plant import Plant
from cdsm_core.sim.plant_backend import PlantBackend
from cdsm_core.sim.uncertainty import draw, load_uncertainty

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / 'config'
PERIOD = 0.004
HELD_OUT = load_uncertainty(CONFIG / 'uncertainty.yaml').seeds.held_out.seeds


@pytest.fixture(scope='module')
def robot():
    return robot_from_dict(load_yaml(CONFIG / 'robot.yaml'), CONFIG / 'robot.yaml')


def settings(robot, hardware_config='', seed=None):
    """What the hardware node hands a backend (config/nodes.yaml's defaults)."""
    return {'robot_config': str(CONFIG / 'robot.yaml'), 'plant_config': str(CONFIG / 'plant.yaml'),
            'hardware_config': str(hardware_config) if hardware_config else '', 'seed': seed,
            'torque_limit': robot.drive.torque_limit, 'tension_limit': 1.25 * robot.cables.tension_max,
            'hold_stiffness': 0.05, 'hold_damping': 5.0e-3}


def config_file(tmp_path, **keys) -> Path:
    path = tmp_path / 'hardware.yaml'
    path.write_text(yaml.safe_dump(keys))
    return path


def campaign_plant(robot, seed):
    """The plant cdsm_core/study/campaign.py run_task builds for a seed."""
    robot_data, plant_data = load_yaml(CONFIG / 'robot.yaml'), load_yaml(CONFIG / 'plant.yaml')
    real = draw(load_uncertainty(CONFIG / 'uncertainty.yaml'), seed, robot_data, plant_data, robot.plane_axes)
    return real, Plant.from_config(real.robot_data, real.plant_data, plant_path=CONFIG / 'plant.yaml',
                                   nominal=robot)


def test_a_realisation_is_the_campaigns_plant_for_that_seed(robot, tmp_path):
    seed = HELD_OUT.start
    path = config_file(tmp_path, uncertainty_config=str(CONFIG / 'uncertainty.yaml'), realisation=seed,
                       held_out=True)
    backend = PlantBackend()
    backend.configure(robot, PERIOD, settings(robot, path))
    real, expected = campaign_plant(robot, seed)
    got = backend.plant
    assert backend.realisation.seed == seed and backend.realisation.drawn == real.drawn
    assert got.seed == expected.seed == real.plant_data['plant']['seed']       # the sensor noise too
    assert np.array_equal(got.true_robot.parameters(), expected.true_robot.parameters())
    for name in ('stiffness', 'rest_lengths', 'rotor_inertia', 'cable_damping', 'capstan_friction'):
        assert np.array_equal(getattr(got, name), getattr(expected, name)), name
    assert np.array_equal(got.true_robot.viscous_friction, expected.true_robot.viscous_friction)
    assert np.array_equal(got.true_robot.cables.point_local, expected.true_robot.cables.point_local)
    # and not plant.yaml's default truth
    default = PlantBackend()
    default.configure(robot, PERIOD, settings(robot))
    assert not np.array_equal(default.plant.stiffness, got.stiffness)
    # the same samples as the campaign's plant stepped alike
    trajectory = load_path(CONFIG / 'experiment.yaml', robot)
    q0 = trajectory.q0 + real.initial_offset
    first = backend.activate(q0)
    expected.reset(q0)
    assert np.array_equal(first.joint_position, expected.measure().joint_position)
    tau = expected.holding_torque.copy()
    backend.write(tau)
    for _ in range(5):
        sample = backend.read()
        expected.step(tau, PERIOD)
        assert np.array_equal(sample.joint_position, expected.measure().joint_position)
        assert np.array_equal(sample.cable_tension, expected.measure().cable_tension)
    truth = backend.truth()
    assert isinstance(truth, Truth) and offers_truth(backend)
    state = backend.plant.state
    assert truth.stamp_ns == sample.stamp_ns
    assert np.array_equal(truth.joint_position, state.q) and np.array_equal(truth.cable_tension, state.tau0)
    assert not np.array_equal(truth.joint_position, sample.joint_position)     # the encoders are noisy


def test_a_relative_uncertainty_config_is_taken_from_the_files_folder(robot, tmp_path):
    (tmp_path / 'u.yaml').write_text((CONFIG / 'uncertainty.yaml').read_text())
    backend = PlantBackend()
    backend.configure(robot, PERIOD, settings(robot, config_file(tmp_path, uncertainty_config='u.yaml',
                                                                 realisation=3)))
    assert backend.realisation.seed == 3


@pytest.mark.parametrize('keys, field, words', [
    ({'realisaton': 100000}, 'realisaton', 'unknown field'),
    ({'uncertainty_config': str(CONFIG / 'uncertainty.yaml'), 'realisation': -1}, 'realisation', '>= 0'),
    ({'uncertainty_config': str(CONFIG / 'uncertainty.yaml'), 'realisation': 'one'}, 'realisation',
     'must be an integer'),
    ({'uncertainty_config': str(CONFIG / 'uncertainty.yaml'), 'realisation': 1.5}, 'realisation',
     'must be an integer'),
    ({'uncertainty_config': str(CONFIG / 'uncertainty.yaml')}, 'realisation', 'missing'),
    ({'realisation': 100000}, 'uncertainty_config', 'missing'),
    ({'uncertainty_config': 'nowhere.yaml', 'realisation': 100000}, 'uncertainty_config', 'no such file'),
    ({'uncertainty_config': str(CONFIG / 'uncertainty.yaml'), 'realisation': 5, 'held_out': True},
     'realisation', 'not a held-out seed'),
    ({'uncertainty_config': str(CONFIG / 'uncertainty.yaml'), 'realisation': 100000, 'held_out': 'yes'},
     'held_out', 'true or false'),
    ({'held_out': True}, 'held_out', 'without a realisation'),
])
def test_malformed_settings_are_refused_naming_the_field(robot, tmp_path, keys, field, words):
    path = config_file(tmp_path, **keys)
    backend = PlantBackend()
    with pytest.raises(ConfigError, match=words) as info:
        backend.configure(robot, PERIOD, settings(robot, path))
    assert info.value.field == field and info.value.path == str(path)
    assert backend.plant is None and not backend.active          # nothing built, nothing moves


def test_a_realisation_keeps_its_own_noise_seed(robot, tmp_path):
    path = config_file(tmp_path, uncertainty_config=str(CONFIG / 'uncertainty.yaml'), realisation=100000)
    with pytest.raises(ConfigError, match='must stay -1') as info:
        PlantBackend().configure(robot, PERIOD, settings(robot, path, seed=7))
    assert info.value.field == 'realisation'


def test_without_a_hardware_config_the_plant_is_plant_yamls(robot):
    backend = PlantBackend()
    backend.configure(robot, PERIOD, settings(robot))
    assert backend.realisation is None
    plant = Plant.from_config(load_yaml(CONFIG / 'robot.yaml'), load_yaml(CONFIG / 'plant.yaml'))
    assert np.array_equal(backend.plant.stiffness, plant.stiffness) and backend.plant.seed == plant.seed


def test_a_truth_is_matched_by_name():
    from cdsm_core.runtime.input_checks import Rejected
    truth = Truth(4, ('j2', 'j1'), np.array([2.0, 1.0]), np.array([20.0, 10.0]), ('c2', 'c1'),
                  np.array([200.0, 100.0]))
    back = truth.aligned(('j1', 'j2'), ('c1', 'c2'))
    assert back.joint_position.tolist() == [1.0, 2.0] and back.joint_velocity.tolist() == [10.0, 20.0]
    assert back.cable_tension.tolist() == [100.0, 200.0] and back.stamp_ns == 4
    assert truth.aligned(('j2', 'j1'), ('c2', 'c1')) is truth
    with pytest.raises(Rejected, match='missing'):
        truth.aligned(('j1', 'j3'), ('c1', 'c2'))
    assert not offers_truth(object())
