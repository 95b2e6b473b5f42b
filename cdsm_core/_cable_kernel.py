"""Compiled inner loop of the structure matrix J (3), the per-cycle hot path.

One pass over the segments: attachment points from the body placements, the
unit vector, the capstan factor exp(-mu * accumulated contact angle) (A4)-(5),
and the line wrench [u; p x u] mapped to joint torques by the world-frame
Jacobian.  cables.py computes the same J with numpy through V, W and L; the
tests hold the two to 1e-12.
"""
import math

import numpy as np
from numba import njit


@njit(cache=True, fastmath=False)
def structure_matrix_kernel(homogeneous, jacobian, point_body, point_local, segment_a, segment_cable,
                            segment_has_bend, support_diff, mu, out):
    n = jacobian.shape[1]
    out[:, :] = 0.0
    prev = np.zeros(3)
    pa = np.zeros(3)
    pb = np.zeros(3)
    cumulative = 0.0
    for s in range(segment_a.shape[0]):
        a = segment_a[s]
        ha = homogeneous[point_body[a]]
        hb = homogeneous[point_body[a + 1]]
        for r in range(3):
            pa[r] = (ha[r, 0] * point_local[a, 0] + ha[r, 1] * point_local[a, 1]
                     + ha[r, 2] * point_local[a, 2] + ha[r, 3])
            pb[r] = (hb[r, 0] * point_local[a + 1, 0] + hb[r, 1] * point_local[a + 1, 1]
                     + hb[r, 2] * point_local[a + 1, 2] + hb[r, 3])
        u0 = pb[0] - pa[0]
        u1 = pb[1] - pa[1]
        u2 = pb[2] - pa[2]
        length = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
        if length < 1e-12:
            return False
        u0 /= length
        u1 /= length
        u2 /= length
        if segment_has_bend[s]:
            c = prev[0] * u0 + prev[1] * u1 + prev[2] * u2
            c = min(1.0, max(-1.0, c))
            cumulative += math.acos(c)
        else:
            cumulative = 0.0
        prev[0] = u0
        prev[1] = u1
        prev[2] = u2
        factor = math.exp(-mu * cumulative)
        m0 = pa[1] * u2 - pa[2] * u1
        m1 = pa[2] * u0 - pa[0] * u2
        m2 = pa[0] * u1 - pa[1] * u0
        cable = segment_cable[s]
        for j in range(n):
            sign = support_diff[j, s]
            if sign != 0.0:
                out[j, cable] += factor * sign * (jacobian[0, j] * u0 + jacobian[1, j] * u1
                                                  + jacobian[2, j] * u2 + jacobian[3, j] * m0
                                                  + jacobian[4, j] * m1 + jacobian[5, j] * m2)
    return True
