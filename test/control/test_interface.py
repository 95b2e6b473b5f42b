"""The controller interface (cdsm_core/control/interface.py) for every law in the registry.

Each registered law runs 0.2 s headless on the simulated plant (config/plant.yaml), the
high-level laws above Theorem 3 and Theorem 3 below each, through reset/update/state
only; its outputs are finite and of the documented shapes, its state flattens to finite
named values, and after ``reset`` a second run on a fresh plant repeats the first to the bit."""
from pathlib import Path

import numpy as np
import pytest

from cdsm_core.config import load_yaml
from cdsm_core.control import registry
from cdsm_core.control.interface import (CableSample, Controller, HighLevelOutput, JointReference,
                                         JointSample, LowLevelOutput, TensionSetpoint)
from cdsm_core.control.tension_distribution import TensionStatus
from cdsm_core.control.trajectory import load_path
from cdsm_core.model.robot_file import robot_from_dict
from cdsm_core.runtime.named_values import NamedValues, flatten_state
from cdsm_core.sim.plant import Plant

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / 'config'
DT = 0.004
STEPS = 51                    # 0 .. 0.2 s


@pytest.fixture(scope='module')
def setup():
    data = load_yaml(CONFIG / 'robot.yaml')
    robot = robot_from_dict(data, CONFIG / 'robot.yaml')
    trajectory = load_path(CONFIG / 'experiment.yaml', robot)
    reference = trajectory.table(DT)
    q0 = trajectory.q0 + np.asarray(trajectory.spec.initial_offset, float)
    return data, robot, reference, q0


def pairs():
    """(high, low): every high-level law above the default low level, every low-level law
    below the default high level."""
    default = registry.DEFAULTS
    return ([(name, default[registry.LOW]) for name in registry.names(registry.HIGH)]
            + [(default[registry.HIGH], name) for name in registry.names(registry.LOW)
               if name != default[registry.LOW]])


def run(high, low, setup):
    """0.2 s of the cascade on a fresh plant (the same seed every time); every output and state."""
    data, robot, reference, q0 = setup
    plant = Plant.from_config(data, load_yaml(CONFIG / 'plant.yaml'))
    plant.reset(q0)
    m = plant.measure()
    high.reset(0.0, JointSample(m.joint_position, m.joint_velocity))
    low.reset(0.0, CableSample(m.cable_tension, m.motor_velocity))
    record = {'mu': [], 'tau0_d': [], 'dtau0_d': [], 'status': [], 'tau_m': [], 'saturated': [],
              'high_state': [], 'low_state': []}
    names = {}
    for k in range(STEPS):
        m = plant.measure()
        out = high.update(k * DT, DT, JointSample(m.joint_position, m.joint_velocity),
                          JointReference(reference['q'][k], reference['dq'][k], reference['ddq'][k]))
        command = low.update(k * DT, DT, CableSample(m.cable_tension, m.motor_velocity, robot.cable_rate(m.joint_position, m.joint_velocity)),
                             TensionSetpoint(out.tau0_d, out.dtau0_d))
        assert isinstance(out, HighLevelOutput) and isinstance(command, LowLevelOutput)
        assert isinstance(out.status, TensionStatus)
        for key in ('mu', 'tau0_d', 'dtau0_d', 'status'):
            record[key].append(np.asarray(getattr(out, key), float).copy())
        record['tau_m'].append(command.tau_m.copy())
        record['saturated'].append(np.asarray(command.saturated).copy())
        for level, ctrl in (('high_state', high), ('low_state', low)):
            state = ctrl.state()
            assert isinstance(state, NamedValues)
            layout, values = flatten_state(state)
            assert names.setdefault(level, layout) == layout        # one layout per run
            record[level].append(values)
        plant.step(command.tau_m, DT)
    return {key: np.array(value) for key, value in record.items()}, names


@pytest.mark.parametrize('high_law,low_law', pairs())
def test_every_law_runs_with_finite_outputs_and_reset_repeats_the_run(setup, high_law, low_law):
    _, robot, _, _ = setup
    n, m = robot.n, robot.m
    high = registry.make(high_law, robot, CONFIG / 'controllers.yaml', registry.HIGH)
    low = registry.make(low_law, robot, CONFIG / 'controllers.yaml', registry.LOW)
    assert isinstance(high, Controller) and high.level == registry.HIGH
    assert isinstance(low, Controller) and low.level == registry.LOW
    first, names = run(high, low, setup)
    shapes = {'mu': (STEPS, n), 'tau0_d': (STEPS, m), 'dtau0_d': (STEPS, m), 'status': (STEPS,),
              'tau_m': (STEPS, m), 'saturated': (STEPS, m)}
    for key, shape in shapes.items():
        assert first[key].shape == shape, key
    for key, value in first.items():
        assert np.all(np.isfinite(value.astype(float))), key
    assert first['saturated'].dtype == bool
    assert np.all(np.abs(first['tau_m']) <= robot.drive.torque_limit + 1e-12)
    # the state names follow the ~/state convention and cover the common entries
    for key in ('mu.1', f'mu.{n}', 'status', 'q_tilde.1', 'sigma_q.1', 'dt'):
        assert key in names['high_state'], key
    for key in ('tau0_tilde.1', f'tau_m.{m}', 'saturated.1'):
        assert key in names['low_state'], key
    assert first['high_state'].shape == (STEPS, len(names['high_state']))
    # the run is not trivial: the arm starts off the path, so the law acts and the cables move
    assert np.ptp(first['tau_m'], axis=0).max() > 0.0 and np.ptp(first['mu'], axis=0).max() > 0.0

    second, names_again = run(high, low, setup)             # the same objects, reset
    assert names_again == names
    for key in first:
        assert np.array_equal(first[key], second[key]), key
    fresh, _ = run(registry.make(high_law, robot, CONFIG / 'controllers.yaml'),
                   registry.make(low_law, robot, CONFIG / 'controllers.yaml'), setup)
    for key in first:
        assert np.array_equal(first[key], fresh[key]), key   # reset = a new controller


@pytest.mark.parametrize('law', registry.names(registry.HIGH) + registry.names(registry.LOW))
def test_state_and_update_before_reset_are_refused(setup, law):
    _, robot, _, _ = setup
    ctrl = registry.make(law, robot, CONFIG / 'controllers.yaml')
    with pytest.raises(RuntimeError):
        ctrl.state()
    n, m = robot.n, robot.m
    if ctrl.level == registry.HIGH:
        args = (JointSample(np.zeros(n), np.zeros(n)), JointReference(*[np.zeros(n)] * 3))
    else:
        args = (CableSample(np.full(m, 100.0), np.zeros(m)), TensionSetpoint(np.full(m, 100.0), np.zeros(m)))
    with pytest.raises(RuntimeError):
        ctrl.update(0.0, DT, *args)
    ctrl.reset(0.0, args[0])
    ctrl.update(0.0, DT, *args)
    ctrl.state()
    ctrl.reset(0.0, args[0])                 # a reset forgets the last update's state
    with pytest.raises(RuntimeError):
        ctrl.state()
