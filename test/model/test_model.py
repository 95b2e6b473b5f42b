"""The CDSM model against independent truths: Pinocchio's RNEA, finite differences,
virtual work, the capstan law recomputed from the points, and closed forms."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from cdsm_core import generated_robot, load_robot

ROOT = Path(__file__).resolve().parents[2]
ROBOT = ROOT / 'config' / 'robot.yaml'


@pytest.fixture(scope='module')
def robot():
    return load_robot(ROBOT)


@pytest.fixture(scope='module', params=[3, 6])
def generated(request):
    return generated_robot(request.param)


def states(n, count=10, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield tuple(rng.uniform(-2.0, 2.0, n) for _ in range(4))


def test_prototype_sizes(robot):
    # Section 6.1: 3 DOF, 6 cables, 36 attachment points, 30 segments; 13 parameters (A5).
    assert (robot.n, robot.m) == (3, 6)
    assert robot.cables.n_points == 36 and robot.cables.n_segments == 30
    assert robot.n_parameters == 13
    assert robot.parameter_names()[:4] == ['m_1', 'm_r_z_1', 'm_r_x_1', 'I_yy_1']


def test_parameters_match_table_2(robot):
    pi = robot.parameters()
    # pi_1..pi_4 of (A5) from Table 2: m1, m1 r_z, m1 r_x, I_yy + m1 (r_z^2 + r_x^2)
    m1, rx, rz, iyy = 5.0581, 0.069546, -0.15156, 0.067485
    assert pi[:4] == pytest.approx([m1, m1 * rz, m1 * rx, iyy + m1 * (rz ** 2 + rx ** 2)], rel=1e-12)
    assert pi[-1] == pytest.approx(0.5)


def test_mass_matrix_symmetric_positive_definite(robot, generated):
    for model in (robot, generated):
        for q, *_ in states(model.n):
            M = model.mass_matrix(q)
            assert np.allclose(M, M.T, atol=1e-14)
            assert np.linalg.eigvalsh(M)[0] > 0.0


def test_skew_symmetry_property_3(robot, generated):
    """x^T (M' - 2C) x = 0 with M' from central differences of M along q'."""
    h = 1e-6
    for model in (robot, generated):
        for q, dq, x, _ in states(model.n):
            M_dot = (model.mass_matrix(q + h * dq) - model.mass_matrix(q - h * dq)) / (2 * h)
            N = M_dot - 2.0 * model.coriolis_matrix(q, dq)
            scale = np.linalg.norm(M_dot) * (x @ x)
            assert abs(x @ N @ x) < 1e-7 * max(scale, 1.0)
            assert np.allclose(N, -N.T, atol=1e-6 * max(np.abs(M_dot).max(), 1.0))


def test_regressor_reproduces_dynamics(robot, generated):
    """Phi pi = M q_r'' + C(q, q') q_r' + F q_r' + g to 1e-9 (15)."""
    for model in (robot, generated):
        pi = model.parameters()
        F = model.friction_matrix()
        for q, dq, dq_r, ddq_r in states(model.n):
            expected = (model.mass_matrix(q) @ ddq_r + model.coriolis_matrix(q, dq) @ dq_r
                        + F @ dq_r + model.gravity(q))
            assert np.abs(model.regressor(q, dq, dq_r, ddq_r) @ pi - expected).max() < 1e-9


def test_regressor_equals_rnea_when_reference_is_state(robot, generated):
    """With q_r = q: Phi(q, q', q', q'') pi = RNEA(q, q', q'') + F q'."""
    for model in (robot, generated):
        pi = model.parameters()
        for q, dq, _, ddq in states(model.n):
            rnea = pin.rnea(model.model, model.model.createData(), q, dq, ddq)
            assert np.abs(model.regressor(q, dq, dq, ddq) @ pi
                          - (rnea + model.viscous_friction * dq)).max() < 1e-9


def test_identifiability(robot):
    """Only 10 of the 13 combinations are identifiable; m_1 never acts."""
    result = robot.identifiability(samples=100)
    assert result['rank'] == 10
    null = result['null_space']
    assert null.shape == (13, 3)
    e_m1 = np.zeros(13)
    e_m1[0] = 1.0
    # m_1 sits on the fixed joint-1 axis's link origin only through r: its column is zero.
    assert np.linalg.norm(null @ (null.T @ e_m1) - e_m1) < 1e-9


def lengths_jacobian(model, q, h=1e-6):
    return np.array([(model.cable_lengths(q + h * e) - model.cable_lengths(q - h * e)) / (2 * h)
                     for e in np.eye(model.n)]).T


def test_structure_matrix_is_virtual_work_without_friction(robot, generated):
    """mu = 0: J = -(dl/dq)^T (3) by finite differences."""
    for model in (robot, generated):
        for q, *_ in states(model.n, count=5):
            J = model.structure_matrix(q, mu=0.0)
            assert np.abs(J + lengths_jacobian(model, q).T).max() < 1e-8


def test_structure_matrix_equals_vwl(robot, generated):
    """The compiled hot path equals J = -(V W)^T L formed explicitly from (2)-(5)."""
    for model in (robot, generated):
        for q, *_ in states(model.n, count=5):
            geometry = model.cable_geometry(q)
            explicit = -(geometry.V @ geometry.W).T @ geometry.L
            assert np.abs(model.structure_matrix(q) - explicit).max() < 1e-12
            other = model.cable_geometry(q, mu=0.35)
            assert np.abs(model.structure_matrix(q, mu=0.35) + (other.V @ other.W).T @ other.L).max() < 1e-12


def test_structure_matrices_of_many_configurations_in_one_call(robot, generated):
    """The batched J (one compiled call for a whole trajectory) equals J row by row, for any mu."""
    for model in (robot, generated):
        Q = np.array([q for q, *_ in states(model.n, count=7, seed=4)])
        for mu in (None, 0.0, 0.35):
            batch = model.structure_matrices(Q, mu)
            assert batch.shape == (7, model.n, model.m)
            for q, J in zip(Q, batch):
                np.testing.assert_array_equal(J, model.structure_matrix(q, mu))


def test_segment_tensions_fall_by_capstan_law(robot):
    """T_ij = T_i(j-1) exp(-mu phi_ij), phi from (A4) recomputed here from the points."""
    mu = robot.cables.mu
    tau0 = np.linspace(50.0, 300.0, robot.m)
    for q, *_ in states(robot.n, count=5):
        geometry = robot.cable_geometry(q)
        tensions = geometry.L @ tau0
        points = geometry.points
        for i in range(robot.m):
            first = robot.cables.point_start[i]
            count = robot.cables.points_per_cable[i]
            p = points[first:first + count]
            unit = np.diff(p, axis=0)
            unit /= np.linalg.norm(unit, axis=1)[:, None]
            seg = tensions[robot.cables.segment_first[i]:robot.cables.segment_first[i] + count - 1]
            assert seg[0] == pytest.approx(tau0[i], rel=1e-14)
            for j in range(1, count - 1):
                phi = np.arccos(np.clip(unit[j - 1] @ unit[j], -1, 1))
                assert seg[j] == pytest.approx(seg[j - 1] * np.exp(-mu * phi), rel=1e-12)
            assert np.all(np.diff(seg) <= 1e-12)


def test_joint_torque_is_sum_of_segment_forces(robot):
    """J tau0 equals the generalized force of the segment forces via point Jacobians."""
    model, data = robot.model, robot.model.createData()
    tau0 = np.linspace(30.0, 200.0, robot.m)
    for q, *_ in states(robot.n, count=3):
        geometry = robot.cable_geometry(q)
        tensions = geometry.L @ tau0
        pin.computeJointJacobians(model, data, q)
        pin.forwardKinematics(model, data, q)
        torque = np.zeros(robot.n)
        c = robot.cables
        for s, (a, b) in enumerate(zip(c.segment_a, c.segment_b)):
            u = geometry.unit_vectors[s]
            for point, sign in ((a, 1.0), (b, -1.0)):
                body = c.point_body[point]
                if body == 0:
                    continue
                J6 = pin.getJointJacobian(model, data, int(body), pin.LOCAL_WORLD_ALIGNED)
                r = geometry.points[point] - data.oMi[int(body)].translation
                J_point = J6[:3] - pin.skew(r) @ J6[3:]
                torque += J_point.T @ (sign * tensions[s] * u)
        assert np.abs(robot.structure_matrix(q) @ tau0 - torque).max() < 1e-10


def test_ball_screw_closed_form(robot):
    """(8)-(9): reflected mass of Table 2 and power balance of the drive."""
    drive = robot.drive
    assert drive.reflected_mass[0] == pytest.approx((9.6e-6 + 6.8e-6) / 0.6366e-3 ** 2 + 0.386, rel=1e-12)
    assert drive.reflected_mass[0] == pytest.approx(40.9, abs=0.05)
    rng = np.random.default_rng(3)
    tau0 = rng.uniform(20, 800, robot.m)
    dtheta = rng.normal(size=robot.m) * 50
    ddtheta = rng.normal(size=robot.m) * 500
    tau_m = drive.motor_torque(tau0, ddtheta, dtheta)
    # The equation of motion inverts (8): the same torque gives back the acceleration.
    assert np.allclose(drive.motor_acceleration(tau_m, tau0, dtheta), ddtheta, rtol=1e-12)
    # Power: tau_m theta' = cable power + d/dt kinetic energy + slider damping loss.
    power_in = tau_m * dtheta
    kinetic_rate = drive.rotor_inertia * ddtheta * dtheta
    damping = drive.slider_damping * (drive.lead * dtheta) ** 2
    assert np.allclose(power_in, drive.lead * tau0 * dtheta + kinetic_rate + damping, rtol=1e-12)


def test_generated_family_up_to_24():
    for n in (1, 12, 24):
        model = generated_robot(n)
        assert (model.n, model.m) == (n, 2 * n)
        assert model.n_parameters == 4 * n + 1
        J = model.structure_matrix(np.zeros(n))
        assert J.shape == (n, 2 * n)
        assert np.linalg.matrix_rank(J) == n


def test_import_loads_no_ros():
    # `import cdsm_core` alone, then every module of the package: none may pull in ROS.
    code = ('import sys, importlib, pkgutil, cdsm_core; '
            'ros = ("rclpy", "rcl_interfaces", "sensor_msgs", "std_msgs", "trajectory_msgs", '
            '"geometry_msgs", "builtin_interfaces", "diagnostic_msgs", "visualization_msgs", '
            '"rosidl_runtime_py", "rpyutils"); '
            'bad = [m for m in sys.modules if m.split(".")[0] in ros]; '
            '[importlib.import_module("cdsm_core." + m.name) for m in pkgutil.iter_modules(cdsm_core.__path__)]; '
            'bad += [m for m in sys.modules if m.split(".")[0] in ros]; '
            'print(bad); sys.exit(1 if bad else 0)')
    result = subprocess.run([sys.executable, '-c', code], cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_end_effector_poses_match_pinocchio(robot):
    rng = np.random.default_rng(5)
    Q = rng.uniform(-np.pi, np.pi, (50, robot.n))
    poses = robot.end_effector_poses(Q)
    for q, pose in zip(Q, poses):
        placement = robot.end_effector_placement(q)
        quaternion = pin.Quaternion(placement.rotation)
        expected = np.array([quaternion.x, quaternion.y, quaternion.z, quaternion.w])
        expected *= np.sign(expected[3]) or 1.0
        assert np.allclose(pose[:3], placement.translation, atol=1e-12)
        assert np.allclose(pose[3:], expected, atol=1e-12)


def test_rotation_to_quaternion_every_pivot():
    from cdsm_core.model.rotations import rotation_to_quaternion
    rng = np.random.default_rng(6)
    quaternions = [pin.Quaternion(*rng.normal(size=4)).normalized() for _ in range(200)]
    # include rotations by ~pi about each axis, where w is small and x, y or z pivots
    quaternions += [pin.Quaternion(0.01, *axis).normalized() for axis in np.eye(3)]
    R = np.array([q.toRotationMatrix() for q in quaternions])
    back = rotation_to_quaternion(R)
    for rotation, quaternion in zip(R, back):
        assert np.allclose(pin.Quaternion(quaternion[3], *quaternion[:3]).toRotationMatrix(), rotation,
                           atol=1e-12)

