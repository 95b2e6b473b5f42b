#!/usr/bin/env python3
"""What taking a trajectory costs the high level inside its 4 ms loop: rclpy's message
objects and the per-point checks (parse_trajectory) against the bytes parsed in place
(parse_trajectory_cdr, the high level's raw subscription).

Usage: python bench/trajectory.py [--repeat N]

One row per trajectory length (the experiment's 10 s path at 4 ms is 2501 points; n = 3),
milliseconds, median of ``--repeat`` repeats: ``deserialize`` (rclpy's
``deserialize_message``, what a typed subscription does before its callback),
``parse`` (parse_trajectory on those objects), their sum, ``cdr`` (parse_trajectory_cdr on
the serialized bytes), and the ratio.  Both paths give the same arrays (checked per row).
"""
import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from cdsm_core.runtime.held_trajectory import parse_trajectory, parse_trajectory_cdr  # noqa: E402
from cdsm_core.runtime.input_checks import stamp_ns  # noqa: E402

JOINTS = ['joint_1', 'joint_2', 'joint_3']


def trajectory(points: int):
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    rng = np.random.default_rng(points)
    msg = JointTrajectory(joint_names=JOINTS)
    msg.header.frame_id = 'base'
    msg.header.stamp.sec = 1_800_000_000
    for i in range(points):
        p = JointTrajectoryPoint(positions=rng.normal(size=3).tolist(), velocities=rng.normal(size=3).tolist(),
                                 accelerations=rng.normal(size=3).tolist())
        p.time_from_start.sec, p.time_from_start.nanosec = divmod(i * 4_000_000, 10**9)
        msg.points.append(p)
    return msg


def timed(call, repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        out = call()
        times.append(time.perf_counter() - start)
    return statistics.median(times) * 1e3, out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeat', type=int, default=15)
    args = parser.parse_args()
    from rclpy.serialization import deserialize_message, serialize_message
    from trajectory_msgs.msg import JointTrajectory
    print(f'{"points":>7} {"deserialize":>12} {"parse":>8} {"sum":>8} {"cdr":>8} {"ratio":>7}   (median ms)')
    for points in (25, 250, 2501):
        raw = serialize_message(trajectory(points))
        t_des, msg = timed(lambda: deserialize_message(raw, JointTrajectory), args.repeat)
        t_parse, slow = timed(lambda: parse_trajectory(stamp_ns(msg.header.stamp), msg.joint_names,
                                                       msg.points, JOINTS), args.repeat)
        t_cdr, fast = timed(lambda: parse_trajectory_cdr(raw, JOINTS), args.repeat)
        assert all(np.array_equal(slow[k], fast[k]) for k in ('time_from_start', 'positions', 'velocities',
                                                              'accelerations'))
        total = t_des + t_parse
        print(f'{points:>7} {t_des:>12.2f} {t_parse:>8.2f} {total:>8.2f} {t_cdr:>8.2f} {total / t_cdr:>6.1f}x')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
