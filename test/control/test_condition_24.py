"""Theorem 2's sufficient condition (24) (cdsm_core.control.adaptive.condition_24), on the
closed-form cases the condition itself states, and on the law built from a config."""
import numpy as np

from cdsm_core import load_robot
from cdsm_core.control import registry
from cdsm_core.control.adaptive import condition_24
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_each_branch_of_24():
    F = [0.5, 0.5, 0.5]
    assert condition_24([0.8, 1.0, 0.51], [5.0, 0.1, 1e-6], F) == []          # 1/2 < alpha <= 1: any K_D > 0
    assert len(condition_24([0.5, 0.8, 0.8], [5.0, 5.0, 5.0], F)) == 1        # alpha = 1/2 is not > 1/2
    assert len(condition_24([0.8, 0.8, 0.8], [5.0, 0.0, 5.0], F)) == 1        # K_D = 0 with alpha <= 1
    # alpha = 2 > 1: K_D < F / (alpha - 1) = 0.5
    assert condition_24([2.0, 2.0, 2.0], [0.49, 0.49, 0.49], F) == []
    found = condition_24([2.0, 2.0, 2.0], [0.49, 0.5, 0.51], F)
    assert [line.split(':')[0] for line in found] == ['joint 2', 'joint 3'] and '0.5' in found[0]


def test_the_law_reports_the_gains_in_force():
    robot = load_robot(ROOT / 'config' / 'robot.yaml')
    law = registry.make('theorem2', robot, ROOT / 'config' / 'controllers.yaml')
    assert law.outside_condition_24 == []             # the default: Lambda = 1, K_D > 0
    law.Lambda = np.full(3, 3.97)                      # the campaign's tuned Lambda
    assert len(law.outside_condition_24) == 3          # with K_D [20, 4, 0.3] >> F / 2.97 = 0.17
