"""The true CDSM's physics at a configuration, without time: its cables through the plant's
compiled kernels (l, dl/dq, the fixed or sliding J_mu), the static balance, the undamped modes.

:class:`~cdsm_core.sim.plant.Plant` is this plus time, state and sensors; its module docstring
states the model.  Equation numbers refer to Lou et al., Sensors 2021, 21, 1623.
"""
from __future__ import annotations

import math

import daqp
import numpy as np

from cdsm_core.config import ConfigError
from cdsm_core.model._cable_kernel import chain_arrays, support_matrix
from cdsm_core.model.robot import Robot
from cdsm_core.sim.plant_kernels import _cable_terms, _segment_terms, _sliding_structure
from cdsm_core.sim.plant_settings import PlantConfig


class PlantPhysics:
    """The true robot with elastic cables and its drives: true k, c, D, rotor inertia, capstan mu,
    the routing the kernels take, and the queries at a configuration q."""

    def __init__(self, true_robot: Robot, cfg: PlantConfig):
        self.true_robot = true_robot
        self.config = cfg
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
