"""config/nodes.yaml, docs/GUIDE.md's parameter table and docs/CONFIG.md are generated from the
schemas (cdsm_core/reference_docs.py): regenerated here, they must equal what the checkout holds."""
import dataclasses
import shutil
from pathlib import Path

import pytest
import yaml

from cdsm_core.config import CONTROL_PERIOD, default_of, settings
from cdsm_core.node_parameters import NODES
from cdsm_core.reference_docs import generated_files, main, yaml_value

ROOT = Path(__file__).resolve().parents[1]


def test_generated_files_equal_the_checkout():
    for path, text in generated_files(ROOT).items():
        assert path.read_text(encoding='utf-8') == text, (
            f'{path.relative_to(ROOT)} differs from the schemas: run python -m cdsm_core.reference_docs --write')
    assert main(['--check']) == 0


def test_a_hand_edit_is_caught(tmp_path):
    for name in ('config/nodes.yaml', 'docs/CONFIG.md'):
        (tmp_path / name).parent.mkdir(exist_ok=True)
        shutil.copy(ROOT / name, tmp_path / name)
    guide = (ROOT / 'docs' / 'GUIDE.md').read_text(encoding='utf-8')
    assert '| `watchdog_timeout` | `0.1` |' in guide
    (tmp_path / 'docs' / 'GUIDE.md').write_text(guide.replace('| `watchdog_timeout` | `0.1` |',
                                                              '| `watchdog_timeout` | `0.2` |'), encoding='utf-8')
    yaml_path = tmp_path / 'config' / 'nodes.yaml'
    yaml_path.write_text(yaml_path.read_text().replace('watchdog_timeout: 0.1 ', 'watchdog_timeout: 0.2 '))
    stale = [p for p, text in generated_files(tmp_path).items() if p.read_text(encoding='utf-8') != text]
    assert sorted(p.name for p in stale) == ['GUIDE.md', 'nodes.yaml']       # CONFIG.md untouched


def test_nodes_yaml_holds_every_default_with_its_ros_type():
    """Read as a YAML parser reads it (YAML 1.1, as ROS's parameter files are): every value is
    the schema's default, floats stay floats (a ROS double refuses an integer)."""
    data = yaml.safe_load((ROOT / 'config' / 'nodes.yaml').read_text())
    assert list(data) == list(NODES)
    for node, schema in NODES.items():
        params = data[node]['ros__parameters']
        expected = {f.name: default_of(f) for f, _ in settings(schema)}
        assert params == expected, node
        for name, value in params.items():
            assert type(value) is type(expected[name]), (node, name)


@pytest.mark.parametrize('value', [1e-6, 3.5e-4, 0.004, 120.0, 1e5, -2.5e-12])
def test_floats_render_as_yaml_floats(value):
    assert yaml.safe_load(f'x: {yaml_value(value)}')['x'] == value


def test_the_control_period_is_written_once():
    periods = {node: default_of(next(f for f, _ in settings(schema) if f.name == 'period'))
               for node, schema in NODES.items() if 'period' in {f.name for f in dataclasses.fields(schema)}}
    assert set(periods) == {'trajectory_publisher', 'high_level_controller', 'low_level_controller',
                            'hardware_node', 'robot_state_node'}
    assert set(periods.values()) == {CONTROL_PERIOD}
    offenders = []
    for path in sorted((ROOT / 'cdsm_core').rglob('*.py')) + sorted((ROOT / 'cdsm_ros').rglob('*.py')):
        for number, line in enumerate(path.read_text().splitlines(), 1):
            code = line.split('#')[0]
            if '0.004' in code and path.name != 'config.py':
                offenders.append(f'{path.relative_to(ROOT)}:{number}: {line.strip()}')
    assert not offenders, '\n'.join(offenders)
