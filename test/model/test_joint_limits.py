"""The joint limits of every robot config hold what their comments claim (config/robot.yaml,
config/planar2/robot.yaml, cdsm_core/model/generated.py): the path fits inside with room,
no cable's arm flips sign inside, the arm held still anywhere inside is force-closed, the
velocity keeps every cable under half the drives' rated slider speed and the acceleration
is one the cables can give each joint alone (independent LPs: cdsm_core.model.closure)."""
import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from cdsm_core import generated_robot, load_robot
from cdsm_core.config import load_yaml
from cdsm_core.control.trajectory import load_path
from cdsm_core.model.closure import box_margin

ROOT = Path(__file__).resolve().parents[2]
#: the slider speed at the motor's rated speed (robot.yaml: 3000 rpm assumed) x D, halved
CABLE_SPEED = 0.5 * 3000 * 2 * math.pi / 60 * 0.6366e-3
ROBOTS = {
    # robot file, experiment file, torque box [N m], widening over the path [rad] (lower, upper)
    'prototype': ('robot.yaml', 'experiment.yaml', (10.0, 5.0, 2.0), ((0.25,) * 3, (0.25,) * 3)),
    'planar2': ('planar2/robot.yaml', 'planar2/experiment.yaml', None, ((0.25, 0.25), (0.25, 0.10))),
}


@pytest.fixture(scope='module', params=sorted(ROBOTS))
def arm(request):
    robot_file, experiment_file, box, widening = ROBOTS[request.param]
    robot = load_robot(ROOT / 'config' / robot_file)
    trajectory = load_path(ROOT / 'config' / experiment_file, robot)
    if box is None:
        box = tuple(load_yaml(ROOT / 'config' / experiment_file)['closure']['torque_box'])
    return request.param, robot, trajectory, trajectory.table(0.02), np.array(box), widening


def grid(limits, points=3):
    return [np.array(q) for q in itertools.product(*[np.linspace(a, b, points)
                                                      for a, b in zip(limits.lower, limits.upper)])]


def test_the_path_and_its_initial_offset_fit_inside_with_room(arm):
    name, robot, trajectory, table, _, (below, above) = arm
    limits = robot.joint_limits
    q = np.vstack([table['q'], trajectory.q0 + trajectory.spec.initial_offset])
    assert np.all(q.min(axis=0) - limits.lower >= np.array(below) - 1e-9), (q.min(axis=0), limits.lower)
    assert np.all(limits.upper - q.max(axis=0) >= np.array(above) - 1e-9), (q.max(axis=0), limits.upper)
    # the rates: at least 1.3x the path's
    assert np.all(limits.velocity >= 1.3 * np.abs(table['dq']).max(axis=0))
    assert np.all(limits.acceleration >= 10.0 * np.abs(table['ddq']).max(axis=0))


def test_no_cable_arm_flips_sign_within_a_margin_beyond_the_limits(arm):
    """Sweeping each joint alone from 0.1 rad below its range to 0.1 rad above (the others at
    the middle), every cable that crosses it keeps the sign of its arm and at least a third
    of its size at the middle: the guides never meet inside."""
    _, robot, *_ = arm
    limits = robot.joint_limits
    for k in range(robot.n):
        middle = robot.structure_matrix(limits.middle, 0.0)[k]
        crossing = np.abs(middle) > 1e-9
        for angle in np.linspace(limits.lower[k] - 0.1, limits.upper[k] + 0.1, 41):
            q = limits.middle.copy()
            q[k] = angle
            arms = robot.structure_matrix(q, 0.0)[k]
            assert np.all(arms[crossing] * np.sign(middle[crossing]) > np.abs(middle[crossing]) / 3), (k, angle)


def test_held_still_anywhere_inside_the_arm_is_force_closed(arm):
    name, robot, _, _, box, _ = arm
    bounds = robot.cables.tension_min, robot.cables.tension_max
    margins = [box_margin(robot.structure_matrix(q), robot.gravity(q), *bounds, box) for q in grid(robot.joint_limits)]
    assert min(margins) > {'prototype': 40.0, 'planar2': 100.0}[name], min(margins)


def test_the_velocity_limit_keeps_every_cable_under_half_the_rated_slider_speed(arm):
    _, robot, *_ = arm
    limits = robot.joint_limits
    speeds = [np.abs(robot.structure_matrix(q, 0.0)).T @ limits.velocity for q in grid(limits, 5)]
    assert np.max(speeds) <= CABLE_SPEED, np.max(speeds)


def test_the_cables_give_each_joint_alone_its_acceleration_limit_and_not_much_more(arm):
    """At rest anywhere in the box, q'' = +-a_k e_k leaves the torque box force-closed within
    the tension bounds; at the worst corner 1.35 a_k does not for some joint direction (the
    limits are ~80 % of what the cables give, not far below it)."""
    name, robot, _, _, box, _ = arm
    limits = robot.joint_limits
    bounds = robot.cables.tension_min, robot.cables.tension_max
    for q in grid(limits):
        J, g, M = robot.structure_matrix(q), robot.gravity(q), robot.mass_matrix(q)
        for k in range(robot.n):
            for sign in (1.0, -1.0):
                assert box_margin(J, g + sign * limits.acceleration[k] * M[:, k], *bounds, box) >= 0.0, (q, k, sign)
    corner = {'prototype': np.array([-0.15, -0.60, -0.45]), 'planar2': np.array([0.80, -0.55])}[name]
    J, g, M = robot.structure_matrix(corner), robot.gravity(corner), robot.mass_matrix(corner)
    for k in range(robot.n):
        assert min(box_margin(J, g + sign * 1.35 * limits.acceleration[k] * M[:, k], *bounds, box)
                   for sign in (1.0, -1.0)) < 0.0, k


@pytest.mark.parametrize('n', [2, 3])
def test_the_generated_family_limits(n):
    robot = generated_robot(n)
    limits = robot.joint_limits
    bounds = robot.cables.tension_min, robot.cables.tension_max
    poses = grid(limits)
    for q in poses:
        J, g, M = robot.structure_matrix(q), robot.gravity(q), robot.mass_matrix(q)
        assert box_margin(J, g, *bounds, np.zeros(n)) > 0.0
        for k in range(n):
            for sign in (1.0, -1.0):
                assert box_margin(J, g + sign * limits.acceleration[k] * M[:, k], *bounds, np.zeros(n)) > 0.0
        assert np.all(np.abs(robot.structure_matrix(q, 0.0)).T @ limits.velocity <= CABLE_SPEED * (1 + 1e-9))
    # the arms keep their signs over the whole range (the guides meet at twice it)
    signs = np.sign(robot.structure_matrix(np.zeros(n), 0.0))
    for q in poses:
        J0 = robot.structure_matrix(q, 0.0)
        assert np.all((np.sign(J0) == signs) | (signs == 0))
