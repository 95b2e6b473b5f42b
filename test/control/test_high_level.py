"""High-level laws: Lyapunov decrease (27), projection bounds, sign of (21), input checks, config."""
import copy

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cdsm_core import ConfigError, load_robot
from cdsm_core.control import registry
from cdsm_core.control.adaptive import SmoothBoxProjection, Theorem1Controller
from cdsm_core.control.interface import HighLevelOutput, JointReference, JointSample
from cdsm_core.control.tension_distribution import TensionStatus
from cdsm_core.control.trajectory import load_path
from rigid_model import rk4_step

CONFIG = 'config/controllers.yaml'
LAWS = ('theorem1', 'theorem2', 'pid')


@pytest.fixture(scope='module')
def robot():
    return load_robot('config/robot.yaml')


@pytest.fixture(scope='module')
def traj(robot):
    return load_path('config/experiment.yaml', robot)


def load_gains(path, law):
    return registry.load_section(path, law)


def make_high_level(law, robot, gains):
    return registry.make(law, robot, CONFIG, registry.HIGH, section=gains)


def build(law, robot, **overrides):
    gains = copy.deepcopy(load_gains(CONFIG, law))
    gains.update(overrides)
    return make_high_level(law, robot, gains)


def step(ctrl, t, dt, q, dq, q_d, dq_d, ddq_d):
    """One update through the interface's typed inputs."""
    return ctrl.update(t, dt, JointSample(q, dq), JointReference(q_d, dq_d, ddq_d))


def begin(ctrl, t0, q, dq):
    ctrl.reset(t0, JointSample(q, dq))


# ---------------------------------------------------------------------- Lyapunov (27)
def test_theorem1_lyapunov_function_does_not_increase(robot, traj):
    """pi_hat(0) = pi, mu applied straight to the rigid model (eta = 0): V of (27) is non-increasing.

    V is computed here from the model and the configured gains, not from the controller."""
    gains = load_gains(CONFIG, 'theorem1')
    ctrl = build('theorem1', robot, pi_hat0_factor=1.0)
    Lambda = np.asarray(gains['Lambda'], float)
    K_D = np.asarray(gains['K_D'], float)
    K_pi = np.asarray(gains['K_pi'], float)
    pi = robot.parameters()

    def V(t, q, dq, pi_hat):
        q_d, dq_d, _ = traj.sample(t)
        q_tilde = q_d - q
        sigma = dq_d - dq + Lambda * q_tilde
        pi_tilde = pi_hat - pi
        return (0.5 * sigma @ robot.mass_matrix(q) @ sigma + q_tilde @ (Lambda * K_D * q_tilde)
                + 0.5 * pi_tilde @ (K_pi * pi_tilde))

    h = 2.5e-4
    q = traj.sample(0.0)[0] + 0.15          # q(0) = q_d(0) + 0.15 rad (section 6.2.2)
    dq = np.zeros(robot.n)
    begin(ctrl, 0.0, q, dq)
    values = []
    for k in range(int(1.5 / h)):
        t = k * h
        out = step(ctrl, t, h, q, dq, *traj.sample(t))
        values.append(V(t, q, dq, ctrl.pi_hat))   # the estimate this cycle's mu used
        q, dq = rk4_step(robot, q, dq, out.mu, h)
    values = np.array(values)
    increases = np.diff(values)
    assert values[0] > 0.05
    assert increases.max() <= 1e-6 * values[0], (increases.max(), int(np.argmax(increases)))
    assert values[-1] < 0.05 * values[0]


def test_theorem1_robust_term_is_equation_52(robot):
    ctrl = build('theorem1', robot)
    rho, eps1 = ctrl.rho, ctrl.epsilon1
    outside = np.array([3.0, -4.0, 0.0]) * eps1           # ||sigma|| = 5 eps1
    np.testing.assert_allclose(ctrl.robust_term(outside), rho * outside / (5 * eps1))
    inside = np.array([0.1, 0.2, -0.1]) * eps1
    np.testing.assert_allclose(ctrl.robust_term(inside), rho / eps1 * inside)
    np.testing.assert_allclose(ctrl.robust_term(np.zeros(3)), 0.0)


# ---------------------------------------------------------------------- projection
box_values = st.floats(-1e6, 1e6, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(theta=st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3),
       update=st.lists(box_values, min_size=3, max_size=3),
       dt=st.floats(0.0, 10.0))
def test_projection_keeps_estimate_in_box(theta, update, dt):
    proj = SmoothBoxProjection([-1.0, 0.0, 2.0], [1.0, 0.5, 10.0], [0.2, 0.1, 1.0])
    theta = np.clip(theta, proj.lower, proj.upper)
    stepped = proj.step(theta, np.array(update), dt)
    assert np.all(stepped >= proj.lower) and np.all(stepped <= proj.upper)


@settings(max_examples=300, deadline=None)
@given(theta=st.lists(st.floats(-1.0, 1.0), min_size=2, max_size=2),
       update=st.lists(box_values, min_size=2, max_size=2),
       star=st.lists(st.floats(-0.8, 0.8), min_size=2, max_size=2))
def test_projection_never_increases_the_lyapunov_term(theta, update, star):
    """(theta - theta*)^T (Proj(u) - u) <= 0 for theta* at least one layer inside the box."""
    proj = SmoothBoxProjection([-1.0, -1.0], [1.0, 1.0], [0.2, 0.2])
    theta, update, star = np.array(theta), np.array(update), np.array(star)
    assert (theta - star) @ (proj(theta, update) - update) <= 1e-9 * (1 + np.abs(update).sum())


def test_projection_is_identity_inside_and_continuous():
    proj = SmoothBoxProjection([-1.0], [1.0], [0.2])
    np.testing.assert_allclose(proj(np.array([0.5]), np.array([3.0])), [3.0])
    np.testing.assert_allclose(proj(np.array([1.0]), np.array([3.0])), [0.0])     # on the face
    np.testing.assert_allclose(proj(np.array([1.0]), np.array([-3.0])), [-3.0])   # inward passes
    values = [proj(np.array([x]), np.array([1.0]))[0] for x in np.linspace(0.7, 1.0, 301)]
    assert np.max(np.abs(np.diff(values))) < 0.02


def test_theorem2_estimates_stay_in_bounds_under_adversarial_input(robot):
    ctrl = build('theorem2', robot)
    begin(ctrl, 0.0, np.zeros(3), np.zeros(3))
    rng = np.random.default_rng(3)
    lower, upper = ctrl.projection.lower, ctrl.projection.upper
    for _ in range(300):
        q = rng.uniform(-3, 3, 3)
        dq = rng.normal(scale=50.0, size=3)
        step(ctrl, 0.0, rng.choice([0.004, 0.05, 1.0]), q, dq, rng.uniform(-3, 3, 3),
                    rng.normal(scale=50.0, size=3), rng.normal(scale=500.0, size=3))
        assert np.all(ctrl.pi_hat >= lower) and np.all(ctrl.pi_hat <= upper)
        assert ctrl.zeta_projection.lower[0] <= ctrl.zeta_hat <= ctrl.zeta_projection.upper[0]


def test_theorem2_leakage_has_the_sign_the_proof_needs(robot, traj):
    """sigma_q = 0: (21) reduces to pi_hat' = -beta0 K_pi^-1 pi_hat (sigma-modification;
    the earlier form, ``leakage_toward: zero``)."""
    ctrl = build('theorem2', robot, projection={'enabled': False}, leakage_toward='zero')
    q_d, dq_d, ddq_d = traj.sample(1.0)
    begin(ctrl, 0.0, q_d, dq_d)
    before = ctrl.pi_hat.copy()
    dt = 0.004
    step(ctrl, 1.0, dt, q_d, dq_d, q_d, dq_d, ddq_d)
    expected = before - dt * ctrl.beta0 / ctrl.K_pi * before
    np.testing.assert_allclose(ctrl.pi_hat, expected, rtol=1e-12)
    assert np.all(np.abs(ctrl.pi_hat) <= np.abs(before))
    # zeta_hat' = -beta zeta_hat / lambda when sigma_q = 0
    assert ctrl.zeta_hat == pytest.approx(ctrl.zeta_hat0 * (1 - dt * ctrl.beta / ctrl.lambda_))


def test_theorem2_robust_term_is_equation_20(robot):
    ctrl = build('theorem2', robot)
    sigma = np.array([0.3, -0.1, 0.2])
    z, e2 = ctrl.zeta_hat, ctrl.epsilon2
    np.testing.assert_allclose(ctrl.robust_term(sigma),
                               z ** 2 * sigma / (np.linalg.norm(sigma) * z + e2))


# ---------------------------------------------------------------------- PID
def test_pid_integral_is_clamped_and_frozen_when_infeasible(robot, traj):
    # fast windup and limits well inside the cables' torque headroom, for a short test
    ctrl = build('pid', robot, K_I=[1000.0, 1000.0, 1000.0], integral_limit=[5.0, 3.0, 2.0])
    q_d, dq_d, ddq_d = traj.sample(0.0)
    begin(ctrl, 0.0, q_d, dq_d)
    q = q_d - 0.02                                      # persistent error
    for k in range(1000):
        step(ctrl, k * 0.004, 0.004, q, dq_d, q_d, dq_d, ddq_d)
    assert np.all(np.abs(ctrl.state().integral_term) <= ctrl.integral_limit + 1e-12)
    assert np.allclose(np.abs(ctrl.state().integral_term), ctrl.integral_limit)
    # an infeasible demand: huge error -> the integrator must not move on the next cycle
    begin(ctrl, 0.0, q_d, dq_d)
    far = q_d + np.array([0.0, 0.0, 50.0])
    step(ctrl, 0.0, 0.004, far, dq_d, q_d, dq_d, ddq_d)
    assert ctrl.state().status == TensionStatus.INFEASIBLE
    frozen = ctrl.integral.copy()
    step(ctrl, 0.004, 0.004, far, dq_d, q_d, dq_d, ddq_d)
    np.testing.assert_array_equal(ctrl.integral, frozen)


def test_pid_is_plain_pid(robot):
    ctrl = build('pid', robot, K_I=[0.0, 0.0, 0.0])
    begin(ctrl, 0.0, np.zeros(3), np.zeros(3))
    q = np.array([0.1, -0.2, 0.3])
    dq = np.array([0.5, 0.0, -0.5])
    out = step(ctrl, 0.0, 0.004, q, dq, np.zeros(3), np.zeros(3), np.ones(3))   # ddq_d unused
    np.testing.assert_allclose(out.mu, ctrl.K_P * (-q) + ctrl.K_D * (-dq))


# ---------------------------------------------------------------------- outputs, inputs, config
@pytest.mark.parametrize('law', LAWS)
def test_output_is_distributed_and_complete(robot, traj, law):
    ctrl = build(law, robot)
    q_d, dq_d, ddq_d = traj.sample(0.0)
    begin(ctrl, 0.0, q_d, dq_d)
    out = step(ctrl, 0.0, 0.004, q_d, dq_d, q_d, dq_d, ddq_d)
    assert isinstance(out, HighLevelOutput) and out.status == TensionStatus.OK
    np.testing.assert_allclose(robot.structure_matrix(q_d) @ out.tau0_d, out.mu, atol=1e-8)
    assert out.dtau0_d.shape == (robot.m,) and np.all(out.dtau0_d == 0.0)   # first sample
    q2, dq2, ddq2 = traj.sample(0.004)
    out2 = step(ctrl, 0.004, 0.004, q2, dq2, q2, dq2, ddq2)
    assert np.any(out2.dtau0_d != 0.0)
    state = ctrl.state()
    np.testing.assert_array_equal(state.mu, out2.mu)
    assert state.status == int(out2.status)
    for key in ('mu', 'status', 'sigma_q', 'q_tilde'):
        assert key in state.keys()
    if law != 'pid':
        assert 'pi_hat' in state.keys() and 'omega' in state.keys()


BAD_VALUES = {'wrong length': lambda n: np.zeros(n + 1), 'NaN': lambda n: np.full(n, np.nan),
              'inf': lambda n: np.full(n, np.inf)}


@pytest.mark.parametrize('law', LAWS)
@pytest.mark.parametrize('name', ['q', 'dq', 'q_d', 'dq_d', 'ddq_d'])
@pytest.mark.parametrize('kind', list(BAD_VALUES))
def test_bad_input_names_the_input(robot, law, name, kind):
    ctrl = build(law, robot)
    begin(ctrl, 0.0, np.zeros(3), np.zeros(3))
    args = {key: np.zeros(3) for key in ('q', 'dq', 'q_d', 'dq_d', 'ddq_d')}
    args[name] = BAD_VALUES[kind](3)
    with pytest.raises(ValueError, match=f'^{name}:'):
        ctrl.update(0.0, 0.004, JointSample(args['q'], args['dq']),
                    JointReference(args['q_d'], args['dq_d'], args['ddq_d']))


@pytest.mark.parametrize('law', LAWS)
@pytest.mark.parametrize('name,value', [('t', np.nan), ('dt', np.inf), ('dt', -0.004)])
def test_bad_time_names_the_input(robot, law, name, value):
    ctrl = build(law, robot)
    begin(ctrl, 0.0, np.zeros(3), np.zeros(3))
    times = {'t': 0.0, 'dt': 0.004, name: value}
    with pytest.raises(ValueError, match=f'^{name}:'):
        step(ctrl, times['t'], times['dt'], *[np.zeros(3)] * 5)


def test_reset_checks_inputs(robot):
    ctrl = build('theorem1', robot)
    with pytest.raises(ValueError, match='^q:'):
        begin(ctrl, 0.0, np.zeros(2), np.zeros(3))
    with pytest.raises(RuntimeError):
        step(build('theorem2', robot), 0.0, 0.004, *[np.zeros(3)] * 5)


@pytest.mark.parametrize('law,key,value,field', [
    ('theorem1', 'K_D', [1.0, 2.0], 'theorem1.K_D'),
    ('theorem1', 'rho', 'big', 'theorem1.rho'),
    ('theorem1', 'Lamda', 5.0, 'theorem1.Lamda'),
    ('theorem2', 'zeta_hat0', 50.0, 'theorem2.zeta_hat0'),
    ('theorem2', 'epsilon2', -1.0, 'theorem2.epsilon2'),
    ('theorem2', 'projection', {'relative_widht': 0.5}, 'theorem2.projection.relative_widht'),
    ('pid', 'K_I', [1.0, float('nan'), 1.0], 'pid.K_I'),
])
def test_config_errors_name_the_field(robot, law, key, value, field):
    gains = copy.deepcopy(load_gains(CONFIG, law))
    gains[key] = value
    with pytest.raises(ConfigError, match=field.replace('.', r'\.')):
        make_high_level(law, robot, gains)


def test_missing_gain_and_unknown_law(robot):
    gains = copy.deepcopy(load_gains(CONFIG, 'theorem1'))
    del gains['epsilon1']
    with pytest.raises(ConfigError, match=r'theorem1\.epsilon1'):
        make_high_level('theorem1', robot, gains)
    with pytest.raises(ValueError, match='theorem7'):
        make_high_level('theorem7', robot, {})
    with pytest.raises(ValueError, match='high-level law .theorem3'):    # a low-level law
        make_high_level('theorem3', robot, {})
    assert isinstance(build('theorem1', robot), Theorem1Controller)


def on_the_reference(ctrl, q_d, dq_d, ddq_d, seconds=10.0, dt=0.004):
    """Run the controller ``seconds`` on the reference itself (sigma_q = 0: only the leakage
    moves pi_hat); pi_hat before and after."""
    begin(ctrl, 0.0, q_d, dq_d)
    start = ctrl.pi_hat.copy()
    for k in range(round(seconds / dt)):
        step(ctrl, 1.0 + k * dt, dt, q_d, dq_d, q_d, dq_d, ddq_d)
    return start, ctrl.pi_hat.copy()


def test_printed_leakage_sign_diverges_and_ours_stays_bounded(robot, traj):
    """(21) as printed, pi_hat' = ... + beta0 K_pi^-1 pi_hat, run through the controller
    (``leakage_toward: printed``) with sigma_q = 0: without Proj pi_hat grows
    exponentially (nothing in the proof bounds it); the -beta0 of the proof decays."""
    q_d, dq_d, ddq_d = traj.sample(1.0)
    start, printed = on_the_reference(build('theorem2', robot, projection={'enabled': False},
                                            leakage_toward='printed'), q_d, dq_d, ddq_d)
    growth = np.abs(printed) / np.maximum(np.abs(start), 1e-12)
    assert growth.max() > 10.0                     # e^(beta0 / K_pi * 10 s) for the smallest K_pi
    assert np.all(growth >= 1.0)                   # nothing shrinks: positive feedback on every one
    _, ours = on_the_reference(build('theorem2', robot, projection={'enabled': False},
                                     leakage_toward='zero'), q_d, dq_d, ddq_d)
    assert np.all(np.abs(ours) <= np.abs(start))


def test_printed_leakage_with_proj_pins_the_fast_estimates_at_the_box_edge_away_from_zero(robot, traj):
    """Proj (on by default) bounds the printed form's growth, but only at the box: every
    estimate whose leakage rate beta0/K_pi is >= 0.1/s ends on the edge of the box away from
    zero, 50 % or more off the true parameter, where the proof's form (toward the prior)
    keeps every estimate within its 10 % prior error and clear of the edges."""
    q_d, dq_d, ddq_d = traj.sample(1.0)
    ctrl = build('theorem2', robot, leakage_toward='printed')
    _, printed = on_the_reference(ctrl, q_d, dq_d, ddq_d)
    box, pi = ctrl.projection, ctrl.pi
    fast = ctrl.beta0 / ctrl.K_pi >= 0.1
    assert fast.sum() >= 3
    edge = np.where(np.abs(box.upper) >= np.abs(box.lower), box.upper, box.lower)   # away from zero
    np.testing.assert_allclose(printed[fast], edge[fast], rtol=0, atol=1e-9 + 1e-6 * np.abs(edge[fast]).max())
    assert np.all(np.abs(printed[fast] - pi[fast]) >= 0.5 * np.abs(pi[fast]))
    nominal = build('theorem2', robot, leakage_toward='nominal')
    start, ours = on_the_reference(nominal, q_d, dq_d, ddq_d)
    assert np.all(np.abs(ours - pi) <= np.abs(start - pi) + 1e-15)
    clearance = np.minimum(ours - box.lower, box.upper - ours)
    assert np.all(clearance > box.layer)


@pytest.mark.parametrize('law', LAWS)
def test_a_gap_integrates_at_most_two_samples(robot, traj, law):
    """The first update after a stall sees dt = the gap; adaptation and integral take 8 ms."""
    gains = {k: v for k, v in load_gains(CONFIG, law).items() if k != 'max_dt'}
    q_d, dq_d, ddq_d = traj.sample(1.0)
    q, dq = q_d - 0.05, dq_d - 0.1
    outputs = {}
    for dt in (0.006, 0.008, 0.048):
        high = make_high_level(law, robot, gains)                # the code's default clamp
        begin(high, 0.0, q, dq)
        step(high, 0.0, 0.004, q, dq, q_d, dq_d, ddq_d)
        outputs[dt] = step(high, dt, dt, q, dq, q_d, dq_d, ddq_d)
    np.testing.assert_array_equal(outputs[0.048].mu, outputs[0.008].mu)
    assert not np.array_equal(outputs[0.006].mu, outputs[0.008].mu)
    assert high.state().dt == 0.048 and high.state().dt_clamped == 1.0


def test_theorem2_leakage_forms_side_by_side(robot, traj):
    """sigma_q = 0 for 10 s, the three forms of (21)'s leakage from pi_hat(0) = 0.9 pi:
    printed +beta0 K_pi^-1 pi_hat grows without bound; -beta0 K_pi^-1 pi_hat (the
    earlier form) drags every estimate toward 0, by more than the 10 % prior error on the
    fastest-leaking parameters; -beta0 K_pi^-1 (pi_hat - pi_0) (the default) pulls toward
    the nominal prior pi_0 and never away from it."""
    q_d, dq_d, ddq_d = traj.sample(1.0)
    dt = 0.004
    ends = {}
    for form in ('zero', 'nominal'):
        ctrl = build('theorem2', robot, projection={'enabled': False}, leakage_toward=form)
        begin(ctrl, 0.0, q_d, dq_d)
        start = ctrl.pi_hat.copy()
        for k in range(2500):
            step(ctrl, 1.0 + k * dt, dt, q_d, dq_d, q_d, dq_d, ddq_d)
        ends[form] = ctrl.pi_hat.copy()
    pi = ctrl.pi
    rate = ctrl.beta0 / ctrl.K_pi
    _, printed = on_the_reference(build('theorem2', robot, projection={'enabled': False}, leakage_toward='printed'),
                                  q_d, dq_d, ddq_d)
    assert np.max(np.abs(printed) / np.maximum(np.abs(start), 1e-12)) > 10.0
    toward_zero = np.abs(ends['zero'] - pi) / np.maximum(np.abs(pi), 1e-12)
    assert toward_zero.max() > 0.5                               # far beyond the prior's 10 %
    error_start = np.abs(start - pi)
    error_nominal = np.abs(ends['nominal'] - pi)
    assert np.all(error_nominal <= error_start + 1e-15)
    assert np.any(error_nominal < 0.5 * error_start)
    # the default form, one step: expected by hand
    ctrl = build('theorem2', robot, projection={'enabled': False})
    assert ctrl.leakage_toward == 'nominal'
    begin(ctrl, 0.0, q_d, dq_d)
    before = ctrl.pi_hat.copy()
    step(ctrl, 1.0, dt, q_d, dq_d, q_d, dq_d, ddq_d)
    np.testing.assert_allclose(ctrl.pi_hat, before - dt * rate * (before - pi), rtol=1e-12)


def test_adaptation_off_keeps_pi_hat_fixed(robot, traj):
    """The ablation switch (K_pi^-1 = 0): pi_hat stays pi_hat(0) whatever sigma_q is."""
    ctrl = build('theorem1', robot, adaptation=False)
    q_d, dq_d, ddq_d = traj.sample(1.0)
    begin(ctrl, 0.0, q_d - 0.1, dq_d)
    for k in range(50):
        step(ctrl, k * 0.004, 0.004, q_d - 0.1, dq_d + 0.2, q_d, dq_d, ddq_d)
    np.testing.assert_array_equal(ctrl.pi_hat, ctrl.pi_hat0)
    moving = build('theorem1', robot)
    begin(moving, 0.0, q_d - 0.1, dq_d)
    for k in range(50):
        step(moving, k * 0.004, 0.004, q_d - 0.1, dq_d + 0.2, q_d, dq_d, ddq_d)
    assert np.max(np.abs(moving.pi_hat - moving.pi_hat0)) > 1e-3
