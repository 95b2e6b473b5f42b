"""The prototype is force-closed along the whole experiment path, with a margin."""
from pathlib import Path

import numpy as np
import pytest

from cdsm_core import load_robot
from cdsm_core.model.closure import box_margin, path_closure, tension_margin
from cdsm_core.control.trajectory import load_path

ROOT = Path(__file__).resolve().parents[2]
# Torque head-room around the nominal inverse dynamics for feedback and model error
# [N m]: about half the gravity torque at joint 1 and several times that at joints 2-3.
BOX = (10.0, 5.0, 2.0)


@pytest.fixture(scope='module')
def setup():
    robot = load_robot(ROOT / 'config' / 'robot.yaml')
    return robot, load_path(ROOT / 'config' / 'experiment.yaml', robot)


def test_margin_closed_form():
    # Two antagonistic cables on one joint, arms +-0.1 m: mu = 0.1 (t1 - t2).
    J = np.array([[0.1, -0.1]])
    # mu = 0 -> t1 = t2, best centred at 55 N in [10, 100]: margin 45 N.
    assert tension_margin(J, np.array([0.0]), 10.0, 100.0) == pytest.approx(45.0)
    # mu = 5 N m -> t1 - t2 = 50: margin (90 - 50) / 2 = 20 N.
    assert tension_margin(J, np.array([5.0]), 10.0, 100.0) == pytest.approx(20.0)
    assert tension_margin(J, np.array([10.0]), 10.0, 100.0) < 0  # 100 N difference impossible
    assert box_margin(J, np.array([0.0]), 10.0, 100.0, [5.0]) == pytest.approx(20.0)


def test_force_closed_along_experiment_path(setup):
    robot, trajectory = setup
    result = path_closure(robot, trajectory.table(0.05), BOX)
    assert result['min_margin'] > 50.0, result


def test_force_closed_at_initial_error(setup):
    """The run starts 0.15 rad off the path, at rest: the arm must be holdable there too."""
    robot, trajectory = setup
    for shift in np.linspace(0.0, 0.15, 4):
        q = trajectory.q0 + shift
        margin = box_margin(robot.structure_matrix(q), robot.gravity(q), robot.cables.tension_min,
                            robot.cables.tension_max, BOX)
        assert margin > 50.0
