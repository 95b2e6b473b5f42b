"""A message stamped ahead of the receiver's clock is refused and never becomes the order
reference; set-points are range-checked (cdsm_core.runtime.input_checks)."""
import numpy as np
import pytest

from cdsm_core.runtime.input_checks import (InputGuard, Rejected, parse_joint_state, parse_tension_setpoint)

PERIOD = 4_000_000
NAMES = ['cable_1', 'cable_2']


class FakeClock:
    def __init__(self, ns):
        self.ns = ns

    def __call__(self):
        return self.ns


def feed(guard, clock, stamps):
    accepted = 0
    for stamp in stamps:
        clock.ns = max(clock.ns, stamp)          # a genuine sample is received at or after its tick
        parsed = guard(parse_joint_state, stamp, NAMES, {'effort': [100.0, 100.0]}, NAMES, ('effort',))
        accepted += parsed is not None
    return accepted


@pytest.mark.parametrize('ahead_s', [2.0, 0.5, 0.021])
def test_one_message_stamped_ahead_is_refused_and_the_genuine_samples_go_on(ahead_s):
    clock = FakeClock(10**18)
    guard = InputGuard('cable_tensions', max_ahead=0.02, clock=clock)
    start = clock.ns
    assert feed(guard, clock, [start]) == 1
    rogue = start + int(ahead_s * 1e9)
    assert guard(parse_joint_state, rogue, NAMES, {'effort': [1.0, 1.0]}, NAMES, ('effort',)) is None
    assert guard.rejected == {'future': 1}
    genuine = [start + k * PERIOD for k in range(1, 501)]
    assert feed(guard, clock, genuine) == 500          # none refused as out of order
    assert guard.last_ns == genuine[-1]


def test_without_the_clock_check_one_message_ahead_refuses_what_follows():
    """The hole the check closes: the order reference trusts the newest stamp seen."""
    clock = FakeClock(10**18)
    guard = InputGuard('cable_tensions')
    start = clock.ns
    feed(guard, clock, [start])
    guard(parse_joint_state, start + 2 * 10**9, NAMES, {'effort': [1.0, 1.0]}, NAMES, ('effort',))
    genuine = [start + k * PERIOD for k in range(1, 501)]
    assert feed(guard, clock, genuine) == 0
    assert guard.rejected['stamp'] == 500


def test_a_message_just_inside_the_tolerance_costs_at_most_the_tolerance():
    clock = FakeClock(10**18)
    guard = InputGuard('cable_tensions', max_ahead=0.02, clock=clock)
    start = clock.ns
    feed(guard, clock, [start])
    assert guard(parse_joint_state, start + 19 * 10**6, NAMES, {'effort': [1.0, 1.0]}, NAMES, ('effort',))
    genuine = [start + k * PERIOD for k in range(1, 101)]
    refused = 100 - feed(guard, clock, genuine)
    assert refused <= 0.02 * 1e9 // PERIOD              # 19 ms ahead: samples 1-4 look old


class Point:
    def __init__(self, positions, velocities, time_from_start=0.0):
        self.positions, self.velocities = positions, velocities
        sec = int(time_from_start // 1)
        self.time_from_start = type('T', (), {'sec': sec, 'nanosec': int(round((time_from_start - sec) * 1e9))})()


def setpoint(values, tfs=0.0, ns=5 * 10**9, last=None):
    return parse_tension_setpoint(ns, NAMES, [Point(values, [0.0, 0.0], tfs)], NAMES, 20.0, 800.0, last)


def test_set_points_outside_the_planning_bounds_are_refused_naming_the_entry():
    assert np.allclose(setpoint([20.0, 800.0])['positions'], [20.0, 800.0])
    for values, bad in (([-5.0, 100.0], 0), ([100.0, 1e6], 1), ([19.0, 100.0], 0)):
        with pytest.raises(Rejected) as info:
            setpoint(values)
        assert info.value.reason == 'range' and f'positions[{bad}]' in str(info.value)


def test_a_set_point_is_for_its_stamp_plus_time_from_start_within_a_second():
    assert setpoint([100.0, 100.0], tfs=0.004)['stamp'] == 5 * 10**9 + 4_000_000
    with pytest.raises(Rejected) as info:
        setpoint([100.0, 100.0], tfs=10.0)
    assert info.value.reason == 'range'
    with pytest.raises(Rejected):
        setpoint([100.0, 100.0], ns=5 * 10**9, last=5 * 10**9)
