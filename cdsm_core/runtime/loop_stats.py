"""Loop period, compute time and overruns over a sliding window (numbers for /diagnostics)."""
from __future__ import annotations

from collections import deque

import numpy as np


class LoopStats:
    """Period, compute time and overruns over a sliding window (numbers for /diagnostics)."""

    def __init__(self, period: float, window: int = 2500):
        self.nominal = period
        self.periods = deque(maxlen=window)
        self.computes = deque(maxlen=window)
        self.extra = deque(maxlen=window)   # e.g. latency samples
        self.cycles = 0
        self.overruns = 0
        self._last = None

    def tick(self, now_ns: int) -> None:
        """Start of a cycle (or arrival of the sample that triggers one)."""
        if self._last is not None:
            period = (now_ns - self._last) * 1e-9
            self.periods.append(period)
            self.overruns += period > 1.5 * self.nominal
        self._last = now_ns
        self.cycles += 1

    def compute(self, seconds: float) -> None:
        self.computes.append(seconds)
        self.overruns += seconds > self.nominal

    def values(self) -> dict[str, float]:
        out = {'cycles': self.cycles, 'overruns': self.overruns}
        if self.periods:
            p = np.array(self.periods)
            out.update(period_mean_ms=1e3 * p.mean(), jitter_std_ms=1e3 * p.std(),
                       period_p99_ms=1e3 * np.percentile(p, 99), period_max_ms=1e3 * p.max(),
                       rate_hz=1.0 / p.mean())
        if self.computes:
            c = np.array(self.computes)
            out.update(compute_p50_us=1e6 * np.median(c), compute_p99_us=1e6 * np.percentile(c, 99),
                       compute_max_us=1e6 * c.max())
        if self.extra:
            e = np.array(self.extra)
            out.update(latency_p50_ms=1e3 * np.median(e), latency_p99_ms=1e3 * np.percentile(e, 99),
                       latency_max_ms=1e3 * e.max())
        return out


class SampleGaps:
    """Samples of the hardware's period grid that never reached this reader, counted from
    the gaps between the stamps it received (``missed``).

    The control path subscribes best effort with a short queue (cdsm_ros.qos.qos_profiles):
    after a stall the hardware catches up with a burst of samples, and a reader takes only
    the newest few.  This counts them where they are lost.  A stamp not newer than the last
    one (a duplicate, out of order) counts nothing."""

    def __init__(self, period: float):
        self.period_ns = period * 1e9
        self.last_ns = None
        self.missed = 0

    def see(self, stamp_ns: int) -> int:
        """Count one received stamp; returns the samples missed just before it."""
        last = self.last_ns
        if last is not None and stamp_ns <= last:
            return 0
        self.last_ns = stamp_ns
        if last is None:
            return 0
        gap = max(0, round((stamp_ns - last) / self.period_ns) - 1)
        self.missed += gap
        return gap

    def restart(self) -> None:
        """Forget the last stamp (a pause that is not loss: inactive, reconfigured)."""
        self.last_ns = None


def numba_kernels() -> dict[str, object]:
    """Every numba kernel (dispatcher) in the loaded cdsm_core modules, by name.

    A node lists them after its warm-up and later compares ``len(kernel.signatures)``: a
    kernel compiled inside the loop (a new argument type, a stale cache after a reinstall)
    costs a tick of hundreds of milliseconds, and must be caught, not guessed at."""
    import sys
    try:
        from numba.core.registry import CPUDispatcher
    except ImportError:       # numba not loaded: nothing compiled
        return {}
    out = {}
    for name, module in list(sys.modules.items()):
        if not name.startswith('cdsm_core') or module is None:
            continue
        for attr, value in vars(module).items():
            if isinstance(value, CPUDispatcher):
                out[f'{name}.{attr}'] = value
    return out
