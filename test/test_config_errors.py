"""Every malformed robot config fails at load time with one ConfigError naming field and file."""
import copy
from pathlib import Path

import pytest
import yaml

from cdsm_core import ConfigError, load_robot
from cdsm_core.config import load_yaml

ROBOT = Path(__file__).resolve().parents[1] / 'config' / 'robot.yaml'


@pytest.fixture(scope='module')
def nominal():
    return load_yaml(ROBOT)


def broken(tmp_path, data, change):
    data = copy.deepcopy(data)
    change(data)
    path = tmp_path / 'robot.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


def pop(mapping, key):
    mapping.pop(key)


CASES = {
    'missing field': (lambda d: pop(d['robot']['links'][1], 'mass'), 'robot.links[1].mass'),
    'missing section': (lambda d: pop(d, 'drive'), 'drive'),
    'wrong shape': (lambda d: d['robot']['links'][0].__setitem__('com', [0.1, 0.2]), 'robot.links[0].com'),
    'wrong shape of a drive vector': (lambda d: d['drive'].__setitem__('lead', [1e-3] * 5), 'drive.lead'),
    'unknown body': (lambda d: d['cables']['routing'][2]['points'][3].__setitem__('body', 'link_9'),
                     'cables.routing[2].points[3].body'),
    'one-point cable': (lambda d: d['cables']['routing'][4].__setitem__(
        'points', d['cables']['routing'][4]['points'][:1]), 'cables.routing[4].points'),
    'non-positive mass': (lambda d: d['robot']['links'][2].__setitem__('mass', 0.0), 'robot.links[2].mass'),
    'negative mass': (lambda d: d['robot']['links'][0].__setitem__('mass', -1.0), 'robot.links[0].mass'),
    'inertia not positive definite': (lambda d: d['robot']['links'][1]['inertia'].__setitem__('izz', -0.01),
                                      'robot.links[1].inertia'),
    'too few cables': (lambda d: d['cables'].__setitem__('routing', d['cables']['routing'][:3]),
                       'cables.routing'),
    'non-numeric value': (lambda d: d['cables'].__setitem__('friction_coefficient', 'lots'),
                          'cables.friction_coefficient'),
    'non-finite value': (lambda d: d['robot']['links'][0].__setitem__('com', [0.0, float('nan'), 0.0]),
                         'robot.links[0].com'),
    'bounds reversed': (lambda d: d['cables']['tension_bounds'].__setitem__('max', 10.0),
                        'cables.tension_bounds.max'),
    'bad axis': (lambda d: d['robot']['links'][0]['joint'].__setitem__('axis', 'w'), 'robot.links[0].joint.axis'),
    # a misspelt key is refused, not ignored (its value would silently keep the default)
    'misspelt key': (lambda d: d['robot']['links'][1]['joint'].__setitem__('orign', {'xyz': [0, 0, 0]}),
                     'robot.links[1].joint.orign'),
    'misspelt key of a cable point': (lambda d: d['cables']['routing'][0]['points'][0].__setitem__('xzy', [0, 0, 0]),
                                      'cables.routing[0].points[0].xzy'),
    'unknown section': (lambda d: d.__setitem__('drives', {}), 'drives'),
    # joint limits are required: every robot states what its arm may do
    'missing joint limits': (lambda d: pop(d['robot']['links'][0]['joint'], 'limits'), 'robot.links[0].joint.limits'),
    'missing acceleration limit': (lambda d: pop(d['robot']['links'][1]['joint']['limits'], 'acceleration'),
                                   'robot.links[1].joint.limits.acceleration'),
    'joint range reversed': (lambda d: d['robot']['links'][2]['joint']['limits'].__setitem__('upper', -2.0),
                             'robot.links[2].joint.limits.upper'),
    'non-positive velocity limit': (lambda d: d['robot']['links'][1]['joint']['limits'].__setitem__('velocity', 0.0),
                                    'robot.links[1].joint.limits.velocity'),
}


@pytest.mark.parametrize('case', sorted(CASES))
def test_bad_config_names_field_and_file(tmp_path, nominal, case):
    change, field = CASES[case]
    path = broken(tmp_path, nominal, change)
    with pytest.raises(ConfigError) as info:
        load_robot(path)
    assert info.value.field == field
    assert str(path) in str(info.value) and field in str(info.value)


def test_missing_file_and_bad_yaml(tmp_path):
    with pytest.raises(ConfigError, match='file not found'):
        load_robot(tmp_path / 'absent.yaml')
    path = tmp_path / 'bad.yaml'
    path.write_text('robot: [unclosed')
    with pytest.raises(ConfigError, match='not valid YAML'):
        load_robot(path)


def test_scientific_notation_reads_as_float(tmp_path, nominal):
    path = broken(tmp_path, nominal, lambda d: None)
    text = path.read_text().replace('stiffness: 50000.0', 'stiffness: 5.0e4')
    path.write_text(text)
    assert load_robot(path).cables.stiffness == 5.0e4


PLANT = ROBOT.parent / 'plant.yaml'
PLANT_CASES = {
    'misspelt key, deep': (lambda d: d['plant']['sensors']['load_cell'].__setitem__('nosie', 0.3),
                           'plant.sensors.load_cell.nosie'),
    'misspelt section': (lambda d: d['plant'].__setitem__('sensor', {}), 'plant.sensor'),
    'missing field': (lambda d: pop(d['plant']['truth'], 'capstan_friction'), 'plant.truth.capstan_friction'),
    'wrong length': (lambda d: d['plant']['truth'].__setitem__('viscous_friction', [0.6, 0.6]),
                     'plant.truth.viscous_friction'),
    'rule across fields': (lambda d: d['plant']['reset'].__setitem__('pretension', 10.0),
                           'plant.reset.pretension'),
    'loop probability': (lambda d: d['plant']['loop'].__setitem__('loss', 1.0), 'plant.loop.loss'),
}


@pytest.mark.parametrize('case', sorted(PLANT_CASES))
def test_bad_plant_config_names_field_and_file(tmp_path, nominal, case):
    """plant.yaml against its schema (cdsm_core/sim/plant_settings.py: PlantSettings): a misspelt key
    is refused, not ignored (the value it meant to set would silently keep its default)."""
    from cdsm_core.sim.plant import Plant
    change, field = PLANT_CASES[case]
    data = copy.deepcopy(load_yaml(PLANT))
    change(data)
    path = tmp_path / 'plant.yaml'
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as info:
        Plant.from_config(nominal, load_yaml(path), plant_path=path)
    assert info.value.field == field
    assert str(path) in str(info.value)
