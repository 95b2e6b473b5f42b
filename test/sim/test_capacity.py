"""cdsm_core.sim.capacity: the probe times real headless runs and judges them against a
budget that grows with the cores the graph may use."""
from pathlib import Path

import numpy as np
import pytest

from cdsm_core.sim import capacity, experiment

CONFIG = Path(__file__).resolve().parents[2] / 'config'


@pytest.fixture(scope='module')
def setup():
    return experiment.ExperimentSetup.load(experiment.ExperimentFiles(*(CONFIG / name for name in (
        'robot.yaml', 'experiment.yaml', 'controllers.yaml', 'plant.yaml'))))


def test_the_probe_times_headless_ticks_and_the_verdict_follows_the_cores(setup):
    few = capacity.probe(setup, duration=0.2, repeats=1, cores=1)
    assert np.isfinite(few.tick_ms) and few.tick_ms > 0 and few.cores == 1
    # the same machine with a thousand cores has room; with none, never
    assert capacity.Capacity(few.tick_ms, capacity.budget_ms(1000), 1000).enough
    assert not capacity.Capacity(few.tick_ms, capacity.budget_ms(0), 0).enough
    assert capacity.budget_ms(4) == pytest.approx(2 * capacity.budget_ms(2))


def test_the_description_says_the_numbers_and_the_verdict():
    slow = capacity.Capacity(1.3, capacity.budget_ms(2), 2)
    text = slow.describe()
    assert '1.30 ms per tick' in text and 'NOT enough' in text and '(2 cores): <= 0.60 ms' in text
    assert 'NOT' not in capacity.Capacity(0.5, capacity.budget_ms(2), 2).describe()
