"""The headless experiment with the default config meets the experiment's targets (docs/PAPER.md, the example run).

One 10 s run per law through the full cascade (law -> tension distribution ->
Theorem 3 -> simulated hardware with model error and sensor noise)."""
from pathlib import Path

import numpy as np
import pytest

from cdsm_core.sim import experiment, recording

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / 'config'
FILES = experiment.ExperimentFiles(CONFIG / 'robot.yaml', CONFIG / 'experiment.yaml',
                                   CONFIG / 'controllers.yaml', CONFIG / 'plant.yaml')
TAU_MIN, TAU_MAX = 20.0, 800.0


@pytest.fixture(scope='module')
def recordings():
    reference = experiment.reference_table(FILES)
    return {law: experiment.run_law(law, FILES, reference=reference) for law in experiment.LAWS}


@pytest.fixture(scope='module')
def runs(recordings):
    return {law: rec.arrays() for law, rec in recordings.items()}


def joint_error(run):
    return np.linalg.norm(run['q_d'] - run['q'], axis=1)


def rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


def test_adaptive_laws_converge_from_the_initial_offset(runs):
    for law in ('theorem1', 'theorem2'):
        error = joint_error(runs[law])
        assert error[0] > 0.25                      # 0.15 rad on each joint
        assert error[-1] < 0.05 * error[0], law


def test_plugging_phase_accuracy(runs):
    t = runs['theorem1']['t']
    after_switch = t > 5.0
    assert rms(joint_error(runs['theorem1'])[after_switch]) < 1e-2
    assert rms(joint_error(runs['theorem2'])[after_switch]) < 2e-2
    run = runs['theorem1']
    plug = np.linalg.norm(run['ee_pose'][:, :3] - run['ee_reference'][:, :3], axis=1)[t > 9.0]
    assert plug.mean() < 5e-3                       # at P2, in metres


def test_tensions_stay_in_bounds_and_track(recordings, runs):
    for law in ('theorem1', 'theorem2'):
        run = runs[law]
        assert run['tau0'].min() >= TAU_MIN and run['tau0'].max() <= TAU_MAX, law
        status = run['high_state'][:, recordings[law].high_state_names.index('status')]
        assert np.all(status == 0), law              # no infeasible cycle
        after_transient = run['t'] > 1.0
        tracking = rms((run['tau0_d'] - run['tau0'])[after_transient])
        assert tracking < 0.05 * run['tau0'].mean(), law


def test_pid_is_clearly_worse(runs):
    assert rms(joint_error(runs['pid'])) >= 1.5 * rms(joint_error(runs['theorem1']))


def test_the_drives_run_the_whole_experiment(recordings):
    for law, rec in recordings.items():
        assert set(rec.drive('state')[1:]) == {1.0}, law    # running from the first command on
        assert rec.drive('trips')[-1] == 0 and rec.drive('stale_events')[-1] == 0, law
        a = rec.arrays()
        # the modelled latency's tail (config/plant.yaml loop) puts ~0.1 % past the next tick
        in_time = np.isclose(a['receipt_age'], 0.004)
        assert in_time.mean() >= 0.99 and np.all(a['receipt_age'] <= 0.008 + 1e-12), law


def test_a_headless_trip_is_in_its_bag_with_its_reason(tmp_path):
    """A 200 ms controller stall (longer than the 100 ms watchdog) trips the drives headless;
    the bag carries the supervisor's reason on /diagnostics as the hardware node reports it,
    so the analysis names the watchdog instead of 'reason not in /diagnostics'."""
    from cdsm_core.io.analysis.metrics import analyze_bag, run_problems
    from cdsm_core.sim.loop_model import LoopModel, Stall
    setup = experiment.ExperimentSetup.load(FILES)
    rec = experiment.run_law('pid', setup, duration=1.5, loop=LoopModel(delay=1.0e-3, stalls=(Stall(0.5, 0.2),)))
    assert [state for _, state, _ in rec.drive_events] == ['waiting', 'running', 'safe'], rec.drive_events
    metrics = analyze_bag(recording.write_bag(rec, tmp_path / 'pid'), robot=setup.robot, label='pid')
    assert metrics.trip_state == 'safe' and 'watchdog' in metrics.trip_reason, metrics.trip_reason
    assert any('watchdog' in line for line in run_problems(metrics)), run_problems(metrics)
