"""The generated URDF (cdsm_core/model/urdf.py) against independent readers: urdfdom's
check_urdf (installed with pin) parses it, and Pinocchio's own URDF parser builds a model
whose M(q), plug frame and cable attachment frames equal the Robot's."""
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import linprog

from cdsm_core import generated_robot, load_robot
from cdsm_core.model import urdf as U

ROOT = Path(__file__).resolve().parents[2]
ROBOTS = {'prototype': lambda: load_robot(ROOT / 'config' / 'robot.yaml'),
          'planar2': lambda: load_robot(ROOT / 'config' / 'planar2' / 'robot.yaml'),
          'generated6': lambda: generated_robot(6)}


def _check_urdf() -> str:
    found = shutil.which('check_urdf', path=str(Path(sys.executable).parent)) or shutil.which('check_urdf')
    if found is None:
        pytest.fail('check_urdf not found (urdfdom comes with pin: cmeel-urdfdom)')
    return found


@pytest.mark.parametrize('name', sorted(ROBOTS))
def test_check_urdf_accepts_it(name, tmp_path):
    robot = ROBOTS[name]()
    path = tmp_path / f'{name}.urdf'
    path.write_text(U.urdf(robot))
    done = subprocess.run([_check_urdf(), str(path)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stdout + done.stderr
    assert 'Successfully Parsed XML' in done.stdout
    assert f'robot name is: {robot.name}' in done.stdout
    assert f'root Link: {U.BASE}' in done.stdout


@pytest.mark.parametrize('name', sorted(ROBOTS))
def test_pinocchio_from_the_urdf_has_the_robots_mass_matrix_and_frames(name):
    robot = ROBOTS[name]()
    model = pin.buildModelFromXML(U.urdf(robot))
    data = model.createData()
    assert model.nq == robot.n
    assert [model.names[i] for i in range(1, model.njoints)] == robot.joint_names
    rng = np.random.default_rng(11)
    frames = U.attachment_frames(robot)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, robot.n)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T          # crba fills the upper triangle
        np.testing.assert_allclose(M, robot.mass_matrix(q), rtol=1e-12, atol=1e-12)
        pin.framesForwardKinematics(model, data, q)
        plug = data.oMf[model.getFrameId(U.PLUG)]
        expected = robot.end_effector_placement(q)
        np.testing.assert_allclose(plug.translation, expected.translation, atol=1e-12)
        np.testing.assert_allclose(plug.rotation, expected.rotation, atol=1e-12)
        points = robot.cable_geometry(q).points
        got = np.array([data.oMf[model.getFrameId(frame)].translation for frame, _, _ in frames])
        np.testing.assert_allclose(got, points, atol=1e-12)


@pytest.mark.parametrize('name', sorted(ROBOTS))
def test_the_urdf_carries_the_joint_limits_and_what_the_cables_can_exert(name):
    """<limit> holds robot.yaml's joint limits (as Pinocchio's URDF parser reads them back),
    and effort equals an independent LP: the largest torque on joint k, either way, over
    input tensions within the bounds at the middle of the limits."""
    robot = ROBOTS[name]()
    model = pin.buildModelFromXML(U.urdf(robot))
    limits = robot.joint_limits
    np.testing.assert_array_equal(model.lowerPositionLimit, limits.lower)
    np.testing.assert_array_equal(model.upperPositionLimit, limits.upper)
    np.testing.assert_array_equal(model.velocityLimit, limits.velocity)
    J = robot.structure_matrix(limits.middle)
    bounds = [(robot.cables.tension_min, robot.cables.tension_max)] * robot.m
    for k in range(robot.n):
        both = [-linprog(-sign * J[k], bounds=bounds, method='highs').fun for sign in (1.0, -1.0)]
        assert min(both) > 0.0
        assert model.effortLimit[k] == pytest.approx(min(both), rel=1e-9, abs=1e-9)


def _compose(rows):
    placement = pin.SE3.Identity()
    for row in rows:
        x, y, z, qx, qy, qz, qw = row
        placement = placement * pin.SE3(pin.Quaternion(qw, qx, qy, qz).matrix(), np.array([x, y, z]))
    return placement


@pytest.mark.parametrize('name', sorted(ROBOTS))
def test_tf_chain_places_the_plug_where_the_robot_does(name):
    robot = ROBOTS[name]()
    frames = U.tf_frames(robot)
    assert frames[0][0] == U.BASE and frames[-1][1] == U.PLUG
    Q = np.random.default_rng(3).uniform(-np.pi, np.pi, (50, robot.n))
    tfs = U.transforms(robot, Q)
    assert tfs.shape == (50, robot.n + 1, 7)
    tool = robot.end_effector.link
    for q, rows in zip(Q, tfs):
        chain = list(rows[:tool]) + [rows[-1]]        # base -> ... -> tool link -> plug
        placement = _compose(chain)
        expected = robot.end_effector_placement(q)
        assert np.max(np.abs(placement.translation - expected.translation)) < 1e-9
        np.testing.assert_allclose(placement.rotation, expected.rotation, atol=1e-9)


@pytest.mark.parametrize('name', sorted(ROBOTS))
def test_the_live_path_gives_the_batch_transforms(name):
    robot = ROBOTS[name]()
    chain = U.FrameChain(robot)
    Q = np.random.default_rng(5).uniform(-np.pi, np.pi, (20, robot.n))
    batch = chain.transforms(Q)
    for q, rows in zip(Q, batch):
        np.testing.assert_allclose(np.array(chain.one(q)), rows, atol=1e-14)
