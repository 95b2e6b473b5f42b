"""The plant's compiled kernels (cdsm_core/sim/plant.py says what they integrate and why):
per-segment cable terms and the sliding capstan's J_mu(q, q'), the right-hand side and
RK4 stages of x = (q, q', theta_m, theta_m'), the interval integrator, and the sensors.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from cdsm_core.model._cable_kernel import cable_terms as _cable_terms, forward_kinematics, length_rate, segment_geometry

@njit(cache=True)
def _segment_terms(q, placements, axes, parents, support, point_body, point_local, segment_a,
                   segment_has_bend, seg_dl, seg_phi):
    """Per segment s: its length rate per joint dl_s/dq_j (seg_dl, S x n) and the contact angle
    phi_s of the bend at its start (seg_phi; 0 for a cable's first segment), (A4).

    The geometry of cdsm_core/model/_cable_kernel.py's cable_terms (its segment_geometry and
    length_rate), kept per segment so that the direction-dependent capstan factor can be
    formed from the current q'.
    Returns False if a segment has zero length."""
    nb = placements.shape[0]
    n = q.shape[0]
    T = np.empty((nb, 4, 4))
    forward_kinematics(q, placements, axes, parents, T)
    seg_dl[:, :] = 0.0
    pa = np.empty(3)
    pb = np.empty(3)
    u = np.empty(3)
    prev = np.zeros(3)
    for s in range(segment_a.shape[0]):
        a = segment_a[s]
        ba = point_body[a]
        bb = point_body[a + 1]
        if segment_geometry(T, a, point_body, point_local, pa, pb, u) < 1e-12:
            return False
        if segment_has_bend[s]:
            c = min(1.0, max(-1.0, prev[0] * u[0] + prev[1] * u[1] + prev[2] * u[2]))
            seg_phi[s] = math.acos(c)
        else:
            seg_phi[s] = 0.0
        prev[0] = u[0]
        prev[1] = u[1]
        prev[2] = u[2]
        for j in range(n):
            if support[ba, j] == support[bb, j]:
                continue
            seg_dl[s, j] = length_rate(T, axes, j, support[bb, j] != 0.0, pa, pb, u)
    return True


@njit(cache=True)
def _sliding_structure(dq, n, m, mu, v_s, seg_dl, seg_phi, segment_cable, segment_has_bend, J, v):
    """J_mu(q, q') with the capstan friction opposing the cable's sliding at every bend.

    At the bend b at the start of segment b, the cable slides toward the drive (winding in)
    at v_b = -sum_{s >= b, same cable} dl_s/dq q' (the part beyond the bend shortens; the
    cable is taken inextensible for the sliding speed).  The tension ratio across the bend is
    exp(-mu sgn_eps(v_b) phi_b) with sgn_eps(v) = tanh(v / v_s): winding in (v >> v_s) it
    falls away from the drive, exp(-mu phi) as (A4); paying out (v << -v_s) it rises,
    exp(+mu phi); within the stiction band |v| ~ v_s it passes smoothly through 1.  Segment s
    then carries tau0 exp(-mu sum_{b <= s} sgn_eps(v_b) phi_b), and (3)'s
    J = -sum_s factor_s (dl_s/dq)^T as in the fixed model."""
    S = seg_dl.shape[0]
    for j in range(n):
        for c in range(m):
            J[j, c] = 0.0
    # suffix sums of the segment length rates, per cable (segments of a cable are consecutive);
    # v: scratch of S entries (the sliding speeds)
    tail = 0.0
    for s in range(S - 1, -1, -1):
        if s == S - 1 or segment_cable[s + 1] != segment_cable[s]:
            tail = 0.0
        rate = 0.0
        for j in range(n):
            rate += seg_dl[s, j] * dq[j]
        tail += rate
        v[s] = -tail
    exponent = 0.0
    for s in range(S):
        if not segment_has_bend[s]:
            exponent = 0.0      # a cable's first segment: tau0 itself, as in cable_terms
            factor = 1.0        # (phi = 0 there: no tanh or exp to spend)
        else:
            exponent += math.tanh(v[s] / v_s) * seg_phi[s]
            factor = math.exp(-mu * exponent)
        c = segment_cable[s]
        for j in range(n):
            J[j, c] -= factor * seg_dl[s, j]


@njit(cache=True)
def _rhs(x, tau_m, n, m, cab, jnt, Minv, Cm, g, qref, lref, dl, J, dx, tension):
    """Right-hand side of the frozen-coefficient model: (1), the cables, (8)-(9).

    Cm[j] = C(q_mid, e_j): C(q, q') is linear in q', so C(q_mid, q') q' is evaluated
    exactly for the current q' (freezing C(q_mid, q'_0) instead was the largest error)."""
    q = x[:n]
    dq = x[n:2 * n]
    th = x[2 * n:2 * n + m]
    dth = x[2 * n + m:]
    joint_torque = np.empty(n)
    for j in range(n):
        joint_torque[j] = -g[j] - jnt[0, j] * dq[j]
        if jnt[1, j] != 0.0:
            joint_torque[j] -= jnt[1, j] * math.tanh(dq[j] / jnt[2, j])
        for k in range(n):
            for i in range(n):
                joint_torque[j] -= dq[k] * Cm[k, j, i] * dq[i]
    for c in range(m):
        stretch = lref[c] - cab[2, c] + cab[3, c] * th[c]
        rate = cab[3, c] * dth[c]
        for j in range(n):
            stretch += dl[c, j] * (q[j] - qref[j])
            rate += dl[c, j] * dq[j]
        t = 0.0
        if stretch > 0.0:
            t = cab[0, c] * stretch + cab[1, c] * rate
            if t < 0.0:
                t = 0.0  # a cable cannot push, not even through its damping
        tension[c] = t
        for j in range(n):
            joint_torque[j] += J[j, c] * t
        dx[2 * n + c] = dth[c]
        dx[2 * n + m + c] = (tau_m[c] - cab[3, c] * t - cab[5, c] * dth[c]) / cab[4, c]
    for j in range(n):
        dx[j] = dq[j]
        acc = 0.0
        for i in range(n):
            acc += Minv[j, i] * joint_torque[i]
        dx[n + j] = acc


@njit(cache=True)
def _stage(x, k_prev, step, k_out, tmp, tau_m, n, m, cab, jnt, Minv, Cm, g, q0, l0, dl, J, tension):
    """One RK4 stage: k_out = f(x + step k_prev) (step 0: f(x) itself)."""
    if step == 0.0:
        point = x
    else:
        for r in range(x.shape[0]):
            tmp[r] = x[r] + step * k_prev[r]
        point = tmp
    _rhs(point, tau_m, n, m, cab, jnt, Minv, Cm, g, q0, l0, dl, J, k_out, tension)


@njit(cache=True)
def _integrate(x, seg_tau, seg_h, seg_nsub, snap, n, m, cab, jnt, M, Cm, g, qmid, placements, axes,
               parents, support, point_body, point_local, segment_a, segment_cable, segment_has_bend, mu,
               x_snap, tension, v_s):
    """Advance x with the configuration terms frozen at qmid through the pieces p of an
    interval: motor torques seg_tau[p] held for seg_nsub[p] RK4 substeps of seg_h[p].

    Writes the state after `snap` substeps in all into x_snap (if 0 <= snap <= their sum)
    and the input tensions at the final state (the last piece's torques) into `tension`.  Returns False on a degenerate
    cable geometry.  v_s > 0: the capstan friction follows the sliding direction
    (:func:`_sliding_structure`, with the segment geometry frozen at qmid), formed twice
    per substep: from q' at its start for k1, and from q' at its first half step
    (x + h/2 k1) for k2-k4.  Formed at every RK stage instead, its two transcendentals per
    bend were 60 % of this kernel; against a fine RK4 forming it at every stage the two
    forms differ by 4.6e-6 and 5.5e-7 rad over 1 s (test_plant.py), below the fixed
    model's own 1e-5.  Once per substep is not enough: from the start's q' alone, 2.5e-5
    rad; with k1 reusing the previous substep's, 2.4e-3 rad -- within the stiction band
    the tension ratio is steep in q', so k1 must see its own.  v_s <= 0: the fixed factor
    exp(-mu phi) of (A4)."""
    lmid = np.empty(m)
    dl = np.empty((m, n))
    J = np.empty((n, m))
    if not _cable_terms(qmid, placements, axes, parents, support, point_body, point_local,
                        segment_a, segment_cable, segment_has_bend, mu, lmid, dl, J):
        return False
    # l(q) ~ l(q_0) + dl/dq(q_mid) (q - q_0): anchored at the interval's start, the stretch
    # (and so the tension) is continuous from one interval to the next, and with the
    # midpoint slope l(q_1) is still matched to third order (midpoint rule for the line
    # integral of dl/dq).  l(q_mid) is not needed.
    q0 = x[:n].copy()
    l0 = np.empty(m)
    if not _cable_terms(q0, placements, axes, parents, support, point_body, point_local,
                        segment_a, segment_cable, segment_has_bend, mu, l0, np.empty((m, n)),
                        np.empty((n, m))):
        return False
    sliding = v_s > 0.0
    S = segment_a.shape[0]
    seg_dl = np.empty((S, n))
    seg_phi = np.empty(S)
    v_slide = np.empty(S)
    if sliding and not _segment_terms(qmid, placements, axes, parents, support, point_body, point_local,
                                      segment_a, segment_has_bend, seg_dl, seg_phi):
        return False
    Ms = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            Ms[i, j] = M[min(i, j), max(i, j)]  # crba fills the upper triangle
    Minv = np.linalg.inv(Ms)
    size = x.shape[0]
    k1 = np.empty(size)
    k2 = np.empty(size)
    k3 = np.empty(size)
    k4 = np.empty(size)
    tmp = np.empty(size)
    dq_mid = np.empty(n)
    if snap == 0:
        x_snap[:] = x
    done = 0
    for piece in range(seg_nsub.shape[0]):
        tau_m = seg_tau[piece]
        h = seg_h[piece]
        for _ in range(seg_nsub[piece]):
            # RK4: k1 at x, k2 and k3 at the half steps, k4 at the full step; J_mu of the
            # sliding capstan from q' at the start (k1) and at the first half step (k2-k4)
            if sliding:
                _sliding_structure(x[n:2 * n], n, m, mu, v_s, seg_dl, seg_phi, segment_cable, segment_has_bend,
                                   J, v_slide)
            _stage(x, x, 0.0, k1, tmp, tau_m, n, m, cab, jnt, Minv, Cm, g, q0, l0, dl, J, tension)
            if sliding:
                for j in range(n):
                    dq_mid[j] = x[n + j] + 0.5 * h * k1[n + j]
                _sliding_structure(dq_mid, n, m, mu, v_s, seg_dl, seg_phi, segment_cable, segment_has_bend,
                                   J, v_slide)
            _stage(x, k1, 0.5 * h, k2, tmp, tau_m, n, m, cab, jnt, Minv, Cm, g, q0, l0, dl, J, tension)
            _stage(x, k2, 0.5 * h, k3, tmp, tau_m, n, m, cab, jnt, Minv, Cm, g, q0, l0, dl, J, tension)
            _stage(x, k3, h, k4, tmp, tau_m, n, m, cab, jnt, Minv, Cm, g, q0, l0, dl, J, tension)
            for r in range(size):
                x[r] += h / 6.0 * (k1[r] + 2.0 * k2[r] + 2.0 * k3[r] + k4[r])
            done += 1
            if done == snap:
                x_snap[:] = x
    if sliding:
        _sliding_structure(x[n:2 * n], n, m, mu, v_s, seg_dl, seg_phi, segment_cable, segment_has_bend, J, v_slide)
    _rhs(x, seg_tau[seg_nsub.shape[0] - 1], n, m, cab, jnt, Minv, Cm, g, q0, l0, dl, J, k1, tension)
    return True


@njit(cache=True)
def _sensor_kernel(x, x_snap, tension, noise, last_q, const, calibration, dt, window, n, m):
    """Encoders and load cells at the end of a cycle, section 6.1.

    const = (joint resolution, joint noise [counts], motor resolution, motor noise [counts],
    load-cell resolution, load-cell noise [N]); calibration = (joint zero offsets (n), load-cell
    scales (m), load-cell biases (m)): a joint encoder reads q + offset, a load cell
    scale tau0 + bias.  Positions: round(value / res + sigma * w) * res.
    Joint velocity: backward difference of the joint encoder over the sample period dt.
    Motor velocity: the drive differences its own encoder over `window` (x_snap holds the
    state at the window's start).  Load cells read the input tension tau0 (point 1)."""
    jr, jn, mr, mn, lr, ln = const[0], const[1], const[2], const[3], const[4], const[5]
    q = np.empty(n)
    dq = np.empty(n)
    tau = np.empty(m)
    theta = np.empty(m)
    dtheta = np.empty(m)
    for j in range(n):
        q[j] = np.rint((x[j] + calibration[j]) / jr + jn * noise[j]) * jr
        dq[j] = (q[j] - last_q[j]) / dt if dt > 0.0 else 0.0
    for c in range(m):
        theta[c] = np.rint(x[2 * n + c] / mr + mn * noise[n + c]) * mr
        before = np.rint(x_snap[2 * n + c] / mr + mn * noise[n + m + c]) * mr
        dtheta[c] = (theta[c] - before) / window if window > 0.0 else 0.0
        t = calibration[n + c] * tension[c] + calibration[n + m + c] + ln * noise[n + 2 * m + c]
        tau[c] = np.rint(t / lr) * lr if lr > 0.0 else t
    return q, dq, tau, theta, dtheta
