"""Can this machine carry the 250 Hz graph?  The cycle's own work, timed headless.

The graph is six Python processes (hardware, high level, low level, recorder, robot state,
trajectory publisher); what they need of the CPUs grows with how fast this machine runs
the cycle's Python.  The headless run (:func:`cdsm_core.sim.experiment.run_law`: the
plant, Theorem 1 with the tension distribution, Theorem 3, the recording, in one process)
does the same numerical work per tick without the middleware, so its time per tick is a
probe of the machine, taken in a few seconds before anything starts.

Measured on the project's 2-core VMs (docs/ARCHITECTURE.md, "Capacity"): the headless
Theorem 1 cycle took 1.24-1.35 ms per 4 ms tick, and the graph beside it took 1.85-1.96
of the 2 cores (per-process CPU sampled at SCHED_FIFO 95 and by top; vmstat 0-2 % idle)
-- saturated: most of those runs tripped the watchdog within seconds.  So the graph's share
per millisecond of headless tick is ``GRAPH_CORES_PER_TICK_MS`` (a lower bound: a saturated
graph takes what there is, not what it wants), and the graph is given at most ``HEADROOM``
of the machine's cores, the rest left to what runs beside it (the users' own programs,
a test runner, a `cdsm` command) and to the VM's stalls.
"""
from __future__ import annotations

import os
import statistics
import time
from dataclasses import dataclass

# 1.9 cores (the graph, saturated) per 1.28 ms of headless Theorem 1 tick (the median of
# the probe beside those runs): cores per ms of headless tick
GRAPH_CORES_PER_TICK_MS = 1.9 / 1.28
# the graph may take three quarters of the cores: a quarter for its neighbours and stalls
HEADROOM = 0.75


@dataclass(frozen=True)
class Capacity:
    tick_ms: float          # headless cycle, median ms per tick
    budget_ms: float        # what it may take for the graph to fit in HEADROOM of the cores
    cores: int

    @property
    def enough(self) -> bool:
        return self.tick_ms <= self.budget_ms

    @property
    def graph_cores(self) -> float:
        """Cores the graph would take here (estimated from the probe)."""
        return self.tick_ms * GRAPH_CORES_PER_TICK_MS

    def describe(self) -> str:
        verdict = 'enough' if self.enough else 'NOT enough'
        return (f'this machine runs the headless cycle in {self.tick_ms:.2f} ms per tick; the 250 Hz '
                f'graph would take ~{self.graph_cores:.1f} of its {self.cores} cores (at most '
                f'{HEADROOM * self.cores:.1f}, i.e. <= {self.budget_ms:.2f} ms per tick): {verdict} '
                '(docs/ARCHITECTURE.md, "Capacity")')


def budget_ms(cores: int) -> float:
    """The headless tick (ms) up to which the graph fits in ``HEADROOM`` of ``cores``."""
    return HEADROOM * cores / GRAPH_CORES_PER_TICK_MS


def probe(setup, law: str = 'theorem1', duration: float = 1.0, repeats: int = 3,
          cores: int | None = None) -> Capacity:
    """Time ``repeats`` headless runs of ``duration`` s of ``law`` on ``setup`` (an
    :class:`~cdsm_core.sim.experiment.ExperimentSetup`), after one short warm-up (the
    compiled kernels); the median per tick against the budget for ``cores`` (default: the
    CPUs this process may run on)."""
    from cdsm_core.sim import experiment
    experiment.run_law(law, setup, duration=0.2)
    ticks = round(duration / experiment.SAMPLE_TIME)
    per_tick = []
    for _ in range(repeats):
        started = time.perf_counter()
        experiment.run_law(law, setup, duration=duration)
        per_tick.append((time.perf_counter() - started) / ticks)
    if cores is None:
        cores = len(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity') else (os.cpu_count() or 1)
    return Capacity(statistics.median(per_tick) * 1e3, budget_ms(cores), cores)
