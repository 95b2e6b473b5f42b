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
