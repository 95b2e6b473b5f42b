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

Layout: this module holds the plant in time (life cycle, integrator, sensors, exact state)
and its data types; the true robot's physics at a configuration (cable terms, J_mu, static
balance, modes) in cdsm_core/sim/plant_physics.py, which the plant extends; its compiled
kernels in cdsm_core/sim/plant_kernels.py; plant.yaml's schema in cdsm_core/sim/plant_settings.py.
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from cdsm_core.config import load_yaml
from cdsm_core.model.robot import Robot
from cdsm_core.runtime.hardware_interface import Measurement, motor_names
from cdsm_core.model.robot_file import robot_from_dict
from cdsm_core.sim.plant_kernels import _integrate, _sensor_kernel
from cdsm_core.sim.plant_physics import PlantPhysics
from cdsm_core.sim.plant_settings import PlantConfig, perturbed_robot_config


# ---------------------------------------------------------------------- data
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


# ---------------------------------------------------------------------- the plant
class Plant(PlantPhysics):
    """The simulated CDSM hardware: true arm (1), elastic unilateral cables, drives (8)-(9), sensors.

    Life cycle: ``from_config`` -> ``reset(q0)`` -> repeat ``step(tau_m, dt)`` / ``measure()``."""

    def __init__(self, true_robot: Robot, cfg: PlantConfig, seed: int):
        super().__init__(true_robot, cfg)
        self.seed = int(seed)
        # the sample's names (the seam's Measurement): the robot config's, as a driver reports them
        self.joint_names = tuple(true_robot.joint_names)
        self.motor_names = motor_names(true_robot)
        self.cable_names = tuple(true_robot.cable_names)
        n, m = self.n, self.m
        # calibration errors of the sensors: the encoder reads q + offset, a load cell scale tau0 + bias
        self._calibration = np.concatenate([
            np.zeros(n) if cfg.joint_zero_offset is None else np.asarray(cfg.joint_zero_offset, float),
            np.ones(m) if cfg.load_cell_scale is None else np.asarray(cfg.load_cell_scale, float),
            np.zeros(m) if cfg.load_cell_bias is None else np.asarray(cfg.load_cell_bias, float)])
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
        self._sample = Measurement(int(round(self._t * 1e9)), self.joint_names, q, dq, self.motor_names, theta,
                                   dtheta, self._torque.copy(), self.cable_names, tau)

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
