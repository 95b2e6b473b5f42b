"""High-level (joint-space) controllers of Lou et al. 2021, section 4.1, plus a PID baseline.

Each law turns the measured joint state and the reference into a joint torque mu,
then the shared tension distribution (17) turns mu into cable set-points tau0_d:

* :class:`Theorem1Controller` - (15)-(19) with the boundary-layer robust term (52);
* :class:`Theorem2Controller` - (15)-(17), (20)-(22): adaptive bound zeta_hat, sigma-modification
  and a continuous projection Proj;
* :class:`PIDController` - the joint-space PID baseline of section 6.2.4 (no model).

Symbols follow the paper: q~ = q_d - q (paper's sign), (16)
    dq_r = dq_d + Lambda q~,  ddq_r = ddq_d + Lambda dq~,  sigma_q = dq~ + Lambda q~ = dq_r - dq,
and (15)  mu = Phi(q, dq, dq_r, ddq_r) pi_hat + K_D sigma_q + omega.

Life cycle: the controller interface of cdsm_core/control/interface.py -- build with
cdsm_core.control.registry.make (or a class's ``from_config``), ``reset(t0, JointSample)``,
then ``update(t, dt, JointSample, JointReference) -> HighLevelOutput`` once per sample and
``state()`` for ~/state.  ``dt`` is the *measured* time since the previous sample (the ROS
graph has jitter and the VM stalls); every integral (adaptation, PID integrator) uses
it, capped at ``max_dt`` (default 8 ms, two samples).  A new high-level law subclasses
:class:`HighLevelController` (its ``Settings`` schema, ``_reset_law``, ``_joint_torque`` and
its ``State``) and gets one line in the registry.

Across a gap (a controller stall: samples skipped while the drives hold, then one update
with dt = the whole gap), stage by stage:

* adaptation pi_hat (19)/(21), zeta_hat (22) and the PID integral: integrated over
  min(dt, max_dt) only, with the rate of the first sample after the gap; nothing is
  integrated for the skipped samples (their errors were never measured);
* mu (15), omega (52)/(20) and the PID's P and D terms: static functions of the new
  sample, no memory of the gap;
* the set-point rate tau0_d' for the low level (SetpointRate): the finite difference
  (tau0_d - previous)/dt uses the true dt, i.e. the mean slope over the gap (not divided
  by the clamped dt, which would overstate it), and its first-order filter is discretised
  exactly over the true dt (alpha = 1 - exp(-dt/T)): a gap much longer than T
  = ``rate_filter_time_constant`` (10 ms) leaves ~no memory of the pre-gap rate;
* ``state().dt`` reports the true dt and ``state().dt_clamped`` flags a clamped update.

Adaptation is integrated with the current sample's rate (pi_hat_k = pi_hat_{k-1} +
dt_k * pi_hat'(sigma_k, Phi_k)) before mu is formed, so mu uses the newest estimate.
"""
from __future__ import annotations

from dataclasses import dataclass, fields as dataclass_fields
from typing import ClassVar

import numpy as np

from cdsm_core.config import Fields, gain, parse, setting
from cdsm_core.control.interface import HIGH, Controller, HighLevelOutput, JointReference, JointSample
from cdsm_core.control.tension_distribution import (SetpointRate, TensionDistribution, TensionDistributionSettings,
                                                    TensionStatus, sizes)
from cdsm_core.runtime.input_checks import check_scalar, check_vector
from cdsm_core.runtime.named_values import NamedValues


# ---------------------------------------------------------------------- projection
class SmoothBoxProjection:
    """Continuous projection Proj of (21)-(22) onto a box [lower, upper].

    The paper leaves Proj to its reference [23]; this is the standard
    Lipschitz-continuous per-coordinate version: inside a boundary layer of width
    ``layer`` below each face the outward component of the update is scaled down
    linearly, to zero on the face itself.  Inward components pass unchanged.  Two
    properties follow: the estimate cannot leave the box in continuous time, and
    for any true value theta* at least ``layer`` inside the box
    (theta - theta*)^T (Proj(u) - u) <= 0, so the Lyapunov derivative of the
    unprojected law is not increased (the proofs of Theorems 1-2 still hold).

    :meth:`step` integrates one explicit Euler step and clips to the box: a
    discrete step of a large update can jump over the layer, and the box is a hard
    guarantee (that clip is the only non-smooth part, and only for such steps)."""

    def __init__(self, lower, upper, layer):
        self.lower = np.array(lower, float)
        self.upper = np.array(upper, float)
        self.layer = np.broadcast_to(np.asarray(layer, float), self.lower.shape).copy()
        if np.any(self.upper <= self.lower):
            raise ValueError('projection box: every upper bound must exceed its lower bound')
        if np.any(self.layer <= 0.0) or np.any(2.0 * self.layer > self.upper - self.lower):
            raise ValueError('projection boundary layer must be positive and at most half the box')

    def __call__(self, theta: np.ndarray, update: np.ndarray) -> np.ndarray:
        # np.minimum/np.maximum: same result as np.clip at half its per-call cost
        factor_up = np.minimum(np.maximum((self.upper - theta) / self.layer, 0.0), 1.0)
        factor_down = np.minimum(np.maximum((theta - self.lower) / self.layer, 0.0), 1.0)
        return np.where(update > 0.0, factor_up, factor_down) * update

    def step(self, theta: np.ndarray, update: np.ndarray, dt: float) -> np.ndarray:
        return np.minimum(np.maximum(theta + dt * self(theta, update), self.lower), self.upper)


def parameter_box(pi_nominal: np.ndarray, relative_width: float, absolute_width: float):
    """Box of half width relative_width |pi_i| + absolute_width around the nominal pi."""
    half = relative_width * np.abs(pi_nominal) + absolute_width
    return pi_nominal - half, pi_nominal + half


# ---------------------------------------------------------------------- state
@dataclass(slots=True)
class HighLevelState(NamedValues):
    """What every high-level law reports on ~/state after an update."""
    q_tilde: np.ndarray             # (n,) q~ = q_d - q (16) [rad]
    sigma_q: np.ndarray             # (n,) sigma_q = dq~ + Lambda q~ (16); PID / PD: dq~ [rad/s]
    mu: np.ndarray                  # (n,) joint torque command [N m]
    status: int                     # TensionStatus of the distribution (17)
    residual: float                 # ||J tau0_d - mu|| of the distribution [N m]
    dt: float                       # the measured dt of this update [s]
    dt_clamped: float               # 1.0 if dt > max_dt (integrals took max_dt)


@dataclass(slots=True)
class SlotineLiState(HighLevelState):
    omega: np.ndarray               # (n,) robust term, (52) or (20) [N m]
    pi_hat: np.ndarray              # (r,) parameter estimate, (19) or (21)


@dataclass(slots=True)
class Theorem1State(SlotineLiState):
    rho: float                      # the bound of (52) [N m]


@dataclass(slots=True)
class Theorem2State(SlotineLiState):
    zeta_hat: float                 # adaptive bound of (22) [N m]


@dataclass(slots=True)
class PIDState(HighLevelState):
    integral_term: np.ndarray       # (n,) K_I int q~ dt [N m]


# ---------------------------------------------------------------------- settings
# One schema per law's section of controllers.yaml (cdsm_core/config.py: parse): the
# fields every law shares, then each law's gains.  The values and their reasons live in
# controllers.yaml; the schema says what is accepted, with units.
@dataclass(frozen=True, kw_only=True)
class HighLevelSettings:
    tension_distribution: TensionDistributionSettings = setting(
        "this law's tension distribution (17); default the file's top-level section",
        kind='section', schema=TensionDistributionSettings, default=None)
    max_dt: float = setting('longest dt any integral takes in one update (after a stall)', 's',
                            positive=True, default=0.008)
    tuning: tuple[str, ...] = setting("the gains `cdsm campaign`'s tuning scales, one multiplier each (at most "
                                      'six; cdsm_core/sim/tuning.py)', kind='strings', default=[])

    def check(self, fields: Fields) -> None:
        known = {f.name for f in dataclass_fields(self)} | {'lambda'}
        unknown = [name for name in self.tuning if name not in known or name in ('tension_distribution', 'tuning')]
        if unknown:
            raise fields.error('tuning', f'not a gain of this law: {", ".join(unknown)}')
        if len(self.tuning) > 6:
            raise fields.error('tuning', f'at most six multipliers, got {len(self.tuning)}')


@dataclass(frozen=True, kw_only=True)
class ProjectionSettings:
    """The smooth box Proj keeps pi_hat in, around the nominal parameters (not in (19))."""

    enabled: bool = setting('project pi_hat onto the box', kind='bool', default=True)
    relative_width: float = setting('half width, as a fraction of |pi_i|', nonnegative=True, default=0.5)
    absolute_width: float = setting('half width added to every parameter (so near-zero ones can '
                                    'change sign)', 'parameter units', nonnegative=True, default=0.05)
    boundary_layer: float = setting('smoothing layer, as a fraction of the half width (at most 0.5)',
                                    positive=True, hi=0.5, default=0.1)

    def check(self, fields: Fields) -> None:
        if self.enabled and self.relative_width == 0.0 and self.absolute_width == 0.0:
            raise fields.error('relative_width', 'relative_width and absolute_width cannot both be 0')


@dataclass(frozen=True, kw_only=True)
class SlotineLiSettings(HighLevelSettings):
    Lambda: np.ndarray = gain('diagonal of Lambda (16)', '1/s', kind='vector', length='n', positive=True)
    K_D: np.ndarray = gain('diagonal of K_D (15)', 'N m s/rad', kind='vector', length='n',
                              nonnegative=True)
    K_pi: np.ndarray = gain('diagonal of K_pi (19)/(21), one per inertial parameter',
                               'parameter units', kind='vector', length='p', positive=True)
    pi_hat0_factor: float = setting('pi_hat(0) = factor x nominal pi (section 6.2.2)', positive=True,
                                    default=0.9)
    adaptation: bool = setting('integrate pi_hat (19)/(21); false = the ablation with fixed pi_hat = '
                               'pi_hat(0) (K_pi^-1 = 0)', kind='bool', default=True)
    projection: ProjectionSettings = setting('the box Proj keeps pi_hat in', kind='section',
                                             schema=ProjectionSettings, default=ProjectionSettings())


@dataclass(frozen=True, kw_only=True)
class Theorem1Settings(SlotineLiSettings):
    rho: float = gain('bound rho of the robust term (52)', 'N m', nonnegative=True)
    epsilon1: float = gain('boundary layer epsilon1 of (52)', 'rad/s', positive=True)


@dataclass(frozen=True, kw_only=True)
class Theorem2Settings(SlotineLiSettings):
    beta0: float = gain('sigma-modification of (21)', nonnegative=True)
    leakage_toward: str = setting('what the sigma-modification of (21) pulls pi_hat toward: nominal = the '
                                  "prior, -beta0 K_pi^-1 (pi_hat - pi_0) with pi_0 the nominal model's pi; "
                                  'zero = -beta0 K_pi^-1 pi_hat (the earlier form, kept for comparison); '
                                  'printed = +beta0 K_pi^-1 pi_hat, (21) as printed, kept only to show it fail '
                                  '(positive feedback on pi_hat)',
                                  kind='string', choices=('nominal', 'zero', 'printed'), default='nominal')
    beta: float = gain('leakage beta of (22)', nonnegative=True)
    lambda_: float = gain('adaptation time scale lambda of (22)', key='lambda', positive=True)
    epsilon2: float = gain('epsilon2 of (20)', 'N m rad/s', positive=True)
    zeta_min: float = setting('lower bound of Proj for zeta_hat', 'N m', nonnegative=True)
    zeta_max: float = setting('upper bound of Proj for zeta_hat', 'N m', positive=True)
    zeta_hat0: float = setting('zeta_hat(0), in [zeta_min, zeta_max]', 'N m', nonnegative=True)
    zeta_layer: float | None = setting('smoothing layer of Proj for zeta_hat; default 10 % of '
                                       'zeta_max - zeta_min', 'N m', positive=True, default=None)

    def check(self, fields: Fields) -> None:
        super().check(fields)
        if self.zeta_max <= self.zeta_min:
            raise fields.error('zeta_max', f'must exceed zeta_min ({self.zeta_min})')
        if not self.zeta_min <= self.zeta_hat0 <= self.zeta_max:
            raise fields.error('zeta_hat0', f'must lie in [zeta_min, zeta_max] = '
                                            f'[{self.zeta_min}, {self.zeta_max}]')
        width = self.zeta_max - self.zeta_min
        if self.zeta_layer is not None and 2.0 * self.zeta_layer > width:
            raise fields.error('zeta_layer', f'must be at most half of zeta_max - zeta_min ({width})')


@dataclass(frozen=True, kw_only=True)
class PIDSettings(HighLevelSettings):
    K_P: np.ndarray = gain('proportional gains', 'N m/rad', kind='vector', length='n', nonnegative=True)
    K_I: np.ndarray = gain('integral gains', 'N m/(rad s)', kind='vector', length='n', nonnegative=True)
    K_D: np.ndarray = gain('derivative gains', 'N m s/rad', kind='vector', length='n', nonnegative=True)
    integral_limit: np.ndarray = gain('clamp of the integral term K_I int q~ dt', 'N m', kind='vector',
                                         length='n', nonnegative=True)
    mu_limit: np.ndarray | None = setting('clip of mu (integration freezes while clipped); null = none',
                                          'N m', kind='vector', length='n', positive=True, default=None)


# ---------------------------------------------------------------------- base class
class HighLevelController(Controller):
    """Common life cycle: input checks, errors (16), tension distribution (17), set-point rate.

    Subclasses implement :meth:`_joint_torque` (returns mu and the law's state entries,
    the fields of its ``State`` beyond :class:`HighLevelState`'s mu, status, residual, dt,
    dt_clamped)."""

    level = HIGH
    State: ClassVar[type] = HighLevelState
    Settings: ClassVar[type] = HighLevelSettings    # the law's section of controllers.yaml

    def __init__(self, robot, tension: TensionDistribution, capstan_mu: float | None = None,
                 rate_time_constant: float = 0.0, max_dt: float = 0.008):
        self.robot = robot
        self.n, self.m = robot.n, robot.m
        self.tension = tension
        self.capstan_mu = capstan_mu           # None: the robot's mu; 0: ignore capstan friction in J
        self.rate = SetpointRate(self.m, rate_time_constant)
        self.max_dt = float(max_dt)
        self.t = None
        self._state: HighLevelState | None = None
        # False: the integrals (adaptation, bound estimate, PID integral) stand still -- while
        # the drives do not apply commands (cdsm_core.control.resume)
        self.integrating = True

    # ---------------------------------------------------------------- construction
    @classmethod
    def from_config(cls, robot, section: dict, path=None, prefix: str = ''):
        """Build from the law's section of controllers.yaml; ``prefix`` (the section's name)
        starts the field names in ConfigError."""
        fields = Fields(section, path, prefix)
        return cls.from_settings(robot, parse(cls.Settings, fields, sizes(robot)), fields)

    @classmethod
    def from_settings(cls, robot, settings: HighLevelSettings, fields: Fields | None = None):
        """Build from validated settings (the rules that need the robot raise here)."""
        fields = fields if fields is not None else Fields({}, None, cls.__name__)
        td_settings = settings.tension_distribution or TensionDistributionSettings()
        td_fields = fields.section('tension_distribution', {})
        tension = TensionDistribution.from_settings(robot, td_settings, td_fields)
        common = dict(capstan_mu=td_settings.capstan_mu,
                      rate_time_constant=td_settings.rate_filter_time_constant,
                      max_dt=settings.max_dt)
        return cls(robot, tension, **cls._gains(settings, robot, fields), **common).keep_origin(settings, fields)

    @classmethod
    def _gains(cls, settings, robot, fields: Fields) -> dict:
        """The constructor's gain arguments: every field of the law's schema beyond the shared ones."""
        shared = {f.name for f in dataclass_fields(HighLevelSettings)}
        return {f.name: getattr(settings, f.name) for f in dataclass_fields(settings) if f.name not in shared}

    # ---------------------------------------------------------------- life cycle
    def reset(self, t0: float, sample: JointSample) -> None:
        """Start a run: estimates to their initial values, integrators and set-point rate to zero."""
        self.t = check_scalar(t0, 't0')
        check_vector(sample.q, self.n, 'q')
        check_vector(sample.dq, self.n, 'dq')
        self.rate.reset()
        self._reset_law()
        self._state = None

    def _reset_law(self) -> None:
        raise NotImplementedError

    def update(self, t: float, dt: float, sample: JointSample, reference: JointReference) -> HighLevelOutput:
        """One control cycle.  dt: measured time since the previous sample [s]."""
        if self.t is None:
            raise RuntimeError(f'{type(self).__name__}.update called before reset')
        t = check_scalar(t, 't')
        dt = check_scalar(dt, 'dt', nonnegative=True)
        n = self.n
        q = check_vector(sample.q, n, 'q')
        dq = check_vector(sample.dq, n, 'dq')
        q_d = check_vector(reference.q_d, n, 'q_d')
        dq_d = check_vector(reference.dq_d, n, 'dq_d')
        ddq_d = check_vector(reference.ddq_d, n, 'ddq_d')
        dt_int = min(dt, self.max_dt) if self.integrating else 0.0
        self.t = t

        mu, law_state = self._joint_torque(dt_int, q, dq, q_d, dq_d, ddq_d)
        J = self.robot.structure_matrix(q, self.capstan_mu)
        result = self.tension.solve(J, mu)
        dtau0_d = self.rate.update(result.tau0, dt)
        self._after_distribution(result.status)

        self._state = self.State(**law_state, mu=mu, status=int(result.status), residual=result.residual,
                                 dt=dt, dt_clamped=float(dt > self.max_dt))
        return HighLevelOutput(mu, result.tau0, dtau0_d, result.status)

    def state(self) -> HighLevelState:
        if self._state is None:
            raise RuntimeError(f'{type(self).__name__}.state: no update since reset')
        return self._state

    def _joint_torque(self, dt, q, dq, q_d, dq_d, ddq_d):
        raise NotImplementedError

    def _after_distribution(self, status: TensionStatus) -> None:
        """Hook for anti-windup (PID)."""


# ---------------------------------------------------------------------- the adaptive laws
class _SlotineLiController(HighLevelController):
    """Shared part of Theorems 1 and 2: errors (16), regressor, mu of (15), adaptation of pi_hat."""

    Settings = SlotineLiSettings

    def __init__(self, robot, tension, *, Lambda, K_D, K_pi, pi_hat0_factor=0.9,
                 projection: SmoothBoxProjection | None = None, adaptation: bool = True, **common):
        super().__init__(robot, tension, **common)
        self.Lambda = np.asarray(Lambda, float)       # diagonal of Lambda (16)
        self.K_D = np.asarray(K_D, float)             # diagonal of K_D (15)
        self.K_pi = np.asarray(K_pi, float)           # diagonal of K_pi (19)/(21)
        self.K_pi_inv = 1.0 / self.K_pi
        self.pi = robot.parameters()                  # nominal parameters of the controller's model
        self.pi_hat0 = pi_hat0_factor * self.pi       # pi_hat(0) = 0.9 pi (section 6.2.2)
        self.projection = projection
        self.adaptation = bool(adaptation)            # False: K_pi^-1 = 0 (the fixed-parameter ablation)
        self.leakage_target = np.zeros_like(self.pi)  # what the sigma-modification pulls toward
        self.pi_hat = self.pi_hat0.copy()

    @classmethod
    def _gains(cls, settings, robot, fields: Fields) -> dict:
        gains = super()._gains(settings, robot, fields)
        gains['projection'] = _parameter_projection(settings, robot, fields)
        return gains

    def _reset_law(self) -> None:
        self.pi_hat = self.pi_hat0.copy()

    def _after_retune(self) -> None:
        self.K_pi_inv = 1.0 / self.K_pi

    def _errors(self, q, dq, q_d, dq_d, ddq_d):
        q_tilde = q_d - q                             # paper's sign
        dq_tilde = dq_d - dq
        dq_r = dq_d + self.Lambda * q_tilde           # (16)
        ddq_r = ddq_d + self.Lambda * dq_tilde
        sigma_q = dq_r - dq                           # = dq~ + Lambda q~
        return q_tilde, dq_r, ddq_r, sigma_q

    def _adapt(self, dt, Phi, sigma_q, leakage=0.0) -> None:
        """pi_hat' = [Proj](K_pi^-1 Phi^T sigma_q - beta0 K_pi^-1 (pi_hat - pi_0)), integrated over dt
        (pi_0 = ``leakage_target``); nothing when adaptation is off."""
        if not self.adaptation:
            return
        rate = self.K_pi_inv * (Phi.T @ sigma_q - leakage * (self.pi_hat - self.leakage_target))
        if self.projection is None:
            self.pi_hat = self.pi_hat + dt * rate
        else:
            self.pi_hat = self.projection.step(self.pi_hat, rate, dt)


class Theorem1Controller(_SlotineLiController):
    """Theorem 1: (15)-(19) with the boundary layer (52) of Remark 2.

    omega = rho sigma_q/||sigma_q|| outside ||sigma_q|| < epsilon1, rho/epsilon1 sigma_q
    inside (52); pi_hat' = K_pi^-1 Phi^T sigma_q (19).  (19) has no projection in
    the paper; the optional one here (on by default, a box around the nominal
    parameters) keeps the proof's V' <= 0 whenever the true pi lies inside the box
    (see SmoothBoxProjection) and stops drift along the 3 unidentifiable directions."""

    State = Theorem1State
    Settings = Theorem1Settings

    def __init__(self, robot, tension, *, rho, epsilon1, **kwargs):
        super().__init__(robot, tension, **kwargs)
        self.rho = float(rho)
        self.epsilon1 = float(epsilon1)

    def robust_term(self, sigma_q: np.ndarray) -> np.ndarray:
        """omega of (52)."""
        norm = float(np.sqrt(sigma_q @ sigma_q))
        return (self.rho / max(norm, self.epsilon1)) * sigma_q

    def _joint_torque(self, dt, q, dq, q_d, dq_d, ddq_d):
        q_tilde, dq_r, ddq_r, sigma_q = self._errors(q, dq, q_d, dq_d, ddq_d)
        Phi = self.robot.regressor(q, dq, dq_r, ddq_r)
        self._adapt(dt, Phi, sigma_q)                               # (19)
        omega = self.robust_term(sigma_q)                           # (52)
        mu = Phi @ self.pi_hat + self.K_D * sigma_q + omega         # (15)
        return mu, {'q_tilde': q_tilde, 'sigma_q': sigma_q, 'omega': omega,
                    'pi_hat': self.pi_hat.copy(), 'rho': self.rho}


def condition_24(Lambda, K_D, F) -> list[str]:
    """Theorem 2's sufficient condition (24), per joint i with alpha = Lambda (16):
    alpha_ii > 1/2; K_D,ii > 0 if 1/2 < alpha_ii <= 1; K_D,ii < F_ii / (alpha_ii - 1) if
    alpha_ii > 1.  One line per joint that violates it ([] inside the theorem); F the
    diagonal of the viscous friction the law's model has (robot.yaml)."""
    out = []
    for i, (alpha, k_d, f) in enumerate(zip(np.broadcast_to(Lambda, np.shape(K_D)), K_D, F)):
        if alpha <= 0.5:
            out.append(f'joint {i + 1}: alpha = Lambda = {alpha:.4g} <= 1/2')
        elif alpha <= 1.0 and k_d <= 0.0:
            out.append(f'joint {i + 1}: K_D = {k_d:.4g} <= 0')
        elif alpha > 1.0 and not k_d < f / (alpha - 1.0):
            out.append(f'joint {i + 1}: alpha = {alpha:.4g} > 1 needs K_D < F / (alpha - 1) = {f / (alpha - 1.0):.4g}, '
                       f'K_D = {k_d:.4g}')
    return out


class Theorem2Controller(_SlotineLiController):
    """Theorem 2: (15)-(17) with the adaptive robust term (20) and laws (21)-(22).

    omega = zeta_hat^2 sigma_q / (||sigma_q|| zeta_hat + epsilon2)             (20)
    pi_hat'  = Proj(K_pi^-1 Phi^T sigma_q - beta0 K_pi^-1 (pi_hat - pi_0))      (21)
    zeta_hat' = Proj(||sigma_q|| / lambda - beta zeta_hat / lambda)              (22)

    (21) is printed with +beta0 K_pi^-1 pi_hat; the proof's step
    beta0 pi~^T pi_hat <= -beta0/2 ||pi~||^2 + beta0/2 ||pi||^2 only holds for the
    sigma-modification -beta0 (a + would be positive feedback on pi_hat), so the
    sign the proof needs is used.  The leakage pulls toward the prior pi_0, the nominal
    model's pi (``leakage_toward: nominal``; the proof's bound then reads
    beta0 pi~^T (pi_hat - pi_0) <= -beta0/2 ||pi~||^2 + beta0/2 ||pi - pi_0||^2, small when
    the prior is good); ``zero`` keeps the earlier form -beta0 K_pi^-1 pi_hat, which with
    K_pi cut to ~0.01-50 pulls every estimate toward 0 at up to beta0/K_pi ~ 1/s while the
    paper's Table 4 ratio beta0/K_pi is <= 5e-4/s.  test_high_level.py keeps the printed
    (+beta0), the zero and the nominal forms side by side.  Proj for pi_hat: the smooth box around the
    nominal parameters; for zeta_hat: the same onto [zeta_min, zeta_max].  The upper
    bound matters in practice: inside ||sigma_q|| << epsilon2/zeta_hat, (20) is a
    linear gain zeta_hat^2/epsilon2, and zeta_max caps it at what the loop supports."""

    State = Theorem2State
    Settings = Theorem2Settings

    def __init__(self, robot, tension, *, beta0, beta, lambda_, epsilon2, zeta_hat0, zeta_min,
                 zeta_max, zeta_layer=None, leakage_toward='nominal', **kwargs):
        super().__init__(robot, tension, **kwargs)
        self._viscous_friction = np.asarray(robot.viscous_friction, float)   # F of (24): the model's
        if leakage_toward not in ('nominal', 'zero', 'printed'):
            raise ValueError(f"leakage_toward must be 'nominal', 'zero' or 'printed', got {leakage_toward!r}")
        self.leakage_toward = leakage_toward
        # (21) as printed adds +beta0 K_pi^-1 pi_hat: the same term with the other sign
        self.leakage_sign = -1.0 if leakage_toward == 'printed' else 1.0
        if leakage_toward == 'nominal':
            self.leakage_target = self.pi.copy()
        self.beta0 = float(beta0)
        self.beta = float(beta)
        self.lambda_ = float(lambda_)
        self.epsilon2 = float(epsilon2)
        self.zeta_hat0 = float(zeta_hat0)
        if zeta_layer is None:
            zeta_layer = 0.1 * (zeta_max - zeta_min)
        self.zeta_projection = SmoothBoxProjection([zeta_min], [zeta_max], [zeta_layer])
        self.zeta_hat = self.zeta_hat0

    @property
    def outside_condition_24(self) -> list[str]:
        """The joints where the gains in force violate (24) (:func:`condition_24`): outside it
        the law still runs, but it is not Theorem 2's -- said, never hidden."""
        return condition_24(self.Lambda, self.K_D, self._viscous_friction)

    def _reset_law(self) -> None:
        super()._reset_law()
        self.zeta_hat = self.zeta_hat0

    def robust_term(self, sigma_q: np.ndarray) -> np.ndarray:
        """omega of (20)."""
        norm = float(np.sqrt(sigma_q @ sigma_q))
        return (self.zeta_hat ** 2 / (norm * self.zeta_hat + self.epsilon2)) * sigma_q

    def _joint_torque(self, dt, q, dq, q_d, dq_d, ddq_d):
        q_tilde, dq_r, ddq_r, sigma_q = self._errors(q, dq, q_d, dq_d, ddq_d)
        Phi = self.robot.regressor(q, dq, dq_r, ddq_r)
        self._adapt(dt, Phi, sigma_q, leakage=self.leakage_sign * self.beta0)   # (21), -beta0 (see class doc)
        norm = float(np.sqrt(sigma_q @ sigma_q))
        zeta_rate = (norm - self.beta * self.zeta_hat) / self.lambda_   # (22)
        self.zeta_hat = float(self.zeta_projection.step(np.array([self.zeta_hat]),
                                                        np.array([zeta_rate]), dt)[0])
        omega = self.robust_term(sigma_q)                           # (20)
        mu = Phi @ self.pi_hat + self.K_D * sigma_q + omega         # (15)
        return mu, {'q_tilde': q_tilde, 'sigma_q': sigma_q, 'omega': omega,
                    'pi_hat': self.pi_hat.copy(), 'zeta_hat': self.zeta_hat}


def _parameter_projection(settings: SlotineLiSettings, robot, fields: Fields):
    """The ``projection`` section: box around the nominal pi; None if disabled."""
    proj = settings.projection
    if not proj.enabled:
        return None
    pi = robot.parameters()
    lower, upper = parameter_box(pi, proj.relative_width, proj.absolute_width)
    pi_hat0 = settings.pi_hat0_factor * pi
    if np.any(pi_hat0 < lower) or np.any(pi_hat0 > upper):
        raise fields.error('pi_hat0_factor', 'puts pi_hat(0) outside the projection box')
    return SmoothBoxProjection(lower, upper, proj.boundary_layer * 0.5 * (upper - lower))


# ---------------------------------------------------------------------- PID baseline
class PIDController(HighLevelController):
    """Joint-space PID baseline (section 6.2.4): no model, no feed-forward.

    mu = K_P q~ + K_I int q~ dt + K_D dq~,  q~ = q_d - q, dq~ = dq_d - dq (encoder
    velocity, so no derivative filter is needed).  Anti-windup, two layers:
    the integral term K_I int q~ is clamped to +-integral_limit [N m] per joint, and
    integration is frozen (conditional integration) while the previous cycle's
    tension distribution was infeasible or mu is clipped at +-mu_limit, i.e. while the
    cables could not deliver more torque anyway.  Gains per joint, all configurable,
    so the gain search can be documented in config."""

    State = PIDState
    Settings = PIDSettings

    def __init__(self, robot, tension, *, K_P, K_I, K_D, integral_limit, mu_limit=None, **common):
        super().__init__(robot, tension, **common)
        self.K_P = np.asarray(K_P, float)
        self.K_I = np.asarray(K_I, float)
        self.K_D = np.asarray(K_D, float)
        self.integral_limit = np.asarray(integral_limit, float)
        self.mu_limit = None if mu_limit is None else np.asarray(mu_limit, float)
        self.integral = np.zeros(self.n)      # int q~ dt [rad s]
        self._saturated = False

    def _reset_law(self) -> None:
        self.integral = np.zeros(self.n)
        self._saturated = False

    def _joint_torque(self, dt, q, dq, q_d, dq_d, ddq_d):
        q_tilde = q_d - q
        dq_tilde = dq_d - dq
        if not self._saturated:
            self.integral = self.integral + dt * q_tilde
        # clamp the integral *term*; joints with K_I = 0 keep a zero integral
        bound = np.divide(self.integral_limit, self.K_I, out=np.zeros(self.n), where=self.K_I > 0)
        self.integral = np.clip(self.integral, -bound, bound)
        integral_term = self.K_I * self.integral
        mu = self.K_P * q_tilde + integral_term + self.K_D * dq_tilde
        clipped = False
        if self.mu_limit is not None:
            limited = np.clip(mu, -self.mu_limit, self.mu_limit)
            clipped = bool(np.any(limited != mu))
            mu = limited
        self._saturated = clipped
        return mu, {'q_tilde': q_tilde, 'sigma_q': dq_tilde, 'integral_term': integral_term}

    def _after_distribution(self, status: TensionStatus) -> None:
        self._saturated = self._saturated or status != TensionStatus.OK
