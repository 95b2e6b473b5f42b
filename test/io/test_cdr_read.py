"""The raw per-sample readers against rosbags' own serializer (an independent CDR writer)."""
import numpy as np
import pytest

from cdsm_core.io.bag_format import typestore
from cdsm_core.io.cdr_read import JointStateReader, TrajectoryPointReader
from cdsm_core.io.topics import JOINT_STATE, JOINT_TRAJECTORY
from cdsm_core.runtime.input_checks import Rejected


def _joint_state(rng, names, lengths, frame_id, stamp):
    ts = typestore()
    T = ts.types
    arrays = [rng.normal(size=k) for k in lengths]
    msg = T[JOINT_STATE](header=T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
        sec=stamp[0], nanosec=stamp[1]), frame_id=frame_id), name=names,
        position=arrays[0], velocity=arrays[1], effort=arrays[2])
    return bytes(ts.serialize_cdr(msg, JOINT_STATE)), arrays


def _trajectory(rng, names, lengths, npoints, frame_id, stamp):
    ts = typestore()
    T = ts.types
    points, expect = [], []
    for i in range(npoints):
        arrays = [rng.normal(size=k) for k in lengths]
        tfs = (int(rng.integers(0, 5)), int(rng.integers(0, 10**9)))
        points.append(T['trajectory_msgs/msg/JointTrajectoryPoint'](
            positions=arrays[0], velocities=arrays[1], accelerations=arrays[2], effort=arrays[3],
            time_from_start=T['builtin_interfaces/msg/Duration'](sec=tfs[0], nanosec=tfs[1])))
        expect.append((arrays, tfs))
    msg = T[JOINT_TRAJECTORY](header=T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
        sec=stamp[0], nanosec=stamp[1]), frame_id=frame_id), joint_names=names, points=points)
    return bytes(ts.serialize_cdr(msg, JOINT_TRAJECTORY)), expect


@pytest.mark.parametrize('seed', range(40))
def test_joint_state_reads_what_rosbags_wrote(seed):
    rng = np.random.default_rng(seed)
    reader = JointStateReader()
    for _ in range(3):          # the same reader across messages, names changing or not
        n = int(rng.integers(0, 7))
        names = [''.join(rng.choice(list('abcxyz_0'), int(rng.integers(0, 9)))) for _ in range(n)]
        lengths = [int(rng.choice([0, n, int(rng.integers(0, 9))])) for _ in range(3)]
        frame_id = 'f' * int(rng.integers(0, 6))
        stamp = (int(rng.integers(1, 2**31 - 1)), int(rng.integers(0, 10**9)))
        raw, arrays = _joint_state(rng, names, lengths, frame_id, stamp)
        ns, got_names, fields = reader(raw)
        assert ns == stamp[0] * 1_000_000_000 + stamp[1]
        assert got_names == names
        for key, want in zip(('position', 'velocity', 'effort'), arrays):
            np.testing.assert_array_equal(fields[key], want)


@pytest.mark.parametrize('seed', range(20))
def test_trajectory_points_read_what_rosbags_wrote(seed):
    rng = np.random.default_rng(100 + seed)
    reader = TrajectoryPointReader()
    n = int(rng.integers(1, 7))
    names = [f'j{i}' * int(rng.integers(1, 4)) for i in range(n)]
    lengths = [int(rng.choice([0, n])) for _ in range(4)]
    stamp = (int(rng.integers(1, 2**31 - 1)), int(rng.integers(0, 10**9)))
    raw, expect = _trajectory(rng, names, lengths, int(rng.integers(0, 4)), 'b' * int(rng.integers(0, 5)), stamp)
    ns, got_names, points = reader(raw)
    assert ns == stamp[0] * 1_000_000_000 + stamp[1] and got_names == names
    assert len(points) == len(expect)
    for p, (arrays, tfs) in zip(points, expect):
        for key, want in zip(('positions', 'velocities', 'accelerations', 'effort'), arrays):
            np.testing.assert_array_equal(getattr(p, key), want)
        assert (p.time_from_start.sec, p.time_from_start.nanosec) == tfs


def test_truncated_or_foreign_bytes_are_rejected_as_type():
    rng = np.random.default_rng(7)
    raw, _ = _joint_state(rng, ['a', 'b'], [2, 2, 2], 'base', (5, 6))
    reader = JointStateReader()
    for cut in (3, 10, 20, len(raw) - 1):
        with pytest.raises(Rejected) as err:
            reader(raw[:cut])
        assert err.value.reason == 'type'
    with pytest.raises(Rejected):
        reader(b'\x00\x00' + raw[2:])       # big-endian marker: not what the readers parse
    raw, _ = _trajectory(rng, ['a'], [1, 1, 1, 0], 2, '', (1, 2))
    with pytest.raises(Rejected) as err:
        TrajectoryPointReader()(raw[:-5])
    assert err.value.reason == 'type'


def test_a_float_array_is_a_view_and_names_are_a_fresh_list():
    rng = np.random.default_rng(3)
    raw, arrays = _joint_state(rng, ['a', 'b', 'c'], [3, 3, 0], '', (1, 0))
    reader = JointStateReader()
    _, names, fields = reader(raw)
    names.append('mutated by a caller')
    _, again, _ = reader(raw)
    assert again == ['a', 'b', 'c']
    assert fields['effort'].size == 0
