"""The paper's experiment through the CANopen bus, headless: the same drive cycle
(cdsm_core/runtime/drive_cycle.py) around the CANopen backend and its simulated slaves as
around the in-process plant backend.  Everything between the controllers' torques and the
plant is then CiA 402 frames (scaled to counts, per mille and load-cell units and back), so
the run agrees with the in-process one to what that resolution allows, not bit for bit."""
from pathlib import Path

import numpy as np
import pytest

from cdsm_core.sim.experiment import (ExperimentFiles, ExperimentSetup, configured_backend, rms_joint_error,
                                      run_law)
from cdsm_core.sim.loop_model import LoopModel

CONFIG = Path(__file__).resolve().parents[2] / 'config'
DURATION = 1.5      # [s]: the arc's start, where the initial offset is worked off
BUS = 'cdsm_core.fieldbus.simulated_bus:SimulatedBusBackend'


@pytest.fixture(scope='module')
def setup():
    return ExperimentSetup.load(ExperimentFiles(CONFIG / 'robot.yaml', CONFIG / 'experiment.yaml',
                                                CONFIG / 'controllers.yaml', CONFIG / 'plant.yaml'))


def test_theorem1_runs_through_the_bus_as_through_the_plant_backend(setup):
    seed = 7
    # the ideal link on both sides: the bus backend takes a command at the next tick anyway
    in_process = run_law('theorem1', setup, seed=seed, duration=DURATION, loop=LoopModel(), truth=True)
    backend = configured_backend(BUS, setup, seed=seed)
    try:
        bus = run_law('theorem1', setup, seed=seed, duration=DURATION, loop=LoopModel(), truth=True,
                      backend=backend)
    finally:
        backend.close()
    for rec in (in_process, bus):
        assert int(rec.drive('trips')[-1]) == 0
        state = rec.drive_state_names
        commanded = rec.drive('commanded')[-1] / max(rec.drive('samples')[-1], 1)
        assert commanded >= 0.995, (state, commanded)
    # the tracking error and the plant's true path agree to the bus's resolution
    a, b = rms_joint_error(in_process), rms_joint_error(bus)
    assert abs(b - a) <= 0.01 * a, (a, b)        # measured: 0.02 %
    q_a, q_b = np.array(in_process.q_true), np.array(bus.q_true)
    assert np.abs(q_a - q_b).max() < 5e-3, np.abs(q_a - q_b).max()       # rad; measured 6e-4
    # and they are not one run read twice: the bus's quantisation shows
    assert not np.array_equal(q_a, q_b)
