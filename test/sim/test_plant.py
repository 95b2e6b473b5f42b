"""The simulated hardware (cdsm_core/sim/plant.py) against independent truths.

Independent means: energies from Pinocchio (kinetic_energy, potential_energy) and the
robot's own cable model (cable_lengths, structure_matrix), a reference integrator
written here from the model equations, and physical facts (a slack cable pulls
nothing, saturation, determinism) -- never the plant's own kernels.
"""
from pathlib import Path

import numpy as np
import pytest

from cdsm_core import load_robot
from cdsm_core.config import ConfigError, load_yaml
from cdsm_core.runtime.hardware_interface import Measurement
from cdsm_core.sim.plant import Plant
from cdsm_core.control.trajectory import load_path

ROOT = Path(__file__).resolve().parents[2]
ROBOT = ROOT / 'config' / 'robot.yaml'
PLANT = ROOT / 'config' / 'plant.yaml'
DT = 0.004


@pytest.fixture(scope='module')
def q_start():
    """The experiment's initial state q(0) = q_d(0) + 0.15 rad."""
    nominal = load_robot(ROBOT)
    return load_path(ROOT / 'config' / 'experiment.yaml', nominal).q0 + 0.15


def make_plant(seed=3, **truth):
    cfg = load_yaml(PLANT)
    cfg['plant']['truth'].update(truth)
    return Plant.from_config(str(ROBOT), cfg, seed=seed)


def conservative_plant():
    """Friction, damping and capstan friction off (capstan friction is dissipative)."""
    robot_cfg = load_yaml(ROBOT)
    robot_cfg['drive']['slider_damping'] = 0.0
    cfg = load_yaml(PLANT)
    truth = cfg['plant']['truth']
    truth.update(capstan_friction=0.0, viscous_friction=0.0, cable_damping=0.0)
    truth['coulomb_friction']['torque'] = 0.0
    return Plant.from_config(robot_cfg, cfg, seed=0)


def total_energy(plant, tau_m):
    """Arm kinetic + potential + rotor kinetic + cable elastic - work potential of constant tau_m."""
    robot, s = plant.true_robot, plant.state
    rest = robot.cable_lengths(np.zeros(robot.n))     # l0: each cable just taut at q = 0, theta = 0
    stretch = robot.cable_lengths(s.q) - rest + robot.drive.lead * s.motor_position
    return (robot.kinetic_energy(s.q, s.dq) + robot.potential_energy(s.q)
            + 0.5 * np.sum(robot.drive.rotor_inertia * s.motor_velocity ** 2)
            + 0.5 * np.sum(plant.stiffness * np.maximum(stretch, 0.0) ** 2)
            - float(np.dot(tau_m, s.motor_position)))


# ---------------------------------------------------------------------- the true robot
def test_cable_kernel_matches_robot_model():
    plant = make_plant()
    robot = plant.true_robot
    rng = np.random.default_rng(0)
    for _ in range(10):
        q = rng.uniform(-2.0, 2.0, robot.n)
        lengths, dl, J = plant.cable_terms(q)
        np.testing.assert_allclose(lengths, robot.cable_lengths(q), atol=1e-12)
        np.testing.assert_allclose(J, robot.structure_matrix(q), atol=1e-12)
        np.testing.assert_allclose(dl, -robot.structure_matrix(q, mu=0.0).T, atol=1e-12)
    # and dl/dq really is the derivative of l (central differences)
    q = rng.uniform(-1.0, 1.0, robot.n)
    eps = 1e-6
    fd = np.column_stack([(robot.cable_lengths(q + eps * e) - robot.cable_lengths(q - eps * e)) / (2 * eps)
                          for e in np.eye(robot.n)])
    np.testing.assert_allclose(plant.cable_terms(q)[1], fd, atol=1e-8)


def test_true_robot_is_perturbed_as_configured():
    nominal_cfg = load_yaml(ROBOT)
    nominal = load_robot(ROBOT)
    plant = make_plant()
    true = plant.true_robot
    assert true.cables.mu == 0.25 and nominal.cables.mu == 0.2
    np.testing.assert_allclose(true.viscous_friction, 0.6)
    # Table 2 inertia is the truth (the controllers' error is their 0.9 pi start).
    np.testing.assert_allclose(true.parameters()[:-1], nominal.parameters()[:-1], rtol=1e-14)
    offsets = true.cables.point_local - nominal.cables.point_local
    assert np.all(np.abs(offsets[:, [0, 2]]) <= 0.003) and np.all(offsets[:, 1] == 0.0)
    assert np.std(offsets[:, [0, 2]]) > 0.001          # really offset, ~uniform(+-3 mm)
    assert len(nominal_cfg['cables']['routing']) == true.m
    # the as-built geometry is pinned (attachment_offsets.seed) whatever the run seed
    np.testing.assert_array_equal(make_plant(seed=9).true_robot.cables.point_local,
                                  true.cables.point_local)


def test_modes_and_substep_margin(q_start):
    plant = make_plant()
    freqs = plant.natural_frequencies(q_start)
    k, reflected = plant.stiffness[0], plant.true_robot.drive.reflected_mass[0]
    slider = np.sqrt(k / reflected) / (2 * np.pi)                     # ~5.57 Hz
    assert np.sum(np.isclose(freqs, slider, rtol=1e-6)) >= 3
    assert 15.0 < freqs.max() < 40.0
    # RK4 is stable for omega h < 2.8; keep a wide margin at the stiffest mode.
    assert 2 * np.pi * freqs.max() * plant.config.substep < 0.1


# ---------------------------------------------------------------------- reset
def test_reset_is_static_balance(q_start):
    plant = make_plant()
    plant.reset(q_start)
    s = plant.state
    robot = plant.true_robot
    J = robot.structure_matrix(s.q)
    np.testing.assert_allclose(J @ s.tau0, robot.gravity(s.q), atol=1e-9)
    assert np.all(s.tau0 >= plant.config.min_pretension - 1e-9)
    assert np.all(s.tau0 >= 2 * robot.cables.tension_min - 1e-9)       # comfortably above tau_min
    assert np.all(s.tau0 <= robot.cables.tension_max)
    np.testing.assert_allclose(plant.holding_torque, robot.drive.lead * s.tau0)
    np.testing.assert_allclose(s.tau0, plant.stiffness * s.stretch, rtol=1e-9)
    for _ in range(250):                                                 # 1 s
        plant.step(plant.holding_torque, DT)
    end = plant.state
    assert np.max(np.abs(end.q - q_start)) < 1e-8
    assert np.max(np.abs(end.tau0 - s.tau0)) < 1e-5
    assert end.t == pytest.approx(1.0)


def test_reset_with_velocity_keeps_cable_stretch(q_start):
    plant = make_plant()
    dq0 = np.array([0.3, -0.2, 0.1])
    plant.reset(q_start, dq0)
    s = plant.state
    _, dl, _ = plant.cable_terms(q_start)
    np.testing.assert_allclose(dl @ dq0 + plant.lead * s.motor_velocity, 0.0, atol=1e-12)
    np.testing.assert_allclose(plant.measure().joint_velocity, dq0)


# ---------------------------------------------------------------------- physics
def test_energy_conserved_with_inputs_off(q_start):
    """tau_m = 0: the rotors spin out, cables slacken and retension, the arm falls and swings.

    The frozen-coefficient scheme is second order in the 4 ms interval; over 1 s the total
    energy stays within 1e-3 J while the arm's kinetic energy reaches > 5 J (stated
    tolerance 1e-3 J, measured ~1.4e-4 J)."""
    plant = conservative_plant()
    plant.reset(q_start)
    tau = np.zeros(plant.m)
    e0 = total_energy(plant, tau)
    drift, kinetic, slack = 0.0, 0.0, 0
    for _ in range(250):
        plant.step(tau, DT)
        s = plant.state
        drift = max(drift, abs(total_energy(plant, tau) - e0))
        kinetic = max(kinetic, plant.true_robot.kinetic_energy(s.q, s.dq))
        slack += int(np.sum(s.stretch <= 0.0))
    assert kinetic > 5.0 and slack > 100          # a demanding motion: falls and slack phases
    assert drift < 1e-3


def test_energy_conserved_with_constant_torques(q_start):
    """Constant motor torques are conservative (potential -tau_m . theta): cables stay taut.

    Tolerance 5e-5 J over 0.5 s (measured ~6e-6 J) with the arm swinging at up to ~1 rad/s."""
    plant = conservative_plant()
    plant.reset(q_start, np.array([0.2, -0.2, 0.2]))
    tau = plant.holding_torque
    e0 = total_energy(plant, tau)
    drift = 0.0
    for _ in range(125):
        plant.step(tau, DT)
        drift = max(drift, abs(total_energy(plant, tau) - e0))
    assert np.max(np.abs(plant.state.q - q_start)) > 0.05
    assert drift < 5e-5


def test_damping_dissipates(q_start):
    plant = make_plant(capstan_friction=0.0)
    plant.reset(q_start, np.array([0.2, -0.2, 0.2]))
    tau = plant.holding_torque
    e0 = total_energy(plant, tau)
    for _ in range(50):
        plant.step(tau, DT)
    assert total_energy(plant, tau) < e0 - 1e-3


def test_slack_cable_carries_no_tension(q_start):
    plant = make_plant()
    plant.reset(q_start)
    tau = plant.holding_torque.copy()
    tau[2] = -plant.torque_limit[2]                # unwind cable 3 hard
    slack_steps = 0
    for _ in range(60):
        plant.step(tau, DT)
        s = plant.state
        if s.stretch[2] < 0.0:
            slack_steps += 1
            assert s.tau0[2] == 0.0
            assert abs(plant.measure().cable_tension[2]) < 2.0   # the load cell reads noise only
    assert slack_steps > 10
    # and the slack cable adds no joint torque: over a tiny step from the slack state,
    # M q'' = J_mu (tau0 with tau0_3 = 0) - C q' - F q' - g
    robot = plant.true_robot
    q, dq = s.q.copy(), s.dq.copy()
    h = 1e-6
    plant.step(tau, h)
    ddq = (plant.state.dq - dq) / h
    tension = s.tau0.copy()
    assert tension[2] == 0.0
    np.testing.assert_allclose(ddq, robot.forward_dynamics(q, dq, robot.structure_matrix(q) @ tension),
                               rtol=1e-3, atol=1e-3)


def test_joint_torque_uses_true_capstan_matrix(q_start):
    """Over a tiny step, M q'' + C q' + F q' + g = J_mu(q) tau0 with the true mu (0.25) and F."""
    plant = make_plant()
    plant.reset(q_start)
    tau = plant.holding_torque.copy()
    tau[0] += 0.05
    for _ in range(10):                      # moving, tensions out of balance
        plant.step(tau, DT)
    s = plant.state
    robot = plant.true_robot
    h = 1e-6
    plant.step(tau, h)
    ddq = (plant.state.dq - s.dq) / h
    expected = robot.forward_dynamics(s.q, s.dq, robot.structure_matrix(s.q) @ s.tau0)
    np.testing.assert_allclose(ddq, expected, rtol=1e-3, atol=1e-4)
    nominal_mu = robot.forward_dynamics(s.q, s.dq, robot.structure_matrix(s.q, mu=0.2) @ s.tau0)
    assert np.max(np.abs(nominal_mu - expected)) > 100 * np.max(np.abs(ddq - expected))


def test_torque_limit_enforced(q_start):
    a, b = make_plant(), make_plant()
    a.reset(q_start)
    b.reset(q_start)
    limit = a.torque_limit
    command = np.array([10.0, -10.0, 2.0, -5.0, 0.1, 1.27])
    a.step(command, DT)
    b.step(np.clip(command, -limit, limit), DT)
    np.testing.assert_array_equal(a.state.q, b.state.q)
    np.testing.assert_array_equal(a.state.motor_velocity, b.state.motor_velocity)
    np.testing.assert_allclose(a.measure().motor_torque, [1.27, -1.27, 1.27, -1.27, 0.1, 1.27])
    assert np.all(np.abs(a.state.motor_torque) <= limit)


# ---------------------------------------------------------------------- cheap vs fine integration
def reference_run(plant, x0, torque_law, duration, h=1e-4, structure=None):
    """RK4 at 0.1 ms re-evaluating everything (ABA, l(q), J(q)) from the robot model at every
    stage; ``structure(q, q')`` replaces the robot's J(q) (the sliding capstan's J_mu(q, q'))."""
    robot = plant.true_robot
    if structure is None:
        def structure(q, dq):
            return robot.structure_matrix(q)
    n, m = robot.n, robot.m
    drive = robot.drive
    rest = robot.cable_lengths(np.zeros(n))
    k, c, lead = plant.stiffness, plant.cable_damping, drive.lead

    def tensions(x):
        q, dq, th, dth = x[:n], x[n:2 * n], x[2 * n:2 * n + m], x[2 * n + m:]
        stretch = robot.cable_lengths(q) - rest + lead * th
        rate = -robot.structure_matrix(q, mu=0.0).T @ dq + lead * dth
        return np.where(stretch > 0.0, np.maximum(0.0, k * stretch + c * rate), 0.0)

    def rhs(x, tau):
        q, dq, dth = x[:n], x[n:2 * n], x[2 * n + m:]
        T = tensions(x)
        ddq = robot.forward_dynamics(q, dq, structure(q, dq) @ T)
        ddth = (tau - lead * T - lead ** 2 * drive.slider_damping * dth) / drive.rotor_inertia
        return np.concatenate([dq, ddq, dth, ddth])

    x = x0.copy()
    out = []
    sub = int(round(DT / h))
    for step in range(int(round(duration / DT))):
        # the law's torque, or [(time into the cycle [s], torque), ...] from 0: changes inside
        law = torque_law(step * DT, x)
        pieces = law if isinstance(law, list) else [(0.0, law)]
        for i in range(sub):
            tau = [t for at, t in pieces if at <= i * h + 1e-12][-1]
            tau = np.clip(tau, -drive.torque_limit, drive.torque_limit)
            k1 = rhs(x, tau)
            k2 = rhs(x + 0.5 * h * k1, tau)
            k3 = rhs(x + 0.5 * h * k2, tau)
            k4 = rhs(x + h * k3, tau)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(np.concatenate([x, tensions(x)]))
    return np.array(out)


def motor_servo(plant, q_start):
    """Reset the plant at q_start; (x0, servo(t, x)): motor-angle servo torques that swing the
    arm about q_start (0.15 rad/s sines per joint)."""
    plant.reset(q_start)
    n, m = plant.n, plant.m
    s = plant.state
    x0 = np.concatenate([s.q, s.dq, s.motor_position, s.motor_velocity])
    lead = plant.lead
    dl0 = plant.true_robot.structure_matrix(q_start, mu=0.0).T * -1.0
    kp, kd = 2e4 * lead ** 2, 1266.0 * lead ** 2          # 2e4 N/m, ~0.7 of critical at the slider
    theta0 = s.motor_position.copy()
    hold = plant.holding_torque.copy()

    def servo(t, x):
        dq_ref = 0.15 * np.sin(2 * np.pi * np.array([0.7, 0.9, 1.1]) * t)
        theta_ref = theta0 - dl0 @ dq_ref / lead
        return hold + kp * (theta_ref - x[2 * n:2 * n + m]) - kd * x[2 * n + m:]

    return x0, servo


def servoed_run(plant, servo, steps: int = 250) -> np.ndarray:
    """The 4 ms plant under ``servo(t, x)`` from its current state: rows (q, q', theta_m,
    theta_m', tau0) after each step, as reference_run's."""
    rows = []
    for step in range(steps):
        s = plant.state
        plant.step(servo(step * DT, np.concatenate([s.q, s.dq, s.motor_position, s.motor_velocity])), DT)
        s = plant.state
        rows.append(np.concatenate([s.q, s.dq, s.motor_position, s.motor_velocity, s.tau0]))
    return np.array(rows)


def test_cheap_integrator_matches_fine_reference(q_start):
    """1 s of motion under a motor-position servo moving the arm (up to ~1.4 rad/s, with
    brief slack phases): the 4 ms frozen-coefficient plant vs RK4 at 0.1 ms re-evaluating
    everything.  Tolerances: q 5e-5 rad, q' 1e-3 rad/s, tau0 0.2 N (measured ~1e-5 rad,
    ~1.5e-4 rad/s, ~0.03 N)."""
    plant = make_plant()
    x0, servo = motor_servo(plant, q_start)
    n, m = plant.n, plant.m
    ref = reference_run(plant, x0, servo, 1.0)
    cheap = servoed_run(plant, servo)
    assert np.max(np.abs(ref[:, :n] - q_start)) > 0.1                # the arm really moves
    assert np.max(np.abs(cheap[:, :n] - ref[:, :n])) < 5e-5
    assert np.max(np.abs(cheap[:, n:2 * n] - ref[:, n:2 * n])) < 1e-3
    assert np.max(np.abs(cheap[:, -m:] - ref[:, -m:])) < 0.2


def test_sliding_capstan_integration_matches_fine_reference(q_start):
    """The capstan friction that follows the sliding direction (the campaign's plants), as
    the 4 ms plant integrates it (configuration terms frozen per interval, J_mu(q, q')
    formed twice per substep: plant.py _integrate), against RK4 at 0.1 ms re-evaluating
    everything with J_mu(q, q') at every stage: 1 s of servoed motion whose sines reverse
    every cable's sliding through the stiction band.  Tolerances as the fixed model's test
    (measured 4.6e-6 rad, 1e-4 rad/s, 0.017 N; J_mu at every stage: 5.5e-7 rad; the fixed
    (A4) model is 0.15 rad off the same reference)."""
    plant = make_plant(capstan_direction='sliding')
    x0, servo = motor_servo(plant, q_start)
    n, m = plant.n, plant.m
    ref = reference_run(plant, x0, servo, 1.0, structure=plant.structure_matrix)
    fixed = reference_run(plant, x0, servo, 1.0)
    cheap = servoed_run(plant, servo)
    error = np.max(np.abs(cheap[:, :n] - ref[:, :n]))
    print(f'sliding: q {error:.2e} rad, dq {np.max(np.abs(cheap[:, n:2 * n] - ref[:, n:2 * n])):.2e} rad/s, '
          f'tau0 {np.max(np.abs(cheap[:, -m:] - ref[:, -m:])):.2e} N; the fixed model differs by '
          f'{np.max(np.abs(fixed[:, :n] - ref[:, :n])):.2e} rad')
    assert error < 5e-5
    assert np.max(np.abs(cheap[:, n:2 * n] - ref[:, n:2 * n])) < 1e-3
    assert np.max(np.abs(cheap[:, -m:] - ref[:, -m:])) < 0.2
    assert np.max(np.abs(fixed[:, :n] - ref[:, :n])) > 20 * error       # the friction model matters here


def test_torque_changes_inside_a_step_match_the_fine_reference(q_start):
    """A command reaching the drives part-way through the cycle (Plant.step's ``then``, the
    modelled loop's delay) acts from that instant: against the fine reference switching at
    the same instant, as close as whole-cycle steps are; applied from the cycle's start
    instead, the run is much further off."""
    plant = make_plant()
    x0, servo = motor_servo(plant, q_start)
    n, m = plant.n, plant.m
    hold = plant.holding_torque.copy()
    arrivals = (1.3e-3, 2.9e-3)              # two commands a cycle, both on the 0.1 ms grid

    def schedule(t, x):                      # the cycle's command, then two late corrections
        tau = servo(t, x)
        return [(0.0, tau), (arrivals[0], 1.02 * tau), (arrivals[1], 0.99 * tau)]

    ref = reference_run(plant, x0, schedule, 0.6)
    runs = {}
    for label in ('inside', 'at the start'):
        plant.reset(q_start)
        rows = []
        for step in range(150):
            s = plant.state
            pieces = schedule(step * DT, np.concatenate([s.q, s.dq, s.motor_position, s.motor_velocity]))
            if label == 'inside':
                plant.step(pieces[0][1], DT, then=pieces[1:])
            else:
                plant.step(pieces[-1][1], DT)
            s = plant.state
            rows.append(np.concatenate([s.q, s.dq, s.motor_position, s.motor_velocity, s.tau0]))
        runs[label] = np.array(rows)
    inside, start = runs['inside'], runs['at the start']
    error = np.max(np.abs(inside[:, :n] - ref[:, :n]))
    assert error < 5e-5                     # measured 3.2e-6 rad
    assert np.max(np.abs(inside[:, -m:] - ref[:, -m:])) < 0.2
    assert np.max(np.abs(start[:, :n] - ref[:, :n])) > 100 * error    # measured 3.2e-3 rad
    with pytest.raises(ValueError, match='then'):
        plant.step(hold, DT, then=[(2e-3, hold), (1e-3, hold)])      # not in increasing time
    with pytest.raises(ValueError, match='then'):
        plant.step(hold, DT, then=[(DT, hold)])                     # not inside the step
    with pytest.raises(ValueError, match='tau_m'):
        plant.step(hold, DT, then=[(1e-3, [np.nan] * m)])


# ---------------------------------------------------------------------- sensors
def test_sensor_resolution_and_noise(q_start):
    plant = make_plant()
    plant.reset(q_start)
    cfg = plant.config
    samples = []
    for _ in range(400):
        plant.step(plant.holding_torque, DT)
        samples.append(plant.measure())
    meas = samples[-1]
    assert isinstance(meas, Measurement) and meas.stamp_ns == round(400 * DT * 1e9)
    joint_res = 2 * np.pi / cfg.joint_counts
    np.testing.assert_allclose(meas.joint_position / joint_res, np.rint(meas.joint_position / joint_res), atol=1e-6)
    np.testing.assert_allclose(meas.cable_tension / 0.1, np.rint(meas.cable_tension / 0.1), atol=1e-6)
    tau_true = plant.state.tau0
    errors = np.array([s.cable_tension for s in samples]) - tau_true
    assert 0.25 < errors.std() < 0.35 and abs(errors.mean()) < 0.05
    q_err = np.array([s.joint_position for s in samples]) - plant.state.q
    assert np.max(np.abs(q_err)) < 3 * joint_res
    # joint velocity: encoder differences over the 4 ms sample period
    np.testing.assert_allclose(samples[-1].joint_velocity, (samples[-1].joint_position - samples[-2].joint_position) / DT)
    assert np.all(np.abs(meas.motor_velocity) < 1e-2)          # at rest: quantisation only
    np.testing.assert_array_equal(meas.motor_torque, plant.holding_torque)


def test_motor_velocity_tracks_true_velocity(q_start):
    plant = make_plant()
    plant.reset(q_start)
    tau = plant.holding_torque + 0.05
    for _ in range(20):
        plant.step(tau, DT)
    meas, s = plant.measure(), plant.state
    # a 1 ms difference lags the true velocity by ~0.5 ms of acceleration
    accel = (tau - plant.lead * s.tau0) / plant.rotor_inertia
    assert np.all(np.abs(meas.motor_velocity - s.motor_velocity) < 1e-3 * np.abs(accel) + 0.02)


def test_same_seed_same_run_different_seed_differs(q_start):
    def run(seed, warm_up=0):
        plant = make_plant(seed=seed)
        plant.reset(q_start)
        for _ in range(warm_up):                    # what ran before a reset does not matter
            plant.step(plant.holding_torque, DT)
        if warm_up:
            plant.reset(q_start)
        rng = np.random.default_rng(42)
        out = []
        for _ in range(50):
            plant.step(plant.holding_torque + 0.02 * rng.standard_normal(plant.m), DT)
            m = plant.measure()
            out.append(np.concatenate([m.joint_position, m.joint_velocity, m.cable_tension, m.motor_position, m.motor_velocity]))
        return np.array(out), plant.state.q
    a, qa = run(5)
    b, qb = run(5, warm_up=3)
    c, qc = run(6)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    np.testing.assert_array_equal(qa, qc)           # noise never touches the truth
    # with attachment_offsets.seed: null the run seed also draws the as-built geometry
    free = {'attachment_offsets': {'range': 0.003, 'seed': None}}
    g1 = make_plant(seed=1, **free).true_robot.cables.point_local
    g2 = make_plant(seed=2, **free).true_robot.cables.point_local
    assert not np.array_equal(g1, g2)


# ---------------------------------------------------------------------- validation
def test_bad_input_raises_value_error(q_start):
    plant = make_plant()
    with pytest.raises(RuntimeError):
        plant.step(np.zeros(plant.m), DT)
    plant.reset(q_start)
    for bad in (np.zeros(plant.m - 1), np.zeros((plant.m, 1)), [np.nan] + [0.0] * 5,
                [np.inf] + [0.0] * 5):
        with pytest.raises(ValueError, match='tau_m'):
            plant.step(bad, DT)
    for bad_dt in (0.0, -DT, np.nan, np.inf):
        with pytest.raises(ValueError, match='dt'):
            plant.step(np.zeros(plant.m), bad_dt)
    with pytest.raises(ValueError, match='q0'):
        plant.reset(np.zeros(2))
    with pytest.raises(ValueError, match='dq0'):
        plant.reset(q_start, [np.nan, 0.0, 0.0])
    command = np.full(plant.m, 5.0)
    plant.step(command, DT)
    np.testing.assert_array_equal(command, 5.0)     # the caller's array is not clipped in place


def test_bad_config_raises_config_error():
    cfg = load_yaml(PLANT)
    cfg['plant']['integration']['substep'] = -1.0
    with pytest.raises(ConfigError, match='integration.substep'):
        Plant.from_config(str(ROBOT), cfg, seed=0)
    cfg = load_yaml(PLANT)
    cfg['plant']['truth']['viscous_friction'] = [0.6, 0.6]
    with pytest.raises(ConfigError, match='viscous_friction'):
        Plant.from_config(str(ROBOT), cfg, seed=0)


def test_long_step_is_split(q_start):
    """A stalled caller's 40 ms step equals ten 4 ms steps of the same torque."""
    a, b = make_plant(), make_plant()
    a.reset(q_start, np.array([0.2, -0.1, 0.1]))
    b.reset(q_start, np.array([0.2, -0.1, 0.1]))
    a.step(a.holding_torque, 10 * DT)
    for _ in range(10):
        b.step(b.holding_torque, DT)
    np.testing.assert_allclose(a.state.q, b.state.q, atol=1e-12)


# ---------------------------------------------------------------------- sliding capstan friction
def sliding_plant(**truth):
    """Conservative but for the capstan friction, which follows the sliding direction."""
    robot_cfg = load_yaml(ROBOT)
    robot_cfg['drive']['slider_damping'] = 0.0
    cfg = load_yaml(PLANT)
    t = cfg['plant']['truth']
    t.update(viscous_friction=0.0, cable_damping=0.0, capstan_direction='sliding', **truth)
    t['coulomb_friction']['torque'] = 0.0
    return Plant.from_config(robot_cfg, cfg, seed=0)


def test_sliding_capstan_friction_only_dissipates(q_start):
    """With every other loss off, the sliding model's bends never add energy (the fixed
    (A4) factor does: paying out through a bend whose tension still falls away from the
    drive is a source, ~+3.7 J over the same second).  Tolerance: 1e-5 J per 4 ms step
    of integration error (measured ~-1.5e-7: the energy falls at every step)."""
    plant = sliding_plant()
    plant.reset(q_start, np.array([0.2, -0.2, 0.2]))
    tau = plant.holding_torque
    energies = [total_energy(plant, tau)]
    moved = 0.0
    for _ in range(250):
        plant.step(tau, DT)
        energies.append(total_energy(plant, tau))
        moved = max(moved, float(np.max(np.abs(plant.state.dq))))
    rise = np.diff(energies)
    assert np.max(rise) < 1e-5
    assert energies[0] - energies[-1] > 1e-2              # and it does dissipate
    assert moved > 0.1                                    # while the arm swings


def test_sliding_capstan_matches_segment_by_segment_model(q_start):
    """Plant.structure_matrix(q, q') against the robot's own cable geometry: segment length
    rates by central differences, the sliding speed at each bend from the segments beyond
    it, tension ratio exp(-mu tanh(v/v_s) phi) per bend, J = -sum_s factor_s (dl_s/dq)^T."""
    plant = sliding_plant()
    robot, cables = plant.true_robot, plant.true_robot.cables
    mu, v_s = plant.capstan_friction, plant.config.stiction_speed
    q = q_start + np.array([0.05, -0.1, 0.2])
    h = 1e-6
    rate_per_joint = np.array([(robot.cable_geometry(q + h * e).segment_lengths
                                - robot.cable_geometry(q - h * e).segment_lengths) / (2 * h)
                               for e in np.eye(robot.n)]).T            # (S, n)
    phi = robot.cable_geometry(q).contact_angles[cables.segment_a]     # bend at each segment's start
    for dq in (np.array([0.3, -0.2, 0.5]), np.array([-0.3, 0.2, -0.5]), np.array([0.004, 0.0, -0.002])):
        rates = rate_per_joint @ dq
        expected = np.zeros((robot.n, robot.m))
        for c in range(robot.m):
            segs = np.flatnonzero(cables.segment_cable == c)
            exponent = 0.0
            for s in segs:
                v = -rates[segs[segs >= s]].sum()
                exponent += np.tanh(v / v_s) * phi[s] if cables.segment_has_bend[s] else 0.0
                expected[:, c] -= np.exp(-mu * exponent) * rate_per_joint[s]
        np.testing.assert_allclose(plant.structure_matrix(q, dq), expected, atol=1e-6)
    # winding in fast on every bend it is (A4); the two directions differ
    fixed = robot.structure_matrix(q)
    J_pos, J_neg = plant.structure_matrix(q, np.array([0.3, -0.2, 0.5])), plant.structure_matrix(q, -np.array([0.3, -0.2, 0.5]))
    assert np.max(np.abs(J_pos - J_neg)) > 1e-3
    assert np.max(np.abs(J_pos - fixed)) > 1e-3 or np.max(np.abs(J_neg - fixed)) > 1e-3


# ---------------------------------------------------------------------- calibration errors
def calibrated_plant(sensors=None, seed=3, robot=None, **truth):
    """The default plant with exact sensors (no noise, a fine resolution) unless ``sensors``
    sets something, and ``truth`` on top."""
    cfg = load_yaml(PLANT)
    cfg['plant']['truth'].update(truth)
    s = cfg['plant']['sensors']
    s['joint_encoder'].update(noise_counts=0.0, counts_per_rev=2.0 ** 40)
    s['motor_encoder'].update(noise_counts=0.0, counts_per_rev=2.0 ** 40)
    s['load_cell'].update(noise=0.0, resolution=0.0)
    for name, values in (sensors or {}).items():
        s[name].update(values)
    return Plant.from_config(robot if robot is not None else str(ROBOT), cfg, seed=seed)


def test_encoder_zero_offsets_and_load_cell_bias_and_scale_are_what_the_sensors_add(q_start):
    offset, bias, scale = [0.01, -0.02, 0.005], [2.0, -1.0, 0.5, 0.0, -3.0, 1.5], [1.0, 0.98, 1.02, 1.0, 0.99, 1.01]
    plant = calibrated_plant({'joint_encoder': {'zero_offset': offset},
                              'load_cell': {'bias': bias, 'scale': scale}})
    plant.reset(q_start)
    for _ in range(5):
        plant.step(plant.holding_torque, DT)
        m, x = plant.measure(), plant.state
        np.testing.assert_allclose(m.joint_position, x.q + offset, atol=1e-11)
        np.testing.assert_allclose(m.cable_tension, np.array(scale) * x.tau0 + bias, atol=1e-9)
    exact = calibrated_plant()              # the same plant without them: the motion is the same
    exact.reset(q_start)
    for _ in range(5):
        exact.step(exact.holding_torque, DT)
    np.testing.assert_array_equal(exact.state.q, plant.state.q)


def test_a_torque_constant_error_is_a_scaled_command_and_the_drives_report_the_command(q_start):
    """Drives delivering c tau_m move the arm as exact drives commanded c tau_m (bit for bit),
    and report tau_m; the holding torque is what holds the reset's tensions through them."""
    c = np.array([0.95, 1.0, 0.97, 0.94, 1.0, 0.99])
    weak, exact = calibrated_plant(torque_constant=c.tolist()), calibrated_plant()
    weak.reset(q_start)
    exact.reset(q_start)
    np.testing.assert_allclose(weak.holding_torque * c, exact.holding_torque, rtol=1e-12)
    rng = np.random.default_rng(0)
    for _ in range(20):
        tau = weak.holding_torque * (1.0 + 0.05 * rng.standard_normal(6))
        weak.step(tau, DT)
        exact.step(c * tau, DT)
        np.testing.assert_array_equal(weak.state.q, exact.state.q)
        np.testing.assert_array_equal(weak.measure().motor_torque, tau)


def test_a_true_screw_lead_is_the_robot_with_that_lead(q_start):
    """plant.truth.screw_lead D' is the plant of a robot config whose drive lead is D'."""
    lead = [0.64e-3, 0.63e-3, 0.6366e-3, 0.635e-3, 0.64e-3, 0.632e-3]
    robot = load_yaml(ROBOT)
    robot['drive']['lead'] = lead
    truth, built = calibrated_plant(screw_lead=lead), calibrated_plant(robot=robot)
    for plant in (truth, built):
        plant.reset(q_start)
        for k in range(20):
            plant.step(plant.holding_torque * (1.0 + 0.01 * np.sin(k)), DT)
    np.testing.assert_array_equal(truth.state.q, built.state.q)
    np.testing.assert_array_equal(truth.state.tau0, built.state.tau0)
