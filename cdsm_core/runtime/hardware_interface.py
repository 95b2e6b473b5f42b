"""The seam between the hardware node and the drives: one small ROS-free interface.

Shaped after ros2_control's SystemInterface (on_configure / on_activate / read / write /
on_deactivate) and CASPR's actuator interface, for a managed (lifecycle) node: the hardware
node (cdsm_ros/hardware_node.py) builds a backend named by its ``hardware_backend``
parameter (:func:`load_backend`), configures and activates it once, then on every tick of
*its own* schedule asks the supervisor (cdsm_core.runtime.drive_supervisor) what the drives
must do, calls :meth:`HardwareInterface.write` (running) or :meth:`HardwareInterface.hold`
(waiting, safe, e-stop), then :meth:`HardwareInterface.read` and publishes the sample.

Life cycle::

    backend = Backend()
    backend.configure(robot, period, settings)     # unconfigured -> inactive
    first = backend.activate(q0)                   # inactive -> active, drives holding
    loop every period:  backend.write(tau_m) or backend.hold();  sample = backend.read()
                        backend.estop_input()      # None, or why the wired e-stop chain is open
    backend.set_limits(torque, tension)            # a safety change while inactive (or refused)
    backend.deactivate()                           # active -> inactive, drives off

Two optional methods have defaults here (a class that only has the six life-cycle methods
gets them through :func:`estop_input_of` and :func:`set_limits_of`):

* :meth:`HardwareInterface.estop_input`, read every tick after :meth:`read`: the drives'
  hardware e-stop (a wired chain the drives read, their safe-torque-off input).  When it
  gives a reason, the hardware node trips its supervisor to ``estop`` with that reason --
  the same latch as the software e-stop (the ``~/estop`` service, ``cdsm estop``): the
  drives quick-stop and hold, commands are ignored, and a reset is refused while the chain
  is still open.  After a reset the drives wait, holding, for a fresh command: releasing
  the button never resumes motion by itself.  Default: no such input (always None).
* :meth:`HardwareInterface.set_limits`: new torque and tension limits (an accepted change
  of the node's safety settings while it is inactive), taken together with the supervisor's
  or not at all.  Default: refused (:class:`LimitsRefused`), so a backend that cannot take
  them keeps the node's settings and its own in agreement.

Units are SI throughout: rad, rad/s, N m, N, s; stamps are integer nanoseconds.  Names are
the robot config's (``robot.joint_names``, ``robot.cable_names``) and :func:`motor_names`
(``motor_1``..``motor_m``, the names of ``motor_command``); a backend may report its channels
in any order (its fieldbus order, say), always named: consumers match by name
(:meth:`Measurement.aligned`).  cdsm_core/runtime/conformance.py checks a backend against
these contracts.
"""
from __future__ import annotations

import abc
import importlib
import inspect
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from cdsm_core.runtime.input_checks import Rejected

LIFECYCLE = ('configure', 'activate', 'read', 'write', 'hold', 'deactivate')


class HardwareError(RuntimeError):
    """The backend cannot do what was asked: a call out of life-cycle order, a device fault."""


class CommandRejected(ValueError):
    """``write`` refused a motor command; it never reached the actuators.  ``reason`` is one of
    'length', 'nonfinite', 'limit' (the keys /diagnostics counts rejections by)."""

    def __init__(self, reason: str, detail: str):
        self.reason = reason
        super().__init__(detail)


class LimitsRefused(HardwareError):
    """``set_limits`` refused new limits; the backend keeps the ones it had."""


class BackendError(ValueError):
    """A ``hardware_backend`` name that does not import or does not implement the interface."""


def motor_names(robot) -> tuple[str, ...]:
    """The motors' names, in the robot config's cable order: motor_i drives cable_i."""
    return tuple(f'motor_{i + 1}' for i in range(robot.m))


def name_order(names: Sequence[str], expected: Sequence[str], what: str) -> np.ndarray | None:
    """Indices putting values named ``names`` into the order of ``expected``: values[order].

    None when ``names`` is already ``expected`` (nothing to reorder).  Raises
    :class:`~cdsm_core.runtime.input_checks.Rejected` (reason 'names') naming what is missing,
    unknown or repeated: a sample is matched by name, never by position."""
    names = list(names)
    expected = list(expected)
    if names == expected:
        return None
    index = {name: k for k, name in enumerate(names)}
    missing = [name for name in expected if name not in index]
    unknown = [name for name in names if name not in set(expected)]
    if missing or unknown or len(index) != len(names) or len(names) != len(expected):
        repeated = sorted({name for name in names if names.count(name) > 1})
        parts = [f'missing {missing}' if missing else '', f'unknown {unknown}' if unknown else '',
                 f'repeated {repeated}' if repeated else '']
        raise Rejected('names', f'{what} names {names[:8]} do not match {expected}: '
                                + ', '.join(p for p in parts if p))
    return np.array([index[name] for name in expected], dtype=np.intp)


@dataclass(frozen=True)
class Measurement:
    """One stamped sample of every sensor, named as the robot config names them.

    ``stamp_ns``: when the sample was taken, on the backend's own clock (simulated time for
    the plant); one read per period advances it by one period.  The hardware node stamps
    what it publishes with its own tick; this stamp is the backend's account of freshness.
    ``motor_torque`` is the torque the drives applied over the period that ended at the
    sample (after their own limits)."""

    stamp_ns: int
    joint_names: tuple[str, ...]
    joint_position: np.ndarray    # joint encoders [rad]
    joint_velocity: np.ndarray    # [rad/s]
    motor_names: tuple[str, ...]
    motor_position: np.ndarray    # motor encoders theta_m [rad]
    motor_velocity: np.ndarray    # [rad/s]
    motor_torque: np.ndarray      # applied tau_m [N m]
    cable_names: tuple[str, ...]
    cable_tension: np.ndarray     # load cells: input tension tau0 [N]

    def aligned(self, joint_names: Sequence[str], motor_names_: Sequence[str],
                cable_names: Sequence[str]) -> 'Measurement':
        """This sample with every vector in the given name order (itself if already so).

        Raises :class:`Rejected` (a ValueError) naming a missing, unknown or repeated name,
        and ValueError when a vector's length is not its names'."""
        for names, what in ((self.joint_names, 'joint_position'), (self.joint_names, 'joint_velocity'),
                            (self.motor_names, 'motor_position'), (self.motor_names, 'motor_velocity'),
                            (self.motor_names, 'motor_torque'), (self.cable_names, 'cable_tension')):
            if np.shape(getattr(self, what)) != (len(names),):
                raise ValueError(f'measurement: {what} has shape {np.shape(getattr(self, what))}, '
                                 f'expected ({len(names)},) for its names')
        if self.joint_names == joint_names and self.motor_names == motor_names_ and self.cable_names == cable_names:
            return self             # the common case, every tick: already in order
        joints = name_order(self.joint_names, joint_names, 'joint')
        motors = name_order(self.motor_names, motor_names_, 'motor')
        cables = name_order(self.cable_names, cable_names, 'cable')
        if joints is None and motors is None and cables is None:
            return self

        def pick(values, order):
            return values if order is None else np.asarray(values)[order]
        return Measurement(self.stamp_ns, tuple(joint_names), pick(self.joint_position, joints),
                           pick(self.joint_velocity, joints), tuple(motor_names_),
                           pick(self.motor_position, motors), pick(self.motor_velocity, motors),
                           pick(self.motor_torque, motors), tuple(cable_names),
                           pick(self.cable_tension, cables))


@dataclass(frozen=True)
class Truth:
    """A simulation's exact (noise-free) state at one sample: for analysis only.

    The optional :meth:`truth` a simulated backend may define returns one (the plant
    backend does; a real arm's driver does not: it has no truth to give).  The hardware
    node publishes it on ``~/truth`` (joints) and ``~/truth_tensions`` (cables) when the
    backend offers it (:func:`offers_truth`); no controller may read it."""

    stamp_ns: int
    joint_names: tuple[str, ...]
    joint_position: np.ndarray    # true q [rad]
    joint_velocity: np.ndarray    # true q' [rad/s]
    cable_names: tuple[str, ...]
    cable_tension: np.ndarray     # true input tension tau0 [N]

    def aligned(self, joint_names: Sequence[str], cable_names: Sequence[str]) -> 'Truth':
        """This truth in the given name order (Rejected naming a mismatch, as Measurement's)."""
        joints = name_order(self.joint_names, joint_names, 'truth joint')
        cables = name_order(self.cable_names, cable_names, 'truth cable')
        if joints is None and cables is None:
            return self
        q, dq, tau = (np.asarray(v) for v in (self.joint_position, self.joint_velocity, self.cable_tension))
        return Truth(self.stamp_ns, tuple(joint_names), q if joints is None else q[joints],
                     dq if joints is None else dq[joints], tuple(cable_names),
                     tau if cables is None else tau[cables])


def offers_truth(backend) -> bool:
    """Whether a backend offers the simulation's truth: an optional ``truth() -> Truth``
    method, outside the six life-cycle methods (real drivers leave it out)."""
    return callable(getattr(backend, 'truth', None))


def estop_input_of(backend):
    """The backend's :meth:`HardwareInterface.estop_input` (a duck-typed backend without one:
    a function that always says the chain is closed)."""
    method = getattr(backend, 'estop_input', None)
    return method if callable(method) else (lambda: None)


def set_limits_of(backend, torque_limit, tension_limit) -> None:
    """``backend.set_limits(torque_limit, tension_limit)``; :class:`LimitsRefused` if the
    backend has no such method (a duck-typed one)."""
    method = getattr(backend, 'set_limits', None)
    if not callable(method):
        raise LimitsRefused(f'{type(backend).__name__} cannot take new limits while configured (no '
                            'set_limits): cleanup and configure the node again to change them')
    method(torque_limit, tension_limit)


def check_limits(torque_limit, tension_limit, m: int, who: str) -> tuple[np.ndarray, float]:
    """New limits as (torque limit per motor [N m], a fresh array of m, tension limit [N]), or
    :class:`LimitsRefused` unless all are positive and finite (what ``set_limits`` checks
    first; ``who`` names the backend in the message)."""
    torque = np.broadcast_to(np.asarray(torque_limit, float), (m,)).copy()
    tension = float(tension_limit)
    if not (np.all(np.isfinite(torque)) and np.all(torque > 0.0) and np.isfinite(tension) and tension > 0.0):
        raise LimitsRefused(f'{who}: limits must be positive and finite, got torque '
                            f'{torque.tolist()} N m, tension {tension} N')
    return torque, tension


def check_command(motor_torques, m: int, torque_limit) -> np.ndarray:
    """A motor command as a fresh float array of m finite values within +-torque_limit, or
    :class:`CommandRejected` naming the first bad entry (what every ``write`` must enforce)."""
    try:
        tau = np.array(motor_torques, dtype=float)      # a copy: the caller keeps its array
    except (TypeError, ValueError) as exc:
        raise CommandRejected('length', f'motor command is not a vector of numbers: {exc}') from None
    if tau.shape != (m,):
        raise CommandRejected('length', f'motor command has shape {tau.shape}, expected ({m},)')
    # a finite sum means finite entries (cheap, every tick); else find the bad one
    if not math.isfinite(sum(tau.tolist())) and not np.all(np.isfinite(tau)):
        bad = int(np.flatnonzero(~np.isfinite(tau))[0])
        raise CommandRejected('nonfinite', f'motor command[{bad}] is {tau[bad]}')
    limit = torque_limit        # a backend's own array of m limits is taken as it is (every write)
    if not (isinstance(limit, np.ndarray) and limit.shape == (m,)):
        limit = np.broadcast_to(np.asarray(torque_limit, float), (m,))
    over = np.abs(tau) > limit
    if over.any():
        k = int(np.flatnonzero(over)[0])
        raise CommandRejected('limit', f'motor command[{k}] = {tau[k]:.6g} N m is beyond the '
                                       f'drive limit +-{limit[k]:.6g} N m')
    return tau


class HardwareInterface(abc.ABC):
    """What the hardware node needs from the drives, encoders and load cells.

    Timing: the *caller* owns it.  It calls :meth:`read` once per ``period`` on its own
    schedule (the hardware node's absolute-deadline loop); a backend never sleeps to pace
    the loop.  A clock-driven backend (a real fieldbus) returns its newest sample at once; a
    step-driven one (the simulation) advances its world by one period per read.  No method
    may block for longer than a small part of the period.

    Threading: every method is called from one thread, the node's loop (the e-stop service
    runs there too); a backend with its own I/O thread hands samples over itself."""

    period: float = 0.0

    @abc.abstractmethod
    def configure(self, robot, period: float, settings: Mapping[str, object]) -> None:
        """Load what the backend needs and check it; nothing moves.

        ``robot``: the nominal cdsm_core Robot (names, drive constants: lead, torque_limit);
        ``period``: the sample period [s] the caller will read at; ``settings``: the hardware
        node's backend settings (``robot_config`` path, ``hardware_config`` path or '',
        ``torque_limit`` [N m] per motor and ``tension_limit`` [N] of the supervisor,
        ``hold_stiffness`` [N m/rad] and ``hold_damping`` [N m s/rad] of the quick-stop hold,
        and backend-specific keys, e.g. the plant's ``plant_config`` and ``seed``).  Bad
        settings raise cdsm_core.config.ConfigError naming the file and field."""

    @abc.abstractmethod
    def activate(self, q0=None) -> Measurement:
        """Bring the drives up *holding* (as :meth:`hold`: nothing moves until the first
        :meth:`write`) and return the first sample.

        ``q0`` [rad], in ``robot.joint_names`` order: the pose the experiment starts from.  A
        simulation puts the arm there at rest, its cables pretensioned to hold it; a real arm
        may check that it is near and raise :class:`HardwareError` if not."""

    @abc.abstractmethod
    def read(self) -> Measurement:
        """The sample for this tick (see the class docstring for timing).  Called once per
        period while active; raises :class:`HardwareError` when not active."""

    @abc.abstractmethod
    def write(self, motor_torques) -> None:
        """Apply the motor torques [N m], in :func:`motor_names` order, from now until the
        next write or hold (zero-order hold); ends a hold.

        A bad vector -- wrong length, a non-finite entry, an entry beyond the drive's torque
        limit -- raises :class:`CommandRejected` and never reaches the actuators: they keep
        doing what they did (the previous command, or the hold).  Use :func:`check_command`.
        Raises :class:`HardwareError` when not active."""

    @abc.abstractmethod
    def hold(self) -> None:
        """Quick stop and hold, done by the drives themselves: each motor holds its angle where
        the hold began, with the static torque of the tension it had then, so the sliders
        stand still and the taut cables keep the arm where it was.  Idempotent: repeated
        calls keep the hold that began at the first one (after :meth:`activate`, the hold of
        the activation pose); the next :meth:`write` ends it."""

    @abc.abstractmethod
    def deactivate(self) -> None:
        """Drives off (hold first if the hardware has brakes); read and write then raise
        :class:`HardwareError`.  Safe to call twice."""

    def estop_input(self) -> str | None:
        """The hardware e-stop, read once per tick after :meth:`read`: None while the wired
        e-stop chain is closed, else a short reason naming what opened it (``'e-stop chain
        open at drive 3'``).  It must answer at once (the latest state the drives reported,
        never a bus transaction of its own).  While it gives a reason the hardware node keeps
        its supervisor in ``estop`` (the drives hold; commands are ignored) and refuses a
        reset; the drives' own reaction to the chain (their safe torque off) is theirs.
        Default: no hardware e-stop (None)."""
        return None

    def set_limits(self, torque_limit, tension_limit: float) -> None:
        """Take new limits from now on: ``torque_limit`` [N m] per motor (motor_names order)
        for :meth:`write`'s check and the hold's clip, ``tension_limit`` [N] (the hold clipped
        upwards to D tension_limit, as the supervisor clips).  Called while configured, not
        moving (the node inactive), after the node checked them against the robot config
        (cdsm_core.runtime.drive_supervisor.SupervisorSettings.check_bounds).  Raise
        :class:`LimitsRefused` saying why when the drives cannot take them; they then keep
        the limits they had, and the node keeps its settings.  Default: refused."""
        raise LimitsRefused(f'{type(self).__name__} cannot take new limits while configured: cleanup '
                            'and configure the node again to change them')


def load_backend(spec: str) -> type:
    """The class ``'package.module:ClassName'`` names, checked to implement
    :class:`HardwareInterface` (a subclass, or a class with all six life-cycle methods).

    Raises :class:`BackendError` saying which part is wrong: the form of the name, the
    import (with its error), the attribute, or the methods missing."""
    if not isinstance(spec, str) or spec.count(':') != 1 or not all(spec.split(':')):
        raise BackendError(f'{spec!r} is not of the form package.module:ClassName')
    module_name, class_name = spec.split(':')
    try:
        module = importlib.import_module(module_name)
    except Exception as exc:     # noqa: BLE001 -- any import failure is the user's to see
        raise BackendError(f'{spec!r}: module {module_name!r} does not import: '
                           f'{type(exc).__name__}: {exc}') from None
    cls = getattr(module, class_name, None)
    if cls is None:
        raise BackendError(f'{spec!r}: module {module_name!r} has no {class_name!r}')
    if not inspect.isclass(cls):
        raise BackendError(f'{spec!r}: {class_name!r} is a {type(cls).__name__}, not a class')
    missing = [name for name in LIFECYCLE if not callable(getattr(cls, name, None))]
    if missing:
        raise BackendError(f'{spec!r} does not implement the hardware interface '
                           f'(cdsm_core.runtime.hardware_interface): no {", ".join(missing)}')
    if inspect.isabstract(cls):
        raise BackendError(f'{spec!r} does not implement the hardware interface: abstract '
                           f'methods {", ".join(sorted(cls.__abstractmethods__))} left undefined')
    return cls
