"""The registry (cdsm_core/control/registry.py) is the one list of laws.

A law is one file + one registry line + its config section: the PD + gravity law's name
appears nowhere else in cdsm_core/, cdsm_ros/ or config/; the CLI, the bring-up and both
controller nodes take their law choices from the registry; no other module lists laws."""
import re
import subprocess
import sys
from pathlib import Path

import pytest

from cdsm_core.config import ConfigError, load_yaml
from cdsm_core.control import registry
from cdsm_core.control.interface import Controller

ROOT = Path(__file__).resolve().parents[2]
SCANNED = ('cdsm_core', 'cdsm_ros', 'config')
TEXT = {'.py', '.yaml', '.yml', '.xml', '.md', '.txt', '.cfg', '.toml', '.json'}


def text_files():
    """What a developer writes: the files generated from the registry and the schemas
    (cdsm_core/reference_docs.py: docs/CONFIG.md, config/nodes.yaml, docs/GUIDE.md's table) list
    every law by themselves."""
    from cdsm_core.reference_docs import generated_files
    generated = set(generated_files(ROOT))
    for folder in SCANNED:
        for path in sorted((ROOT / folder).rglob('*')):
            if (path.is_file() and path.suffix in TEXT and '__pycache__' not in path.parts
                    and path not in generated):
                yield path


def test_pd_gravity_is_one_file_one_registry_line_and_its_config_section():
    name = 'pd_gravity'
    found = {path.relative_to(ROOT).as_posix() for path in text_files() if name in path.read_text()}
    # and, beside its own file, the registry and its section: its section in another robot's
    # controllers file, and its starting rule (cdsm gains), which the registry's laws are
    # checked against (a law without one gets a comment in the file it writes)
    allowed = {'cdsm_core/control/pd_gravity.py', 'cdsm_core/control/registry.py', 'config/controllers.yaml',
               'cdsm_core/control/starting_gains.py'}
    found = {f for f in found if not (f.startswith('config/') and f.count('/') == 2 and f.endswith('/controllers.yaml'))}
    assert {'cdsm_core/control/registry.py', 'config/controllers.yaml'} <= found <= allowed, found
    assert (ROOT / 'cdsm_core/control/pd_gravity.py').is_file()
    lines = [line for line in (ROOT / 'cdsm_core/control/registry.py').read_text().splitlines() if name in line]
    assert len(lines) == 1 and lines[0].strip().startswith('Law('), lines
    yaml_lines = [line for line in (ROOT / 'config/controllers.yaml').read_text().splitlines()
                  if name in line and not line.lstrip().startswith('#')]
    assert yaml_lines == [f'{name}:'], yaml_lines               # the section's key, nothing else
    assert name in load_yaml(ROOT / 'config/controllers.yaml')


def test_no_other_module_lists_the_laws():
    """Two registered law names in one string-literal list or tuple, outside the registry."""
    quoted = '|'.join(re.escape(name) for name in registry.LAWS)
    listing = re.compile(rf"""['"]({quoted})['"]\s*,\s*['"]({quoted})['"]""")
    offenders = [path.relative_to(ROOT).as_posix() for path in text_files()
                 if path.suffix == '.py' and path.name != 'registry.py' and listing.search(path.read_text())]
    assert offenders == []


def test_every_registered_law_builds_from_its_section():
    from cdsm_core import load_robot
    robot = load_robot(ROOT / 'config/robot.yaml')
    config = ROOT / 'config/controllers.yaml'
    for law in registry.LAWS.values():
        cls = law.controller_class()
        assert issubclass(cls, Controller) and cls.level == law.level, law
        assert isinstance(registry.make(law.name, robot, config), cls)
    assert registry.names(registry.HIGH, comparison_only=True) == ('theorem1', 'theorem2', 'pid')
    assert set(registry.DEFAULTS.values()) <= set(registry.LAWS)


def test_unknown_law_wrong_level_and_missing_section_are_named(tmp_path):
    from cdsm_core import load_robot
    robot = load_robot(ROOT / 'config/robot.yaml')
    config = ROOT / 'config/controllers.yaml'
    with pytest.raises(ValueError, match="unknown law 'theorem7'.*theorem1"):
        registry.get('theorem7')
    with pytest.raises(ValueError, match="unknown low-level law 'pid'; expected one of theorem3"):
        registry.make('pid', robot, config, registry.LOW)
    partial = tmp_path / 'controllers.yaml'
    partial.write_text('pid: {K_P: 1.0}\n')
    with pytest.raises(ConfigError, match=r'controllers\.yaml: theorem1: missing required section'):
        registry.make('theorem1', robot, partial)
    with pytest.raises(ConfigError, match=r'controllers\.yaml: pid\.K_I: missing required field'):
        registry.make('pid', robot, partial)


def help_text(*command):
    result = subprocess.run([sys.executable, *command, '--help'], cwd=ROOT, capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    return result.stdout


def test_cli_and_bringup_take_their_choices_from_the_registry():
    choices = '{' + ','.join(registry.names(registry.HIGH) + ('all',)) + '}'
    assert choices in help_text('-m', 'cdsm_core.cli', 'sim')
    assert choices in help_text('-m', 'cdsm_ros.bringup')


def test_nodes_declare_the_registered_laws():
    """The nodes' `law` parameter: choices and default from the registry (their schemas in
    cdsm_core/node_parameters.py; the nodes need a ROS graph to start)."""
    from cdsm_core.config import settings
    from cdsm_core.node_parameters import NODES
    for node, level in (('high_level_controller', registry.HIGH), ('low_level_controller', registry.LOW)):
        law = next((f, s) for f, s in settings(NODES[node]) if f.name == 'law')
        assert law[0].default == registry.DEFAULTS[level] and law[1].choices == registry.names(level), node
        source = (ROOT / 'cdsm_ros' / f'{node}.py').read_text()
        assert f'Parameters = {NODES[node].__name__}' in source and 'p.law' in source, node
        assert f'registry.make(self.law, self.robot, gains_path, registry.{level.upper()})' in source