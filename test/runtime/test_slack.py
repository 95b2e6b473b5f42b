"""Slack is a fault: a cable below the floor for longer than the slack time while running
makes the supervisor react (cdsm_core.runtime.drive_supervisor)."""
import numpy as np
import pytest

from cdsm_core.model.robot_file import load_robot
from cdsm_core.runtime.drive_supervisor import RUNNING, SAFE, SupervisorSettings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PERIOD = 4_000_000


@pytest.fixture(scope='module')
def robot():
    return load_robot(ROOT / 'config' / 'robot.yaml')


def running(robot, **settings):
    sup = SupervisorSettings(**settings).supervisor(robot, np.zeros(robot.m), np.full(robot.m, 150.0))
    sup.command_received(np.full(robot.m, 0.1), 0, 0)
    return sup


def run(sup, robot, slack_ticks, low=2.0, cable=3):
    for k in range(1, 40):
        tension = np.full(robot.m, 150.0)
        if k <= slack_ticks:
            tension[cable] = low
        sup.command_received(np.full(robot.m, 0.1), k * PERIOD, k * PERIOD)
        sup.torque(k * PERIOD, np.zeros(robot.m), np.zeros(robot.m), tension)


def test_a_slack_cable_for_longer_than_the_slack_time_quick_stops_naming_it(robot):
    sup = running(robot, slack_reaction='quick_stop')
    run(sup, robot, slack_ticks=12)
    assert sup.state == SAFE and sup.trips == 1 and sup.slack_events == 1
    assert 'cable_4' in sup.reason and 'slack' in sup.reason


def test_a_short_dip_is_not_a_fault(robot):
    sup = running(robot, slack_reaction='quick_stop')
    run(sup, robot, slack_ticks=9)          # 36 ms below the floor: under the 40 ms slack time
    assert sup.state == RUNNING and sup.slack_events == 0


def test_warn_counts_and_keeps_running(robot):
    sup = running(robot)                    # the default
    run(sup, robot, slack_ticks=30)
    assert sup.state == RUNNING and sup.slack_events == 1 and 'cable_4' in sup.slack_reason


def test_a_floor_of_zero_turns_it_off(robot):
    sup = running(robot, slack_floor=0.0)
    run(sup, robot, slack_ticks=30, low=-1.0)
    assert sup.state == RUNNING and sup.slack_events == 0
