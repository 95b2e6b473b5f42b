"""The joint-space PID baseline of Lou et al. 2021, section 6.2.4 (no model).

The shared base, symbols and life cycle: cdsm_core/control/high_level.py.
"""
from __future__ import annotations

from dataclasses import dataclass

import math

import numpy as np

from cdsm_core.config import Fields, gain, setting
from cdsm_core.control.coupling import check_coupling, coupled, coupling_setting
from cdsm_core.control.high_level import HighLevelController, HighLevelSettings, HighLevelState
from cdsm_core.control.tension_distribution import TensionStatus


@dataclass(slots=True)
class PIDState(HighLevelState):
    integral_term: np.ndarray       # (n,) K_I int q~ dt [N m]




@dataclass(frozen=True, kw_only=True)
class PIDSettings(HighLevelSettings):
    K_P: np.ndarray = gain('proportional gains', 'N m/rad', kind='vector', length='n', nonnegative=True)
    K_I: np.ndarray = gain('integral gains', 'N m/(rad s)', kind='vector', length='n', nonnegative=True)
    K_D: np.ndarray = gain('derivative gains', 'N m s/rad', kind='vector', length='n', nonnegative=True)
    integral_limit: np.ndarray = gain('clamp of the integral term K_I int q~ dt', 'N m', kind='vector',
                                         length='n', nonnegative=True)
    mu_limit: np.ndarray | None = setting('clip of mu (integration freezes while clipped); null = none',
                                          'N m', kind='vector', length='n', positive=True, default=None)
    coupling: np.ndarray | None = coupling_setting()     # K_P, K_I, K_D as full matrices (control/coupling.py)

    def check(self, fields: Fields) -> None:
        super().check(fields)
        check_coupling(self.coupling, fields)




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

    def __init__(self, robot, tension, *, K_P, K_I, K_D, integral_limit, mu_limit=None, coupling=None, **common):
        super().__init__(robot, tension, **common)
        self.K_P = np.asarray(K_P, float)
        self.K_I = np.asarray(K_I, float)
        self.K_D = np.asarray(K_D, float)
        self.coupling = None if coupling is None else np.asarray(coupling, float)
        self._after_retune()
        self.integral_limit = np.asarray(integral_limit, float)
        self.mu_limit = None if mu_limit is None else np.asarray(mu_limit, float)
        self.integral = np.zeros(self.n)      # int q~ dt [rad s]
        self._saturated = False

    def _after_retune(self) -> None:
        # the gains as full matrices (control/coupling.py); None: diagonal
        self.K_P_matrix, self.K_I_matrix, self.K_D_matrix = (coupled(k, self.coupling)
                                                             for k in (self.K_P, self.K_I, self.K_D))

    def _reset_law(self) -> None:
        self.integral = np.zeros(self.n)
        self._saturated = False

    def _joint_torque(self, dt, q, dq, q_d, dq_d, ddq_d):
        q_tilde = q_d - q
        dq_tilde = dq_d - dq
        if not self._saturated:
            self.integral = self.integral + dt * q_tilde
        if self.coupling is not None:
            return self._coupled_torque(q_tilde, dq_tilde)
        # clamp the integral *term*; joints with K_I = 0 keep a zero integral
        bound = np.divide(self.integral_limit, self.K_I, out=np.zeros(self.n), where=self.K_I > 0)
        self.integral = np.clip(self.integral, -bound, bound)
        integral_term = self.K_I * self.integral
        mu = self.K_P * q_tilde + integral_term + self.K_D * dq_tilde
        return self._limited(mu, q_tilde, dq_tilde, integral_term)

    def _coupled_torque(self, q_tilde, dq_tilde):
        """The same law with coupled gain matrices: the integral term K_I int q~ is kept within
        +-integral_limit by scaling the integral back along its own direction (a per-joint clip
        of the integral would not bound a coupled term)."""
        integral_term = self.K_I_matrix @ self.integral
        size = np.abs(integral_term)      # a zero limit allows no term at all
        over = np.max(np.divide(size, self.integral_limit, out=np.where(size > 0, np.inf, 0.0),
                                where=self.integral_limit > 0), initial=0.0)
        if over > 1.0:
            self.integral = self.integral / over if math.isfinite(over) else np.zeros(self.n)
            integral_term = self.K_I_matrix @ self.integral
        mu = self.K_P_matrix @ q_tilde + integral_term + self.K_D_matrix @ dq_tilde
        return self._limited(mu, q_tilde, dq_tilde, integral_term)

    def _limited(self, mu, q_tilde, dq_tilde, integral_term):
        clipped = False
        if self.mu_limit is not None:
            limited = np.clip(mu, -self.mu_limit, self.mu_limit)
            clipped = bool(np.any(limited != mu))
            mu = limited
        self._saturated = clipped
        return mu, {'q_tilde': q_tilde, 'sigma_q': dq_tilde, 'integral_term': integral_term}

    def _after_distribution(self, status: TensionStatus) -> None:
        self._saturated = self._saturated or status != TensionStatus.OK
