"""The install layout `ros2 run cdsm_ros <exe>` relies on, checked on a real pip install.

A copy of the source tree (so no build/ or egg-info lands in the checkout) is installed
with ``pip install --no-deps --no-build-isolation --prefix TMP``; then, with
AMENT_PREFIX_PATH=TMP, ament_index_python must find the package, its share/ (package.xml,
config/*.yaml), and every node executable in TMP/lib/cdsm_ros, executable, whose script
really starts the node (a bad parameter makes it exit 2 naming the parameter)."""
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from importlib import metadata

ROOT = Path(__file__).resolve().parents[2]
EXECUTABLES = ('trajectory_publisher', 'high_level_controller', 'low_level_controller', 'hardware_node',
               'robot_state_node')


def installed_record():
    """The running environment's installed cdsm_ros: version and file list (None if absent)."""
    try:
        dist = metadata.distribution('cdsm_ros')
    except metadata.PackageNotFoundError:
        return None
    return dist.version, sorted(str(f) for f in dist.files or ())


@pytest.fixture(scope='module')
def prefix(tmp_path_factory):
    before = installed_record()
    yield _install(tmp_path_factory)
    assert installed_record() == before, 'the layout test changed the running environment'


def _install(tmp_path_factory):
    src = tmp_path_factory.mktemp('src')
    for item in ('setup.py', 'setup.cfg', 'package.xml', 'resource', 'scripts', 'config', 'launch', 'share',
                 'cdsm_core', 'cdsm_ros'):
        source = ROOT / item
        if source.is_dir():
            shutil.copytree(source, src / item, ignore=shutil.ignore_patterns('__pycache__', '*.nbi', '*.nbc'))
        elif source.exists():
            shutil.copy2(source, src / item)
    for item in ('README.md', 'requirements.txt'):
        if (ROOT / item).exists():
            shutil.copy2(ROOT / item, src / item)
    prefix = tmp_path_factory.mktemp('prefix')
    # --ignore-installed: without it pip first uninstalls the copy in the running venv
    # (same package name), and `make test` would leave .venv without cdsm_ros and `cdsm`.
    command = [sys.executable, '-m', 'pip', 'install', '--quiet', '--no-deps', '--ignore-installed',
               '--prefix', str(prefix), '.']
    # Offline first (the venv's setuptools); a setuptools without bdist_wheel (< 70.1, no
    # `wheel` installed) needs pip's isolated build, which fetches setuptools from PyPI.
    proc = subprocess.run(command[:-1] + ['--no-build-isolation', '.'], cwd=src, capture_output=True,
                          text=True, timeout=300)
    if proc.returncode != 0 and 'bdist_wheel' in proc.stdout + proc.stderr:
        proc = subprocess.run(command, cwd=src, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return prefix


def site_packages(prefix: Path) -> Path:
    relative = Path(sysconfig.get_path('purelib')).relative_to(sysconfig.get_paths()['data'])
    return prefix / relative


def test_ament_index_finds_the_package(prefix):
    env = dict(os.environ, AMENT_PREFIX_PATH=str(prefix))
    code = ('from ament_index_python.packages import get_package_prefix, get_package_share_directory\n'
            'print(get_package_prefix("cdsm_ros")); print(get_package_share_directory("cdsm_ros"))')
    proc = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    found_prefix, share = proc.stdout.split()
    assert Path(found_prefix) == prefix
    assert (Path(share) / 'package.xml').is_file()
    for name in ('robot.yaml', 'experiment.yaml', 'nodes.yaml', 'plant.yaml', 'controllers.yaml'):
        assert (Path(share) / 'config' / name).is_file(), name


@pytest.mark.parametrize('name', EXECUTABLES)
def test_each_executable_is_in_lib_and_starts_the_node(prefix, name, ros_domain):
    exe = prefix / 'lib' / 'cdsm_ros' / name
    assert exe.is_file() and os.access(exe, os.X_OK), exe
    assert exe.read_text().startswith('#!/bin/sh')
    # what `ros2 run` does with the environment active: exec the file (a --prefix install
    # has no bin/python3 of its own, so the script takes the python3 on PATH: this venv's)
    env = dict(os.environ, AMENT_PREFIX_PATH=str(prefix), PYTHONPATH=str(site_packages(prefix)),
               PATH=f'{Path(sys.executable).parent}:{os.environ.get("PATH", "/usr/bin:/bin")}',
               ROS_DOMAIN_ID=str(ros_domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    proc = subprocess.run([str(exe), '--ros-args', '-p', 'diagnostics_period:=1000.0'],
                          env=env, capture_output=True, text=True, timeout=60, cwd=prefix)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert 'diagnostics_period' in proc.stderr and 'out of range' in proc.stderr
    # the installed package, not the checkout, was imported
    assert str(ROOT / 'cdsm_ros') not in proc.stderr


def test_the_installed_executable_runs_without_the_venv_activated(ros_domain):
    """`ros2 run cdsm_ros hardware_node` from a shell where the venv is not activated: the
    file in <venv>/lib/cdsm_ros runs the venv's own Python (no VIRTUAL_ENV, no PYTHONPATH,
    a PATH without the venv).  `make test` installs the package into this venv first."""
    exe = Path(sys.prefix) / 'lib' / 'cdsm_ros' / 'hardware_node'
    assert exe.is_file(), f'{exe}: not installed in this environment (make install-self)'
    assert exe.read_text() == (ROOT / 'scripts' / 'hardware_node').read_text(), (
        f'{exe} is an older install than scripts/hardware_node: make install-self')
    env = {'PATH': '/usr/bin:/bin', 'HOME': os.environ.get('HOME', '/tmp'), 'ROS_DOMAIN_ID': str(ros_domain),
           'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    proc = subprocess.run([str(exe), '--ros-args', '-p', 'watchdog_timeout:=1000.0'], env=env,
                          capture_output=True, text=True, timeout=60, cwd='/')
    assert 'ModuleNotFoundError' not in proc.stderr, proc.stderr
    assert proc.returncode == 2, proc.stdout + proc.stderr       # started, and refused the parameter
    assert 'watchdog_timeout' in proc.stderr and 'out of range' in proc.stderr


def test_the_launch_file_is_installed_and_names_what_exists(prefix):
    """launch/cdsm.launch.py for colcon users (no `launch` package here to run it): it is
    installed, compiles, starts only executables of lib/cdsm_ros, and sets only parameters
    the nodes declare."""
    import ast
    import re
    from cdsm_core.config import settings
    from cdsm_core.node_parameters import NODES
    launch = prefix / 'share' / 'cdsm_ros' / 'launch' / 'cdsm.launch.py'
    assert launch.is_file(), launch
    source = launch.read_text()
    compile(source, str(launch), 'exec')
    tree = ast.parse(source)
    names = {node.value for node in ast.walk(tree) if isinstance(node, ast.Constant) and isinstance(node.value, str)}
    executables = set(re.findall(r"executable='(\w+)'", source)) | {n for n in names if n in NODES}
    installed = {p.name for p in (prefix / 'lib' / 'cdsm_ros').iterdir()}
    assert executables and executables <= installed, executables - installed
    for key in ('autostart', 'law'):
        assert any(key in {f.name for f, _ in settings(schema)} for schema in NODES.values()), key
