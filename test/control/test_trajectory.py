"""The experiment path (section 6.2.1): geometry, continuity and IK round trips."""
from pathlib import Path

import numpy as np
import pytest

from cdsm_core import load_robot
from cdsm_core.control.trajectory import load_path

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope='module')
def trajectory():
    robot = load_robot(ROOT / 'config' / 'robot.yaml')
    return load_path(ROOT / 'config' / 'experiment.yaml', robot)


def test_path_geometry(trajectory):
    spec = trajectory.spec
    path = trajectory.path
    # The arc: radius R about the centre, central angle psi, ends at P1; the line: length to P2.
    p0, p1, p2 = (path.pose(t)[0][:2] for t in (0.0, spec.arc_duration - 1e-9, spec.duration))
    centre = spec.arc_centre
    assert np.linalg.norm(p0 - centre) == pytest.approx(spec.radius, rel=1e-12)
    assert np.linalg.norm(p1 - centre) == pytest.approx(spec.radius, rel=1e-9)
    chord = np.linalg.norm(p1 - p0)
    assert chord == pytest.approx(2 * spec.radius * np.sin(spec.central_angle / 2), rel=1e-8)
    assert np.linalg.norm(p2 - p1) == pytest.approx(spec.line_length, rel=1e-8)
    # Tangent continuity at P1: the line leaves along the arc's tangent, the port axis phi1.
    v_arc = path.pose(spec.arc_duration - 1e-3)[1][:2]
    assert np.arctan2(v_arc[1], v_arc[0]) == pytest.approx(spec.phi1, abs=1e-3)
    assert path.pose(0.0)[0][2] == pytest.approx(spec.phi0)
    assert path.pose(spec.arc_duration)[0][2] == pytest.approx(spec.phi1)


def test_derivatives_match_finite_differences(trajectory):
    h = 1e-5
    for t in np.linspace(0.05, trajectory.duration - 0.05, 37):
        if min(abs(t - c) for c in (5.0, 6.0, 8.0, 9.0)) < 2e-3:
            continue  # trapezoid corners
        pose_p, vel_p, _ = trajectory.path.pose(t + h)
        pose_m, vel_m, _ = trajectory.path.pose(t - h)
        _, vel, acc = trajectory.path.pose(t)
        assert np.allclose((pose_p - pose_m) / (2 * h), vel, atol=1e-7)
        assert np.allclose((vel_p - vel_m) / (2 * h), acc, atol=1e-5)


def test_joint_trajectory_continuous_and_round_trips(trajectory):
    table = trajectory.table(0.004)
    robot = trajectory.robot
    for q, pose in zip(table['q'][::10], table['pose'][::10]):
        assert np.allclose(robot.end_effector_planar(q), pose, atol=1e-10)
    # q_d and q_d' are continuous: no step larger than the rate bound allows.
    dt = 0.004
    assert np.max(np.abs(np.diff(table['q'], axis=0))) < 1.01 * dt * np.max(np.abs(table['dq'])) + 1e-9
    assert np.max(np.abs(np.diff(table['dq'], axis=0))) < 1.01 * dt * np.max(np.abs(table['ddq'])) + 1e-9
    # q_d' is the derivative of q_d.
    numeric = np.gradient(table['q'], dt, axis=0)
    assert np.abs(numeric[5:-5] - table['dq'][5:-5]).max() < 1e-3
    # The joint velocity integrates to the path (away from nothing singular).
    jac_cond = max(np.linalg.cond(robot.end_effector_planar_jacobian(q)) for q in table['q'][::50])
    assert jac_cond < 50


def test_reference_starts_and_ends_at_rest(trajectory):
    for t in (0.0, trajectory.duration):
        _, dq, _ = trajectory.sample(t)
        assert np.abs(dq).max() < 1e-12


# ---------------------------------------------------------------------- joint_via_points
import yaml  # noqa: E402

from cdsm_core import ConfigError, generated_robot  # noqa: E402
from cdsm_core.control.trajectory import JointTrajectory, JointViaPointTrajectory  # noqa: E402


def via_point_file(tmp_path, **section):
    data = {'trajectory': {'type': 'joint_via_points', **section}}
    path = tmp_path / 'experiment.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


def via_points(tmp_path, robot, **section):
    return load_path(via_point_file(tmp_path, **section), robot)


# Uneven spacing and a reversal on some joints: nothing a symmetric case could hide.
TIMES = [0.0, 1.0, 2.5, 3.0, 4.5]


def points_for(n, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.0, 1.0, (len(TIMES), n)).round(3).tolist()


def central(f, t, h=1e-5):
    return (f(t + h) - f(t - h)) / (2 * h)


@pytest.mark.parametrize('n', [1, 2, 5])
@pytest.mark.parametrize('interpolation', ['smooth', 'rest_to_rest'])
def test_via_points_pass_through_points_at_their_times(tmp_path, n, interpolation):
    points = points_for(n)
    trajectory = via_points(tmp_path, generated_robot(n), times=TIMES, points=points,
                            interpolation=interpolation, hold_duration=0.5)
    assert isinstance(trajectory, JointViaPointTrajectory)
    assert trajectory.duration == pytest.approx(TIMES[-1] + 0.5)
    assert np.array_equal(trajectory.q0, points[0])
    for t, q in zip(TIMES, points):
        assert np.allclose(trajectory.sample(t)[0], q, atol=1e-12, rtol=0)
    # the table on its grid hits the same points where a grid time is a via time (4 ms grid)
    table = trajectory.table(0.004)
    for t, q in zip(TIMES, points):
        k = int(round(t / 0.004))
        assert table['t'][k] == pytest.approx(t, abs=1e-12)
        assert np.allclose(table['q'][k], q, atol=1e-9)
    assert table['q'].shape == (len(table['t']), n)


@pytest.mark.parametrize('interpolation', ['smooth', 'rest_to_rest'])
def test_via_point_rates_are_derivatives_of_the_position(tmp_path, interpolation):
    """q_d' and q_d'' against central differences of q_d and q_d' (and q_d'' against the
    second difference of q_d), at random times and just beside every interior knot."""
    trajectory = via_points(tmp_path, generated_robot(3), times=TIMES, points=points_for(3, 1),
                            interpolation=interpolation)
    q = lambda t: trajectory.sample(t)[0]
    dq = lambda t: trajectory.sample(t)[1]
    times = list(np.random.default_rng(2).uniform(0.01, TIMES[-1] - 0.01, 40))
    times += [t + d for t in TIMES[1:-1] for d in (-2e-4, 2e-4)]
    h = 1e-5
    for t in times:
        _, rate, acceleration = trajectory.sample(t)
        assert np.allclose(central(q, t, h), rate, atol=1e-7), t
        assert np.allclose(central(dq, t, h), acceleration, atol=1e-5), t
        second = (q(t + 1e-4) - 2 * q(t) + q(t - 1e-4)) / 1e-8
        assert np.allclose(second, acceleration, atol=1e-4), t


def test_smooth_via_points_are_c2_and_do_not_stop(tmp_path):
    trajectory = via_points(tmp_path, generated_robot(2), times=TIMES, points=points_for(2, 3))
    for t in TIMES[1:-1]:
        before, after = trajectory.sample(t - 1e-9), trajectory.sample(t + 1e-9)
        for left, right, tol in zip(before, after, (1e-8, 1e-6, 1e-4)):
            assert np.allclose(left, right, atol=tol), t
    # it passes through the interior via points moving (a rest_to_rest path would stop)
    speeds = [np.linalg.norm(trajectory.sample(t)[1]) for t in TIMES[1:-1]]
    assert min(speeds) > 0.05


def test_via_point_boundary_conditions_and_hold(tmp_path):
    for interpolation in ('smooth', 'rest_to_rest'):
        trajectory = via_points(tmp_path, generated_robot(2), times=TIMES, points=points_for(2, 4),
                                interpolation=interpolation, hold_duration=1.0)
        knots = TIMES if interpolation == 'rest_to_rest' else [TIMES[0], TIMES[-1]]
        for t in knots:            # at rest: q' = q'' = 0 at the ends (and every knot point to point)
            _, rate, acceleration = trajectory.sample(t)
            assert np.abs(rate).max() < 1e-12 and np.abs(acceleration).max() < 1e-9, (interpolation, t)
        last = np.array(points_for(2, 4)[-1])
        for t in (TIMES[-1] + 0.3, trajectory.duration, trajectory.duration + 5.0):
            q, rate, acceleration = trajectory.sample(t)
            assert np.array_equal(q, last) and not rate.any() and not acceleration.any()
        assert np.array_equal(trajectory.sample(-1.0)[0], points_for(2, 4)[0])


def test_rest_to_rest_segment_is_the_minimum_jerk_closed_form(tmp_path):
    """One segment of length T from a to b: q(T/2) = (a + b)/2 with the peak speed
    15 (b - a)/(8 T) there, and the peak acceleration 10 (b - a)/(sqrt(3) T^2) at
    s = 1/2 - sqrt(3)/6 (the textbook minimum-jerk profile)."""
    a, b, T = np.array([0.2, -0.4]), np.array([-0.5, 0.9]), 2.0
    for interpolation in ('rest_to_rest', 'smooth'):    # with two points the two coincide
        trajectory = via_points(tmp_path, generated_robot(2), times=[0.0, T],
                                points=[a.tolist(), b.tolist()], interpolation=interpolation)
        q, rate, _ = trajectory.sample(T / 2)
        assert np.allclose(q, (a + b) / 2, atol=1e-12)
        assert np.allclose(rate, 15 * (b - a) / (8 * T), atol=1e-12)
        s_peak = 0.5 - np.sqrt(3) / 6
        assert np.allclose(trajectory.sample(s_peak * T)[2], 10 * (b - a) / (np.sqrt(3) * T ** 2),
                           atol=1e-10)


def test_paper_path_stays_the_default_type():
    robot = load_robot(ROOT / 'config' / 'robot.yaml')
    assert isinstance(load_path(ROOT / 'config' / 'experiment.yaml', robot), JointTrajectory)


BAD = {
    'point of the wrong length': (dict(times=[0.0, 1.0], points=[[0.0, 0.0], [0.1, 0.2, 0.3]]),
                                  'trajectory.points[1]', 'n = 2'),
    'non-increasing times': (dict(times=[0.0, 1.0, 1.0], points=[[0, 0], [1, 1], [2, 2]]),
                             'trajectory.times', 'strictly increasing'),
    'decreasing times': (dict(times=[0.0, 2.0, 1.0], points=[[0, 0], [1, 1], [2, 2]]),
                         'trajectory.times', 'times[2]'),
    'not starting at 0': (dict(times=[0.5, 1.0], points=[[0, 0], [1, 1]]), 'trajectory.times', 'start at 0'),
    'one point': (dict(times=[0.0], points=[[0, 0]]), 'trajectory.times', 'at least 2'),
    'count mismatch': (dict(times=[0.0, 1.0, 2.0], points=[[0, 0], [1, 1]]), 'trajectory.points', 'times has 3'),
    'non-numeric entry': (dict(times=[0.0, 1.0], points=[[0, 0], [1, 'x']]), 'trajectory.points[1]', 'numbers'),
    'unknown field': (dict(times=[0.0, 1.0], points=[[0, 0], [1, 1]], hold=1.0), 'trajectory.hold', 'unknown'),
    'bad interpolation': (dict(times=[0.0, 1.0], points=[[0, 0], [1, 1]], interpolation='cubic'),
                          'trajectory.interpolation', 'smooth'),
    'negative hold': (dict(times=[0.0, 1.0], points=[[0, 0], [1, 1]], hold_duration=-1.0),
                      'trajectory.hold_duration', 'non-negative'),
    'offset of the wrong length': (dict(times=[0.0, 1.0], points=[[0, 0], [1, 1]], initial_offset=[0.1] * 3),
                                   'trajectory.initial_offset', '2 entries'),
}


@pytest.mark.parametrize('case', sorted(BAD))
def test_bad_via_points_name_file_and_field(tmp_path, case):
    section, field, words = BAD[case]
    path = via_point_file(tmp_path, **section)
    with pytest.raises(ConfigError) as info:
        load_path(path, generated_robot(2))
    assert info.value.field == field and str(path) in str(info.value), str(info.value)
    assert words in str(info.value)


def test_bad_type_and_paper_path_on_another_robot(tmp_path):
    path = tmp_path / 'experiment.yaml'
    path.write_text(yaml.safe_dump({'trajectory': {'type': 'spline'}}))
    with pytest.raises(ConfigError, match='trajectory.type'):
        load_path(path, generated_robot(2))
    # the paper's path needs the 3-DOF arm: a 2-DOF robot is told to use joint_via_points
    with pytest.raises(ConfigError, match='joint_via_points') as info:
        load_path(ROOT / 'config' / 'experiment.yaml', generated_robot(2))
    assert info.value.field == 'trajectory.type'
