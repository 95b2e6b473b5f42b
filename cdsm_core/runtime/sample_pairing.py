"""Pairing the low level's two inputs (cable_tensions, tension_setpoint) by sample stamp."""
from __future__ import annotations


class SamplePairer:
    """Pairs a hardware sample (cable_tensions) with the tension set-point carrying its stamp.

    The low level computes as soon as both halves of stamp s are in.  If the set-point for
    s is not in ``wait`` seconds after the sample, it computes with the newest set-point,
    extrapolated by its rate to s (counted as ``setpoint_late``), so every sample still gets
    a command carrying its stamp -- unless the newest set-point is more than ``max_age``
    older than the sample (the high level stopped): then the sample is dropped (counted as
    ``stale``), no command goes out, and the hardware's watchdog takes over."""

    def __init__(self, wait: float = 0.002, max_age: float = 0.05):
        self.wait_ns = int(wait * 1e9)
        self.max_age_ns = int(max_age * 1e9)
        self.stale = 0
        self.sample = None           # (stamp, arrival monotonic ns, payload)
        self.setpoint = None         # parsed set-point dict
        self.late = 0

    def add_sample(self, stamp: int, payload, now_ns: int) -> list:
        """Returns the (sample, setpoint, matched) triples ready to compute (0, 1 or 2).

        A still-pending older sample is computed first, with the newest set-point."""
        ready = self.flush(force=True)
        self.sample = (stamp, now_ns, payload)
        if self.setpoint is not None and self.setpoint['stamp'] == stamp:
            ready.append(self._take(True))
        return ready

    def add_setpoint(self, setpoint: dict) -> list:
        self.setpoint = setpoint
        if self.sample is not None and self.sample[0] == setpoint['stamp']:
            return [self._take(True)]
        return []

    def deadline(self) -> int | None:
        """Monotonic ns by which the pending sample is computed without its own set-point;
        None while there is nothing it could be computed with (no set-point yet: before the
        start the low level must block, not spin -- at real-time priority a spin starves
        the core)."""
        if self.sample is None or self.setpoint is None:
            return None
        return self.sample[1] + self.wait_ns

    def flush(self, now_ns: int | None = None, force: bool = False) -> list:
        """The pending sample with the newest set-point, if forced or past its deadline."""
        if self.sample is None or self.setpoint is None:
            return []
        if not (force or now_ns >= self.deadline()):
            return []
        if self.sample[0] - self.setpoint['stamp'] > self.max_age_ns:
            self.sample = None
            self.stale += 1
            return []
        self.late += 1
        return [self._take(False)]

    def _take(self, matched: bool):
        sample, self.sample = self.sample, None
        setpoint = self.setpoint
        if not matched:  # extrapolate the newest set-point to the sample's time
            h = (sample[0] - setpoint['stamp']) * 1e-9
            setpoint = dict(setpoint, positions=setpoint['positions'] + h * setpoint['velocities'])
        return sample, setpoint, matched
