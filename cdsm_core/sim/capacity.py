"""Can this machine carry the 250 Hz graph?  The cycle's own work, timed headless.

The graph is six Python processes (hardware, high level, low level, recorder, robot state,
trajectory publisher); what they need of the CPUs grows with how fast this machine runs
the cycle's Python.  The headless run (:func:`cdsm_core.sim.experiment.run_law`: the
plant, Theorem 1 with the tension distribution, Theorem 3, the recording, in one process)
does the same numerical work per tick without the middleware, so its time per tick is a
probe of the machine, taken in a few seconds before anything starts.

What is known, on the project's 2-core VMs (docs/ARCHITECTURE.md, "Capacity"):

* 2026-12-16/17: the campaign's headless runs took ~1.0 s per 10 s run, ~0.40 ms per tick
  (the same work as this probe: 1.36 against 1.27-1.31 ms on another day), and 18 of 18
  law-runs through the graph were commanded on every sample, half of them beside two busy
  loops.
* 2026-12-20: 1.14-1.49 ms per tick (the 2026-12-17 code alike: the host), and 18 of 24
  graph runs tripped; the graph took all of the 2 cores (1.85-1.96, saturated), at half the
  rate still 1.48.

Between the two nothing was measured, and the graph's CPU does not scale with the probe in
proportion (its middleware and wake-ups do not).  So the gate lets the graph run up to
``MARGIN`` times the known-good tick, scaled with the cores (an assumption: more cores,
more room): 0.60 ms per tick on 2 cores.  A machine between that and 1.14 ms may well carry
the graph; it is not claimed.
"""
from __future__ import annotations

import os
import statistics
import time
from dataclasses import dataclass

KNOWN_GOOD_TICK_MS = 0.40   # headless ms per tick when the graph kept up on 2 cores (2026-12-16/17)
KNOWN_GOOD_CORES = 2
MARGIN = 1.5                # how much slower than the known-good machine the gate allows


@dataclass(frozen=True)
class Capacity:
    tick_ms: float          # headless cycle, median ms per tick
    budget_ms: float        # the most it may take for the graph to be let run (budget_ms)
    cores: int

    @property
    def enough(self) -> bool:
        return self.tick_ms <= self.budget_ms

    def describe(self) -> str:
        verdict = 'enough' if self.enough else 'NOT enough'
        return (f'this machine runs the headless cycle in {self.tick_ms:.2f} ms per tick; the 250 Hz graph kept up '
                f'at {KNOWN_GOOD_TICK_MS:.2f} ms on {KNOWN_GOOD_CORES} cores and not at 1.14-1.49 ms; allowed here '
                f'({self.cores} cores): <= {self.budget_ms:.2f} ms per tick: {verdict} '
                '(docs/ARCHITECTURE.md, "Capacity")')


def budget_ms(cores: int) -> float:
    """The headless tick (ms) up to which the graph is let run on ``cores``."""
    return KNOWN_GOOD_TICK_MS * MARGIN * cores / KNOWN_GOOD_CORES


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
