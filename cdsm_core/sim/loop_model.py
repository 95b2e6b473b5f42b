"""The loop between the controllers and the drives, modelled for the headless run (ROS-free).

On the hardware a motor command does not act at its sample instant: it reaches the drives
``delay`` plus a random ``jitter`` after the sample it was computed from, some commands
never arrive (``loss``), and the whole controller side can stall (the controllers skip every
sample of the stall; the drives keep running on what they had).  The drives are the
hardware node's own cycle (:class:`~cdsm_core.runtime.drive_cycle.DriveCycle`: the
supervisor's watchdog, stale-command hold and limits, the receipts, the counters) around the
plant backend: only the link in front of them is modelled here.

Timing (integer nanoseconds, sample k at ``k * period_ns``).  From sample k to sample k + 1
the drives hold the torque they had up to the first arrival inside the period, then the
newly arrived command, and so on; a command whose latency is a
period or more lands in a later period (a queue ordered by arrival).  The supervisor sees
the node's time base: the torque applied between samples k and k + 1 is the hardware node's
tick stamped ``(k + 1) period`` (that tick integrates the period that ends at its stamp), and
a command arriving in that period carries ``tick_ns = k period`` (the node's last tick), so
watchdog and stale-command decisions are those of the node, tick for tick.

The supervisor sees the sensors once per tick, as the hardware node does: every decision in
the period (the tick's checks, each arriving command) is taken on the sample of the
period's start.  The plant integrates the period in one ``step``, each accepted command
acting from its arrival (``Plant.step``'s ``then``), so sensors are sampled once per
period: joint velocity as the 4 ms backward difference of the joint encoder, the drive's
motor-velocity estimate over its ``velocity_window``.  With zero delay, jitter and loss and
no stall, nothing changes inside a period: the loop is the plain zero-order-hold loop.
"""
from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from cdsm_core.config import Fields, parse, setting
from cdsm_core.runtime.drive_cycle import DriveCycle
from cdsm_core.runtime.drive_supervisor import SupervisorSettings

JITTER_DISTRIBUTIONS = ('uniform', 'half_normal')

@dataclass(frozen=True)
class Stall:
    """The controllers skip every sample with start <= t < start + duration [s]."""

    start: float = setting('first skipped sample time', 's', nonnegative=True)
    duration: float = setting('how long the controllers skip samples', 's', positive=True)


@dataclass(frozen=True)
class EStop:
    """The drives e-stopped at ``at`` and reset ``hold`` later (the operator's own actions)."""

    at: float = setting('e-stop time', 's', nonnegative=True)
    hold: float = setting('reset this long after the e-stop', 's', positive=True)


@dataclass(frozen=True)
class LoopModel:
    """Command delay, jitter, loss and controller stalls (see the module docstring).

    ``delay`` [s]: sample -> command at the drives; ``jitter`` [s]: random extra delay,
    uniform on [0, jitter] or half-normal |N(0, jitter^2)| (``jitter_distribution``);
    ``loss``: probability that a command never arrives; ``seed``: of the latency/loss
    stream (None: derived from the run's seed)."""

    delay: float = setting('sample -> command at the drives', 's', nonnegative=True, default=0.0)
    jitter: float = setting('random extra delay: the bound (uniform) or the sigma (half_normal)', 's',
                            nonnegative=True, default=0.0)
    jitter_distribution: str = setting('how the jitter is drawn', kind='string', choices=JITTER_DISTRIBUTIONS,
                                       default='uniform')
    loss: float = setting('probability that a command never arrives', nonnegative=True, below=1.0,
                          default=0.0)
    stalls: tuple[Stall, ...] = setting('controller stalls: the samples the controllers skip',
                                        kind='sections', schema=Stall, default=())
    seed: int | None = setting("seed of the latency/loss stream; null = derived from the run's seed",
                               kind='integer', lo=0, default=None)
    estops: tuple[EStop, ...] = setting('e-stops of the drives, each reset after its hold (as `cdsm estop` '
                                        'then `cdsm reset`)', kind='sections', schema=EStop, default=())

    def __post_init__(self):
        if not (math.isfinite(self.delay) and self.delay >= 0.0):
            raise ValueError(f'delay must be >= 0, got {self.delay}')
        if not (math.isfinite(self.jitter) and self.jitter >= 0.0):
            raise ValueError(f'jitter must be >= 0, got {self.jitter}')
        if self.jitter_distribution not in JITTER_DISTRIBUTIONS:
            raise ValueError(f'jitter_distribution must be one of {JITTER_DISTRIBUTIONS}')
        if not 0.0 <= self.loss < 1.0:
            raise ValueError(f'loss must lie in [0, 1), got {self.loss}')
        object.__setattr__(self, 'stalls', tuple(Stall(float(s.start), float(s.duration))
                                                 if isinstance(s, Stall) else Stall(*map(float, s))
                                                 for s in self.stalls))
        object.__setattr__(self, 'estops', tuple(e if isinstance(e, EStop) else EStop(*map(float, e))
                                                 for e in self.estops))

    @classmethod
    def from_config(cls, plant_cfg: dict, path: str | Path | None = None) -> 'LoopModel':
        """The ``plant.loop`` section of plant.yaml's mapping; absent: the ideal loop."""
        root = Fields(plant_cfg, path)
        fields = root.section('plant') if root.has('plant') else root
        if not fields.has('loop'):
            return cls()
        return parse(cls, fields.section('loop'))

    def with_(self, **changes) -> 'LoopModel':
        """A copy with some values changed (Monte Carlo, tests)."""
        return replace(self, **changes)

    @property
    def ideal(self) -> bool:
        return self.delay == 0.0 and self.jitter == 0.0 and self.loss == 0.0 and not self.stalls and not self.estops

    def stalled(self, stamp_ns: int) -> bool:
        """True if the controllers skip the sample stamped ``stamp_ns``."""
        return any(_ns(s.start) <= stamp_ns < _ns(s.start) + _ns(s.duration) for s in self.stalls)


def _ns(seconds: float) -> int:
    return int(round(seconds * 1e9))


class ModelledDrives:
    """The plant behind the modelled link, ticked through the drives' own cycle.

    The drives are :class:`~cdsm_core.runtime.drive_cycle.DriveCycle` around the plant
    backend (cdsm_core/sim/plant_backend.py), built as the hardware node builds them: the
    supervisor, its receipts and counters are the node's own code.  The link in front of it
    delays, jitters and loses commands and e-stops and resets the drives (the operator).

    ``backend``: another backend instead (configured, not active; ``plant`` None, ``q0`` the
    pose to activate at), e.g. the CANopen drives with their simulated slaves.  One without
    the plant backend's ``stage`` takes a command that arrives inside a period at the next
    tick, as the hardware node does.

    Life cycle: build after ``plant.reset(q0)``; per sample k read :attr:`measurement`,
    :attr:`state` and :attr:`receipts`, :meth:`send` the command computed from it (if any),
    then :meth:`advance` to sample k + 1."""

    def __init__(self, plant, robot, model: LoopModel, period: float, run_seed: int = 0,
                 settings: SupervisorSettings | None = None, backend=None, q0=None):
        from cdsm_core.sim.plant_backend import PlantBackend
        settings = settings or SupervisorSettings()
        torque_limit, tension_limit = settings.limits(robot)
        self.model = model
        self.period_ns = _ns(period)
        if backend is None:
            backend = PlantBackend.around(plant, robot, period, torque_limit, tension_limit,
                                          settings.hold_stiffness, settings.hold_damping)
            q0 = plant.state.q
        elif q0 is None:
            raise ValueError('ModelledDrives: a backend of its own needs q0, the pose to activate at')
        self.backend = backend
        self.within_period = callable(getattr(backend, 'stage', None))
        self.cycle = DriveCycle(self.backend, robot, period, settings)
        self.measurement = self.cycle.activate(q0)
        seed = run_seed if model.seed is None else model.seed
        # A stream of its own (the plant uses children 0 and 1 of the same seed).
        self.rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(3)[2])
        self.k = 0
        self.queue: list[tuple[int, int, int, np.ndarray]] = []   # (arrival, order, stamp, tau)
        self._order = 0
        self.sent = self.lost = 0
        self.receipts: list[tuple[int, int]] = []   # (sample stamp, arrival) since the previous sample

    @property
    def supervisor(self):
        return self.cycle.supervisor

    @property
    def stamp_ns(self) -> int:
        return self.k * self.period_ns

    @property
    def state(self) -> dict:
        """The drives' ~/state values at this sample, as the hardware node publishes them."""
        return self.cycle.state_values()

    def send(self, tau_m, stamp_ns: int) -> None:
        """The controllers publish the command for the sample stamped ``stamp_ns``."""
        # Both draws every time, so changing the loss does not shift the latency stream.
        lost = self.rng.random() < self.model.loss
        if self.model.jitter_distribution == 'uniform':
            extra = self.model.jitter * self.rng.random()
        else:
            extra = self.model.jitter * abs(self.rng.standard_normal())
        self.sent += 1
        if lost:
            self.lost += 1
            return
        arrival = stamp_ns + _ns(self.model.delay + extra)
        heapq.heappush(self.queue, (arrival, self._order, stamp_ns, np.array(tau_m, float)))
        self._order += 1

    def advance(self) -> None:
        """The drives' tick that integrates sample k to k + 1, with the commands due in between.

        The operator's e-stops and resets and the commands that arrived by sample k act
        before the tick decides (as between two of the node's ticks); a command arriving
        inside the period is judged on sample k and acts from its arrival."""
        cycle = self.cycle
        start = self.stamp_ns
        end = start + self.period_ns
        for estop in self.model.estops:     # the operator, judged on the period's sample
            if start <= _ns(estop.at) < end:
                cycle.estop('loop model')
            if start <= _ns(estop.at + estop.hold) < end:
                cycle.reset()
        queue = self.queue
        # a backend that cannot take a command inside the period gets it at the tick
        due = start if self.within_period else end - 1
        while queue and queue[0][0] <= due:
            arrival, _, stamp, tau = heapq.heappop(queue)
            cycle.command(tau, stamp, arrival)
        later = []
        while queue and queue[0][0] < end:
            arrival, _, stamp, tau = heapq.heappop(queue)
            later.append((arrival, stamp, tau))
        measurement = cycle.tick(end, later)
        if measurement is None:     # the plant backend's read does not fail while active
            raise RuntimeError(f'the plant backend gave no sample at {end * 1e-9:.3f} s')
        self.measurement = measurement
        self.k += 1
        self.receipts = cycle.take_receipts()
