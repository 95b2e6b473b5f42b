"""parse_trajectory_cdr (the high level's raw trajectory subscription) against rclpy's own
serializer and the message-object path, parse_trajectory: the same result for any names,
frame id, lengths and effort, the same Rejected reason and message for each kind of fault."""
import numpy as np
import pytest
from rclpy.serialization import serialize_message
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from cdsm_core.runtime.held_trajectory import parse_trajectory, parse_trajectory_cdr
from cdsm_core.runtime.input_checks import Rejected, stamp_ns


def message(rng, n, points, frame_id='', efforts=None, names=None, stamp=1_700_000_000_123_456_789):
    msg = JointTrajectory(joint_names=[f'joint_{i + 1}' for i in range(n)] if names is None else names)
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 10**9)
    for i in range(points):
        p = JointTrajectoryPoint(positions=rng.normal(size=n).tolist(), velocities=rng.normal(size=n).tolist(),
                                 accelerations=rng.normal(size=n).tolist(),
                                 effort=[] if efforts is None else rng.normal(size=efforts[i % len(efforts)]).tolist())
        p.time_from_start.sec, p.time_from_start.nanosec = divmod(i * 4_000_000 + 1_000, 10**9)
        msg.points.append(p)
    return msg


def both(msg, expected):
    """(outcome of the message-object path, outcome of the CDR path): the dict or the Rejected."""
    out = []
    for call in (lambda: parse_trajectory(stamp_ns(msg.header.stamp), msg.joint_names, msg.points, expected),
                 lambda: parse_trajectory_cdr(serialize_message(msg), expected)):
        try:
            out.append(call())
        except Rejected as error:
            out.append(error)
    return out


def assert_same(a, b):
    if isinstance(a, Rejected):
        assert isinstance(b, Rejected), b
        assert (a.reason, str(a)) == (b.reason, str(b))
        return
    assert not isinstance(b, Rejected), b
    assert a.keys() == b.keys() and a['stamp'] == b['stamp']
    for key in ('time_from_start', 'positions', 'velocities', 'accelerations'):
        assert a[key].shape == b[key].shape and np.array_equal(a[key], b[key]), key


@pytest.mark.parametrize('n', [1, 2, 3, 6])
@pytest.mark.parametrize('frame_id', ['', 'b', 'base', 'world_frame'])
def test_same_result_as_the_message_path_for_any_layout(n, frame_id):
    rng = np.random.default_rng(n * 31 + len(frame_id))
    expected = [f'joint_{i + 1}' for i in range(n)]
    for points, efforts in ((1, None), (2, None), (7, [0, 1, 2, 3]), (50, [n]), (333, None)):
        a, b = both(message(rng, n, points, frame_id, efforts), expected)
        assert not isinstance(a, Rejected), a
        assert_same(a, b)
    a, b = both(message(rng, n, 5, frame_id, names=[]), expected)     # names may be left empty
    assert_same(a, b)


def test_each_fault_gets_the_same_reason_and_message():
    rng = np.random.default_rng(7)
    joints = ['joint_1', 'joint_2', 'joint_3']
    cases = []
    msg = message(rng, 3, 4)
    msg.points[2].velocities = [0.0, 0.0]
    cases.append(('length', msg))
    msg = message(rng, 3, 4)
    msg.points[3].accelerations = [0.0, float('nan'), 0.0]
    cases.append(('nonfinite', msg))
    msg = message(rng, 3, 4)
    msg.points[0].positions = [float('inf'), 0.0, 0.0]
    cases.append(('nonfinite', msg))
    msg = message(rng, 3, 4)
    msg.points[2].time_from_start = msg.points[1].time_from_start
    cases.append(('stamp', msg))
    cases.append(('names', message(rng, 3, 4, names=['joint_1', 'joint_3', 'joint_2'])))
    cases.append(('stamp', message(rng, 3, 4, stamp=0)))
    cases.append(('length', message(rng, 3, 0)))
    cases.append(('length', message(rng, 2, 4, names=joints[:2])))   # 2-vectors with 2 names: names fault first
    for reason, msg in cases:
        a, b = both(msg, joints)
        assert isinstance(a, Rejected), (reason, a)
        assert_same(a, b)


def test_truncated_or_foreign_bytes_are_rejected_not_raised():
    rng = np.random.default_rng(3)
    raw = serialize_message(message(rng, 3, 20, 'base'))
    joints = ['joint_1', 'joint_2', 'joint_3']
    # (rclpy's buffer runs ~7 % past the data: cut well inside it)
    for cut in (0, 3, 11, 40, len(raw) // 2, int(0.9 * len(raw))):
        with pytest.raises(Rejected) as error:
            parse_trajectory_cdr(raw[:cut], joints)
        assert error.value.reason == 'type'
    big_endian = b'\x00\x00' + raw[2:]
    with pytest.raises(Rejected, match='little-endian'):
        parse_trajectory_cdr(big_endian, joints)
    empty = serialize_message(message(rng, 3, 0, 'base'))   # ends with its point count, 0
    assert empty[-4:] == b'\x00\x00\x00\x00'
    with pytest.raises(Rejected) as error:              # a count no buffer this size holds
        parse_trajectory_cdr(empty[:-4] + b'\xff\xff\xff\xff', joints)
    assert error.value.reason == 'type'
