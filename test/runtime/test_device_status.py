"""Per-device diagnostics (cdsm_core/runtime/device_status.py): each drive, load cell and
encoder goes WARN on its fault, back to OK in the next window without it, STALE when its
source stops; the frequency check against the 250 Hz nominal."""
from pathlib import Path

import numpy as np
import pytest

from cdsm_core import load_robot
from cdsm_core.runtime.device_status import OK, STALE, WARN, DeviceMonitor

ROBOT = load_robot(Path(__file__).resolve().parents[2] / 'config' / 'robot.yaml')
PERIOD_NS = 4_000_000


def _feed(monitor, start_ns, seconds, rate_hz=250.0, tension=None, torque=None, q=None, sources='all'):
    """Samples at rate_hz from start_ns for `seconds`; returns the next stamp."""
    step = int(1e9 / rate_hz)
    stamp = start_ns
    for _ in range(int(round(seconds * rate_hz))):
        stamp += step
        kinds = {'joints', 'tensions', 'torques'} if sources == 'all' else set(sources)
        monitor.sample(stamp,
                       (np.zeros(ROBOT.n) if q is None else q) if 'joints' in kinds else None,
                       np.zeros(ROBOT.n) if 'joints' in kinds else None,
                       (np.full(ROBOT.m, 150.0) if tension is None else tension) if 'tensions' in kinds else None,
                       (np.full(ROBOT.m, 0.1) if torque is None else torque) if 'torques' in kinds else None)
    return stamp


def _levels(statuses):
    return {s.hardware_id: s.level for s in statuses}


def test_one_status_per_device_with_its_own_hardware_id():
    monitor = DeviceMonitor(ROBOT)
    now = _feed(monitor, 0, 1.0)
    statuses = monitor.statuses(now)
    ids = [s.hardware_id for s in statuses]
    assert len(statuses) == 2 * ROBOT.m + ROBOT.n == len(set(ids))
    assert {'drive:motor_1', 'load_cell:cable_6', 'encoder:joint_3'} <= set(ids)
    assert all(s.level == OK and s.message == 'ok' for s in statuses), [(s.name, s.message) for s in statuses]
    assert statuses[0].name == 'cdsm: drive motor_1'
    assert float(statuses[0].values['frequency_hz']) == pytest.approx(250.0, rel=0.01)


@pytest.mark.parametrize('device, fault, expected', [
    ('load_cell:cable_3', {'tension': np.array([150, 150, 900.0, 150, 150, 150])}, 'tension above 800 N'),
    ('load_cell:cable_1', {'tension': np.array([5.0, 150, 150, 150, 150, 150])}, 'tension below 20 N'),
    ('drive:motor_2', {'torque': np.array([0.1, -1.27, 0.1, 0.1, 0.1, 0.1])}, 'torque at its limit'),
    ('encoder:joint_2', {'q': np.array([0.0, np.nan, 0.0])}, 'non-finite reading'),
])
def test_warn_on_the_fault_then_ok_when_it_clears(device, fault, expected):
    monitor = DeviceMonitor(ROBOT)
    now = _feed(monitor, 0, 1.0)
    assert set(_levels(monitor.statuses(now)).values()) == {OK}
    now = _feed(monitor, now, 0.5)
    now = _feed(monitor, now, 0.1, **fault)          # the fault for 100 ms of the window
    now = _feed(monitor, now, 0.4)
    statuses = {s.hardware_id: s for s in monitor.statuses(now)}
    assert statuses[device].level == WARN, statuses[device]
    assert expected in statuses[device].message
    assert all(s.level == OK for k, s in statuses.items() if k != device)   # only that device
    now = _feed(monitor, now, 1.0)                   # a window without the fault
    statuses = {s.hardware_id: s for s in monitor.statuses(now)}
    assert statuses[device].level == OK, statuses[device]
    assert statuses[device].values['faults_total'] == 25          # counted since start, not latched


def test_stale_when_a_source_stops_and_ok_when_it_returns():
    monitor = DeviceMonitor(ROBOT)
    now = _feed(monitor, 0, 1.0)
    monitor.statuses(now)
    now = _feed(monitor, now, 1.0, sources=('tensions', 'torques'))   # the encoders go quiet
    levels = _levels(monitor.statuses(now))
    assert all(levels[f'encoder:{j}'] == STALE for j in ROBOT.joint_names)
    assert all(levels[f'load_cell:{c}'] == OK for c in ROBOT.cable_names)
    assert all(levels[f'drive:motor_{i + 1}'] == OK for i in range(ROBOT.m))
    now += 2_000_000_000                                              # everything stops
    assert set(_levels(monitor.statuses(now)).values()) == {STALE}
    start = now
    now = _feed(monitor, now, 1.0)
    monitor.statuses(start + 4 * PERIOD_NS)                           # short window: not judged
    assert set(_levels(monitor.statuses(now)).values()) == {OK}


def test_never_seen_is_stale():
    monitor = DeviceMonitor(ROBOT)
    statuses = monitor.statuses(10**9)
    assert {s.level for s in statuses} == {STALE}
    assert 'never' in statuses[0].message


@pytest.mark.parametrize('rate, level, word', [(250.0, OK, ''), (230.0, OK, ''), (200.0, WARN, 'too low'),
                                               (300.0, WARN, 'too high')])
def test_frequency_against_the_250_hz_nominal(rate, level, word):
    monitor = DeviceMonitor(ROBOT)
    now = _feed(monitor, 0, 1.0, rate_hz=rate)
    statuses = monitor.statuses(now)
    assert {s.level for s in statuses} == {level}
    assert all(word in s.message for s in statuses)
