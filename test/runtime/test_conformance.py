"""The hardware seam: the interface's helpers, the plant backend (bit for bit the loop the
hardware node ran before it), and the conformance suite -- which the plant backend passes
and deliberately broken backends fail, each naming the rule it broke."""
from pathlib import Path

import numpy as np
import pytest

from cdsm_core.config import load_yaml
from cdsm_core.runtime.conformance import RULES, check_backend
from cdsm_core.runtime.drive_supervisor import ESTOP, RUNNING, SAFE, WAITING, Supervisor
from cdsm_core.runtime.hardware_interface import (BackendError, CommandRejected, HardwareInterface,
                                                  LimitsRefused, Measurement, check_command, estop_input_of,
                                                  load_backend, motor_names, set_limits_of)
from cdsm_core.runtime.input_checks import Rejected
from cdsm_core.sim.plant import Plant
from cdsm_core.sim.plant_backend import PlantBackend

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / 'config'
PERIOD = 0.004


def settings(robot):
    """What the hardware node hands a backend with config/nodes.yaml's defaults."""
    return {'robot_config': str(CONFIG / 'robot.yaml'), 'plant_config': str(CONFIG / 'plant.yaml'),
            'hardware_config': '', 'seed': None, 'torque_limit': robot.drive.torque_limit,
            'tension_limit': 1.25 * robot.cables.tension_max, 'hold_stiffness': 0.05,
            'hold_damping': 5.0e-3}


def factory(cls, robot):
    def make():
        backend = cls()
        backend.configure(robot, PERIOD, settings(robot))
        return backend
    return make


# ---------------------------------------------------------------------- the interface
def test_load_backend_names_what_is_wrong():
    assert load_backend('cdsm_core.sim.plant_backend:PlantBackend') is PlantBackend
    for spec, words in [('cdsm_core.sim.plant_backend.PlantBackend', 'package.module:ClassName'),
                        ('cdsm_core.sim.no_such_module:X', 'does not import'),
                        ('cdsm_core.sim.plant_backend:NoSuchClass', "has no 'NoSuchClass'"),
                        ('cdsm_core.sim.plant_backend:motor_names', 'not a class'),
                        ('cdsm_core.sim.plant:Plant', 'does not implement'),
                        ('cdsm_core.runtime.hardware_interface:HardwareInterface', 'abstract')]:
        with pytest.raises(BackendError, match=words):
            load_backend(spec)
    with pytest.raises(BackendError, match='no configure, activate, read, write, hold, deactivate'):
        load_backend('cdsm_core.runtime.loop_stats:LoopStats')


def test_check_command_refuses_bad_vectors_with_the_reason():
    limit = np.array([1.0, 2.0, 3.0])
    ok = [0.5, -2.0, 3.0]                      # at the limit is allowed
    out = check_command(ok, 3, limit)
    assert out.tolist() == ok and out is not ok
    for command, reason in [([0.1, 0.2], 'length'), ([[0.1, 0.2, 0.3]], 'length'), ('abc', 'length'),
                            ([0.1, np.nan, 0.1], 'nonfinite'), ([np.inf, 0.0, 0.0], 'nonfinite'),
                            ([0.1, 2.0 + 1e-9, 0.0], 'limit'), ([0.0, 0.0, -3.5], 'limit')]:
        with pytest.raises(CommandRejected) as info:
            check_command(command, 3, limit)
        assert info.value.reason == reason, (command, info.value)


def test_a_measurement_is_matched_by_name_in_any_order():
    rng = np.random.default_rng(1)
    joints, motors, cables = ('j1', 'j2', 'j3'), ('m1', 'm2'), ('c1', 'c2')
    values = {k: rng.normal(size=n) for k, n in (('q', 3), ('dq', 3), ('th', 2), ('dth', 2), ('tau', 2), ('t', 2))}
    in_order = Measurement(7, joints, values['q'], values['dq'], motors, values['th'], values['dth'],
                           values['tau'], cables, values['t'])
    assert in_order.aligned(joints, motors, cables) is in_order
    j, m = [2, 0, 1], [1, 0]
    shuffled = Measurement(7, tuple(joints[i] for i in j), values['q'][j], values['dq'][j],
                           tuple(motors[i] for i in m), values['th'][m], values['dth'][m], values['tau'][m],
                           cables[::-1], values['t'][::-1])
    back = shuffled.aligned(joints, motors, cables)
    for field in ('joint_position', 'joint_velocity', 'motor_position', 'motor_velocity', 'motor_torque',
                  'cable_tension'):
        assert np.array_equal(getattr(back, field), getattr(in_order, field)), field
    for names, words in [(('j1', 'j1', 'j3'), 'repeated'), (('j1', 'j2', 'x'), "missing \\['j3'\\]")]:
        bad = Measurement(7, names, values['q'], values['dq'], motors, values['th'], values['dth'],
                          values['tau'], cables, values['t'])
        with pytest.raises(Rejected, match=words):
            bad.aligned(joints, motors, cables)


# ---------------------------------------------------------------------- the plant backend
def test_the_plant_backend_is_bit_for_bit_the_loop_the_hardware_node_ran(robot, q0):
    """The hardware node's tick before the seam (Supervisor.torque, Plant.step, Plant.measure,
    the supervisor's own hold) against the tick through PlantBackend (write when running,
    hold otherwise, read): every sample equal to the last bit, through waiting, commands, a
    stale stretch, a watchdog trip, a reset, an e-stop during motion and its reset."""
    data = load_yaml(CONFIG / 'robot.yaml')
    plant = Plant.from_config(data, load_yaml(CONFIG / 'plant.yaml'))
    plant.reset(q0)
    plant.step(plant.holding_torque, 0.004)
    plant.reset(q0)
    old_m = plant.measure()
    drive = robot.drive
    args = (0.1, drive.torque_limit, 1.25 * robot.cables.tension_max, drive.lead, 0.05, 5e-3)
    old_sup = Supervisor(*args, old_m.motor_position, plant.holding_torque / drive.lead)
    backend = factory(PlantBackend, robot)()
    new_m = backend.activate(q0)
    new_sup = Supervisor(*args, new_m.motor_position, new_m.cable_tension)
    assert np.array_equal(new_m.joint_position, old_m.joint_position)
    static = drive.lead * old_m.cable_tension
    period_ns = 4_000_000
    rng = np.random.default_rng(5)
    seen = set()
    for tick in range(400):
        stamp = (tick + 1) * period_ns
        # gaps: 40 ms (a stale hold), from 150 on (stale, then the watchdog trips at ~175)
        if 20 <= tick < 120 or 130 <= tick < 150 or 220 <= tick < 300 or tick >= 330:
            tau = static * (1.0 + 0.02 * rng.normal(size=robot.m))
            for sup in (old_sup, new_sup):
                sup.command_received(tau, stamp, stamp)
        if tick == 210 or tick == 320:
            for sup in (old_sup, new_sup):
                sup.reset()
        if tick == 260:                        # e-stop while running, from each one's latest sample
            old_sup.trip(ESTOP, 'e-stop', old_m.motor_position, old_m.cable_tension)
            new_sup.trip(ESTOP, 'e-stop', new_m.motor_position, new_m.cable_tension)
        old_tau = old_sup.torque(stamp, old_m.motor_position, old_m.motor_velocity, old_m.cable_tension)
        plant.step(old_tau, PERIOD)
        old_m = plant.measure()
        new_tau = new_sup.torque(stamp, new_m.motor_position, new_m.motor_velocity, new_m.cable_tension)
        if new_sup.state == RUNNING:
            backend.write(new_tau)
        else:
            backend.hold()
        new_m = backend.read()
        assert new_sup.state == old_sup.state, tick
        seen.add(old_sup.state)
        for old, new in ((old_m.joint_position, new_m.joint_position), (old_m.joint_velocity, new_m.joint_velocity),
                         (old_m.motor_position, new_m.motor_position), (old_m.cable_tension, new_m.cable_tension),
                         (old_m.motor_torque, new_m.motor_torque), (old_tau, new_m.motor_torque)):
            assert np.array_equal(old, new), (tick, old_sup.state, old - new)
        assert new_m.stamp_ns == stamp
    # the schedule went through every state and a stale stretch
    assert seen == {WAITING, RUNNING, SAFE, ESTOP} and old_sup.trips == 2 and old_sup.stale_events >= 2
    assert old_sup.state == RUNNING


# ---------------------------------------------------------------------- conformance
def test_the_plant_backend_conforms(robot, q0):
    assert check_backend(factory(PlantBackend, robot), robot, q0) == []


class Reporting(PlantBackend):
    """A plant backend whose samples pass through ``report`` on their way out (its own
    loop keeps the true ones)."""
    def report(self, sample):
        return sample

    def activate(self, q0=None):
        return self.report(super().activate(q0))

    def read(self):
        return self.report(super().read())


def replaced(sample, **changes):
    return Measurement(**{**{f: getattr(sample, f) for f in Measurement.__dataclass_fields__}, **changes})


class WrongStamps(Reporting):
    """Stamps every sample with the activation time."""
    def report(self, sample):
        return replaced(sample, stamp_ns=0)


class WrongNames(Reporting):
    """Names its joints j1..jn instead of the robot config's."""
    def report(self, sample):
        return replaced(sample, joint_names=tuple(f'j{i + 1}' for i in range(len(sample.joint_names))))


class SwappedChannels(Reporting):
    """Reports the motors in reverse fieldbus order but keeps the config's names on them."""
    def report(self, sample):
        return replaced(sample, **{f: getattr(sample, f)[::-1].copy()
                                   for f in ('motor_position', 'motor_velocity', 'motor_torque')})


class ReorderedChannels(SwappedChannels):
    """The same reverse order, named correctly: matching by name makes it conform."""
    def report(self, sample):
        return replaced(super().report(sample), motor_names=sample.motor_names[::-1])


class LimpHold(PlantBackend):
    """hold() lets the drives go limp (zero torque) instead of holding."""
    def hold(self):
        self._require_active('hold')
        self._command, self._holding = np.zeros(self.m), False


class ClipsBadCommands(PlantBackend):
    """write() clips an out-of-limit command and applies it, instead of refusing it."""
    def write(self, motor_torques):
        self._require_active('write')
        tau = np.array(motor_torques, float)
        if tau.shape == (self.m,) and np.all(np.isfinite(tau)):
            self._command, self._holding = np.clip(tau, -self.torque_limit, self.torque_limit), False
        else:
            super().write(motor_torques)


class ExceedsLimit(PlantBackend):
    """Drives configured 20 % above their rated torque, and a write that allows it."""
    def configure(self, robot, period, settings):
        super().configure(robot, period, settings)
        self.plant.torque_limit = 1.2 * self.plant.torque_limit

    def write(self, motor_torques):
        self._require_active('write')
        self._command = check_command(motor_torques, self.m, 1.2 * self.torque_limit)
        self._holding = False


class ReadsWhenInactive(PlantBackend):
    """Keeps integrating after deactivate."""
    def deactivate(self):
        pass


class DeafEstop(PlantBackend):
    """The button is pressed, but estop_input never says so."""
    def estop_input(self):
        return None


class KeepsOldLimits(PlantBackend):
    """set_limits says yes and keeps its old limits."""
    def set_limits(self, torque_limit, tension_limit):
        pass


class NoSetLimits(PlantBackend):
    """A backend that cannot take new limits (the interface's default: refused)."""
    set_limits = HardwareInterface.set_limits


@pytest.mark.parametrize('cls, rule', [
    (WrongStamps, 'stamps_advance_by_period'),
    (WrongNames, 'names_match_robot'),
    (SwappedChannels, 'names_map_channels'),
    (LimpHold, 'hold_keeps_still'),
    (ClipsBadCommands, 'bad_command_refused'),
    (ExceedsLimit, 'limits_respected'),
    (ReadsWhenInactive, 'lifecycle'),
    (DeafEstop, 'estop_input'),
    (KeepsOldLimits, 'set_limits'),
])
def test_a_broken_backend_fails_naming_the_rule(cls, rule, robot, q0):
    failures = check_backend(factory(cls, robot), robot, q0)
    rules = {f.rule for f in failures}
    assert rule in rules, failures
    message = next(f.message for f in failures if f.rule == rule)
    assert message and str(next(f for f in failures if f.rule == rule)).startswith(rule + ':')


def test_a_backend_reporting_in_its_own_order_conforms_when_it_names_it(robot, q0):
    assert check_backend(factory(ReorderedChannels, robot), robot, q0) == []


def test_unknown_rules_are_refused(robot):
    with pytest.raises(ValueError, match='no_such_rule'):
        check_backend(factory(PlantBackend, robot), robot, rules=('no_such_rule',))
    assert set(RULES) >= {'stamps_advance_by_period', 'names_match_robot', 'hold_keeps_still',
                          'limits_respected', 'bad_command_refused', 'names_map_channels'}
    assert motor_names(robot) == tuple(f'motor_{i + 1}' for i in range(robot.m))
    assert issubclass(PlantBackend, HardwareInterface)


def test_a_backend_refusing_new_limits_conforms_and_keeps_its_own(robot, q0):
    """The interface's default set_limits refuses (LimitsRefused): the rule accepts a refusal
    that keeps the old limits."""
    assert check_backend(factory(NoSetLimits, robot), robot, q0, rules=('set_limits',)) == []
    backend = factory(NoSetLimits, robot)()
    with pytest.raises(LimitsRefused, match='cannot take new limits'):
        backend.set_limits(np.full(robot.m, 1.0), 900.0)
    assert np.allclose(backend.torque_limit, robot.drive.torque_limit)


def test_the_plant_backends_estop_button_and_new_limits(robot, q0):
    """The simulated button: pressed, estop_input names it every tick until released; new
    limits go to write's check and the hold's clip at once, bad ones are refused whole."""
    backend = factory(PlantBackend, robot)()
    backend.activate(q0)
    assert backend.estop_input() is None
    backend.press_estop('chain opened by the test')
    backend.read()
    assert backend.estop_input() == 'chain opened by the test'
    backend.release_estop()
    assert backend.estop_input() is None
    backend.set_limits(np.full(robot.m, 0.9), 950.0)
    assert np.allclose(backend.torque_limit, 0.9) and backend.tension_limit == 950.0
    assert np.allclose(backend.upper, np.minimum(0.9, robot.drive.lead * 950.0))
    with pytest.raises(CommandRejected, match='drive limit'):
        backend.write(np.full(robot.m, 0.95))
    for torque, tension in ((np.full(robot.m, np.nan), 900.0), (np.full(robot.m, 1.0), -1.0),
                            (np.zeros(robot.m), 900.0)):
        with pytest.raises(LimitsRefused):
            backend.set_limits(torque, tension)
        assert np.allclose(backend.torque_limit, 0.9) and backend.tension_limit == 950.0
    # a duck-typed backend (the six methods only) refuses through set_limits_of, and has no
    # hardware e-stop
    assert estop_input_of(object())() is None
    with pytest.raises(LimitsRefused, match='no set_limits'):
        set_limits_of(object(), 1.0, 900.0)


def test_the_estop_rule_presses_through_the_given_hook(robot, q0):
    """press_estop= reaches a backend whose button the suite cannot find by itself."""
    class Wired(PlantBackend):
        press_estop = release_estop = None          # hidden: the hook must be used
    pressed = []

    def hook(backend, down):
        pressed.append(down)
        backend._estop = 'wired chain' if down else None
    assert check_backend(factory(Wired, robot), robot, q0, rules=('estop_input',), press_estop=hook) == []
    assert pressed == [True, False]
