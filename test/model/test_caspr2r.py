"""config/caspr2r/: CASPR's Example_2R_planar_XZ written as a cdsm robot.

Its J and M against a closed form of the published model (a planar 2R arm whose links act
as point masses, cables as straight lines from the base to a point on a link), typed from
CASPR's XML here rather than read from the config; and the claims of the file's comments
(joint limits, force closure, cable speed, accelerations) by independent LPs
(cdsm_core.model.closure); and the four rules its drives were sized by."""
import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from cdsm_core.config import CONTROL_PERIOD, load_yaml
from cdsm_core.control.trajectory import load_path
from cdsm_core.model.closure import box_margin
from cdsm_core.model.robot_file import load_robot

ROOT = Path(__file__).resolve().parents[2]
FOLDER = ROOT / 'config' / 'caspr2r'
#: config/planar2's cable speed bound: half the prototype's slider speed at the motor's rated
#: speed (3000 rpm) x its D, as test_joint_limits.py
CABLE_SPEED = 0.5 * 3000 * 2 * math.pi / 60 * 0.6366e-3
RATED_SPEED = 3000 * 2 * math.pi / 60          # rad/s: the prototype's 400 W servo motor

# The published model (Example_2R_planar_XZ_bodies.xml / _cables.xml, cable set "basic"):
MASS, LENGTH, COM = 0.1, 1.0, 0.5
I_YY = 1.0e-6                           # published 0; the loader needs > 0 (robot.yaml)
BASE = {1: (0.5, 0.0), 2: (1.5, 0.0), 3: (-0.5, 0.0), 4: (-1.5, 0.0)}              # (x, z) on link 0
ON_LINK = {1: (1, (0.1, 0.3)), 2: (2, (0.1, 0.3)), 3: (1, (-0.1, 0.3)), 4: (2, (-0.1, 0.3))}  # about the COM


@pytest.fixture(scope='module')
def robot():
    return load_robot(FOLDER / 'robot.yaml')


def rotate(angle, x, z):
    """A rotation about +y in the x-z plane: (x, z) -> (x cos + z sin, -x sin + z cos)."""
    return np.array([x * math.cos(angle) + z * math.sin(angle), -x * math.sin(angle) + z * math.cos(angle)])


def closed_form(q):
    q1, q2 = q
    c2 = math.cos(q2)
    m11 = 2 * I_YY + MASS * COM ** 2 + MASS * (LENGTH ** 2 + COM ** 2 + 2 * LENGTH * COM * c2)
    m12 = I_YY + MASS * (COM ** 2 + LENGTH * COM * c2)
    M = np.array([[m11, m12], [m12, I_YY + MASS * COM ** 2]])
    joints = [np.zeros(2), rotate(q1, 0.0, LENGTH)]
    J = np.zeros((2, 4))
    for k in range(1, 5):
        link, (x, z) = ON_LINK[k]
        angle = q1 if link == 1 else q1 + q2
        point = joints[link - 1] + rotate(angle, x, COM + z)      # attachment_reference="com"
        pull = np.array(BASE[k]) - point
        u = pull / np.linalg.norm(pull)
        for j in range(link):                                   # the joints the cable spans
            r = point - joints[j]
            J[j, k - 1] = r[1] * u[0] - r[0] * u[1]              # (r x u)_y with r, u in the x-z plane
    return J, M


def test_j_and_m_match_the_closed_form_of_the_published_model(robot):
    rng = np.random.default_rng(19)
    for q in [np.zeros(2), *rng.uniform(robot.joint_limits.lower, robot.joint_limits.upper, size=(6, 2))]:
        J, M = closed_form(q)
        assert np.allclose(robot.mass_matrix(q), M, rtol=0, atol=1e-12), q
        assert np.allclose(robot.structure_matrix(q), J, rtol=0, atol=1e-12), q
    # gravity by finite differences of the potential energy of the two point masses
    def potential(q):
        z1 = COM * math.cos(q[0])
        z2 = LENGTH * math.cos(q[0]) + COM * math.cos(q[0] + q[1])
        return MASS * 9.81 * (z1 + z2)
    q, h = np.array([0.2, -0.1]), 1e-6
    grad = [(potential(q + h * e) - potential(q - h * e)) / (2 * h) for e in np.eye(2)]
    assert np.allclose(robot.gravity(q), grad, atol=1e-8)


def grid(limits, points=3):
    return [np.array(q) for q in itertools.product(*[np.linspace(a, b, points)
                                                      for a, b in zip(limits.lower, limits.upper)])]


def test_the_comments_claims_hold(robot):
    limits = robot.joint_limits
    trajectory = load_path(FOLDER / 'experiment.yaml', robot)
    table = trajectory.table(CONTROL_PERIOD)
    box = np.array(load_yaml(FOLDER / 'experiment.yaml')['closure']['torque_box'])
    bounds = robot.cables.tension_min, robot.cables.tension_max
    q = np.vstack([table['q'], trajectory.q0 + trajectory.spec.initial_offset])
    assert np.all(q >= limits.lower) and np.all(q <= limits.upper)
    assert np.all(limits.velocity >= 1.2 * np.abs(table['dq']).max(axis=0))
    # force-closed along the path with its offset, and held still anywhere in the box
    assert min(box_margin(robot.structure_matrix(x), robot.gravity(x), *bounds, box) for x in q[::25]) > 35.0
    poses = grid(limits)
    assert min(box_margin(robot.structure_matrix(x), robot.gravity(x), *bounds, box) for x in poses) > 14.0
    # no cable faster than half the rated slider speed at the velocity limit
    assert max(np.max(np.abs(robot.structure_matrix(x, 0.0)).T @ limits.velocity) for x in grid(limits, 5)) \
        <= CABLE_SPEED
    # each joint's acceleration limit alone is given everywhere; 1.35 x it is not, somewhere
    for k in range(robot.n):
        def margin(x, scale, sign):
            return box_margin(robot.structure_matrix(x), robot.gravity(x) + sign * scale * limits.acceleration[k]
                              * robot.mass_matrix(x)[:, k], *bounds, box)
        assert all(margin(x, 1.0, s) >= 0.0 for x in poses for s in (1.0, -1.0)), k
        assert min(margin(x, 1.35, s) for x in poses for s in (1.0, -1.0)) < 0.0, k


def drive_to_arm(robot, folder: Path, every: int = 5) -> float:
    """max along the path (and the path shifted by its initial offset) of the largest eigenvalue
    of M^-1 J diag(m_r) J^T: the drives' inertia through the cables against the arm's, as the
    generalized eigenproblem eigh(J diag(m_r) J^T, M)."""
    from scipy.linalg import eigh
    trajectory = load_path(folder / 'experiment.yaml', robot)
    q = np.asarray(trajectory.table(CONTROL_PERIOD)['q'])[::every]
    offset = trajectory.spec.initial_offset
    m_r = robot.drive.reflected_mass
    worst = 0.0
    for x in np.vstack([q, q + offset]):
        J = robot.structure_matrix(x)
        worst = max(worst, float(eigh((J * m_r) @ J.T, robot.mass_matrix(x), eigvals_only=True)[-1]))
    return worst


def test_the_drives_follow_the_rules_they_were_sized_by(robot):
    """robot.yaml, drive: rules 1-4, each recomputed here from the configs' numbers."""
    drive, cables = robot.drive, robot.cables
    # 1. no heavier against the arm than config/planar2/'s drives (computed, not copied) ...
    planar = drive_to_arm(load_robot(ROOT / 'config' / 'planar2' / 'robot.yaml'), ROOT / 'config' / 'planar2')
    ours = drive_to_arm(robot, FOLDER)
    assert planar == pytest.approx(19.3, abs=0.1) and ours == pytest.approx(18.2, abs=0.1)
    assert ours <= planar
    # ... which the prototype's ball screw on this arm is not, by two orders of magnitude
    prototype = load_robot(ROOT / 'config' / 'robot.yaml').drive
    assert ours * float(prototype.reflected_mass[0] / drive.reflected_mass[0]) > 100 * planar
    # the drum: m_r = (J_m + J_drum) / D^2, J_drum of an aluminium cylinder of 5.5 mm x 20 mm
    D = float(drive.lead[0])
    drum = 0.5 * (2700 * math.pi * D ** 2 * 0.020) * D ** 2
    assert float(drive.screw_inertia[0]) == pytest.approx(drum, rel=0.01)
    assert float(drive.reflected_mass[0]) == pytest.approx((9.6e-6 + drum) / D ** 2, rel=1e-4)
    # 2. the rated torque covers tau_max with at least 2x
    assert float(drive.torque_limit[0]) / (D * cables.tension_max) >= 2.0
    # 3. the rated winding speed far above the path's fastest cable
    table = load_path(FOLDER / 'experiment.yaml', robot).table(CONTROL_PERIOD)
    fastest = max(float(np.max(np.abs(robot.structure_matrix(x, 0.0).T @ v)))
                  for x, v in zip(table['q'][::5], table['dq'][::5]))
    assert RATED_SPEED * D >= 20 * fastest
    # 4. the slider-cable mode at the prototype's, within 1 %
    omega = math.sqrt(cables.stiffness / float(drive.reflected_mass[0]))
    omega_prototype = math.sqrt(5.0e4 / float(prototype.reflected_mass[0]))
    assert omega == pytest.approx(omega_prototype, rel=0.01)
