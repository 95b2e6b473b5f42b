"""The reference runs in bags/reference/ (recorded through the ROS graph, `make reference-bags`)
meet the graph's bar, read with the same analyzer as every other run."""
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from cdsm_core import load_robot
from cdsm_core.sim import experiment
from cdsm_core.io.analysis.metrics import analyze_bag

ROOT = Path(__file__).resolve().parents[2]
REFERENCE = ROOT / 'bags' / 'reference'
CONFIG = ROOT / 'config'
# The reference bags keep the topics the metrics read (`bringup --reference`: compressed,
# with the hardware's state, command receipts and diagnostics, without motor_states, the
# controllers' ~/state and markers, to stay under 6 MB: /tf, written by the recorder from
# /joint_states, and cable length and rate in /cable_tensions added ~0.4 MB per law-run to the
# 1.5 MB each had); each is published once per 4 ms sample.
PERIODIC = ('/joint_states', '/cable_tensions', '/end_effector', '/end_effector_reference',
            '/joint_reference', '/tension_setpoint', '/motor_command')


@pytest.fixture(scope='module')
def headless():
    files = experiment.ExperimentFiles(CONFIG / 'robot.yaml', CONFIG / 'experiment.yaml',
                                       CONFIG / 'controllers.yaml', CONFIG / 'plant.yaml')
    reference = experiment.reference_table(files)
    out = {}
    for law in experiment.LAWS:
        a = experiment.run_law(law, files, reference=reference).arrays()
        out[law] = float(np.sqrt(np.mean(np.sum((a['q_d'] - a['q']) ** 2, axis=1))))
    return out


def test_reference_bags_are_small():
    sizes = [f.stat().st_size for f in REFERENCE.rglob('*') if f.is_file()]
    assert sizes, f'no reference bags in {REFERENCE}: run `make reference-bags`'
    assert sum(sizes) < 6 * 1024 * 1024


@pytest.mark.parametrize('law', experiment.LAWS)
def test_reference_bag_meets_the_graph_bar(law, headless):
    bag = REFERENCE / law
    with AnyReader([bag]) as reader:                  # opens with rosbags' AnyReader
        topics = {c.topic for c in reader.connections}
    assert set(PERIODIC) <= topics
    metrics = analyze_bag(bag, robot=load_robot(CONFIG / 'robot.yaml'))
    for topic in PERIODIC:
        assert abs(metrics.rates[topic] - 250.0) < 2.5, (topic, metrics.rates[topic])
    # coverage and latency as the drives saw them (the hardware's command receipts)
    assert metrics.receipts_recorded and metrics.latency_source == 'drive'
    assert metrics.commanded >= 0.995 and metrics.in_time >= 0.98
    assert metrics.latency_p50 < 4e-3              # a command within the sample's own cycle
    assert metrics.hardware_state_recorded and not metrics.trip_state
    # The graph is as good a controller as the headless loop: RMS ||q~|| within 20 %.
    assert abs(metrics.q_rms - headless[law]) <= 0.2 * headless[law], (metrics.q_rms, headless[law])
