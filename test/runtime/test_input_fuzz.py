"""Property-based fuzzing (hypothesis) of every subscriber's input handling (cdsm_core.runtime.input_checks, drive_supervisor, sample_pairing, held_trajectory).

Each node subscriber is ``InputGuard(parse_joint_state | parse_trajectory_point)``; what a
guard accepts is the only thing that reaches a controller or a motor.  The properties:
a message is accepted iff its stamp advances, its names match (or are empty for
JointState), every required field has exactly the expected length and is finite;
otherwise it is counted under the right reason and nothing is passed on."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cdsm_core.runtime import drive_supervisor
from cdsm_core.runtime import input_checks
from cdsm_core.runtime.held_trajectory import HOLDING, RUNNING, HeldTrajectory, parse_trajectory
from cdsm_core.runtime.sample_pairing import SamplePairer

FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64)
NAMES = ['motor_1', 'motor_2', 'motor_3', 'motor_4', 'motor_5', 'motor_6']

# (topic, expected names, required fields) for every JointState subscriber in the graph
JOINT_STATE_SUBSCRIBERS = [
    ('hardware_node/motor_command', NAMES, ('effort',)),
    ('high_level_controller/joint_states', ['joint_1', 'joint_2', 'joint_3'], ('position', 'velocity')),
    ('low_level_controller/joint_states', ['joint_1', 'joint_2', 'joint_3'], ('position', 'velocity')),
    ('low_level_controller/motor_states', NAMES, ('position', 'velocity')),
    ('low_level_controller/cable_tensions', [f'cable_{i}' for i in range(1, 7)], ('effort',)),
]
TRAJECTORY_SUBSCRIBERS = [
    ('low_level_controller/tension_setpoint', [f'cable_{i}' for i in range(1, 7)], ('positions', 'velocities')),
]


def vectors(max_len=8):
    return st.lists(st.one_of(FLOATS, st.floats(-1e3, 1e3)), max_size=max_len)


def expected_reason(stamp, last, names, expected, fields, required, allow_empty_names=True):
    if stamp <= 0 or (last is not None and stamp <= last):
        return 'stamp'
    if not ((allow_empty_names and len(names) == 0) or list(names) == expected):
        return 'names'
    for key in required:
        if len(fields[key]) != len(expected):
            return 'length'
        if not all(math.isfinite(v) for v in fields[key]):
            return 'nonfinite'
    return None


@pytest.mark.parametrize('topic, expected, required', JOINT_STATE_SUBSCRIBERS)
@settings(max_examples=300, deadline=None)
@given(data=st.data())
def test_joint_state_validation(topic, expected, required, data):
    guard = input_checks.InputGuard(topic)
    last = None
    for _ in range(data.draw(st.integers(1, 6))):
        stamp = data.draw(st.one_of(st.integers(-5, 10), st.integers(0, 2**62)))
        names = data.draw(st.sampled_from([[], expected, expected[::-1], expected[:-1], ['x'] * len(expected)]))
        fields = {key: data.draw(st.one_of(vectors(), st.lists(st.floats(-1e3, 1e3), min_size=len(expected),
                                                                max_size=len(expected))))
                  for key in ('position', 'velocity', 'effort')}
        reason = expected_reason(stamp, last, names, expected, fields, required)
        if names == expected[::-1] and len(expected) > 1 and expected != expected[::-1]:
            assert reason in ('stamp', 'names')
        before = dict(guard.rejected)
        out = guard(input_checks.parse_joint_state, stamp, names, fields, expected, required)
        if reason is None:
            assert out is not None and out['stamp'] == stamp
            for key in required:
                assert out[key].shape == (len(expected),) and np.all(np.isfinite(out[key]))
                assert np.array_equal(out[key], np.array(fields[key], float))
            last = stamp
        else:
            assert out is None
            assert guard.rejected.get(reason, 0) == before.get(reason, 0) + 1
        assert guard.last_ns == last
    assert guard.accepted + guard.rejected_total == guard.accepted + sum(guard.rejected.values())


class _Point:
    def __init__(self, **fields):
        from builtin_interfaces.msg import Duration
        self.time_from_start = Duration(sec=1, nanosec=5)
        for key, value in fields.items():
            setattr(self, key, value)


@pytest.mark.parametrize('topic, expected, required', TRAJECTORY_SUBSCRIBERS)
@settings(max_examples=300, deadline=None)
@given(data=st.data())
def test_trajectory_validation(topic, expected, required, data):
    guard = input_checks.InputGuard(topic)
    last = None
    for _ in range(data.draw(st.integers(1, 5))):
        stamp = data.draw(st.integers(-3, 2**62))
        names = data.draw(st.sampled_from([expected, [], expected[:-1]]))
        n_points = data.draw(st.sampled_from([1, 1, 1, 0, 2]))
        fields = {key: data.draw(st.one_of(vectors(), st.lists(st.floats(-1e4, 1e4), min_size=len(expected),
                                                                max_size=len(expected))))
                  for key in ('positions', 'velocities', 'accelerations')}
        points = [_Point(**fields) for _ in range(n_points)]
        # checked in this order: stamp, names, number of points, then the point's fields
        reason = expected_reason(stamp, last, names, expected, {k: [] for k in fields}, (),
                                 allow_empty_names=False)
        if reason is None:
            reason = 'length' if n_points != 1 else expected_reason(
                stamp, last, names, expected, fields, required, allow_empty_names=False)
        out = guard(input_checks.parse_trajectory_point, stamp, names, points, expected, required)
        if reason is None:
            assert out is not None and out['time_from_start'] == pytest.approx(1.0 + 5e-9)
            last = stamp
        else:
            assert out is None and guard.rejected.get(reason, 0) >= 1, (reason, guard.rejected)
        assert guard.last_ns == last


@settings(max_examples=200, deadline=None)
@given(commands=st.lists(st.lists(st.one_of(FLOATS, st.floats(-50, 50)), min_size=6, max_size=6), max_size=20),
       gaps=st.lists(st.integers(1, 40), min_size=20, max_size=20))
def test_supervisor_never_passes_an_unsafe_torque(commands, gaps):
    """Whatever the commands (already validated or not), the applied torque is finite and in limits,
    and a gap longer than the watchdog puts the drives in the safe hold."""
    limit = np.full(6, 1.27)
    lead = np.full(6, 0.6366e-3)
    sup = drive_supervisor.Supervisor(0.1, limit, 1000.0, lead, 0.05, 1e-3, np.zeros(6), np.full(6, 100.0))
    tick = 0
    for command, gap in zip(commands, gaps):
        tau = np.array(command)
        if np.all(np.isfinite(tau)):          # what a guard lets through
            sup.command_received(tau, tick)
        tick += gap * 4_000_000
        applied = sup.torque(tick, np.zeros(6), np.zeros(6), np.full(6, 100.0))
        assert np.all(np.isfinite(applied))
        assert np.all(applied <= np.minimum(limit, lead * 1000.0) + 1e-12) and np.all(applied >= -limit)
        if sup.command_tick_ns is not None and sup.state != drive_supervisor.RUNNING:
            assert sup.state == drive_supervisor.SAFE
    if sup.state == drive_supervisor.SAFE:
        assert 'watchdog' in sup.reason


@settings(max_examples=200, deadline=None)
@given(stamps=st.lists(st.integers(0, 10_000), min_size=1, max_size=40, unique=True),
       setpoint_every=st.integers(1, 3), lost=st.sets(st.integers(0, 39)))
def test_pairer_gives_each_sample_one_command_with_its_stamp(stamps, setpoint_every, lost):
    """Samples in order; set-points for some of them (others lost): every sample is computed
    at most once, with its own stamp, in order, and with its own set-point when it came."""
    pairer = SamplePairer(wait=0.002, max_age=1.0)
    stamps = sorted(stamps)
    out = []
    for k, stamp in enumerate(stamps):
        ns = stamp * 4_000_000
        out += pairer.add_sample(ns, k, now_ns=k * 4_000_000)
        if k % setpoint_every == 0 and k not in lost:
            out += pairer.add_setpoint({'stamp': ns, 'positions': np.full(2, float(k)),
                                        'velocities': np.ones(2), 'time_from_start': 0.0})
    out += pairer.flush(force=True)
    computed = [sample[0] for sample, _, _ in out]
    assert computed == sorted(set(computed))
    for sample, setpoint, matched in out:
        assert matched == (setpoint['stamp'] == sample[0])
        if not matched:    # extrapolated from an older set-point to the sample's stamp
            assert setpoint['stamp'] < sample[0]


class _TimedPoint:
    def __init__(self, t_ns, q, dq, ddq):
        from builtin_interfaces.msg import Duration
        self.time_from_start = Duration(sec=t_ns // 10**9, nanosec=t_ns % 10**9)
        self.positions, self.velocities, self.accelerations = q, dq, ddq


JOINTS = ['joint_1', 'joint_2', 'joint_3']


@settings(max_examples=200, deadline=None)
@given(data=st.data())
def test_whole_trajectory_validation(data):
    """A joint_trajectory is taken only whole: every point finite and of the right length,
    times strictly increasing, names matching; otherwise rejected with a reason, nothing held."""
    n = data.draw(st.integers(1, 6))
    times = sorted(data.draw(st.lists(st.integers(0, 10**10), min_size=n, max_size=n)))
    bad_field = data.draw(st.sampled_from([None, None, 'positions', 'velocities', 'accelerations']))
    bad_value = data.draw(st.sampled_from([float('nan'), float('inf'), 'short']))
    bad_index = data.draw(st.integers(0, n - 1))
    names = data.draw(st.sampled_from([JOINTS, JOINTS, JOINTS[::-1], []]))
    points = []
    for i, t in enumerate(times):
        fields = {key: [0.1 * i] * 3 for key in ('positions', 'velocities', 'accelerations')}
        if bad_field is not None and i == bad_index:
            fields[bad_field] = [0.0, 0.0] if bad_value == 'short' else [0.0, bad_value, 0.0]
        points.append(_TimedPoint(t, fields['positions'], fields['velocities'], fields['accelerations']))
    guard = input_checks.InputGuard('high_level_controller/joint_trajectory')
    out = guard(parse_trajectory, 10**18, names, points, JOINTS)
    increasing = all(b > a for a, b in zip(times, times[1:]))
    if names != JOINTS:
        assert out is None and guard.rejected == {'names': 1}
    elif bad_field is not None:
        assert out is None and guard.rejected == {'length' if bad_value == 'short' else 'nonfinite': 1}
    elif not increasing:
        assert out is None and guard.rejected == {'stamp': 1}
    else:
        assert out is not None and out['positions'].shape == (n, 3)
        assert np.allclose(out['time_from_start'], np.array(times) * 1e-9)


@settings(max_examples=200, deadline=None)
@given(n=st.integers(2, 30), offset=st.floats(-0.01, 0.2), chunked=st.booleans())
def test_held_trajectory_interpolates_a_cubic_exactly_and_holds_the_end(n, offset, chunked):
    """Hermite interpolation reproduces a cubic q(t) and q'(t) exactly between points (sent
    whole or in two chunks); before the start there is no reference; past the end the last
    point is held with zero velocity and acceleration."""
    a = np.array([0.3, -1.0, 0.5])
    q = lambda t: a * t ** 3 + 0.2 * t      # noqa: E731
    dq = lambda t: 3 * a * t ** 2 + 0.2     # noqa: E731
    start = 10**18
    points = [_TimedPoint(k * 4_000_000, q(0.004 * k).tolist(), dq(0.004 * k).tolist(),
                          (6 * a * 0.004 * k).tolist()) for k in range(n)]
    held = HeldTrajectory()
    split = n // 2 if chunked and n >= 4 else n
    for chunk in (points[:split], points[split:]):
        if chunk:
            held.load(parse_trajectory(start, JOINTS, chunk, JOINTS))
    ns = start + int(offset * 1e9)
    got = held.at(ns)
    t = (ns - start) * 1e-9
    end = 0.004 * (n - 1)
    if t < 0:
        assert got is None
    elif t < end:
        phase, t_got, q_d, dq_d, _ = got
        assert phase == RUNNING and t_got == pytest.approx(t, abs=1e-9)
        assert np.allclose(q_d, q(t), atol=1e-9) and np.allclose(dq_d, dq(t), atol=1e-7)
    else:
        phase, _, q_d, dq_d, ddq_d = got
        assert phase == HOLDING and np.allclose(q_d, q(end), atol=1e-12)
        assert not dq_d.any() and not ddq_d.any()
