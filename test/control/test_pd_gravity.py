"""PD plus gravity compensation (cdsm_core/control/pd_gravity.py), against independent truths:
g_hat is the gradient of the nominal model's potential energy (central differences), the
regulation Lyapunov function of the module docstring never increases on the rigid model
and the error goes to zero, and `cdsm sim --law pd_gravity` runs the headless experiment."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cdsm_core import load_robot
from cdsm_core.config import load_yaml
from cdsm_core.control import registry
from cdsm_core.control.interface import JointReference, JointSample
from cdsm_core.control.tension_distribution import TensionStatus
from cdsm_core.control.trajectory import load_path
from cdsm_core.io.bag_reader import read_bag
from rigid_model import rk4_step

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / 'config' / 'controllers.yaml'
LAW = 'pd_gravity'


@pytest.fixture(scope='module')
def robot():
    return load_robot(ROOT / 'config' / 'robot.yaml')


def build(robot, **overrides):
    section = registry.load_section(CONFIG, LAW)
    section.update(overrides)
    return registry.make(LAW, robot, CONFIG, registry.HIGH, section=section)


def potential_gradient(robot, q, h=1e-6):
    grad = np.zeros(robot.n)
    for i in range(robot.n):
        step = np.zeros(robot.n)
        step[i] = h
        grad[i] = (robot.potential_energy(q + step) - robot.potential_energy(q - step)) / (2 * h)
    return grad


def test_gains_are_pids_as_the_config_says():
    data = load_yaml(CONFIG)
    assert data[LAW]['K_P'] == data['pid']['K_P'] and data[LAW]['K_D'] == data['pid']['K_D']


def test_mu_is_the_potential_gradient_plus_pd(robot):
    ctrl = build(robot)
    rng = np.random.default_rng(4)
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, robot.n)
        dq = rng.normal(size=robot.n)
        ctrl.reset(0.0, JointSample(q, dq))
        out = ctrl.update(0.0, 0.004, JointSample(q, dq), JointReference(q, dq, rng.normal(size=robot.n)))
        gravity = potential_gradient(robot, q)
        assert np.abs(gravity).max() > 1.0                       # the arm does weigh something
        np.testing.assert_allclose(out.mu, gravity, atol=1e-5)   # no error: gravity only, no feed-forward
        np.testing.assert_allclose(ctrl.state().g_hat, gravity, atol=1e-5)
        e, de = rng.normal(scale=0.05, size=robot.n), rng.normal(scale=0.2, size=robot.n)
        out = ctrl.update(0.004, 0.004, JointSample(q, dq), JointReference(q + e, dq + de, np.zeros(robot.n)))
        np.testing.assert_allclose(out.mu - gravity, ctrl.K_P * e + ctrl.K_D * de, atol=1e-5)


def test_regulation_on_the_nominal_model_follows_the_lyapunov_function(robot):
    """Constant q_d, mu applied to the rigid nominal model: V = 1/2 q'^T M q' + 1/2 q~^T K_P q~
    never increases (V' = -q'^T (K_D + F) q') and q~ -> 0."""
    ctrl = build(robot)
    q_d = load_path(ROOT / 'config' / 'experiment.yaml', robot).q0
    zero = np.zeros(robot.n)
    q, dq = q_d + 0.15, zero.copy()
    h = 2.5e-4
    ctrl.reset(0.0, JointSample(q, dq))

    def V(q, dq):
        e = q_d - q
        return 0.5 * dq @ robot.mass_matrix(q) @ dq + 0.5 * e @ (ctrl.K_P * e)

    values = []
    for k in range(int(4.0 / h)):
        out = ctrl.update(k * h, h, JointSample(q, dq), JointReference(q_d, zero, zero))
        assert out.status == TensionStatus.OK
        values.append(V(q, dq))
        q, dq = rk4_step(robot, q, dq, out.mu, h)
    values = np.array(values)
    assert np.diff(values).max() <= 1e-6 * values[0]
    assert np.linalg.norm(q_d - q) < 0.01 * np.linalg.norm(np.full(robot.n, 0.15))


def test_cdsm_sim_runs_the_law_headless(tmp_path):
    result = subprocess.run([sys.executable, '-m', 'cdsm_core.cli', 'sim', '--law', LAW, '--duration', '1.0',
                             '--out', str(tmp_path)], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert f'{LAW}: RMS ||q~||' in result.stdout and 'no trip' in result.stdout, result.stdout
    topics = read_bag(tmp_path / LAW)
    state = topics['/high_level_controller/state']
    assert {'g_hat.1', 'mu.1', 'status'} <= set(state.names)
    assert len(topics['/motor_command'].stamp) == 251
