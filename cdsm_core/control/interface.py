"""One controller interface for both levels of the cascade (Lou et al. 2021, section 4).

Every law, high level (section 4.1: joint torque mu (15), then the tension distribution
(17)) or low level (section 4.2: motor torques from the tension error (53)-(59)), has the
same life cycle (ros2_controllers style):

    ctrl = registry.make(law, robot, controllers_yaml)     # cdsm_core/control/registry.py
    ctrl.reset(t0, sample)                                 # start from a measured sample
    out = ctrl.update(t, dt, sample, reference)            # once per sample
    ctrl.state()                                           # typed internals for ~/state

* ``sample`` is what was measured at time t: :class:`JointSample` for the high level,
  :class:`CableSample` for the low level;
* ``reference`` is what is asked of it: :class:`JointReference` (the trajectory at t) or
  :class:`TensionSetpoint` (the high level's output);
* ``out`` is :class:`HighLevelOutput` (mu, tau0_d, its rate and the tension status) or
  :class:`LowLevelOutput` (motor torques tau_m);
* ``dt`` is the *measured* time since the previous update [s] (each law clamps what it
  integrates, ``max_dt``); ``t`` the experiment time [s].
* ``state()`` is a :class:`~cdsm_core.runtime.named_values.NamedValues` dataclass of the
  last update (flattened to the ~/state topics by cdsm_core.runtime.named_values).

Inputs are checked on every update (cdsm_core.runtime.input_checks: a wrong length or a
non-finite entry raises Rejected, a ValueError whose message starts with the input's name).
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from cdsm_core.config import ConfigError, Fields, key_of, parse, settings as schema_fields
from cdsm_core.control.tension_distribution import TensionStatus, sizes
from cdsm_core.runtime.input_checks import check_scalar
from cdsm_core.runtime.named_values import NamedValues


# ---------------------------------------------------------------------- high level
@dataclass(slots=True)
class JointSample:
    """The measured arm at one sample (joint_states)."""
    q: np.ndarray                   # (n,) joint angles [rad]
    dq: np.ndarray                  # (n,) joint velocities [rad/s]


@dataclass(slots=True)
class JointReference:
    """The planned trajectory at the sample's time (joint_reference)."""
    q_d: np.ndarray                 # (n,) [rad]
    dq_d: np.ndarray                # (n,) [rad/s]
    ddq_d: np.ndarray               # (n,) [rad/s^2]


@dataclass(slots=True)
class HighLevelOutput:
    """What the high level sends the low level (tension_setpoint), and the mu behind it."""
    mu: np.ndarray                  # (n,) joint torque command [N m]
    tau0_d: np.ndarray              # (m,) tension set-point from (17) [N]
    dtau0_d: np.ndarray             # (m,) its rate [N/s]
    status: TensionStatus           # OK | INFEASIBLE | SOLVER_ERROR (never hidden)


# ---------------------------------------------------------------------- low level
@dataclass(slots=True)
class CableSample:
    """What the low level measures at one sample: cable_tensions, motor_states and, for
    the cable rate J(q)^T q', joint_states."""
    tau0: np.ndarray                        # (m,) measured input tensions [N]
    motor_velocity: np.ndarray              # (m,) theta_m' [rad/s]
    cable_rate: np.ndarray | None = None    # (m,) J(q; 0)^T q' = -l' [m/s]; None: taken as 0


@dataclass(slots=True)
class TensionSetpoint:
    """The high level's set-point for the sample (tension_setpoint)."""
    tau0_d: np.ndarray              # (m,) [N]
    dtau0_d: np.ndarray             # (m,) [N/s]


@dataclass(slots=True)
class LowLevelOutput:
    """What the low level sends the drives (motor_command)."""
    tau_m: np.ndarray               # (m,) motor torques [N m], within the drives' limits
    saturated: np.ndarray           # (m,) bool: clipped at the torque limit this cycle


# ---------------------------------------------------------------------- the interface
class Controller(ABC):
    """A control law of either level.  Subclasses set ``level`` and ``Settings`` and implement
    the four methods.

    ``Settings`` is the schema of the law's section of config/controllers.yaml (a frozen
    dataclass of cdsm_core/config.py ``setting`` fields: units, bounds, defaults; the
    registry says which section); ``from_config(robot, section, path)`` validates the section
    against it and builds the law."""

    level: ClassVar[str] = ''
    Settings: ClassVar[type]

    @classmethod
    @abstractmethod
    def from_config(cls, robot, section: dict, path=None) -> 'Controller':
        """Build from the law's config section; ConfigError names the file and field."""

    @abstractmethod
    def reset(self, t0: float, sample) -> None:
        """Start a run from a measured sample: estimates and integrators to their initial values."""

    @abstractmethod
    def update(self, t: float, dt: float, sample, reference):
        """One control cycle; ``dt``: measured time since the previous update [s]."""

    @abstractmethod
    def state(self) -> NamedValues:
        """The internals of the last update (RuntimeError before the first update after reset)."""

    def _cycle_times(self, t: float, dt: float) -> tuple[float, float]:
        """An update's ``t`` and ``dt``, checked (finite; dt >= 0); RuntimeError while the law
        has not been reset (a law sets ``self.t`` in reset, None before)."""
        if self.t is None:
            raise RuntimeError(f'{type(self).__name__}.update called before reset')
        return check_scalar(t, 't'), check_scalar(dt, 'dt', nonnegative=True)

    # ------------------------------------------------------------------ live gains
    # ``from_config`` keeps what it was built from (``settings``, the raw section, where it
    # came from: ``_origin``) so a gain can change while the law runs, validated with the rest.
    settings: object = None
    _origin: tuple[dict, object, str] = ({}, None, '')

    def keep_origin(self, settings, fields: Fields) -> 'Controller':
        self.settings, self._origin = settings, (dict(fields.data), fields.path, fields.prefix)
        return self

    def live_gains(self) -> dict:
        """The gains that may change while the law runs (its ``Settings`` fields marked
        ``live``), by their config key, with their current values."""
        return {key_of(f, s): getattr(self.settings, f.name) for f, s in schema_fields(self.Settings)
                if s.changes == 'live'}

    def retune(self, changes: dict) -> None:
        """Change live gains from the next update on.  The new values are validated with the
        rest of the law's section by its schema: a ConfigError names the field and says why,
        and then nothing changes."""
        live = {key_of(f, s): f for f, s in schema_fields(self.Settings) if s.changes == 'live'}
        section, path, prefix = self._origin
        for key in changes:
            if key not in live:
                raise ConfigError(f'{prefix}.{key}' if prefix else key,
                                  f'not a live gain of this law (live: {", ".join(live)})', path)
        merged = {**section, **{k: np.asarray(v).tolist() for k, v in changes.items()}}
        new = parse(self.Settings, Fields(merged, path, prefix), sizes(self.robot))
        for key in changes:
            name = live[key].name
            value = getattr(new, name)
            setattr(self, name, np.array(value, float) if isinstance(value, np.ndarray) else float(value))
        self.settings, self._origin = new, (merged, path, prefix)
        self._after_retune()

    def _after_retune(self) -> None:
        """Recompute what the law derives from its gains (e.g. K_pi^-1)."""
