"""The rules of the hardware backend conformance suite (cdsm_core/runtime/conformance.py
says what each checks and runs them: ``check_backend``).

A rule is ``rule(session, q0, tolerances)``: it drives one fresh backend through a
:class:`Session` and raises :class:`Broken` with its verdict when the backend breaks it.
"""
from __future__ import annotations

import time

import numpy as np

from cdsm_core.runtime.hardware_interface import (CommandRejected, HardwareError, LimitsRefused, Measurement,
                                                  estop_input_of, motor_names, set_limits_of)


class Broken(Exception):
    """A rule's own verdict (as opposed to the backend raising something unexpected)."""


def _check(condition: bool, message: str) -> None:
    if not condition:
        raise Broken(message)


class Session:
    """One backend under test: reads on schedule, matches samples by name, logs every sample."""

    def __init__(self, backend, robot, period: float, realtime: bool):
        self.backend = backend
        self.robot = robot
        self.period = period
        self.realtime = realtime
        self.names = (tuple(robot.joint_names), motor_names(robot), tuple(robot.cable_names))
        self.samples: list[Measurement] = []
        self._deadline = None

    def activate(self, q0) -> Measurement:
        first = self.backend.activate(q0)
        self._deadline = time.monotonic() + self.period
        self.samples.append(first)
        return first

    def read(self) -> Measurement:
        if self.realtime:
            delay = self._deadline - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            self._deadline += self.period
        sample = self.backend.read()
        self.samples.append(sample)
        return sample

    def aligned(self, sample: Measurement) -> Measurement:
        return sample.aligned(*self.names)


# ---------------------------------------------------------------------- the rules
def _static_torque(session: Session, sample: Measurement) -> np.ndarray:
    """D tau0 of a sample, in motor order: the torque that holds the tensions it measured."""
    return np.asarray(session.robot.drive.lead, float) * session.aligned(sample).cable_tension


def _limit(session: Session) -> np.ndarray:
    return np.broadcast_to(np.asarray(session.robot.drive.torque_limit, float), (session.robot.m,))


def _stamps(session: Session, q0, tol) -> None:
    session.activate(q0)
    for _ in range(50):
        session.read()
    stamps = np.array([s.stamp_ns for s in session.samples], dtype=np.int64)
    steps = np.diff(stamps) * 1e-9
    bad = np.flatnonzero(np.abs(steps - session.period) > tol['stamp'])
    _check(not bad.size, f'stamp step {steps[bad[0]] * 1e3:.6g} ms after read {bad[0]} '
                         f'(period {session.period * 1e3:g} ms, tolerance {tol["stamp"] * 1e3:g} ms)'
           if bad.size else '')


def _names(session: Session, q0, tol) -> None:
    session.activate(q0)
    session.read()
    expected = dict(zip(('joint', 'motor', 'cable'), session.names))
    for sample in session.samples:
        got = {'joint': sample.joint_names, 'motor': sample.motor_names, 'cable': sample.cable_names}
        for kind, names in got.items():
            _check(sorted(names) == sorted(expected[kind]) and len(set(names)) == len(names),
                   f'{kind} names {list(names)} are not the robot config\'s {list(expected[kind])} '
                   '(each exactly once, any order)')
        for field, kind in (('joint_position', 'joint'), ('joint_velocity', 'joint'),
                            ('motor_position', 'motor'), ('motor_velocity', 'motor'),
                            ('motor_torque', 'motor'), ('cable_tension', 'cable')):
            _check(np.shape(getattr(sample, field)) == (len(expected[kind]),),
                   f'{field} has shape {np.shape(getattr(sample, field))}, expected '
                   f'({len(expected[kind])},)')


def _mapping(session: Session, q0, tol) -> None:
    first = session.activate(q0)
    # distinct torques per motor around the static ones: +-1 % steps, small enough to keep
    # the arm where it is for the two reads
    static = _static_torque(session, first)
    command = static * (1.0 + 0.01 * (np.arange(session.robot.m) - 0.5 * (session.robot.m - 1)))
    command = np.clip(command, -0.9 * _limit(session), 0.9 * _limit(session))
    session.backend.write(command)
    for _ in range(2):
        got = session.aligned(session.read()).motor_torque
        worst = int(np.argmax(np.abs(got - command)))
        _check(np.all(np.abs(got - command) <= tol['torque']),
               f'{session.names[1][worst]} reports {got[worst]:.6g} N m, written {command[worst]:.6g} N m '
               '(values matched by name)')


def _still(session: Session, q0, tol, what: str) -> None:
    start = len(session.samples)
    for _ in range(int(round(0.5 / session.period))):
        session.read()
    held = [session.aligned(s) for s in session.samples[start:]]
    q = np.array([s.joint_position for s in held])
    tension = np.array([s.cable_tension for s in held])
    motion = float(np.ptp(q, axis=0).max())
    _check(motion <= tol['hold'], f'{what}: the joints moved {motion:.3g} rad in 0.5 s of hold '
                                  f'(tolerance {tol["hold"]:g} rad)')
    _check(tension.min() > 0.0, f'{what}: a cable went slack ({tension.min():.3g} N) while held')


def _hold(session: Session, q0, tol) -> None:
    first = session.activate(q0)
    session.backend.hold()
    _still(session, q0, tol, 'after activate')
    # a burst of commands that sets the arm moving (the static torques, 2 % up and down on
    # alternate motors for 0.1 s: ~0.13 rad/s on the plant), then hold: the arm is stopped and
    # still 1 s later (the plant's elastic cables settle within it)
    sign = np.where(np.arange(session.robot.m) % 2 == 0, 1.0, -1.0)
    command = np.clip(_static_torque(session, first) * (1.0 + 0.02 * sign),
                      -0.9 * _limit(session), 0.9 * _limit(session))
    session.backend.write(command)
    for _ in range(int(round(0.1 / session.period))):
        session.read()
    session.backend.hold()
    for _ in range(int(round(1.0 / session.period))):
        session.read()
    _still(session, q0, tol, 'after commands')


def _limits(session: Session, q0, tol) -> None:
    first = session.activate(q0)
    limit = _limit(session)
    command = np.clip(_static_torque(session, first), -0.9 * limit, 0.9 * limit)
    command[0] = limit[0]                      # motor 1 at its limit: must be accepted
    session.backend.write(command)
    for _ in range(3):
        session.read()
    beyond = command.copy()
    beyond[0] = 1.1 * limit[0]                 # beyond it: refused, or applied no further than it
    try:
        session.backend.write(beyond)
    except CommandRejected:
        pass
    for _ in range(3):
        session.read()
    session.backend.hold()
    for _ in range(20):
        session.read()
    for k, sample in enumerate(session.samples):
        s = session.aligned(sample)
        for field in ('joint_position', 'joint_velocity', 'motor_position', 'motor_velocity',
                      'motor_torque', 'cable_tension'):
            _check(np.all(np.isfinite(getattr(s, field))), f'sample {k}: {field} not finite')
        over = np.abs(s.motor_torque) - limit
        worst = int(np.argmax(over))
        _check(over[worst] <= tol['torque'], f'sample {k}: {session.names[1][worst]} applied '
                                             f'{s.motor_torque[worst]:.6g} N m, beyond its limit '
                                             f'{limit[worst]:.6g} N m')
    reached = [session.aligned(s).motor_torque[0] for s in session.samples[1:4]]
    _check(all(abs(r - limit[0]) <= tol['torque'] for r in reached),
           f'a command at the limit was not applied: motor 1 reported {reached} N m, written '
           f'{limit[0]:.6g} N m')


def _bad_command(session: Session, q0, tol) -> None:
    first = session.activate(q0)
    m = session.robot.m
    good = np.clip(_static_torque(session, first), -0.9 * _limit(session), 0.9 * _limit(session))
    session.backend.write(good)
    session.read()
    beyond = good.copy()
    beyond[-1] = 1.5 * _limit(session)[-1]
    bad_commands = {'a NaN': np.where(np.arange(m) == 1, np.nan, good),
                    'an infinity': np.where(np.arange(m) == 2, -np.inf, good),
                    'one entry too few': good[:-1], 'one entry too many': np.append(good, 0.0),
                    'an entry beyond the torque limit': beyond}
    for what, command in bad_commands.items():
        try:
            session.backend.write(command)
        except CommandRejected:
            pass
        else:
            raise Broken(f'a command with {what} was accepted (expected CommandRejected)')
        got = session.aligned(session.read()).motor_torque
        _check(np.all(np.abs(got - good) <= tol['torque']),
               f'after refusing a command with {what} the drives apply {np.round(got, 6).tolist()} '
               f'N m, not the previous command {np.round(good, 6).tolist()}: it reached the actuators')


def _refused_while_inactive(backend, zero: np.ndarray, when: str) -> None:
    """read, write and hold each raise HardwareError (``when``: 'before activate', ...)."""
    for what, call in (('read', backend.read), ('write', lambda: backend.write(zero)), ('hold', backend.hold)):
        try:
            call()
        except HardwareError:
            continue
        raise Broken(f'{what} {when} did not raise HardwareError')


def _lifecycle(session: Session, q0, tol) -> None:
    backend = session.backend
    zero = np.zeros(session.robot.m)
    _refused_while_inactive(backend, zero, 'before activate')
    session.activate(q0)
    session.read()
    backend.deactivate()
    _refused_while_inactive(backend, zero, 'after deactivate')


def _presser(session: Session, tol):
    """press(pressed: bool), or None when the suite cannot press this backend's button."""
    backend = session.backend
    if tol['press_estop'] is not None:
        return lambda pressed: tol['press_estop'](backend, pressed)
    press, release = getattr(backend, 'press_estop', None), getattr(backend, 'release_estop', None)
    if callable(press) and callable(release):
        return lambda pressed: press() if pressed else release()
    return None


def _estop_input(session: Session, q0, tol) -> None:
    backend = session.backend
    estop = estop_input_of(backend)
    session.activate(q0)
    session.backend.hold()
    took = []
    for k in range(50):
        session.read()
        start = time.perf_counter()
        value = estop()
        took.append(time.perf_counter() - start)
        _check(value is None, f'estop_input gave {value!r} after read {k} with the e-stop chain closed '
                              '(expected None)')
    slow = float(np.median(took))
    _check(slow < 0.05 * session.period, f'estop_input took {slow * 1e6:.0f} us (median of 50), over 5 % '
                                         f'of the period {session.period * 1e3:g} ms: it must answer at once')
    press = _presser(session, tol)
    if press is None:
        return
    press(True)
    session.read()
    value = estop()
    _check(isinstance(value, str) and value.strip() != '',
           f'estop_input gave {value!r} on the tick after the button was pressed (expected a non-empty reason)')
    _still(session, q0, tol, 'with the e-stop pressed')
    _check(isinstance(estop(), str) and estop(), 'estop_input lost the reason while the button stayed pressed')
    press(False)
    session.read()
    value = estop()
    _check(value is None, f'estop_input gave {value!r} after the button was released (expected None)')


def _set_limits(session: Session, q0, tol) -> None:
    first = session.activate(q0)
    rated = _limit(session)
    lower = 0.8 * rated
    tension = 1.25 * session.robot.cables.tension_max
    static = np.clip(_static_torque(session, first), -0.5 * lower, 0.5 * lower)
    try:
        set_limits_of(session.backend, lower, tension)
    except LimitsRefused:
        # refused: the old limits stay -- a command at the rated torque is still applied
        command = static.copy()
        command[0] = rated[0]
        session.backend.write(command)
        got = session.aligned(session.read()).motor_torque[0]
        _check(abs(got - rated[0]) <= tol['torque'],
               f'set_limits refused new limits, but a command at the old limit {rated[0]:.6g} N m was '
               f'applied as {got:.6g} N m: the old limits were not kept')
        return
    beyond = static.copy()
    beyond[0] = 0.9 * rated[0]                 # within the old limit, beyond the new one
    try:
        session.backend.write(beyond)
    except CommandRejected:
        pass
    for _ in range(3):
        got = session.aligned(session.read()).motor_torque
        _check(abs(got[0]) <= lower[0] + tol['torque'],
               f'after set_limits({lower[0]:.6g} N m, ...) motor_1 applied {got[0]:.6g} N m: the new '
               'torque limit was not taken')
    at = static.copy()
    at[0] = lower[0]
    session.backend.write(at)
    got = session.aligned(session.read()).motor_torque[0]
    _check(abs(got - lower[0]) <= tol['torque'],
           f'a command at the new limit {lower[0]:.6g} N m was applied as {got:.6g} N m')
    session.backend.hold()
    for _ in range(5):
        session.read()


#: rule name -> rule, in the order check_backend runs them
CHECKS = {'stamps_advance_by_period': _stamps, 'names_match_robot': _names,
          'names_map_channels': _mapping, 'hold_keeps_still': _hold, 'limits_respected': _limits,
          'bad_command_refused': _bad_command, 'lifecycle': _lifecycle, 'estop_input': _estop_input,
          'set_limits': _set_limits}
