#!/usr/bin/env python3
"""Do the CDR templates pay?  Messages per second, template vs rosbags' own serializer.

Usage: python bench/bag.py [--repeat N]

One row per message shape the nodes publish on the control path and its observers (the
prototype: n = 3 joints, m = 6 cables; ~/state with 30 named values); thousands of messages
per second, median of ``--repeat`` repeats:

* ``tpl one``: ``CdrTemplate.one`` -- what FixedPublisher / StatePublisher publish
  (cdsm_ros/messages.py) and the bag writer's one-message calls;
* ``rosbags``: build the rosbags message and ``serialize_cdr`` it (the writer without templates);
* ``rclpy``: fill an rclpy message and ``serialize_message`` it (a node publishing a message:
  rclpy validates each field in Python and converts it in C) -- only if rclpy imports;
* ``tpl batch``: ``CdrTemplate.many`` over a 10 s run (2500 rows), per message (the headless writer);
* ``tpl decode`` / ``rosbags read``: the reader's vectorized decode of the same rows vs
  ``deserialize_cdr`` message by message.
"""
import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from cdsm_core.io.bag_format import typestore  # noqa: E402
from cdsm_core.io.cdr import joint_state_template, trajectory_template  # noqa: E402
from cdsm_core.io.topics import JOINT_STATE, JOINT_TRAJECTORY  # noqa: E402

N, M, STATE = 3, 6, 30
JOINTS = [f'joint_{i + 1}' for i in range(N)]
CABLES = [f'cable_{i + 1}' for i in range(M)]
MOTORS = [f'motor_{i + 1}' for i in range(M)]
VALUES = [f'value.{i + 1}' for i in range(STATE)]
#: (label, message type, names, lengths) as the nodes publish them (hardware_node,
#: high_level_controller, low_level_controller FixedPublisher lengths; StatePublisher)
SHAPES = [
    ('joint_states (3; p v)', JOINT_STATE, JOINTS, (N, N, 0)),
    ('cable_tensions (6; e)', JOINT_STATE, CABLES, (0, 0, M)),
    ('motor_states (6; p v e)', JOINT_STATE, MOTORS, (M, M, M)),
    ('motor_command (6; e)', JOINT_STATE, MOTORS, (0, 0, M)),
    ('~/state (30; p)', JOINT_STATE, VALUES, (STATE, 0, 0)),
    ('joint_reference (3; p v a)', JOINT_TRAJECTORY, JOINTS, (N, N, N, 0)),
    ('tension_setpoint (6; p v)', JOINT_TRAJECTORY, CABLES, (M, M, 0, 0)),
]
ROWS = 2500                 # a 10 s run at 250 Hz
NS0 = 1_765_000_000_000_000_000


def rate(function, count: int, repeat: int) -> float:
    """Median of ``repeat`` runs of ``function()`` (which handles ``count`` messages), in k msg/s."""
    function()               # warm up
    rates = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        rates.append(count / (time.perf_counter() - start) / 1e3)
    return float(np.median(rates))


def rosbags_message(msgtype, names, arrays, ns):
    types = typestore().types
    stamp = types['builtin_interfaces/msg/Time'](sec=ns // 10**9, nanosec=ns % 10**9)
    header = types['std_msgs/msg/Header'](stamp=stamp, frame_id='')
    if msgtype == JOINT_STATE:
        return types[JOINT_STATE](header=header, name=names, position=arrays[0], velocity=arrays[1],
                                  effort=arrays[2])
    point = types['trajectory_msgs/msg/JointTrajectoryPoint'](
        positions=arrays[0], velocities=arrays[1], accelerations=arrays[2], effort=arrays[3],
        time_from_start=types['builtin_interfaces/msg/Duration'](sec=0, nanosec=0))
    return types[JOINT_TRAJECTORY](header=header, joint_names=names, points=[point])


def rclpy_filler(msgtype, names):
    """() -> fill(ns, arrays) -> bytes with rclpy, or None without rclpy."""
    try:
        from rclpy.serialization import serialize_message
        from sensor_msgs.msg import JointState
        from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    except ImportError:
        return None
    if msgtype == JOINT_STATE:
        msg = JointState()
        msg.name = list(names)

        def fill(ns, arrays):
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 10**9)
            msg.position, msg.velocity, msg.effort = (a.tolist() for a in arrays)
            return serialize_message(msg)
        return fill
    msg = JointTrajectory()
    msg.joint_names = list(names)
    msg.points = [JointTrajectoryPoint()]

    def fill(ns, arrays):
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 10**9)
        point = msg.points[0]
        point.positions, point.velocities, point.accelerations, point.effort = (a.tolist() for a in arrays)
        return serialize_message(msg)
    return fill


def bench(msgtype, names, lengths, repeat: int) -> dict:
    rng = np.random.default_rng(0)
    ns = NS0 + np.arange(ROWS, dtype=np.int64) * 4_000_000
    columns = [rng.normal(size=(ROWS, k)) for k in lengths]
    if msgtype == JOINT_STATE:
        tpl = joint_state_template(tuple(names), tuple(lengths), '')
    else:
        tpl = trajectory_template(tuple(names), tuple(lengths), '', 0)
    single = 500                          # messages per timed run of the one-at-a-time forms
    rows_k = [[np.ascontiguousarray(c[k]) for c in columns] for k in range(single)]
    stamps = ns[:single].tolist()
    ts = typestore()
    # the two serializers agree byte for byte (test/io/test_bag.py checks it in general)
    assert tpl.one(stamps[0], rows_k[0]) == bytes(ts.serialize_cdr(
        rosbags_message(msgtype, names, rows_k[0], stamps[0]), msgtype))

    def template_one():
        for stamp, arrays in zip(stamps, rows_k):
            tpl.one(stamp, arrays)

    def rosbags_one():
        for stamp, arrays in zip(stamps, rows_k):
            ts.serialize_cdr(rosbags_message(msgtype, names, arrays, stamp), msgtype)

    out = {'tpl one': rate(template_one, single, repeat), 'rosbags': rate(rosbags_one, single, repeat)}
    fill = rclpy_filler(msgtype, names)
    if fill is not None:
        def rclpy_one():
            for stamp, arrays in zip(stamps, rows_k):
                fill(stamp, arrays)
        out['rclpy'] = rate(rclpy_one, single, repeat)
    out['tpl batch'] = rate(lambda: tpl.many(ns, columns), ROWS, repeat)
    rows = tpl.many(ns, columns)
    raws = [bytes(r) for r in rows]
    out['tpl decode'] = rate(lambda: tpl.decode(rows), ROWS, repeat)
    out['rosbags read'] = rate(lambda: [ts.deserialize_cdr(r, msgtype) for r in raws[:single]], single, repeat)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeat', type=int, default=15)
    args = parser.parse_args()
    keys = ['tpl one', 'rosbags', 'rclpy', 'tpl batch', 'tpl decode', 'rosbags read']
    print(f'{"message (names; filled arrays)":30s}' + ''.join(f'{k:>13s}' for k in keys)
          + '   (k msg/s, median)')
    for label, msgtype, names, lengths in SHAPES:
        r = bench(msgtype, names, lengths, args.repeat)
        print(f'{label:30s}' + ''.join(f'{r[k]:13.1f}' if k in r else f'{"-":>13s}' for k in keys),
              flush=True)


if __name__ == '__main__':
    main()
