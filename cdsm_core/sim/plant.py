"""The simulated hardware: the true CDSM, elastic cables, ball-screw drives and sensors.

This is the truth the controllers do not know (README, "The experiment and
the controllers").  Equation numbers refer to Lou et al., Sensors 2021, 21, 1623.

Model
-----
* Arm, (1) with Gamma_e = 0, on the *true* robot: Table 2 inertia (the
  controllers start from 0.9 pi), attachment points a few mm off the nominal
  ones, a different capstan coefficient mu (A4) and viscous friction F, and an
  optional smooth Coulomb term:

      M(q) q'' + C(q, q') q' + F q' + tau_c tanh(q'/v_c) + g(q) = J_mu(q[, q']) tau0.

* Capstan friction at the bends, ``truth.capstan_direction``.  ``fixed`` is (A4)-(5) as
  the controllers model it: segment s carries tau0 exp(-mu phi_1..s), the tension always
  falling away from the drive.  ``sliding`` lets the friction oppose the cable's actual
  motion through each bend b: with the sliding speed toward the drive
  v_b = -sum_{s >= b} dl_s/dq q' (the part of the cable beyond the bend shortens; the
  elastic stretch rate is neglected here) and the smooth sign sgn(v) = tanh(v / v_s),

      segment s carries  tau0 exp(-mu sum_{b <= s} tanh(v_b / v_s) phi_b),
      J_mu(q, q') = -sum_s exp(-mu sum_{b <= s} tanh(v_b / v_s) phi_b) (dl_s/dq)^T   (3),

  so a cable winding in (v_b >> v_s) is (A4) exactly, one paying out (v_b << -v_s) gains
  tension away from the drive, exp(+mu phi_b), and within the stiction band |v_b| ~ v_s
  the ratio passes smoothly through 1 (at rest the bends carry no friction: the static
  balance of reset uses J at mu = 0).  The friction force at a bend,
  T_b-1 - T_b, has the sign of v_b, so it only ever dissipates (test_plant.py).
* Cables, elastic and unilateral.  Cable i is wound in by D_i theta_m,i at the
  drive (x_T = -D theta_m, ball_screw.py), so its stretch is

      s_i = l_i(q) - l0_i + D_i theta_m,i,
      tau0_i = max(0, k_i s_i + c_i s_i')  if s_i > 0,  else 0,

  with the rest length l0 = l(q_home), q_home = 0 (the motor-angle origin is
  where each cable is just taut in the home pose).  A slack cable carries
  nothing; the damping c_i acts only while taut and can never push.
* Drives, (8)-(9) solved for the motor acceleration (x_T = -D theta_m):

      (J_m + J_s + D^2 M_T) theta_m'' = tau_m - D tau0 - D^2 C_T theta_m',

  with tau_m saturated at +-torque_limit.

Integrator
----------
The configuration-dependent terms change slowly (the arm moves ~1 mrad per
4 ms cycle) while the cable-slider-arm dynamics ring at up to ~24 Hz.  So each
interval of at most ``max_interval`` (4 ms) evaluates M, C(q, .), g, J_mu,
l and dl/dq *once*, at the predicted midpoint q_mid = q + h q'/2 (midpoint
freezing keeps the scheme second order in the interval), and integrates

    x = (q, q', theta_m, theta_m')

with l(q) ~ l(q_0) + dl/dq(q_mid) (q - q_0) and the other terms frozen, by RK4 at
``substep`` inside one compiled call.  The cable kinematics (l, dl/dq, J_mu)
are computed in the same call from q, so per interval there are 2 + n Pinocchio
calls (crba, gravity, and the n Coriolis matrices C(q_mid, e_j), so that the
quadratic C(q, q') q' follows q' inside the interval) and one numba call.  An
interval is also shortened so that no joint turns more than ``max_angle`` in it:
the freezing error grows as (q' h)^2.  The tests hold this against a fine RK4
that re-evaluates everything every 0.1 ms (1e-5 rad over 1 s of servoed motion
at up to 1.4 rad/s).  Violent motion is less exact: the arm falling and bouncing
off its cables at 3-4 rad/s differs from the reference by ~2e-4 rad over 1 s.

Sensors
-------
Sampled at the end of every ``step`` (the paper's 4 ms cycle, section 6.1):
joint encoders (quantised + noise; velocity = backward difference over the
sample period, as a 4 ms fieldbus master sees it), motor encoders (velocity =
difference over the drive's own short window), load cells reading the input
tension tau0 (quantised + noise).  All noise comes from one numpy Generator
seeded at construction: same seed, same run.
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from pathlib import Path

import daqp
import numpy as np
import pinocchio as pin
from numba import njit

from cdsm_core.model._cable_kernel import (cable_terms as _cable_terms, chain_arrays, forward_kinematics,
                                          length_rate, segment_geometry, support_matrix)
from cdsm_core.config import ConfigError, Fields, load_yaml, parse, setting
from cdsm_core.model.robot import Robot, robot_from_dict
from cdsm_core.sim.loop_model import LoopModel



# ---------------------------------------------------------------------- compiled kernels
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


# ---------------------------------------------------------------------- data
@dataclass(frozen=True)
class Measurement:
    """One sensor sample, as the hardware publishes it every cycle (noise and resolution applied)."""

    t: float                      # sample time [s]
    q: np.ndarray                 # joint encoders [rad]
    dq: np.ndarray                # joint velocity from encoder differences [rad/s]
    tau0: np.ndarray              # load cells: input cable tensions [N]
    motor_position: np.ndarray    # motor encoders [rad]
    motor_velocity: np.ndarray    # drive's velocity estimate [rad/s]
    motor_effort: np.ndarray      # torque the drive applied (after its limit) [N m]


@dataclass(frozen=True)
class PlantState:
    """The exact, noise-free state (for tests and analysis, never for controllers)."""

    t: float
    q: np.ndarray
    dq: np.ndarray
    motor_position: np.ndarray    # theta_m [rad]
    motor_velocity: np.ndarray    # theta_m' [rad/s]
    tau0: np.ndarray              # true input tensions [N]
    stretch: np.ndarray           # s = l(q) - l0 + D theta_m [m]; <= 0 means slack
    motor_torque: np.ndarray      # applied (saturated) tau_m [N m]


# ---------------------------------------------------------------------- plant.yaml's schema
# One schema per section (cdsm_core/config.py: parse); PlantConfig below is the flat view
# the plant reads.  The values and their reasons live in config/plant.yaml.
@dataclass(frozen=True, kw_only=True)
class IntegrationSettings:
    substep: float = setting('RK4 step inside a cycle (at most max_interval)', 's', positive=True)
    max_interval: float = setting('longest interval with frozen configuration terms', 's', positive=True)
    max_angle: float = setting('largest joint rotation within one frozen interval', 'rad', positive=True)

    def check(self, fields: Fields) -> None:
        if self.substep > self.max_interval:
            raise fields.error('substep', f'must not exceed max_interval ({self.max_interval}), '
                                          f'got {self.substep}')


@dataclass(frozen=True, kw_only=True)
class AttachmentOffsetSettings:
    range: float = setting('half-width of the uniform offset of each attachment point, per in-plane '
                           'coordinate', 'm', nonnegative=True)
    seed: int | None = setting("seed of the offsets (a fixed as-built robot); null = the run's seed",
                               kind='integer', lo=0, default=None)


@dataclass(frozen=True, kw_only=True)
class CoulombFrictionSettings:
    torque: np.ndarray = setting('tau_c of tau_c tanh(q\'/v_c); 0 = off', 'N m', kind='vector', length='n',
                                 nonnegative=True)
    velocity_scale: float = setting('v_c of the tanh', 'rad/s', positive=True)


@dataclass(frozen=True, kw_only=True)
class TruthSettings:
    attachment_offsets: AttachmentOffsetSettings = setting(
        'mounting tolerance of eyelets, guides and pulleys', kind='section', schema=AttachmentOffsetSettings)
    capstan_friction: float = setting('true capstan coefficient mu of (A4)', nonnegative=True)
    capstan_direction: str = setting("fixed: tension always falls away from the drive, exp(-mu phi) as (A4); "
                                     "sliding: the friction opposes the cable's sliding through each bend "
                                     "(reverses while paying out)", kind='string',
                                     choices=('fixed', 'sliding'), default='fixed')
    stiction_speed: float = setting('sliding model: v_s of the smooth sign tanh(v/v_s) of the sliding speed',
                                    'm/s', positive=True, default=5.0e-3)
    viscous_friction: np.ndarray = setting('true joint viscous friction F_ii', 'N m s/rad', kind='vector',
                                           length='n', nonnegative=True)
    coulomb_friction: CoulombFrictionSettings = setting('smooth Coulomb joint friction', kind='section',
                                                        schema=CoulombFrictionSettings)
    cable_stiffness: np.ndarray | None = setting("true k_i; null = the robot config's cables.stiffness",
                                                 'N/m', kind='vector', length='m', positive=True, default=None)
    cable_damping: np.ndarray = setting('cable damping c_i, only while taut', 'N s/m', kind='vector',
                                        length='m', nonnegative=True)
    slider_damping: np.ndarray | None = setting("true guide damping C_T; null = the robot config's",
                                                'N s/m', kind='vector', length='m', nonnegative=True,
                                                default=None)
    torque_constant: np.ndarray | None = setting('torque each drive applies per unit it is commanded (its motor '
                                                 "torque constant against the drive's nominal one; a warm "
                                                 'motor gives less); null = 1', kind='vector', length='m',
                                                 positive=True, default=None)
    screw_lead: np.ndarray | None = setting("true ball-screw lead D of (8)-(9); null = the robot config's "
                                            '(what the controllers use)', 'm/rad', kind='vector', length='m',
                                            positive=True, default=None)


@dataclass(frozen=True, kw_only=True)
class ResetSettings:
    pretension: float = setting('preferred tension of the initial static balance', 'N', positive=True)
    min_pretension: float = setting('lowest tension the initial balance allows', 'N', positive=True)

    def check(self, fields: Fields) -> None:
        if self.pretension < self.min_pretension:
            raise fields.error('pretension', f'must be >= min_pretension ({self.min_pretension})')


@dataclass(frozen=True, kw_only=True)
class EncoderSettings:
    counts_per_rev: float = setting('encoder counts per revolution', positive=True)
    noise_counts: float = setting('encoder noise (sigma)', 'counts', nonnegative=True)


@dataclass(frozen=True, kw_only=True)
class MotorEncoderSettings(EncoderSettings):
    velocity_window: float = setting("the drive's velocity differencing window", 's', positive=True)


@dataclass(frozen=True, kw_only=True)
class JointEncoderSettings(EncoderSettings):
    zero_offset: np.ndarray | None = setting('reading at the true zero of each joint (homing error): the '
                                             'encoder reads q + offset; null = 0', 'rad', kind='vector',
                                             length='n', default=None)


@dataclass(frozen=True, kw_only=True)
class LoadCellSettings:
    resolution: float = setting('load cell resolution', 'N', nonnegative=True)
    noise: float = setting('load cell noise (sigma)', 'N', nonnegative=True)
    bias: np.ndarray | None = setting('zero error of each load cell: it reads scale * tau0 + bias; null = 0',
                                      'N', kind='vector', length='m', default=None)
    scale: np.ndarray | None = setting('gain error of each load cell (1 = calibrated); null = 1',
                                       kind='vector', length='m', positive=True, default=None)


@dataclass(frozen=True, kw_only=True)
class SensorSettings:
    joint_encoder: JointEncoderSettings = setting('joint encoders', kind='section', schema=JointEncoderSettings)
    motor_encoder: MotorEncoderSettings = setting('motor encoders', kind='section', schema=MotorEncoderSettings)
    load_cell: LoadCellSettings = setting('load cells', kind='section', schema=LoadCellSettings)


@dataclass(frozen=True, kw_only=True)
class PlantSettings:
    """plant.yaml's ``plant`` section."""

    seed: int = setting('default run seed (sensor noise) when a caller passes none', kind='integer',
                        lo=0, default=0)
    loop: LoopModel = setting('the loop between the controllers and the drives (delay, jitter, loss, '
                              'stalls); absent = the ideal loop', kind='section', schema=LoopModel,
                              default=LoopModel())
    integration: IntegrationSettings = setting('the integrator', kind='section', schema=IntegrationSettings)
    truth: TruthSettings = setting('the true arm, cables and drives', kind='section', schema=TruthSettings)
    reset: ResetSettings = setting('the initial static balance', kind='section', schema=ResetSettings)
    sensors: SensorSettings = setting('encoders and load cells', kind='section', schema=SensorSettings)


@dataclass(frozen=True)
class PlantConfig:
    substep: float                # RK4 step inside a cycle [s]
    max_interval: float           # longest interval with frozen configuration terms [s]
    max_angle: float              # largest joint rotation within one frozen interval [rad]
    attachment_offset: float      # half-width of the uniform offset per in-plane coordinate [m]
    attachment_seed: int | None   # None: draw the offsets from the run seed
    capstan_friction: float       # true mu of (A4)
    capstan_sliding: bool         # friction follows the sliding direction (else exp(-mu phi) always)
    stiction_speed: float         # v_s of the sliding model's tanh [m/s]
    viscous_friction: np.ndarray  # true F_ii [N m s/rad]
    coulomb_torque: np.ndarray    # tau_c [N m]; 0 switches Coulomb friction off
    coulomb_velocity: float       # v_c of the tanh [rad/s]
    cable_stiffness: np.ndarray | None  # k_i [N/m]; None: the robot config's value
    cable_damping: np.ndarray     # c_i [N s/m], only while taut
    slider_damping: np.ndarray | None   # C_T [N s/m]; None: the robot config's value
    pretension: float             # reset: preferred tension [N]
    min_pretension: float         # reset: lowest tension allowed [N]
    joint_counts: float           # joint encoder counts per revolution
    joint_noise: float            # joint encoder noise [counts, sigma]
    motor_counts: float           # motor encoder counts per revolution
    motor_noise: float            # motor encoder noise [counts, sigma]
    motor_velocity_window: float  # drive's velocity differencing window [s]
    load_cell_resolution: float   # [N]
    load_cell_noise: float        # [N, sigma]
    seed: int                     # default seed
    torque_constant: np.ndarray | None = None    # applied / commanded torque per drive; None: 1
    screw_lead: np.ndarray | None = None         # true D [m/rad]; None: the robot config's
    joint_zero_offset: np.ndarray | None = None  # encoder reading at the true zero [rad]; None: 0
    load_cell_bias: np.ndarray | None = None     # [N]; None: 0
    load_cell_scale: np.ndarray | None = None    # None: 1

    @classmethod
    def from_dict(cls, data: dict, n: int, m: int, path: str | Path | None = None) -> 'PlantConfig':
        """plant.yaml's mapping (its ``plant`` section, or the section itself), validated by
        :class:`PlantSettings` (unknown keys refused naming the field)."""
        root = Fields(data, path)
        fields = root.section('plant') if root.has('plant') else root
        return cls.from_settings(parse(PlantSettings, fields, {'n': n, 'm': m}))

    @classmethod
    def from_settings(cls, settings: PlantSettings) -> 'PlantConfig':
        integ, truth, reset, sensors = settings.integration, settings.truth, settings.reset, settings.sensors
        offsets, coulomb = truth.attachment_offsets, truth.coulomb_friction
        joint, motor, cell = sensors.joint_encoder, sensors.motor_encoder, sensors.load_cell
        return cls(
            substep=integ.substep, max_interval=integ.max_interval, max_angle=integ.max_angle,
            attachment_offset=offsets.range, attachment_seed=offsets.seed,
            capstan_friction=truth.capstan_friction, viscous_friction=truth.viscous_friction,
            capstan_sliding=truth.capstan_direction == 'sliding', stiction_speed=truth.stiction_speed,
            coulomb_torque=coulomb.torque, coulomb_velocity=coulomb.velocity_scale,
            cable_stiffness=truth.cable_stiffness, cable_damping=truth.cable_damping,
            slider_damping=truth.slider_damping,
            pretension=reset.pretension, min_pretension=reset.min_pretension,
            joint_counts=joint.counts_per_rev, joint_noise=joint.noise_counts,
            motor_counts=motor.counts_per_rev, motor_noise=motor.noise_counts,
            motor_velocity_window=motor.velocity_window,
            load_cell_resolution=cell.resolution, load_cell_noise=cell.noise,
            seed=settings.seed, torque_constant=truth.torque_constant, screw_lead=truth.screw_lead,
            joint_zero_offset=joint.zero_offset, load_cell_bias=cell.bias, load_cell_scale=cell.scale,
        )


def perturbed_robot_config(robot_config: dict, cfg: PlantConfig, rng: np.random.Generator,
                           plane_axes: tuple[int, int]) -> dict:
    """The true robot's config: the nominal one with the plant's perturbations applied.

    Inertial parameters stay the config's Table 2 values.  Every attachment point moves by
    an independent uniform offset in [-r, r] along each in-plane axis (mounting tolerance of
    eyelets and guides); mu and F are replaced by the true values."""
    data = copy.deepcopy(robot_config)
    for cable in data['cables']['routing']:
        for point in cable['points']:
            xyz = [float(v) for v in point['xyz']]
            for axis in plane_axes:
                xyz[axis] += float(rng.uniform(-cfg.attachment_offset, cfg.attachment_offset))
            point['xyz'] = xyz
    data['cables']['friction_coefficient'] = cfg.capstan_friction
    friction = data['robot'].setdefault('viscous_friction', {})
    friction['coefficients'] = [float(v) for v in cfg.viscous_friction]
    if not np.allclose(cfg.viscous_friction, cfg.viscous_friction[0]):
        friction['parameters'] = 'per_joint'
    if cfg.slider_damping is not None:
        data['drive']['slider_damping'] = [float(v) for v in cfg.slider_damping]
    return data


# ---------------------------------------------------------------------- the plant
class Plant:
    """The simulated CDSM hardware: true arm (1), elastic unilateral cables, drives (8)-(9), sensors.

    Life cycle: ``from_config`` -> ``reset(q0)`` -> repeat ``step(tau_m, dt)`` / ``measure()``."""

    def __init__(self, true_robot: Robot, cfg: PlantConfig, seed: int):
        self.true_robot = true_robot
        self.config = cfg
        self.seed = int(seed)
        self.n = n = true_robot.n
        self.m = m = true_robot.m
        robot = true_robot
        drive = robot.drive
        self._model, self._data = robot.model, robot.data
        cables = robot.cables
        if cfg.cable_stiffness is not None:
            self.stiffness = np.asarray(cfg.cable_stiffness, float).copy()
        elif cables.stiffness is not None:
            self.stiffness = np.full(m, float(cables.stiffness))
        else:
            raise ConfigError('cables.stiffness', 'the plant needs a cable stiffness (robot config '
                              'or plant.truth.cable_stiffness)', robot.source)
        self.cable_damping = np.asarray(cfg.cable_damping, float).copy()
        self.lead = (drive.lead if cfg.screw_lead is None else np.asarray(cfg.screw_lead, float)).copy()
        self.torque_constant = np.ones(m) if cfg.torque_constant is None else np.asarray(cfg.torque_constant, float).copy()
        # calibration errors of the sensors: the encoder reads q + offset, a load cell scale tau0 + bias
        self._calibration = np.concatenate([
            np.zeros(n) if cfg.joint_zero_offset is None else np.asarray(cfg.joint_zero_offset, float),
            np.ones(m) if cfg.load_cell_scale is None else np.asarray(cfg.load_cell_scale, float),
            np.zeros(m) if cfg.load_cell_bias is None else np.asarray(cfg.load_cell_bias, float)])
        # the slider seen through the true screw (BallScrewDrive.rotor_inertia with the true lead)
        self.rotor_inertia = drive.motor_inertia + drive.screw_inertia + self.lead ** 2 * drive.slider_mass
        self.torque_limit = drive.torque_limit.copy()
        self.capstan_friction = float(cables.mu)
        # The sliding model's v_s (0: the fixed factor).  At rest its smooth sign is 0, so the
        # static balance of reset uses J at mu = 0 (the stiction band carries no friction).
        self._stiction_speed = float(cfg.stiction_speed) if cfg.capstan_sliding else 0.0
        self._static_mu = 0.0 if cfg.capstan_sliding else self.capstan_friction
        # Kinematic chain and routing for the compiled kernels.
        model = robot.model
        self._placements, self._axes, self._parents = chain_arrays(model)
        self._support = support_matrix(model)
        self._point_body = cables.point_body.astype(np.int64)
        self._point_local = cables.point_local.copy()
        self._segment_a = cables.segment_a.astype(np.int64)
        self._segment_cable = cables.segment_cable.astype(np.int64)
        self._segment_has_bend = cables.segment_has_bend.copy()
        # Per-cable constants: k, c, l0, D, rotor inertia, D^2 C_T (rows of one array:
        # fewer arguments through the numba dispatcher).
        self.home = np.zeros(n)
        self.rest_lengths = self.cable_terms(self.home)[0]
        self._cab = np.vstack([self.stiffness, self.cable_damping, self.rest_lengths, self.lead,
                               self.rotor_inertia, self.lead ** 2 * drive.slider_damping])
        self._jnt = np.vstack([robot.viscous_friction, cfg.coulomb_torque,
                               np.full(n, cfg.coulomb_velocity)])
        self._sensor_constants = np.array([2.0 * math.pi / cfg.joint_counts, cfg.joint_noise,
                                           2.0 * math.pi / cfg.motor_counts, cfg.motor_noise,
                                           cfg.load_cell_resolution, cfg.load_cell_noise])
        self._rng = np.random.default_rng(np.random.SeedSequence(self.seed).spawn(2)[1])
        self._x = None
        self._x_snap = np.empty(2 * n + 2 * m)
        self._coriolis = np.empty((n, n, n))   # C(q_mid, e_j), j = 1..n
        self._unit = np.eye(n)
        self._tension = np.zeros(m)
        self._torque = np.zeros(m)
        self._t = 0.0
        self._sample: Measurement | None = None

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_config(cls, robot_config, plant_cfg: dict, seed: int | None = None,
                    plant_path: str | Path | None = None, nominal=None) -> 'Plant':
        """Build the plant from the nominal robot config (path or dict) and plant.yaml's mapping.

        ``seed`` drives the sensor noise (and the attachment offsets when
        ``truth.attachment_offsets.seed`` is null); None takes ``plant.seed``.
        ``plant_path``: the file plant_cfg came from, named in its errors.  ``nominal``: the
        robot already built from ``robot_config`` (else built here)."""
        if isinstance(robot_config, (str, Path)):
            source = str(robot_config)
            robot_config = load_yaml(robot_config)
        else:
            source = None
            robot_config = copy.deepcopy(robot_config)
        if nominal is None:
            nominal = robot_from_dict(robot_config, source)
        cfg = PlantConfig.from_dict(plant_cfg, nominal.n, nominal.m, plant_path)
        seed = cfg.seed if seed is None else int(seed)
        if seed < 0:
            raise ValueError(f'seed: must be >= 0, got {seed}')
        geometry_seed = cfg.attachment_seed if cfg.attachment_seed is not None else seed
        geometry_rng = np.random.default_rng(np.random.SeedSequence(geometry_seed).spawn(2)[0])
        true_config = perturbed_robot_config(robot_config, cfg, geometry_rng, nominal.plane_axes)
        true_robot = robot_from_dict(true_config, f'{source or "<robot dict>"} (plant truth)')
        return cls(true_robot, cfg, seed)

    # ------------------------------------------------------------------ model pieces
    def cable_terms(self, q, mu: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(l(q), dl/dq (m x n), J_mu(q) (n x m)) of the true robot, through the plant's kernel
        (``mu``: override the capstan coefficient; default the true one, the fixed model)."""
        q = np.asarray(q, float)
        mu = self.capstan_friction if mu is None else float(mu)
        lengths = np.empty(self.m)
        dl = np.empty((self.m, self.n))
        J = np.empty((self.n, self.m))
        if not _cable_terms(q, self._placements, self._axes, self._parents, self._support,
                            self._point_body, self._point_local, self._segment_a, self._segment_cable,
                            self._segment_has_bend, mu, lengths, dl, J):
            raise ValueError('a cable segment has zero length: two consecutive attachment points coincide')
        return lengths, dl, J

    def structure_matrix(self, q, dq) -> np.ndarray:
        """J_mu(q, q') the arm feels: the fixed (A4) factor, or the sliding model's
        (:func:`_sliding_structure`) for the velocity dq."""
        q = np.asarray(q, float)
        if not self.config.capstan_sliding:
            return self.cable_terms(q)[2]
        S = self._segment_a.shape[0]
        seg_dl, seg_phi, J = np.empty((S, self.n)), np.empty(S), np.empty((self.n, self.m))
        _segment_terms(q, self._placements, self._axes, self._parents, self._support, self._point_body,
                       self._point_local, self._segment_a, self._segment_has_bend, seg_dl, seg_phi)
        _sliding_structure(np.asarray(dq, float), self.n, self.m, self.capstan_friction,
                           self.config.stiction_speed, seg_dl, seg_phi, self._segment_cable,
                           self._segment_has_bend, J, np.empty(S))
        return J

    def static_tensions(self, q) -> np.ndarray:
        """Input tensions holding the arm at rest at q: J_mu(q) tau0 = g(q), (1) with q' = q'' = 0.

        Among those in [min_pretension, tension_max], the one closest to the preferred
        pretension (a QP): tau0 = tau_p + N lambda with tau_p = J^+ g and N an orthonormal
        null-space basis, so the balance holds to rounding whatever the solver tolerance."""
        q = np.asarray(q, float)
        J = self.cable_terms(q, self._static_mu)[2]
        g = self.true_robot.gravity(q)
        tau_p = np.linalg.lstsq(J, g, rcond=None)[0]
        _, sv, vt = np.linalg.svd(J)
        rank = int(np.sum(sv > 1e-9 * sv[0]))
        N = vt[rank:].T
        lower = self.config.min_pretension
        upper = self.true_robot.cables.tension_max
        preferred = np.full(self.m, self.config.pretension)
        lam, _, exitflag, _ = daqp.solve(np.eye(N.shape[1]), N.T @ (tau_p - preferred), N.copy(),
                                         upper - tau_p, lower - tau_p)
        tau0 = tau_p + N @ np.asarray(lam)
        if exitflag < 1 or np.any(tau0 < lower - 1e-6) or np.any(tau0 > upper + 1e-6):
            raise ValueError(f'q0: no input tensions in [{lower}, {upper}] N hold the arm at rest '
                             f'at q = {np.round(q, 4).tolist()} (QP exit flag {exitflag})')
        return tau0

    def _vector(self, value, length: int, name: str) -> np.ndarray:
        array = np.array(value, dtype=float)   # a copy: the caller's array is never clipped in place
        if array.shape != (length,):
            raise ValueError(f'{name}: expected {length} values, got shape {array.shape}')
        # a finite sum means finite entries (cheap, every cycle); else check them one by one
        if not math.isfinite(sum(array.tolist())) and not np.all(np.isfinite(array)):
            raise ValueError(f'{name}: must be finite, got {array.tolist()}')
        return array

    # ------------------------------------------------------------------ life cycle
    def reset(self, q0, dq0=None) -> None:
        """Arm at q0 (velocity dq0, default 0), cables pretensioned for static balance.

        Tensions from :meth:`static_tensions`; motor angles from the stretches
        D theta_m = tau0 / k - l(q0) + l0; motor velocities keep the stretch constant
        (D theta_m' = -dl/dq dq0); the drives hold D tau0, which is (8) at rest."""
        q0 = self._vector(q0, self.n, 'q0')
        dq0 = np.zeros(self.n) if dq0 is None else self._vector(dq0, self.n, 'dq0')
        tau0 = self.static_tensions(q0)
        lengths, dl, _ = self.cable_terms(q0)
        theta = (tau0 / self.stiffness - lengths + self.rest_lengths) / self.lead
        dtheta = -(dl @ dq0) / self.lead + 0.0  # + 0.0: no -0.0 at rest
        self._x = np.concatenate([q0, dq0, theta, dtheta])
        self._tension = tau0.copy()
        self._torque = self.lead * tau0 / self.torque_constant   # what the drives command to hold it
        self._t = 0.0
        # Every reset restarts the sensor-noise stream: a run after reset(q0) is the same
        # whatever was simulated before (the hardware node steps once to compile, then resets).
        self._rng = np.random.default_rng(np.random.SeedSequence(self.seed).spawn(2)[1])
        self.holding_torque = self._torque.copy()
        self._last_q_meas = np.zeros(self.n)
        self._x_snap[:] = self._x
        self._sample_sensors(None, 0.0)

    def step(self, tau_m, dt, then=()) -> None:
        """Hold the motor torques tau_m (zero-order hold, saturated at +-torque_limit) for dt.

        ``then``: torques that take over part-way, as (time from the step's start [s],
        torques) pairs in increasing time inside (0, dt) -- a command that reaches the drives
        within the cycle (cdsm_core/sim/loop_model.py).  The sensors are sampled once, at the
        end of the step.

        Splits dt into intervals of at most ``max_interval`` (and short enough that no
        joint turns more than ``max_angle`` in one at the current speed); each freezes the
        configuration terms at its predicted midpoint and runs RK4 substeps of at
        most ``substep`` (see the module docstring), each torque change starting a new
        substep.  Samples the sensors at the end."""
        if self._x is None:
            raise RuntimeError('Plant.step called before reset')
        dt = float(dt)
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f'dt: must be positive and finite, got {dt}')
        limit = self.torque_limit
        torques = [np.minimum(np.maximum(self._vector(tau_m, self.m, 'tau_m'), -limit), limit)]
        times = [0.0]
        for at, tau in then:
            at = float(at)
            if not (times[-1] < at < dt):
                raise ValueError(f'then: each change must come after the previous one and before '
                                 f'dt = {dt}, got {at}')
            times.append(at)
            torques.append(np.minimum(np.maximum(self._vector(tau, self.m, 'tau_m'), -limit), limit))
        times.append(dt)
        cfg = self.config
        n, m = self.n, self.m
        commanded = torques
        torques = [self.torque_constant * tau for tau in torques]   # what the motors deliver
        # Enough intervals that none is longer than max_interval nor lets a joint turn more
        # than max_angle (the freezing error grows with (q' h)^2: a fast fall gets finer steps).
        speed = max(abs(v) for v in self._x[n:2 * n].tolist())
        intervals = max(1, math.ceil(dt / cfg.max_interval - 1e-9),
                        math.ceil(dt * speed / cfg.max_angle - 1e-9))
        span = dt / intervals
        model, data, x = self._model, self._data, self._x
        for interval in range(intervals):
            pieces = self._pieces(interval * span, dt if interval == intervals - 1 else (interval + 1) * span,
                                  span, times, torques)
            seg_tau, seg_h, seg_nsub = pieces
            snap = -1
            if interval == intervals - 1:
                # the drive's velocity window: its last substeps, counted back from the end
                # (on Python numbers: a dozen numpy scalar operations cost more than the rest)
                hs, nsubs = seg_h.tolist(), seg_nsub.tolist()
                total = sum(nsubs)
                window_steps = min(total, max(1, round(cfg.motor_velocity_window / hs[-1])))
                snap = total - window_steps
                window, left = 0.0, window_steps
                for p in range(len(hs) - 1, -1, -1):
                    used = min(left, nsubs[p])
                    window += used * hs[p]
                    left -= used
                    if not left:
                        break
            q = x[:n]
            dq = x[n:2 * n]
            qmid = q + 0.5 * span * dq
            M = pin.crba(model, data, qmid)
            g = pin.computeGeneralizedGravity(model, data, qmid)
            C = self._coriolis
            for j in range(n):
                C[j] = pin.computeCoriolisMatrix(model, data, qmid, self._unit[j])
            if not _integrate(x, seg_tau, seg_h, seg_nsub, snap, n, m, self._cab, self._jnt, M, C, g, qmid,
                              self._placements, self._axes, self._parents, self._support,
                              self._point_body, self._point_local, self._segment_a,
                              self._segment_cable, self._segment_has_bend, self.capstan_friction,
                              self._x_snap, self._tension, self._stiction_speed):
                raise ValueError('a cable segment has zero length: two consecutive attachment points coincide')
        if not math.isfinite(sum(x.tolist())):
            raise FloatingPointError(f'plant state diverged at t = {self._t + dt:.4f} s')
        self._t += dt
        self._torque = commanded[-1]          # the drives report what they were asked for
        self._sample_sensors(dt, window)

    def _pieces(self, start: float, end: float, span: float, times: list, torques: list):
        """The torque pieces of the interval [start, end]: (torques (K x m), substep h (K),
        substeps (K)), each piece's substeps at most ``substep``.  An interval with no torque
        change inside is one piece of length ``span``."""
        substep = self.config.substep
        index = 0                     # the torque in effect at `start`
        while index + 1 < len(torques) and times[index + 1] <= start:
            index += 1
        if index + 1 == len(torques) or times[index + 1] >= end:
            nsub = max(1, math.ceil(span / substep - 1e-9))
            return torques[index][None, :], np.array([span / nsub]), np.array([nsub], np.int64)
        taus, hs, nsubs = [], [], []
        a = start
        while a < end:
            b = times[index + 1] if index + 1 < len(torques) and times[index + 1] < end else end
            nsub = max(1, math.ceil((b - a) / substep - 1e-9))
            taus.append(torques[index])
            hs.append((b - a) / nsub)
            nsubs.append(nsub)
            a = b
            index += 1
        return np.array(taus), np.array(hs), np.array(nsubs, np.int64)

    # ------------------------------------------------------------------ sensors
    def _sample_sensors(self, dt: float | None, window: float) -> None:
        """Read every sensor at the current state (noise + resolution, see :func:`_sensor_kernel`).

        One draw of n + 3m normals per sample whatever the noise levels, so changing a
        sigma never shifts the random stream of the others.  dt is the time since the
        previous sample (None at reset: no earlier sample to difference)."""
        noise = self._rng.standard_normal(self.n + 3 * self.m)
        q, dq, tau, theta, dtheta = _sensor_kernel(self._x, self._x_snap, self._tension, noise,
                                                   self._last_q_meas, self._sensor_constants, self._calibration,
                                                   0.0 if dt is None else dt, window, self.n, self.m)
        if dt is None:
            # The drives initialise their velocity estimates from the known initial state.
            dq = self._x[self.n:2 * self.n].copy()
            dtheta = self._x[2 * self.n + self.m:].copy()
        self._last_q_meas = q
        self._sample = Measurement(self._t, q, dq, tau, theta, dtheta, self._torque.copy())

    def measure(self) -> Measurement:
        """The latest sensor sample (taken at reset and at the end of every step)."""
        if self._sample is None:
            raise RuntimeError('Plant.measure called before reset')
        return self._sample

    # ------------------------------------------------------------------ truth
    @property
    def t(self) -> float:
        return self._t

    @property
    def state(self) -> PlantState:
        """Exact state: q, q', theta_m, theta_m', true tensions and stretches, applied torque."""
        if self._x is None:
            raise RuntimeError('Plant.state read before reset')
        n, m, x = self.n, self.m, self._x
        stretch = self.cable_terms(x[:n])[0] - self.rest_lengths + self.lead * x[2 * n:2 * n + m]
        return PlantState(self._t, x[:n].copy(), x[n:2 * n].copy(), x[2 * n:2 * n + m].copy(),
                          x[2 * n + m:].copy(), self._tension.copy(), stretch, self._torque.copy())

    def energy(self) -> dict[str, float]:
        """Arm kinetic + potential, rotor kinetic and cable elastic energy [J] of the exact state.

        The rotor term 1/2 (J_m + J_s + D^2 M_T) theta_m'^2 includes the slider's
        1/2 M_T x_T'^2 (x_T = -D theta_m)."""
        s = self.state
        robot = self.true_robot
        elastic = 0.5 * float(np.sum(self.stiffness * np.maximum(s.stretch, 0.0) ** 2))
        parts = {'arm_kinetic': robot.kinetic_energy(s.q, s.dq),
                 'arm_potential': robot.potential_energy(s.q),
                 'rotor_kinetic': 0.5 * float(np.sum(self.rotor_inertia * s.motor_velocity ** 2)),
                 'cable_elastic': elastic}
        parts['total'] = sum(parts.values())
        return parts

    def natural_frequencies(self, q) -> np.ndarray:
        """Undamped modes [Hz] about q with every cable taut: arm + rotors on the cable springs.

        Mass diag(M(q), J_m + J_s + D^2 M_T), stiffness k B^T B with B = [dl/dq, D]
        (the gravity and tension-geometric stiffness are two orders smaller)."""
        q = np.asarray(q, float)
        dl = self.cable_terms(q)[1]
        mass = np.zeros((self.n + self.m,) * 2)
        mass[:self.n, :self.n] = self.true_robot.mass_matrix(q)
        mass[self.n:, self.n:] = np.diag(self.rotor_inertia)
        B = np.hstack([dl, np.diag(self.lead)])
        K = B.T @ (self.stiffness[:, None] * B)
        w2 = np.linalg.eigvals(np.linalg.solve(mass, K)).real
        return np.sort(np.sqrt(np.maximum(w2, 0.0))) / (2.0 * math.pi)
