"""Rotations as unit quaternions (x, y, z, w), for many matrices at once: the plug poses
a run records (cdsm_core/model/robot.py) and the /tf frames (cdsm_core/model/urdf.py)."""
from __future__ import annotations

import numpy as np


def rotation_to_quaternion(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (x, y, z, w) of rotation matrices R (N, 3, 3), w >= 0.

    Shepperd's method: each row uses the largest of w, x, y, z as the pivot, so no
    division by a small number."""
    R = np.asarray(R, float)
    trace = R[:, 0, 0] + R[:, 1, 1] + R[:, 2, 2]
    diag = np.stack([trace, R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]], axis=1)
    pivot = np.argmax(diag, axis=1)
    q = np.empty((R.shape[0], 4))   # (x, y, z, w)
    for case in range(4):
        rows = pivot == case
        if not rows.any():
            continue
        r = R[rows]
        if case == 0:
            s = 2.0 * np.sqrt(1.0 + trace[rows])
            q[rows] = np.stack([(r[:, 2, 1] - r[:, 1, 2]) / s, (r[:, 0, 2] - r[:, 2, 0]) / s,
                                (r[:, 1, 0] - r[:, 0, 1]) / s, 0.25 * s], axis=1)
        elif case == 1:
            s = 2.0 * np.sqrt(1.0 + r[:, 0, 0] - r[:, 1, 1] - r[:, 2, 2])
            q[rows] = np.stack([0.25 * s, (r[:, 0, 1] + r[:, 1, 0]) / s, (r[:, 0, 2] + r[:, 2, 0]) / s,
                                (r[:, 2, 1] - r[:, 1, 2]) / s], axis=1)
        elif case == 2:
            s = 2.0 * np.sqrt(1.0 + r[:, 1, 1] - r[:, 0, 0] - r[:, 2, 2])
            q[rows] = np.stack([(r[:, 0, 1] + r[:, 1, 0]) / s, 0.25 * s, (r[:, 1, 2] + r[:, 2, 1]) / s,
                                (r[:, 0, 2] - r[:, 2, 0]) / s], axis=1)
        else:
            s = 2.0 * np.sqrt(1.0 + r[:, 2, 2] - r[:, 0, 0] - r[:, 1, 1])
            q[rows] = np.stack([(r[:, 0, 2] + r[:, 2, 0]) / s, (r[:, 1, 2] + r[:, 2, 1]) / s, 0.25 * s,
                                (r[:, 1, 0] - r[:, 0, 1]) / s], axis=1)
    q[q[:, 3] < 0.0] *= -1.0
    return q
