"""High-level (joint-space) controllers of Lou et al. 2021, section 4.1, plus a PID baseline.

Each law turns the measured joint state and the reference into a joint torque mu,
then the shared tension distribution (17) turns mu into cable set-points tau0_d:

* Theorem1Controller - (15)-(19) with the boundary-layer robust term (52), and
  Theorem2Controller - (15)-(17), (20)-(22): adaptive bound zeta_hat, sigma-modification and
  a continuous projection Proj (cdsm_core/control/adaptive.py);
* PIDController - the joint-space PID baseline of section 6.2.4, no model (cdsm_core/control/pid.py);
* PDGravityController - PD plus the nominal gravity (a file of its own, the registry names it).

This module holds what they share: the state every law reports, the settings every section
has, and the base class that runs the tension distribution.  One file per law.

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

from cdsm_core.config import Fields, parse, setting
from cdsm_core.control.interface import Controller, HighLevelOutput, JointReference, JointSample
from cdsm_core.control.registry import HIGH
from cdsm_core.control.tension_distribution import (SetpointRate, TensionDistribution, TensionDistributionSettings,
                                                    TensionStatus, sizes)
from cdsm_core.runtime.input_checks import check_scalar, check_vector
from cdsm_core.runtime.named_values import NamedValues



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
                                      'six; cdsm_core/study/tuning.py)', kind='strings', default=[])

    def check(self, fields: Fields) -> None:
        known = {f.name for f in dataclass_fields(self)} | {'lambda'}
        unknown = [name for name in self.tuning if name not in known or name in ('tension_distribution', 'tuning')]
        if unknown:
            raise fields.error('tuning', f'not a gain of this law: {", ".join(unknown)}')
        if len(self.tuning) > 6:
            raise fields.error('tuning', f'at most six multipliers, got {len(self.tuning)}')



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
        t, dt = self._cycle_times(t, dt)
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
