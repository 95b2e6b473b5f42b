"""Compiled cable kinematics, the per-cycle hot path of the controllers and the plant.

One pass over the segments gives l(q), dl/dq and J(q) = -(V W)^T L of (3): body
placements by forward kinematics of the revolute chain (x, y or z joints, as
`Robot` builds them), attachment points, unit vectors, the capstan factor
exp(-mu * accumulated contact angle) (A4)-(5), and each segment's length rate
per joint.  cables.py forms V, W and L explicitly with numpy and Pinocchio; the
tests hold the two together to 1e-12 and J(mu = 0) to -(dl/dq)^T by finite
differences.
"""
import math

import numpy as np
from numba import njit


@njit(cache=True)
def forward_kinematics(q, placements, axes, parents, out):
    """Body placements T_k = T_parent(k) * placement_k * Rot(axis_k, q_k); body 0 is the base."""
    out[0, :, :] = 0.0
    for r in range(4):
        out[0, r, r] = 1.0
    for k in range(1, placements.shape[0]):
        c = math.cos(q[k - 1])
        s = math.sin(q[k - 1])
        rot = np.eye(4)
        a = axes[k]
        if a == 0:
            rot[1, 1] = c; rot[1, 2] = -s; rot[2, 1] = s; rot[2, 2] = c
        elif a == 1:
            rot[0, 0] = c; rot[0, 2] = s; rot[2, 0] = -s; rot[2, 2] = c
        else:
            rot[0, 0] = c; rot[0, 1] = -s; rot[1, 0] = s; rot[1, 1] = c
        out[k] = out[parents[k]] @ placements[k] @ rot


@njit(cache=True, inline='always')
def segment_geometry(T, a, point_body, point_local, pa, pb, u) -> float:
    """The segment from point a to point a + 1 at placements T: its end points pa, pb in the
    base frame and its unit vector u (filled in), and its length (< 1e-12: degenerate, u is
    then left unnormalised).  Shared by every kernel that walks the segments."""
    ba = point_body[a]
    bb = point_body[a + 1]
    for r in range(3):
        pa[r] = (T[ba, r, 0] * point_local[a, 0] + T[ba, r, 1] * point_local[a, 1]
                 + T[ba, r, 2] * point_local[a, 2] + T[ba, r, 3])
        pb[r] = (T[bb, r, 0] * point_local[a + 1, 0] + T[bb, r, 1] * point_local[a + 1, 1]
                 + T[bb, r, 2] * point_local[a + 1, 2] + T[bb, r, 3])
    u[0] = pb[0] - pa[0]
    u[1] = pb[1] - pa[1]
    u[2] = pb[2] - pa[2]
    length = math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
    if length >= 1e-12:
        u[0] /= length
        u[1] /= length
        u[2] /= length
    return length


@njit(cache=True, inline='always')
def length_rate(T, axes, j, moving_end_b, pa, pb, u) -> float:
    """dl_s/dq_j of a segment that joint j moves at one end only: u . (w_j x (p - o_j)) of
    its moving end p (pb if ``moving_end_b``, else pa, with the opposite sign), written as
    (p - o) . (u x w)."""
    k = j + 1
    w0 = T[k, 0, axes[k]]
    w1 = T[k, 1, axes[k]]
    w2 = T[k, 2, axes[k]]
    if moving_end_b:
        d0 = pb[0] - T[k, 0, 3]; d1 = pb[1] - T[k, 1, 3]; d2 = pb[2] - T[k, 2, 3]
        sign = 1.0
    else:
        d0 = pa[0] - T[k, 0, 3]; d1 = pa[1] - T[k, 1, 3]; d2 = pa[2] - T[k, 2, 3]
        sign = -1.0
    return sign * (d0 * (u[1] * w2 - u[2] * w1) + d1 * (u[2] * w0 - u[0] * w2) + d2 * (u[0] * w1 - u[1] * w0))


@njit(cache=True)
def cable_terms(q, placements, axes, parents, support, point_body, point_local, segment_a,
                 segment_cable, segment_has_bend, mu, lengths, dl, J):
    """l(q), dl/dq (m x n) and J_mu(q) (n x m) of (3)-(5) in one pass over the segments.

    dl_s/dq_j = u_s . (dp_b/dq_j - dp_a/dq_j) with dp/dq_j = w_j x (p - o_j) when joint
    j carries the point's body.  J_mu = -sum_s exp(-mu phi_s) (dl_s/dq)^T: the capstan
    factor (A4)-(5) of segment s times its line wrench; with mu = 0, J = -(dl/dq)^T.
    Returns False if a segment has zero length."""
    nb = placements.shape[0]
    n = q.shape[0]
    T = np.empty((nb, 4, 4))
    forward_kinematics(q, placements, axes, parents, T)
    lengths[:] = 0.0
    dl[:, :] = 0.0
    J[:, :] = 0.0
    pa = np.empty(3)
    pb = np.empty(3)
    u = np.empty(3)
    prev = np.zeros(3)
    cumulative = 0.0
    for s in range(segment_a.shape[0]):
        a = segment_a[s]
        ba = point_body[a]
        bb = point_body[a + 1]
        length = segment_geometry(T, a, point_body, point_local, pa, pb, u)
        if length < 1e-12:
            return False
        if segment_has_bend[s]:
            c = min(1.0, max(-1.0, prev[0] * u[0] + prev[1] * u[1] + prev[2] * u[2]))
            cumulative += math.acos(c)
        else:
            cumulative = 0.0
        prev[0] = u[0]
        prev[1] = u[1]
        prev[2] = u[2]
        factor = math.exp(-mu * cumulative)
        cable = segment_cable[s]
        lengths[cable] += length
        for j in range(n):
            sa = support[ba, j]
            sb = support[bb, j]
            if sa == sb:
                continue  # both ends ride on joint j (or neither): its rotation keeps the length
            g = length_rate(T, axes, j, sb != 0.0, pa, pb, u)   # only the moving end contributes
            dl[cable, j] += g
            J[j, cable] -= factor * g
    return True


@njit(cache=True)
def structure_matrices(Q, placements, axes, parents, support, point_body, point_local, segment_a,
                       segment_cable, segment_has_bend, mu, m, out):
    """J_mu(q) of :func:`cable_terms` for every row of Q into out (N, n, m), in one call (a
    whole trajectory checked without a Python call per sample).  Returns the index of the
    first row where a segment has zero length, or -1."""
    n = Q.shape[1]
    lengths = np.empty(m)
    dl = np.empty((m, n))
    J = np.empty((n, m))
    for i in range(Q.shape[0]):
        if not cable_terms(Q[i], placements, axes, parents, support, point_body, point_local,
                           segment_a, segment_cable, segment_has_bend, mu, lengths, dl, J):
            return i
        out[i] = J
    return -1


def chain_arrays(model):
    """The revolute chain of a Pinocchio model for :func:`forward_kinematics`:
    joint placements (njoints, 4, 4), axis index per joint (0/1/2 for x/y/z), parents."""
    axis_of = {'JointModelRX': 0, 'JointModelRY': 1, 'JointModelRZ': 2}
    placements = np.array([model.jointPlacements[k].homogeneous for k in range(model.njoints)])
    axes = np.array([0] + [axis_of[model.joints[k].shortname()] for k in range(1, model.njoints)],
                    dtype=np.int64)
    return placements, axes, np.array(list(model.parents), dtype=np.int64)


def support_matrix(model) -> np.ndarray:
    """(njoints, nv): 1 where joint j moves body k (body k is carried by joint k; row 0 is
    the base), the ``support`` argument of :func:`cable_terms`."""
    support = np.zeros((model.njoints, model.nv))
    for body in range(1, model.njoints):
        for joint_id in model.supports[body][1:]:
            support[body, model.joints[joint_id].idx_v] = 1.0
    return support


@njit(cache=True)
def frame_placements(Q, placements, axes, parents, body, local, out):
    """Homogeneous placement of a frame fixed on `body` (offset `local`, 4x4) for every row of Q."""
    T = np.empty((placements.shape[0], 4, 4))
    for i in range(Q.shape[0]):
        forward_kinematics(Q[i], placements, axes, parents, T)
        out[i] = T[body] @ local
