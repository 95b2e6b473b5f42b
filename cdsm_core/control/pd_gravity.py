"""PD plus gravity compensation from the nominal model: the baseline of the next study.

    mu = g_hat(q) + K_P q~ + K_D dq~,    q~ = q_d - q,  dq~ = dq_d - dq            (PD+G)

g_hat(q) is g(q) of (1) for the *nominal* robot model (config/robot.yaml, the model every
controller holds; the simulated plant's truth differs from it, cdsm_core/sim/plant.py):
Robot.gravity, Pinocchio's generalized gravity (RNEA at zero velocity and acceleration).
mu goes through the same tension distribution (17) and set-point rate as every high-level
law (cdsm_core/control/high_level.py: HighLevelController).  No feed-forward of the
reference, no adaptation, no integral: what the nominal gravity model alone buys over the
PID baseline of section 6.2.4, which holds gravity by its integrator.

Why it regulates: for a constant q_d, exact g and the torque delivered, (1) becomes
M q'' + C q' + F q' = K_P q~ - K_D q', and V = 1/2 q'^T M q' + 1/2 q~^T K_P q~ has
V' = -q'^T (K_D + F) q' + 1/2 q'^T (M' - 2C) q' = -q'^T (K_D + F) q' <= 0 (Property 3:
M' - 2C skew), so q~ -> 0 by LaSalle.  Along a moving reference, or with g_hat != g, the
error is bounded, not zero: no term of (PD+G) knows M q_d'' or the model error.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cdsm_core.config import Fields, gain
from cdsm_core.control.coupling import check_coupling, coupled, coupling_setting
from cdsm_core.control.high_level import HighLevelController, HighLevelSettings, HighLevelState


@dataclass(slots=True)
class PDGravityState(HighLevelState):
    g_hat: np.ndarray               # (n,) nominal gravity torque g_hat(q) [N m]


@dataclass(frozen=True, kw_only=True)
class PDGravitySettings(HighLevelSettings):
    K_P: np.ndarray = gain('proportional gains', 'N m/rad', kind='vector', length='n', nonnegative=True)
    K_D: np.ndarray = gain('derivative gains', 'N m s/rad', kind='vector', length='n', nonnegative=True)
    coupling: np.ndarray | None = coupling_setting()     # K_P, K_D as full matrices (control/coupling.py)

    def check(self, fields: Fields) -> None:
        super().check(fields)
        check_coupling(self.coupling, fields)


class PDGravityController(HighLevelController):
    """(PD+G) of the module docstring; gains K_P [N m/rad], K_D [N m s/rad] per joint."""

    State = PDGravityState
    Settings = PDGravitySettings

    def __init__(self, robot, tension, *, K_P, K_D, coupling=None, **common):
        super().__init__(robot, tension, **common)
        self.K_P = np.asarray(K_P, float)
        self.K_D = np.asarray(K_D, float)
        self.coupling = None if coupling is None else np.asarray(coupling, float)
        self._after_retune()

    def _after_retune(self) -> None:
        self.K_P_matrix = coupled(self.K_P, self.coupling)   # None: diagonal gains
        self.K_D_matrix = coupled(self.K_D, self.coupling)

    def _reset_law(self) -> None:
        """Nothing to reset: the law has no memory."""

    def _joint_torque(self, dt, q, dq, q_d, dq_d, ddq_d):
        q_tilde = q_d - q
        dq_tilde = dq_d - dq
        g_hat = self.robot.gravity(q)                                 # g(q) of (1), nominal model
        if self.K_P_matrix is None:
            mu = g_hat + self.K_P * q_tilde + self.K_D * dq_tilde     # (PD+G)
        else:
            mu = g_hat + self.K_P_matrix @ q_tilde + self.K_D_matrix @ dq_tilde
        return mu, {'q_tilde': q_tilde, 'sigma_q': dq_tilde, 'g_hat': g_hat}
