"""The high level's buffer of joint_reference points, evaluated at a sample's stamp."""
from __future__ import annotations

from collections import deque

import numpy as np


class ReferenceBuffer:
    """Stamped reference points (q_d, q_d', q_d''), evaluated at any sample stamp.

    Between two points: cubic Hermite on (q_d, q_d'), linear on q_d''.  Past the newest
    point: second-order extrapolation for at most ``max_extrapolation`` seconds.  Before
    the oldest point (the experiment has not started) or too far ahead: None."""

    def __init__(self, capacity: int = 256, max_extrapolation: float = 0.05):
        self.points: deque = deque(maxlen=capacity)
        self.max_extrapolation = max_extrapolation
        self.extrapolated = 0

    def add(self, ns: int, t: float, q, dq, ddq) -> None:
        self.points.append((ns, t, np.asarray(q, float), np.asarray(dq, float), np.asarray(ddq, float)))

    def at(self, ns: int):
        """(t, q_d, dq_d, ddq_d) at stamp ns, or None."""
        points = self.points
        if not points or ns < points[0][0]:
            return None
        last = points[-1]
        if ns >= last[0]:
            h = (ns - last[0]) * 1e-9
            if h > self.max_extrapolation:
                return None
            if h > 0:
                self.extrapolated += 1
            _, t, q, dq, ddq = last
            return t + h, q + dq * h + 0.5 * ddq * h * h, dq + ddq * h, ddq
        k = len(points) - 2  # newest points are the likely ones: search backwards
        while points[k][0] > ns:
            k -= 1
        n0, t0, q0, v0, a0 = points[k]
        n1, t1, q1, v1, a1 = points[k + 1]
        h = (n1 - n0) * 1e-9
        s = (ns - n0) / (n1 - n0)
        h00, h10, h01, h11 = (2 * s ** 3 - 3 * s ** 2 + 1, s ** 3 - 2 * s ** 2 + s,
                              -2 * s ** 3 + 3 * s ** 2, s ** 3 - s ** 2)
        q = h00 * q0 + h10 * h * v0 + h01 * q1 + h11 * h * v1
        dq = ((6 * s ** 2 - 6 * s) * q0 + (3 * s ** 2 - 4 * s + 1) * h * v0
              + (-6 * s ** 2 + 6 * s) * q1 + (3 * s ** 2 - 2 * s) * h * v1) / h
        return t0 + s * (t1 - t0), q, dq, a0 + s * (a1 - a0)
