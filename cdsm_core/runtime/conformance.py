"""A conformance suite any hardware backend runs (cdsm_core.runtime.hardware_interface).

``check_backend(make_backend, robot, q0)`` builds a fresh backend per rule with
``make_backend()`` (configured, not yet active), runs the rule and returns one
:class:`Failure` per broken rule, naming it; an empty list means the backend conforms.
ROS-free, so a driver can be checked on the bench before any node runs it::

    from cdsm_core.runtime.conformance import check_backend
    failures = check_backend(lambda: my_configured_driver(), robot, q0)
    assert not failures, '\\n'.join(map(str, failures))

Rules (``RULES``):

* ``stamps_advance_by_period`` -- each read's stamp is the previous one plus one period
  (within ``stamp_tolerance``).
* ``names_match_robot`` -- every sample names each joint, motor and cable of the robot
  config exactly once, with one value per name.
* ``names_map_channels`` -- matching by name in any order: the torque reported under each
  motor's name is the torque written for that motor (distinct torques per motor), so a
  backend that reorders its channels must reorder their names with them.
* ``hold_keeps_still`` -- after activation ``hold`` keeps the arm still, and after a burst of
  commands that set it moving it stops it: joint motion under ``hold_tolerance`` over 0.5 s
  (from 1 s after the hold began), every cable taut.
* ``limits_respected`` -- a command at the drive's torque limit is accepted and applied; one
  beyond it is refused or applied no further than the limit; no sample (holds included)
  reports a torque beyond the limit, and every value is finite.
* ``bad_command_refused`` -- a command with a NaN, an infinity, the wrong length or an entry
  beyond the torque limit raises CommandRejected, and the next sample shows the drives still
  applying the previous command: it never reached the actuators.
* ``lifecycle`` -- read, write and hold before activate and after deactivate raise
  HardwareError (nothing moves outside the active state).
* ``estop_input`` -- the hardware e-stop input (``estop_input()``, read every tick): None or
  a non-empty reason, answered at once (each call well under a period); with the chain
  closed, None on every tick.  Where the suite can press the button (``press_estop``, by
  default a simulation's own ``press_estop`` / ``release_estop``), pressed gives a reason on
  the next tick and the hold still keeps the arm still, released gives None again.
* ``set_limits`` -- new limits (``set_limits(torque, tension)``) are taken or refused as a
  whole: refused with LimitsRefused and the old limits kept (a command at the old limit is
  still applied); or taken, and a command beyond the new torque limit is refused or applied
  no further than it while one at it is applied.

Timing: a step-driven backend (the simulation) is read back to back; pass ``realtime=True``
for a clock-driven one (a real fieldbus), and the suite reads on a ``period`` schedule.
Tolerances are arguments: a real drive reports its torque from its current loop, not the
command bit for bit (``torque_tolerance``).

Layout: the rules themselves are in cdsm_core/runtime/conformance_rules.py.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from cdsm_core.config import CONTROL_PERIOD
from cdsm_core.runtime.conformance_rules import CHECKS, Broken, Session

#: the rules, in the order check_backend runs them (the module docstring says what each checks)
RULES = tuple(CHECKS)


@dataclass(frozen=True)
class Failure:
    rule: str
    message: str

    def __str__(self) -> str:
        return f'{self.rule}: {self.message}'


def check_backend(make_backend: Callable[[], object], robot, q0=None, *, period: float = CONTROL_PERIOD,
                  realtime: bool = False, stamp_tolerance: float | None = None,
                  hold_tolerance: float = 1e-3, torque_tolerance: float = 1e-9,
                  rules: tuple[str, ...] = RULES, press_estop: Callable | None = None) -> list[Failure]:
    """Run ``rules`` on fresh backends from ``make_backend()`` (configured for ``robot`` and
    ``period``, not active); return the failures, each naming its rule.

    ``q0`` [rad]: the pose to activate at (None: the backend's own); ``stamp_tolerance`` [s]:
    allowed deviation of a stamp step from the period (default 1 us, a quarter period with
    ``realtime``); ``hold_tolerance`` [rad]: the largest joint motion while held;
    ``torque_tolerance`` [N m]: reported vs written torque; ``press_estop(backend, pressed)``:
    opens (True) or closes (False) the backend's wired e-stop chain for the ``estop_input``
    rule (default: the backend's own ``press_estop()`` / ``release_estop()`` if it has them, a
    simulation's; else that rule checks the closed chain only)."""
    unknown = [rule for rule in rules if rule not in RULES]
    if unknown:
        raise ValueError(f'unknown conformance rules {unknown}; known: {", ".join(RULES)}')
    tolerance = stamp_tolerance if stamp_tolerance is not None else (0.25 * period if realtime else 1e-6)
    failures = []
    for rule in rules:
        backend = make_backend()
        session = Session(backend, robot, period, realtime)
        try:
            CHECKS[rule](session, q0, {'stamp': tolerance, 'hold': hold_tolerance,
                                       'torque': torque_tolerance, 'press_estop': press_estop})
        except Broken as broken:
            failures.append(Failure(rule, str(broken)))
        except Exception as exc:     # noqa: BLE001 -- the backend broke the rule by raising
            failures.append(Failure(rule, f'raised {type(exc).__name__}: {exc}'))
        finally:
            try:
                backend.deactivate()
            except Exception as exc:     # noqa: BLE001 -- "safe to call twice" is the contract
                failures.append(Failure('lifecycle', f'deactivate raised {type(exc).__name__}: {exc}'))
    return failures
