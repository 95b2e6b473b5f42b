"""Low-level tension controller: Theorem 3, (58)-(59), of Lou et al. 2021 (section 4.2).

Per cable, with the tension error tau0~ = tau0_d - tau0 (53):

    zeta(t) = (K_s + 1)(tau0~(t) - tau0~(0))
              + int_0^t [(K_s + 1) Lambda1 tau0~ + 2 K_r sgn(tau0~)] ds          (59)
    tau_m'  = D tau0_d' + tau_f' + zeta                                          (58)  [printed]

Why (58) fails as printed, and the change made
----------------------------------------------
zeta is in newtons (it is built from tension errors) but (58) adds it to a motor
*torque rate* [N m/s].  Through the drive, tension responds to torque by 1/D, so the
loop tension error -> tension has an integral gain of (K_s + 1)/D ~ 4 / 0.6366e-3
~ 6e3 1/s for Table 3's K_s = 3.  Sampled at 4 ms that is a gain-times-period of
~25 (an Euler integrator is unstable beyond 2), and even in continuous time its
crossover lies far above the slider-cable resonance sqrt(k / m_r) ~ 35 rad/s
(m_r = (J_m + J_s)/D^2 + M_T ~ 40.9 kg reflected to the slider, k ~ 5e4 N/m), where
the plant already lags 180 deg.  ``form: printed`` keeps this version for tests.

``form: scaled`` (default) makes the two smallest physically sensible changes:

1. the correction is scaled by D into torque units, tau_m' = D (tau0_d' + zeta) + tau_f';
   the loop gain becomes (K_s + 1) [1/s] in tension units, as the proof's
   "D sigma = ... - zeta" intends when D is a unit-free scale;
2. active damping of the slider: - D c_a (D theta_m' - r), with the motor-encoder
   velocity theta_m' and the cable rate r = J(q)^T q' [m/s] (the winding speed that
   holds the tension constant while the arm moves; with mu = 0, J = -(dl/dq)^T so
   r = -l').  D theta_m' - r is the cable's elongation rate: the term is a damper
   across the cable spring, in parallel with the guide's C_T (~30 N s/m, damping
   ratio ~0.01).  Without it the force-controlled slider rings at ~5-6 Hz at every
   set-point change and the joint-level loop inherits the ringing.  Optionally the
   damper references the elongation rate the set-point asks for, tau0_d'/k, when a
   stiffness estimate ``damping_stiffness`` is given (otherwise it lags tension
   ramps by c_a/k ~ 40 ms, which the integral removes).

Both forms are integrated in position form: tau_m(t) = tau_m(0) + D (tau0_d(t) -
tau0_d(0)) + [D] Z(t), Z' = zeta, which equals (58) exactly in continuous time and
avoids integrating the (noisy) set-point rate.  tau_m(0) = D tau0(0): the drive
holds the measured tension at reset (bumpless, (8) at rest); tau0~(0) and
tau0_d(0) are taken at the first update after reset.  tau_f' of (58): only the
viscous part of (9), D^2 C_T theta_m', is available without differentiating the
encoder twice; it is optional (``friction_feedforward``).

The motor torque is clipped to the drive's torque limit; the integrators of a
clipped channel are held (conditional integration, anti-windup).

Across a gap (a controller stall: the drives hold while samples are skipped, then one
update with dt = the whole gap): the two integrators, I of (59) and Z (the position form
of (58)), advance by min(dt, ``max_dt``) (default 8 ms, two samples) with the tension
error of the first sample after the gap; integrating the whole gap in one step with that
error (which grew while the drives held) is what drove a 48 ms stall into a tension trip.
The feed-forward D (tau0_d - tau0_d(0)) and the active damping are static in the new
sample, so they follow at once.  The recorded tension rate in ``sigma_tau0`` (54) is the
finite difference (tau0 - previous)/dt over the true dt (the mean rate over the gap); it is
for the state topic only and never enters tau_m.

Starting against tensions the drives hold (:class:`DriveHoldBridge`): the law is only
bumpless if the first command the drives *apply* is the one computed right after reset.
The drives apply nothing while they wait (before the first command, after a reset), hold
(safe, e-stop, inactive, the command-path guard's hold), or have not yet heard a restarted
controller at all (its commands refused or not yet delivered); the tension error the law
sees then does not respond, and I and Z integrate it: Z grows as (K_s + 1) Lambda1 tau0~ t^2 / 2
(controllers.yaml's K_s = 30, Lambda1 = 2.5 and a 160 N error: 6.2e3 t^2 N, 250 N after 0.2 s,
1000 N after 0.4 s), all of it applied as a step when the drives take the first command.  So the
law restarts, bumpless from the measured tension, on every sample until the drives report
that they apply its commands.
"""
from __future__ import annotations

from dataclasses import dataclass, fields as dataclass_fields

import numpy as np

from cdsm_core.config import Fields, gain, parse, setting
from cdsm_core.control.interface import CableSample, Controller, LowLevelOutput, TensionSetpoint
from cdsm_core.control.registry import LOW
from cdsm_core.control.tension_distribution import sizes
from cdsm_core.runtime.drive_supervisor import drives_apply
from cdsm_core.runtime.input_checks import check_scalar, check_vector
from cdsm_core.runtime.named_values import NamedValues

FORMS = ('scaled', 'printed')


@dataclass(frozen=True, kw_only=True)
class TensionControllerSettings:
    """controllers.yaml ``low_level``: Theorem 3's gains, per cable (one value: every cable)."""

    Lambda1: np.ndarray = gain('Lambda1 of (54)/(59)', '1/s', kind='vector', length='m', positive=True)
    K_s: np.ndarray = gain('K_s of (59)', kind='vector', length='m', nonnegative=True)
    K_r: np.ndarray = gain('K_r of (59), the sign term', 'N/s', kind='vector', length='m',
                              nonnegative=True)
    form: str = setting('scaled: (58) with zeta scaled by D and active damping; printed: (58) as '
                        'printed (unstable on the prototype, kept for tests)', kind='string',
                        choices=FORMS, default='scaled')
    active_damping: np.ndarray = gain('damper c_a across the cable spring (scaled form)', 'N s/m',
                                         kind='vector', length='m', nonnegative=True, default=0.0)
    damping_stiffness: float | None = setting('cable stiffness estimate: the damper references '
                                              "tau0_d'/k; null = the damper references 0", 'N/m',
                                              positive=True, default=None)
    friction_feedforward: bool = setting("tau_f' of (58): the viscous part D^2 C_T theta_m'",
                                         kind='bool', default=False)
    torque_limit: np.ndarray | None = setting("motor torque clip; null = the drive's rated torque",
                                              'N m', kind='vector', length='m', positive=True, default=None)
    max_dt: float = setting('longest dt the integrators take in one update (after a stall)', 's',
                            positive=True, default=0.008)

    def check(self, fields: Fields) -> None:
        if self.form == 'printed' and np.any(np.asarray(self.active_damping) > 0):
            raise fields.error('active_damping', 'the printed form of (58) has no active damping; set 0')


@dataclass(slots=True)
class TensionState(NamedValues):
    """What Theorem 3 reports on ~/state after an update."""
    tau0_tilde: np.ndarray          # (m,) tension error tau0_d - tau0 (53) [N]
    sigma_tau0: np.ndarray          # (m,) (dtau0_d - dtau0) + Lambda1 tau0~ (54) [N/s]
    zeta: np.ndarray                # (m,) zeta of (59) [N]
    tau_m: np.ndarray               # (m,) motor torques sent [N m]
    saturated: np.ndarray           # (m,) 1.0 where clipped at the torque limit


class TensionController(Controller):
    """Theorem 3 for m cables; see the module docstring for the ``scaled`` / ``printed`` forms.

    The controller interface of cdsm_core/control/interface.py: ``reset(t0, CableSample)``,
    ``update(t, dt, CableSample, TensionSetpoint) -> LowLevelOutput``, ``state()``."""

    level = LOW
    Settings = TensionControllerSettings    # the law's section of controllers.yaml

    def __init__(self, robot, *, Lambda1, K_s, K_r, form: str = 'scaled', active_damping=0.0,
                 damping_stiffness: float | None = None, friction_feedforward: bool = False,
                 torque_limit=None, max_dt: float = 0.008):
        if form not in FORMS:
            raise ValueError(f'form must be one of {FORMS}, got {form!r}')
        self.robot = robot
        self.m = robot.m
        drive = robot.drive
        self.D = np.asarray(drive.lead, float)
        self.slider_damping = np.asarray(drive.slider_damping, float)
        self.Lambda1 = _broadcast(Lambda1, self.m)
        self.K_s = _broadcast(K_s, self.m)
        self.K_r = _broadcast(K_r, self.m)
        self.form = form
        self.active_damping = _broadcast(active_damping, self.m)
        self.damping_stiffness = damping_stiffness
        self.friction_feedforward = bool(friction_feedforward)
        self.torque_limit = (np.asarray(drive.torque_limit, float) if torque_limit is None
                             else _broadcast(torque_limit, self.m))
        self.max_dt = float(max_dt)
        self.t = None
        self._state: TensionState | None = None

    @classmethod
    def from_config(cls, robot, section: dict, path=None, prefix: str = '') -> 'TensionController':
        """Build from the law's section of controllers.yaml; ``prefix`` (the section's name)
        starts the field names in ConfigError."""
        fields = Fields(section, path, prefix)
        return cls.from_settings(robot, parse(cls.Settings, fields, sizes(robot)), fields)

    @classmethod
    def from_settings(cls, robot, settings: 'TensionControllerSettings', fields: Fields | None = None):
        kwargs = {f.name: getattr(settings, f.name) for f in dataclass_fields(settings)}
        for optional in ('damping_stiffness', 'torque_limit'):
            if kwargs[optional] is None:
                del kwargs[optional]         # the constructor's default (from the robot)
        return cls(robot, **kwargs).keep_origin(settings, fields or Fields({}, None, 'low_level'))

    # ---------------------------------------------------------------- life cycle
    def reset(self, t0: float, sample: CableSample) -> None:
        """Start holding the measured tension: tau_m(0) = D tau0(0) (+ viscous drive friction)."""
        self.t = check_scalar(t0, 't0')
        tau0 = check_vector(sample.tau0, self.m, 'tau0')
        dtheta = check_vector(sample.motor_velocity, self.m, 'motor_velocity')
        self._tau0_start = tau0.copy()
        self._first = True
        self._tau0_d_start = None
        self._error_start = None
        self._Z = np.zeros(self.m)          # int zeta dt
        self._I = np.zeros(self.m)          # the integral inside (59)
        self._tau0_previous = tau0.copy()
        self.tau_m = self.D * tau0 + self._friction(dtheta)
        self._state = None

    def update(self, t: float, dt: float, sample: CableSample, setpoint: TensionSetpoint) -> LowLevelOutput:
        """One cycle: motor torques tau_m [N m] so that tau0 follows tau0_d.

        sample: tau0 [N], motor_velocity theta_m' [rad/s], cable_rate J(q)^T q' [m/s]
        (None: taken as 0, i.e. damping against the slider's absolute velocity);
        setpoint: tau0_d [N], dtau0_d [N/s].  dt: measured time since the previous update [s]."""
        t, dt = self._cycle_times(t, dt)
        m = self.m
        tau0 = check_vector(sample.tau0, m, 'tau0')
        tau0_d = check_vector(setpoint.tau0_d, m, 'tau0_d')
        dtau0_d = check_vector(setpoint.dtau0_d, m, 'dtau0_d')
        dtheta = check_vector(sample.motor_velocity, m, 'motor_velocity')
        cable_rate = sample.cable_rate
        rate = np.zeros(m) if cable_rate is None else check_vector(cable_rate, m, 'cable_rate')
        h = min(dt, self.max_dt)
        self.t = t

        error = tau0_d - tau0                                         # (53)
        if self._first:
            self._tau0_d_start = tau0_d.copy()
            self._error_start = error.copy()
            self._first = False
            h = 0.0                                                   # zeta(0) = 0: nothing to integrate yet
        gain = self.K_s + 1.0
        I_new = self._I + h * (gain * self.Lambda1 * error + 2.0 * self.K_r * np.sign(error))
        zeta = gain * (error - self._error_start) + I_new             # (59)
        Z_new = self._Z + h * zeta

        scale = self.D if self.form == 'scaled' else 1.0              # the units fix (module doc)
        tau_m = (self.D * (self._tau0_start + tau0_d - self._tau0_d_start) + scale * Z_new
                 + self._friction(dtheta))
        if self.form == 'scaled':
            elongation_rate = self.D * dtheta - rate
            if self.damping_stiffness is not None:
                elongation_rate = elongation_rate - dtau0_d / self.damping_stiffness
            tau_m = tau_m - self.D * self.active_damping * elongation_rate

        saturated = np.abs(tau_m) > self.torque_limit
        tau_m = np.minimum(np.maximum(tau_m, -self.torque_limit), self.torque_limit)
        # anti-windup: hold both integrators of a clipped channel
        self._I = np.where(saturated, self._I, I_new)
        self._Z = np.where(saturated, self._Z, Z_new)
        self.tau_m = tau_m

        dtau0 = (tau0 - self._tau0_previous) / dt if dt > 0.0 else np.zeros(self.m)
        self._tau0_previous = tau0.copy()
        self._state = TensionState(error, (dtau0_d - dtau0) + self.Lambda1 * error,   # (54)
                                   zeta, tau_m.copy(), saturated.astype(float))
        return LowLevelOutput(tau_m.copy(), saturated)

    def state(self) -> TensionState:
        if self._state is None:
            raise RuntimeError('TensionController.state: no update since reset')
        return self._state

    def _friction(self, dtheta: np.ndarray) -> np.ndarray:
        """Viscous part of tau_f (9): D^2 C_T theta_m' (x_T = -D theta_m)."""
        if not self.friction_feedforward:
            return np.zeros(self.m)
        return self.D ** 2 * self.slider_damping * dtheta


SLEW_RATE = 1000.0   # [N/s] DriveHoldBridge's default: see there


class DriveHoldBridge:
    """Starts a low-level law (Theorem 3, (58)-(59)) only against drives that apply it.

    ``drive_state(code, guard_hold)`` takes the drives' state as the hardware reports it
    (cdsm_core.runtime.drive_supervisor.STATE_CODES, and its ``guard_hold`` flag).  Until the
    drives apply commands (:func:`~cdsm_core.runtime.drive_supervisor.drives_apply`: running,
    no guard hold; a stale-command hold counts as applying, see there) -- no drive state heard
    yet, waiting, safe, e-stop, inactive, the guard's hold -- every :meth:`update` first
    resets the law on its sample (tau_m(0) = D tau0(0), the integrators of (58)-(59) at 0), so
    the first command the drives apply is the bumpless one and the integration starts with it
    (module docstring).  ``holds`` counts holds that began after the law had run; ``restarts``
    the samples computed from a fresh reset.

    After a hold that interrupted the law (not at the first start), the set-point the law
    tracks is *slewed* from the measured tensions: it starts at the tensions the drives held
    and moves toward the high level's set-point at ``slew_rate`` per cable at most, until it
    reaches it (``slews`` counts them).  The tension distribution (17) may pick other
    tensions for the held pose than the ones the hold kept; a step of that difference would
    ring the slider-cable mode (5.6 Hz, period 0.18 s), a ramp over a period or more barely
    does: 1000 N/s takes a 180 N difference in one period."""

    def __init__(self, slew_rate: float = SLEW_RATE):
        self.slew_rate = float(slew_rate)
        self.applying = False        # no drive state heard yet: the drives may not apply
        self.started = False
        self.ran = False             # the law has computed for drives that apply it
        self.slewed: np.ndarray | None = None   # the slewed set-point (None: the high level's)
        self.holds = 0
        self.restarts = 0
        self.slews = 0

    def start(self) -> None:
        """The law starts afresh on the next sample (a node's activate)."""
        self.started = False

    def drive_state(self, code: float, guard_hold: float = 0.0) -> None:
        applying = drives_apply(code, guard_hold)
        if self.applying and not applying and self.started:
            self.holds += 1
        self.applying = applying

    def update(self, law: Controller, t: float, dt: float, sample: CableSample,
               setpoint: TensionSetpoint) -> LowLevelOutput:
        if not (self.started and self.applying):     # bumpless from the held tension
            law.reset(t, sample)
            self.started = True
            self.restarts += 1
            if self.ran:                             # a resume: slew from what the drives hold
                if self.slewed is None:
                    self.slews += 1
                self.slewed = np.array(sample.tau0, float)
                return law.update(t, dt, sample, TensionSetpoint(self.slewed.copy(), np.zeros_like(self.slewed)))
            return law.update(t, dt, sample, setpoint)
        self.ran = True
        if self.slewed is not None:
            step = self.slew_rate * max(dt, 0.0)
            gap = np.asarray(setpoint.tau0_d, float) - self.slewed
            if float(np.max(np.abs(gap))) <= step:
                self.slewed = None                   # caught up: the high level's set-point again
            else:
                move = np.clip(gap, -step, step)
                self.slewed = self.slewed + move
                rate = move / dt if dt > 0.0 else np.zeros_like(move)
                return law.update(t, dt, sample, TensionSetpoint(self.slewed.copy(), rate))
        return law.update(t, dt, sample, setpoint)


def _broadcast(value, m: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(value, float), (m,)).copy()
