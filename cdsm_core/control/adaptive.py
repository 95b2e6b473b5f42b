"""Theorems 1 and 2 of Lou et al. 2021 (section 4.1): Slotine-Li adaptive laws with a robust term.

* :class:`Theorem1Controller` - (15)-(19) with the boundary-layer robust term (52);
* :class:`Theorem2Controller` - (15)-(17), (20)-(22): adaptive bound zeta_hat, sigma-modification
  and a continuous projection Proj;
* :func:`condition_24` - Theorem 2's sufficient condition on its gains.

The shared base, symbols and life cycle: cdsm_core/control/high_level.py.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cdsm_core.config import Fields, gain, setting
from cdsm_core.control.coupling import check_coupling, check_uniform_lambda, coupled, coupling_setting
from cdsm_core.control.high_level import HighLevelController, HighLevelSettings, HighLevelState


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
    coupling: np.ndarray | None = coupling_setting()     # K_D of (15) as a full matrix (control/coupling.py)

    def check(self, fields: Fields) -> None:
        super().check(fields)
        check_coupling(self.coupling, fields)
        check_uniform_lambda(self.Lambda, self.coupling, fields)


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



# ---------------------------------------------------------------------- the adaptive laws
class _SlotineLiController(HighLevelController):
    """Shared part of Theorems 1 and 2: errors (16), regressor, mu of (15), adaptation of pi_hat."""

    Settings = SlotineLiSettings

    def __init__(self, robot, tension, *, Lambda, K_D, K_pi, pi_hat0_factor=0.9,
                 projection: SmoothBoxProjection | None = None, adaptation: bool = True, coupling=None,
                 **common):
        super().__init__(robot, tension, **common)
        self.Lambda = np.asarray(Lambda, float)       # diagonal of Lambda (16)
        self.K_D = np.asarray(K_D, float)             # diagonal of K_D (15)
        self.coupling = None if coupling is None else np.asarray(coupling, float)
        self.K_D_matrix = coupled(self.K_D, self.coupling)   # K_D of (15) in full; None: diagonal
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
        self.K_D_matrix = coupled(self.K_D, self.coupling)

    def _damping(self, sigma_q: np.ndarray) -> np.ndarray:
        """K_D sigma_q of (15): the diagonal K_D, or the coupled matrix (control/coupling.py)."""
        return self.K_D * sigma_q if self.K_D_matrix is None else self.K_D_matrix @ sigma_q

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
        mu = Phi @ self.pi_hat + self._damping(sigma_q) + omega      # (15)
        return mu, {'q_tilde': q_tilde, 'sigma_q': sigma_q, 'omega': omega,
                    'pi_hat': self.pi_hat.copy(), 'rho': self.rho}


def condition_24(Lambda, K_D, F) -> list[str]:
    """Theorem 2's sufficient condition (24), per joint i with alpha = Lambda (16):
    alpha_ii > 1/2; K_D,ii > 0 if 1/2 < alpha_ii <= 1; K_D,ii < F_ii / (alpha_ii - 1) if
    alpha_ii > 1.  One line per joint that violates it ([] inside the theorem); F the
    diagonal of the viscous friction the law's model has (robot.yaml).

    A full symmetric K_D (a coupled one, control/coupling.py, with Lambda = alpha I): (45)'s Q is
    positive definite when alpha > 1/2 and F + (1 - alpha) K_D is, so the condition reads
    alpha > 1/2 and, for alpha > 1, lambda_min(F - (alpha - 1) K_D) > 0."""
    if np.ndim(K_D) == 2:
        return _condition_24_matrix(float(np.max(Lambda)), np.asarray(K_D, float), np.asarray(F, float))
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


def _condition_24_matrix(alpha: float, K_D: np.ndarray, F: np.ndarray) -> list[str]:
    if alpha <= 0.5:
        return [f'alpha = Lambda = {alpha:.4g} <= 1/2']
    least = float(np.linalg.eigvalsh(np.diag(F) - (alpha - 1.0) * K_D)[0]) if alpha > 1.0 else \
        float(np.linalg.eigvalsh(K_D)[0])
    if least > 0.0:
        return []
    what = 'F - (alpha - 1) K_D' if alpha > 1.0 else 'K_D'
    return [f'alpha = {alpha:.4g}: lambda_min({what}) = {least:.4g} <= 0']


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
        return condition_24(self.Lambda, self.K_D if self.K_D_matrix is None else self.K_D_matrix,
                            self._viscous_friction)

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
        mu = Phi @ self.pi_hat + self._damping(sigma_q) + omega      # (15)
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
