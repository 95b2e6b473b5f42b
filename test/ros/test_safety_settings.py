"""The hardware node's safety settings through `cdsm param set`, with a real hardware node
(its own ROS_DOMAIN_ID, localhost): while inactive, a value outside what the robot config
allows is refused naming the field and the bound (exit 1) and changes nothing; an accepted
one is in force in the supervisor and the backend alike (both in /diagnostics); a backend
that cannot take new limits refuses the change; and a parameter file out of bounds fails
configure naming the field."""
import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

from cdsm_core.runtime.hardware_interface import HardwareInterface
from cdsm_core.sim.plant_backend import PlantBackend
from test_graph import Probe, ROOT, ros_env, stop
from test_managed import cdsm

HERE = Path(__file__).resolve().parent


class NoSetLimits(PlantBackend):
    """The plant behind a driver that cannot take new limits (the interface's default)."""
    set_limits = HardwareInterface.set_limits


def start_hardware(domain: int, log: Path, *params: str) -> subprocess.Popen:
    env = dict(ros_env(domain), PYTHONPATH=os.pathsep.join([str(ROOT), str(HERE), os.environ.get('PYTHONPATH', '')]))
    cmd = [sys.executable, '-m', 'cdsm_ros.hardware_node', '--ros-args', '--params-file',
           str(ROOT / 'config' / 'nodes.yaml'), '-p', 'diagnostics_period:=0.2', *params]
    return subprocess.Popen(cmd, env=env, stdout=open(log, 'w'), stderr=subprocess.STDOUT, cwd=ROOT,
                            start_new_session=True)


def diag(probe) -> dict:
    return probe.diagnostics.get('/hardware_node: loop', {})


def limits(values: dict):
    """(supervisor torque limits, tension limit, backend torque limits, tension limit) of /diagnostics."""
    return (ast.literal_eval(values['torque_limit']), float(values['tension_limit']),
            ast.literal_eval(values['backend_torque_limit']), float(values['backend_tension_limit']))


@pytest.fixture(scope='module')
def inactive(module_ros_domain, tmp_path_factory):
    """A hardware node, started and then deactivated (drives holding, settings may change)."""
    domain = module_ros_domain
    log = tmp_path_factory.mktemp('safety') / 'hardware_node.log'
    proc = start_hardware(domain, log)
    probe = Probe(domain)
    try:
        if not probe.spin(180, until=lambda: 'backend_torque_limit' in diag(probe)):
            pytest.fail(f'the hardware node did not start (exit code {proc.poll()}, heard '
                        f'{list(probe.diagnostics)}): {log.read_text()[-3000:]}')
        done = cdsm(domain, 'lifecycle', 'hardware_node', 'deactivate')
        assert done.returncode == 0 and 'now inactive' in done.stdout, done.stdout + done.stderr
        yield {'domain': domain, 'probe': probe, 'log': log}
    finally:
        probe.close()
        stop([proc])


@pytest.mark.parametrize('name, value, words', [
    ('tension_limit', '1e5', ['tension_limit', 'cables.breaking_load / 2 = 2000 / 2 = 1000 N']),
    ('tension_limit', '700.0', ['tension_limit', 'planning maximum cables.tension_bounds.max = 800 N']),
    ('torque_limit', '5.0', ['torque_limit', "rated torque drive.torque_limit = 1.27 N m"]),
    ('torque_limit', '0.3', ['torque_limit', 'below drive.lead x cables.tension_bounds.max']),
    ('stale_timeout', '0.5', ['stale_timeout', 'not below watchdog_timeout = 0.1 s']),
])
def test_a_value_out_of_bounds_is_refused_naming_field_and_bound(inactive, name, value, words):
    before = cdsm(inactive['domain'], 'param', 'get', 'hardware_node', name).stdout.strip()
    done = cdsm(inactive['domain'], 'param', 'set', 'hardware_node', name, value)
    assert done.returncode == 1 and 'refused' in done.stdout, done.stdout + done.stderr
    assert all(word in done.stdout for word in words), done.stdout
    assert cdsm(inactive['domain'], 'param', 'get', 'hardware_node', name).stdout.strip() == before


def test_an_accepted_change_is_in_force_in_the_supervisor_and_the_backend(inactive):
    domain, probe = inactive['domain'], inactive['probe']
    for name, value in (('tension_limit', '900.0'), ('torque_limit', '1.0')):
        done = cdsm(domain, 'param', 'set', 'hardware_node', name, value)
        assert done.returncode == 0 and 'set' in done.stdout, done.stdout + done.stderr
    # /diagnostics sent before the second change may still arrive: wait for a report with both
    assert probe.spin(30, until=lambda: 'backend_torque_limit' in diag(probe)
                      and limits(diag(probe))[1] == 900.0 and limits(diag(probe))[0] == [1.0] * 6), diag(probe)
    torque, tension, backend_torque, backend_tension = limits(diag(probe))
    assert tension == backend_tension == 900.0
    assert torque == backend_torque == [1.0] * 6
    # back to the defaults (0: 1.25 x tension max, the rated torque), in both
    for name in ('tension_limit', 'torque_limit'):
        assert cdsm(domain, 'param', 'set', 'hardware_node', name, '0.0').returncode == 0
    assert probe.spin(30, until=lambda: limits(diag(probe))[1] == 1000.0
                      and limits(diag(probe))[0] == [1.27] * 6), diag(probe)
    torque, tension, backend_torque, backend_tension = limits(diag(probe))
    assert tension == backend_tension == 1000.0 and torque == backend_torque == [1.27] * 6


def test_a_backend_that_cannot_take_new_limits_refuses_the_change(ros_domain, tmp_path):
    proc = start_hardware(ros_domain, tmp_path / 'hardware_node.log', '-p', 'autostart:=false',
                          '-p', 'hardware_backend:=test_safety_settings:NoSetLimits')
    try:
        done = cdsm(ros_domain, 'lifecycle', 'hardware_node', 'configure', timeout=120)
        assert done.returncode == 0 and 'now inactive' in done.stdout, done.stdout + done.stderr
        refused = cdsm(ros_domain, 'param', 'set', 'hardware_node', 'tension_limit', '900.0')
        assert refused.returncode == 1 and 'refused the new limits' in refused.stdout, refused.stdout
        assert 'cannot take new limits' in refused.stdout
        assert cdsm(ros_domain, 'param', 'get', 'hardware_node', 'tension_limit').stdout.strip() == '0.0'
        # a setting that leaves the limits as they are does not ask the backend: it changes
        ok = cdsm(ros_domain, 'param', 'set', 'hardware_node', 'watchdog_timeout', '0.2')
        assert ok.returncode == 0 and 'set' in ok.stdout, ok.stdout + ok.stderr
    finally:
        stop([proc])


def test_a_parameter_file_out_of_bounds_fails_configure_naming_the_field(ros_domain, tmp_path):
    proc = start_hardware(ros_domain, tmp_path / 'hardware_node.log', '-p', 'tension_limit:=5000.0')
    try:
        assert proc.wait(120) == 2
    finally:
        stop([proc])
    text = (tmp_path / 'hardware_node.log').read_text()
    assert 'configure' in text and 'tension_limit' in text and 'breaking_load' in text, text[-2000:]
