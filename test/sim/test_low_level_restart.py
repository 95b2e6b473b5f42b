"""A low level (re)started against tensions the drives hold: bumpless only if the law's
integrators start with the first command the drives apply (cdsm_core.control.low_level,
DriveHoldBridge).

The truth is the plant (cdsm_core/sim/plant.py) behind the drive supervisor: the arm at rest
off the reference, the drives waiting and holding it (quick-stop hold), the high level
(Theorem 1) running all along so its set-points drift from the held tensions, as in the
graph after the watchdog and the e-stop (test/ros/test_graph.py).  The low level then starts,
but the drives receive nothing from it for ``REFUSED`` (a restarted node's first commands
not yet delivered), then every command."""
from pathlib import Path

import numpy as np
import pytest

from cdsm_core.control import registry
from cdsm_core.control.interface import CableSample, JointReference, JointSample, TensionSetpoint
from cdsm_core.control.low_level import DriveHoldBridge
from cdsm_core.runtime.drive_supervisor import STATE_CODES
from cdsm_core.sim.experiment import SAMPLE_TIME, ExperimentFiles, ExperimentSetup
from cdsm_core.sim.loop_model import LoopModel, ModelledDrives
from cdsm_core.sim.plant import Plant

CONFIG = Path(__file__).resolve().parents[2] / 'config'
HOLD = 1.0          # [s] the drives hold, the high level runs, no low level
REFUSED = 0.4       # [s] then the low level computes, its commands not yet at the drives
AFTER = 1.0         # [s] then every command reaches them


@pytest.fixture(scope='module')
def setup():
    return ExperimentSetup.load(ExperimentFiles(CONFIG / 'robot.yaml', CONFIG / 'experiment.yaml',
                                                CONFIG / 'controllers.yaml', CONFIG / 'plant.yaml'))


def restart(setup, bridged: bool):
    """(held tensions, first set-point, the true tensions after the low level started [N],
    the drives' state codes after it started)."""
    robot, ref = setup.robot, setup.reference
    plant = Plant.from_config(setup.robot_data, setup.plant_data, seed=1, nominal=robot)
    q_d = ref['q'][-1]
    plant.reset(q_d + 0.05)        # at rest off the reference, held by the drives
    drives = ModelledDrives(plant, robot, LoopModel(), SAMPLE_TIME)
    high = registry.make('theorem1', robot, CONFIG / 'controllers.yaml', registry.HIGH, data=setup.controllers_data)
    low = registry.make('theorem3', robot, CONFIG / 'controllers.yaml', registry.LOW, data=setup.controllers_data)
    bridge = DriveHoldBridge()
    m = drives.measurement
    high.reset(0.0, JointSample(m.joint_position, m.joint_velocity))
    zero = np.zeros(robot.n)
    period_ns = int(round(SAMPLE_TIME * 1e9))
    held = setpoint = None
    tensions, states = [], []
    for k in range(int(round((HOLD + REFUSED + AFTER) / SAMPLE_TIME))):
        t = k * SAMPLE_TIME
        m = drives.measurement
        out = high.update(t, SAMPLE_TIME, JointSample(m.joint_position, m.joint_velocity), JointReference(q_d, zero, zero))
        if t >= HOLD - 1e-9:
            sample = CableSample(m.cable_tension, m.motor_velocity, robot.cable_rate(m.joint_position, m.joint_velocity))
            target = TensionSetpoint(out.tau0_d, out.dtau0_d)
            if held is None:
                held, setpoint = m.cable_tension.copy(), out.tau0_d.copy()
                low.reset(t, sample)       # main's node: the law starts on its first sample
            if bridged:
                bridge.drive_state(drives.state['state'])
                tau_m = bridge.update(low, t, SAMPLE_TIME, sample, target).tau_m
            else:
                tau_m = low.update(t, SAMPLE_TIME, sample, target).tau_m
            if t >= HOLD + REFUSED - 1e-9:
                drives.send(tau_m, k * period_ns)
            tensions.append(drives.backend.truth().cable_tension)      # the plant's exact tensions
            states.append(drives.state['state'])
        drives.advance()
    return held, setpoint, np.array(tensions), np.array(states)


def test_the_set_point_drifted_from_the_held_tensions(setup):
    held, setpoint, _, _ = restart(setup, bridged=True)
    assert np.abs(setpoint - held).max() > 100.0          # the start the law must bridge


def test_a_law_started_before_the_drives_apply_it_winds_up_and_trips(setup):
    """What the low-level node did: the law starts on its first sample while the drives
    still wait, integrates the error they do not respond to, and its first applied command
    is a step far beyond the tension limit (1000 N)."""
    _, _, tension, states = restart(setup, bridged=False)
    assert tension.max() > 1000.0 and STATE_CODES['safe'] in states


def test_the_bridged_law_starts_bumpless_when_the_drives_apply_it(setup):
    held, setpoint, tension, states = restart(setup, bridged=True)
    assert STATE_CODES['safe'] not in states and states[-1] == STATE_CODES['running']
    assert tension.min() > 0.0
    # no overshoot beyond the larger of what the drives held and what the high level asks
    assert tension.max() < max(held.max(), setpoint.max()) + 50.0 < 1000.0
