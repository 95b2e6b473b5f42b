"""The gate of the tests that run the whole graph at 250 Hz and judge its real-time health.

They run where the machine can carry the graph (cdsm_core.sim.capacity, probed once per
session); elsewhere they are skipped with the probe's numbers in the reason, so a too-slow
machine reads as what it is, not as a broken controller.  CDSM_REALTIME_TESTS=1 runs
them anyway (to see how the graph fails on such a machine)."""
import functools
import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@functools.lru_cache(maxsize=1)
def capacity():
    from cdsm_core.sim import capacity as cap, experiment
    files = experiment.ExperimentFiles(*(ROOT / 'config' / name for name in (
        'robot.yaml', 'experiment.yaml', 'controllers.yaml', 'plant.yaml')))
    return cap.probe(experiment.ExperimentSetup.load(files))


def require_realtime_host() -> None:
    """Skip the calling test (or fixture) unless this machine can carry the 250 Hz graph."""
    if os.environ.get('CDSM_REALTIME_TESTS') == '1':
        return
    found = capacity()
    if not found.enough:
        pytest.skip(f'real-time graph test skipped: {found.describe()}; CDSM_REALTIME_TESTS=1 runs it')
