"""Theorem 3 (58)-(59) on a known tension plant: the printed form fails, the scaled form converges.

The plant is built here from (8)-(9) as the BallScrewDrive states them,
    rotor_inertia theta'' = tau_m - D tau0 - D^2 C_T theta',
and an elastic, unilateral cable of stiffness k = 5e4 N/m to an anchor that moves
slowly (the arm's motion seen by the cable; its rate is the controller's cable_rate): tau0 = k max(0, D theta - x_c(t)).
The controller runs every 4 ms (zero-order hold), the plant is integrated with RK4
at 0.1 ms in between.
"""
import copy

import numpy as np
import pytest

from cdsm_core import ConfigError, load_robot
from cdsm_core.control import registry
from cdsm_core.control.interface import CableSample, LowLevelOutput, TensionSetpoint
from cdsm_core.control.low_level import TensionController

CONFIG = 'config/controllers.yaml'
K_CABLE = 5.0e4
DT = 0.004
SUBSTEPS = 40


def load_gains(path, law):
    assert law == 'low_level'
    return registry.load_section(path, 'theorem3')


def update(low, t, dt, tau0, tau0_d, dtau0_d, motor_velocity, cable_rate):
    """One update through the interface's typed inputs; the motor torques."""
    out = low.update(t, dt, CableSample(tau0, motor_velocity, cable_rate), TensionSetpoint(tau0_d, dtau0_d))
    assert isinstance(out, LowLevelOutput)
    return out.tau_m


@pytest.fixture(scope='module')
def robot():
    return load_robot('config/robot.yaml')


class CablePlant:
    def __init__(self, drive, m, tension0=100.0, anchor_amplitude=0.02, anchor_rate=0.5):
        self.drive, self.m = drive, m
        self.theta = np.zeros(m)
        self.dtheta = np.zeros(m)
        self.offset = -tension0 / K_CABLE
        self.amplitude, self.rate = anchor_amplitude, anchor_rate
        self.phase = np.linspace(0.0, np.pi, m)      # each cable's anchor moves differently

    def anchor(self, t):
        # starts at the offset (tau0(0) = tension0), then moves +-2 cm at up to 1 cm/s, like the
        # cable path of the arm (J^T q' ~ 0.08 m x 0.25 rad/s); uncompensated that is +-1000 N
        return self.offset + self.amplitude * (np.sin(self.rate * t + self.phase) - np.sin(self.phase))

    def anchor_rate(self, t):
        return self.amplitude * self.rate * np.cos(self.rate * t + self.phase)

    def tension(self, t, theta=None):
        theta = self.theta if theta is None else theta
        return K_CABLE * np.maximum(self.drive.lead * theta - self.anchor(t), 0.0)

    def step(self, t, tau_m, dt):
        h = dt / SUBSTEPS
        theta, dtheta = self.theta, self.dtheta

        def f(tt, th, dth):
            return dth, self.drive.motor_acceleration(tau_m, self.tension(tt, th), dth)
        for j in range(SUBSTEPS):
            tt = t + j * h
            k1 = f(tt, theta, dtheta)
            k2 = f(tt + h / 2, theta + h / 2 * k1[0], dtheta + h / 2 * k1[1])
            k3 = f(tt + h / 2, theta + h / 2 * k2[0], dtheta + h / 2 * k2[1])
            k4 = f(tt + h, theta + h * k3[0], dtheta + h * k3[1])
            theta = theta + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            dtheta = dtheta + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        self.theta, self.dtheta = theta, dtheta


def setpoint(t, m):
    """100 N -> 180 N over 1 s (smooth), then hold: tau0_d and its rate."""
    s = np.clip(t / 1.0, 0.0, 1.0)
    value = 100.0 + 80.0 * (3 * s ** 2 - 2 * s ** 3)
    rate = 80.0 * (6 * s - 6 * s ** 2) / 1.0 if t < 1.0 else 0.0
    return np.full(m, value), np.full(m, rate)


def run(robot, gains, duration=5.0):
    low = TensionController.from_config(robot, gains)
    plant = CablePlant(robot.drive, robot.m)
    low.reset(0.0, CableSample(plant.tension(0.0), plant.dtheta))
    times, errors = [], []
    for k in range(int(duration / DT)):
        t = k * DT
        tau0 = plant.tension(t)
        tau0_d, dtau0_d = setpoint(t, robot.m)
        tau_m = update(low, t, DT, tau0, tau0_d, dtau0_d, plant.dtheta, plant.anchor_rate(t))
        plant.step(t, tau_m, DT)
        times.append(t + DT)
        errors.append(setpoint(t + DT, robot.m)[0] - plant.tension(t + DT))
        if not np.all(np.isfinite(plant.theta)):
            break
    return np.array(times), np.array(errors), low


def test_scaled_form_drives_tension_error_to_zero(robot):
    gains = load_gains(CONFIG, 'low_level')
    assert gains['form'] == 'scaled'
    times, errors, low = run(robot, gains)
    final = np.abs(errors[times > 4.0])
    assert final.max() < 0.5, final.max()                     # N, with the anchor still moving
    assert np.abs(errors[times > 2.0]).max() < np.abs(errors).max()
    assert not np.any(low.state().saturated)


def test_printed_form_fails_at_4ms(robot):
    gains = copy.deepcopy(load_gains(CONFIG, 'low_level'))
    gains.update(gains['paper'])                              # Table 3's gains, verbatim
    gains.update(form='printed', active_damping=0.0)
    times, errors, _ = run(robot, gains, duration=3.0)
    late = errors[times > 2.0]
    assert (not np.all(np.isfinite(late))) or np.abs(late).max() > 50.0


def test_scaled_form_without_active_damping_rings(robot):
    """The damping is the part of the fix that cannot be dropped (C_T alone: damping ratio ~0.01)."""
    gains = copy.deepcopy(load_gains(CONFIG, 'low_level'))
    gains['active_damping'] = 0.0
    times, errors, _ = run(robot, gains, duration=3.0)
    late = errors[times > 2.0]
    assert (not np.all(np.isfinite(late))) or np.abs(late).max() > 10.0


def test_reset_holds_measured_tension_and_torque_is_clipped(robot):
    low = TensionController.from_config(robot, load_gains(CONFIG, 'low_level'))
    tau0 = np.full(robot.m, 150.0)
    low.reset(0.0, CableSample(tau0, np.zeros(robot.m)))
    tau_m = update(low, 0.0, DT, tau0, tau0, np.zeros(robot.m), np.zeros(robot.m), np.zeros(robot.m))
    np.testing.assert_allclose(tau_m, robot.drive.lead * tau0)          # (8) at rest
    huge = np.full(robot.m, 1.0e6)
    for k in range(5):
        tau_m = update(low, k * DT, DT, tau0, huge, np.zeros(robot.m), np.zeros(robot.m), None)
    assert np.all(np.abs(tau_m) <= robot.drive.torque_limit + 1e-12)
    assert np.all(low.state().saturated == 1.0)


@pytest.mark.parametrize('name', ['tau0', 'tau0_d', 'dtau0_d', 'motor_velocity', 'cable_rate'])
@pytest.mark.parametrize('bad', [np.zeros(5), np.full(6, np.nan), np.full(6, np.inf)],
                         ids=['wrong length', 'NaN', 'inf'])
def test_bad_input_names_the_input(robot, name, bad):
    low = TensionController.from_config(robot, load_gains(CONFIG, 'low_level'))
    low.reset(0.0, CableSample(np.full(6, 100.0), np.zeros(6)))
    args = {key: np.zeros(6) for key in ('tau0', 'tau0_d', 'dtau0_d', 'motor_velocity', 'cable_rate')}
    args[name] = bad
    with pytest.raises(ValueError, match=f'^{name}:'):
        update(low, 0.0, DT, **args)


@pytest.mark.parametrize('name,value', [('t', np.nan), ('dt', np.inf), ('dt', -1.0)])
def test_bad_time_names_the_input(robot, name, value):
    low = TensionController.from_config(robot, load_gains(CONFIG, 'low_level'))
    low.reset(0.0, CableSample(np.full(6, 100.0), np.zeros(6)))
    times = {'t': 0.0, 'dt': DT, name: value}
    with pytest.raises(ValueError, match=f'^{name}:'):
        update(low, times['t'], times['dt'], *[np.zeros(6)] * 5)
    with pytest.raises(ValueError, match='^tau0:'):
        low.reset(0.0, CableSample(np.zeros(3), np.zeros(6)))


@pytest.mark.parametrize('key,value,field', [
    ('K_s', [1.0, 2.0], 'low_level.K_s'),
    ('form', 'printd', 'low_level.form'),
    ('Lambda_1', 1.0, 'low_level.Lambda_1'),
    ('active_damping', -5.0, 'low_level.active_damping'),
])
def test_config_errors_name_the_field(robot, key, value, field):
    gains = copy.deepcopy(load_gains(CONFIG, 'low_level'))
    gains[key] = value
    with pytest.raises(ConfigError, match=field.replace('.', r'\.')):
        registry.make('theorem3', robot, CONFIG, registry.LOW, section=gains)


def test_a_gap_integrates_at_most_two_samples(robot):
    """After a stall the first update sees dt = the gap: the integrators take 8 ms of it."""
    gains = {k: v for k, v in load_gains(CONFIG, 'low_level').items() if k != 'max_dt'}
    tau0 = np.full(robot.m, 150.0)
    outputs = {}
    for dt in (0.006, 0.008, 0.048):
        low = TensionController.from_config(robot, gains)        # the code's default clamp
        low.reset(0.0, CableSample(tau0, np.zeros(robot.m)))
        update(low, 0.0, DT, tau0, tau0, np.zeros(robot.m), np.zeros(robot.m), None)
        outputs[dt] = update(low, dt, dt, tau0, tau0 + 30.0, np.zeros(robot.m), np.zeros(robot.m), None)
    np.testing.assert_array_equal(outputs[0.048], outputs[0.008])
    assert np.all(outputs[0.006] < outputs[0.008])                # below the clamp dt counts
