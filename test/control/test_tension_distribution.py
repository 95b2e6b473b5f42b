"""Tension distribution (17): equality, bounds, infeasibility, against independent solvers."""
import numpy as np
import pytest
from scipy.optimize import lsq_linear

from cdsm_core import ConfigError, load_robot
from cdsm_core.model.closure import tension_margin
from cdsm_core.control.tension_distribution import SetpointRate, TensionDistribution, TensionStatus
from cdsm_core.control.trajectory import load_path


@pytest.fixture(scope='module')
def robot():
    return load_robot('config/robot.yaml')


@pytest.fixture(scope='module')
def path_samples(robot):
    traj = load_path('config/experiment.yaml', robot)
    out = []
    for t in np.linspace(0.0, traj.duration, 11):
        q, dq, ddq = traj.sample(t)
        out.append((robot.structure_matrix(q), robot.inverse_dynamics(q, dq, ddq)))
    return out


def make(robot, reference=100.0):
    return TensionDistribution(robot.n, robot.m, robot.cables.tension_min, robot.cables.tension_max,
                               reference)


def test_feasible_demands_meet_equality_and_bounds(robot, path_samples):
    td = make(robot)
    rng = np.random.default_rng(1)
    for J, mu in path_samples:
        for scale in (0.0, 1.0, 3.0):
            demand = mu + scale * rng.normal(size=robot.n)
            result = td.solve(J, demand)
            assert result.status == TensionStatus.OK
            np.testing.assert_allclose(J @ result.tau0, demand, atol=1e-8)
            assert np.all(result.tau0 >= robot.cables.tension_min - 1e-9)
            assert np.all(result.tau0 <= robot.cables.tension_max + 1e-9)


def test_interior_solution_is_equation_17_with_reference_null_space(robot, path_samples):
    """No active bound: tau0 = J^+ mu + (I - J^+ J) tau_ref, the closed form of (17)."""
    td = make(robot, reference=400.0)       # mid-range reference keeps the bounds inactive
    for J, mu in path_samples:
        result = td.solve(J, mu)
        J_pinv = np.linalg.pinv(J)
        expected = J_pinv @ mu + (np.eye(robot.m) - J_pinv @ J) @ td.reference
        assert np.all((expected > robot.cables.tension_min) & (expected < robot.cables.tension_max))
        np.testing.assert_allclose(result.tau0, expected, atol=1e-6)


def test_status_agrees_with_force_closure_lp(robot, path_samples):
    """Feasibility verdicts match an independent LP (HiGHS) margin, away from the boundary."""
    td = make(robot)
    rng = np.random.default_rng(2)
    checked = {True: 0, False: 0}
    for J, mu in path_samples:
        for _ in range(15):
            demand = mu + rng.normal(size=robot.n) * rng.choice([1.0, 30.0, 100.0])
            margin = tension_margin(J, demand, robot.cables.tension_min, robot.cables.tension_max)
            if abs(margin) < 1e-3:
                continue
            result = td.solve(J, demand)
            assert (result.status == TensionStatus.OK) == (margin > 0), (margin, result)
            checked[margin > 0] += 1
    assert checked[True] > 10 and checked[False] > 10


def test_infeasible_demand_is_reported_with_bounded_least_squares_tensions(robot, path_samples):
    td = make(robot)
    J, mu = path_samples[3]
    demand = mu + np.array([0.0, 0.0, 200.0])      # joint 3 can do ~17 N m beyond nominal
    result = td.solve(J, demand)
    assert result.status == TensionStatus.INFEASIBLE
    assert np.all(result.tau0 >= robot.cables.tension_min) and np.all(result.tau0 <= robot.cables.tension_max)
    # independent solver for min ||J tau0 - mu|| over the box
    reference = lsq_linear(J, demand, bounds=(robot.cables.tension_min, robot.cables.tension_max),
                           tol=1e-12)
    best = np.linalg.norm(J @ reference.x - demand)
    assert result.residual == pytest.approx(best, rel=1e-4, abs=1e-6)
    assert result.residual > 1.0
    # the same demand again: still infeasible, never a stale OK
    assert td.solve(J, demand).status == TensionStatus.INFEASIBLE
    assert td.solve(J, mu).status == TensionStatus.OK


def test_setpoints_are_continuous_in_the_demand(robot, path_samples):
    """A small change of mu gives a small change of tau0 (why a QP and not an LP)."""
    td = make(robot)
    J, mu = path_samples[5]
    direction = np.array([1.0, -0.5, 0.2])
    previous = td.solve(J, mu).tau0
    for step in np.linspace(0.0, 20.0, 201)[1:]:
        current = td.solve(J, mu + step * direction).tau0
        assert np.max(np.abs(current - previous)) < 40.0 * 0.1 * np.linalg.norm(direction)
        previous = current


def test_setpoint_rate_finite_difference():
    rate = SetpointRate(2)
    assert np.all(rate.update(np.array([1.0, 2.0]), 0.004) == 0.0)
    np.testing.assert_allclose(rate.update(np.array([1.4, 1.0]), 0.004), [100.0, -250.0])
    filtered = SetpointRate(1, time_constant=0.01)
    filtered.update(np.array([0.0]), 0.004)
    value = filtered.update(np.array([0.4]), 0.004)[0]
    assert 0.0 < value < 100.0


def test_config_errors_name_the_field(robot):
    with pytest.raises(ConfigError, match='tension_distribution.referense'):
        TensionDistribution.from_config(robot, {'referense': 50.0})
    with pytest.raises(ConfigError, match='tension_distribution.reference'):
        TensionDistribution.from_config(robot, {'reference': 5.0})
    with pytest.raises(ConfigError, match='tension_distribution.tension_max'):
        TensionDistribution.from_config(robot, {'tension_max': 10.0})
