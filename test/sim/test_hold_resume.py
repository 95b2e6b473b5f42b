"""E-stop and reset mid-path, headless (the loop model's ``estops``): the arm resumes from where
it is, below the planning maximum, with no second trip -- and without the hold-and-resume rule
(the reference clock on the wall, the law integrating through the hold) it does not."""
from pathlib import Path

import numpy as np
import pytest

import cdsm_core.sim.experiment as experiment
from cdsm_core.control.resume import HoldResume, Reference
from cdsm_core.sim.loop_model import EStop, LoopModel

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope='module')
def setup():
    files = experiment.ExperimentFiles(*(ROOT / 'config' / name for name in
                                         ('robot.yaml', 'experiment.yaml', 'controllers.yaml', 'plant.yaml')))
    return experiment.ExperimentSetup.load(files)


def estop_run(setup, law, estops):
    base = LoopModel.from_config(setup.plant_data, setup.files.plant)
    return experiment.run_law(law, setup, loop=base.with_(estops=tuple(EStop(*e) for e in estops)))


def after_resume(rec, at, hold, seconds=2.0):
    a = rec.arrays()
    window = (a['t'] >= at + hold) & (a['t'] < at + hold + seconds)
    return a['tau0'][window]


@pytest.mark.parametrize('law', ['theorem1', 'theorem2', 'pid'])
def test_estop_and_reset_at_random_points_resume_below_the_planning_maximum(setup, law):
    tension_max = setup.robot.cables.tension_max
    rng = np.random.default_rng(17)
    for at, hold in zip(rng.uniform(0.5, 8.5, 3), rng.uniform(0.5, 5.0, 3)):
        at, hold = round(float(at), 3), round(float(hold), 3)
        rec = estop_run(setup, law, [(at, hold)])
        peak = float(after_resume(rec, at, hold).max())
        assert peak < tension_max, (law, at, hold, peak)
        assert int(rec.drive('trips')[-1]) == 1, (law, at, hold)         # the e-stop, no second trip
        assert rec.holds == 1 and rec.resumes == 1
        kinds = [kind for kind, _, _ in rec.events]
        if at + hold < 9.0:                     # room left to join the trajectory again
            assert 'rejoined' in kinds, rec.events


def test_without_the_rule_the_resume_drives_into_a_trip(setup, monkeypatch):
    """The behaviour before: the trajectory sampled at wall-clock time and the law integrating
    against the held arm (a copy of what the node did, kept to show the rule is needed)."""
    class WallClock(HoldResume):
        def reference(self, stamp, q, evaluate):
            return Reference(*evaluate(stamp), True)
    monkeypatch.setattr(experiment, 'HoldResume', WallClock)
    rec = estop_run(setup, 'theorem1', [(1.0, 5.0)])
    assert float(after_resume(rec, 1.0, 5.0).max()) > setup.robot.cables.tension_max
    assert int(rec.drive('trips')[-1]) == 2                               # tripped again
