"""The cascade's shape without cdsm: what rclpy and the middleware alone give on this machine.

    PYTHONPATH=. .venv/bin/python bench/cascade.py [--runs 3] [--seconds 20] [--load none busy]

Three processes on SCHED_FIFO (80 / 75 / 70, as `cdsm run` sets them): a "hardware" that
publishes a sensor_msgs/JointState every 4 ms on an absolute-deadline loop, a "high level"
that answers each with 60 us of busy work and a trajectory_msgs/JointTrajectory, a "low
level" that answers that with 20 us and a JointState "command", which the hardware receives;
best-effort QoS on every hop, EventsExecutor with spin_once, Fast DDS without shared memory
(cdsm_ros.transport.apply_middleware_environment: its only cdsm import), as the cdsm nodes do.  The
hardware records sample -> command latency at its own receive time and whether the command
came before its next tick.  ``busy``: two normal-priority busy loops run beside it.  Prints
p50 / p99 / max and the in-time fraction per run and the medians: the floor under cdsm's
own figures (bench/soak.py).  ROS_DOMAIN_ID defaults to 103 here.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
PERIOD_NS = 4_000_000


def node_main(role: str, seconds: float, out: str) -> None:
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    priority = {'hardware': 80, 'high': 75, 'low': 70}[role]
    try:
        for tid in os.listdir('/proc/self/task'):
            os.sched_setscheduler(int(tid), os.SCHED_FIFO, os.sched_param(priority))
    except OSError:
        pass
    # the middleware settings the cdsm nodes use (no shared memory), for equal terms
    sys.path.insert(0, str(ROOT))
    from cdsm_ros.transport import apply_middleware_environment
    apply_middleware_environment()
    rclpy.init()
    node = rclpy.create_node(f'cascade_{role}')
    qos = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT)
    executor = EventsExecutor()
    executor.add_node(node)

    def work(us: float) -> None:
        end = time.perf_counter() + us * 1e-6
        while time.perf_counter() < end:
            pass

    if role == 'high':
        pub = node.create_publisher(JointTrajectory, 'c_setpoint', qos)
        msg = JointTrajectory(joint_names=[f'c{i}' for i in range(6)], points=[JointTrajectoryPoint()])

        def on_sample(s):
            work(60)
            msg.header.stamp = s.header.stamp
            msg.points[0].positions = list(s.position) * 2
            pub.publish(msg)
        node.create_subscription(JointState, 'c_joint_states', on_sample, qos)
    elif role == 'low':
        pub = node.create_publisher(JointState, 'c_command', qos)
        msg = JointState(name=[f'm{i}' for i in range(6)])

        def on_setpoint(s):
            work(20)
            msg.header.stamp = s.header.stamp
            msg.effort = list(s.points[0].positions)
            pub.publish(msg)
        node.create_subscription(JointTrajectory, 'c_setpoint', on_setpoint, qos)
    else:
        pub = node.create_publisher(JointState, 'c_joint_states', qos)
        sample = JointState(name=['j1', 'j2', 'j3'], position=[0.1, 0.2, 0.3], velocity=[0.0] * 3)
        received = []        # (sample stamp, receive wall ns)

        def on_command(s):
            received.append((s.header.stamp.sec * 1_000_000_000 + s.header.stamp.nanosec, time.time_ns()))
        node.create_subscription(JointState, 'c_command', on_command, qos)
        # wait for the chain to connect, then run
        end = time.monotonic() + 30
        while time.monotonic() < end and pub.get_subscription_count() == 0:
            executor.spin_once(timeout_sec=0.1)
        time.sleep(2.0)
        wall0, mono0 = time.time_ns(), time.monotonic_ns()
        deadline, stamps = mono0, []
        while deadline - mono0 < seconds * 1e9:
            while time.monotonic_ns() < deadline:
                executor.spin_once(timeout_sec=max(0.0, (deadline - time.monotonic_ns()) * 1e-9))
            stamp = wall0 + (deadline - mono0)
            sample.header.stamp.sec, sample.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
            pub.publish(sample)
            stamps.append(stamp)
            deadline += PERIOD_NS
        executor.spin_once(timeout_sec=0.05)
        first = {}
        for stamp, at in received:
            first.setdefault(stamp, at)
        latency = [(first[s] - s) * 1e-9 for s in stamps if s in first]
        in_time = sum(1 for s in stamps if s in first and first[s] < s + PERIOD_NS)
        Path(out).write_text(json.dumps({'samples': len(stamps), 'commanded': len(latency),
                                         'in_time': in_time, 'latency': latency}))
        rclpy.shutdown()
        return
    end = time.monotonic() + seconds + 40
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.1)
    rclpy.shutdown()


def one_run(seconds: float, domain: int) -> dict:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / 'hardware.json'
        procs = [subprocess.Popen([sys.executable, __file__, '--role', role, '--seconds', str(seconds),
                                   '--result', str(out)], env=env) for role in ('low', 'high')]
        hardware = subprocess.run([sys.executable, __file__, '--role', 'hardware', '--seconds', str(seconds),
                                   '--result', str(out)], env=env, timeout=seconds + 120)
        for proc in procs:
            proc.kill()
            proc.wait()
        if hardware.returncode != 0 or not out.exists():
            raise SystemExit('the cascade did not run')
        return json.loads(out.read_text())


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--runs', type=int, default=3)
    parser.add_argument('--seconds', type=float, default=20.0)
    parser.add_argument('--load', nargs='+', choices=('none', 'busy'), default=['none', 'busy'])
    parser.add_argument('--role', default=None, help=argparse.SUPPRESS)
    parser.add_argument('--result', default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.role:
        node_main(args.role, args.seconds, args.result)
        return 0
    domain = int(os.environ.get('ROS_DOMAIN_ID', '103'))
    print('| load | run | p50 [ms] | p99 [ms] | max [ms] | commanded [%] | in time [%] |')
    print('|---|---|---|---|---|---|---|')
    for load in args.load:
        workers = ([subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(2)]
                   if load == 'busy' else [])
        rows = []
        try:
            for i in range(args.runs):
                r = one_run(args.seconds, domain)
                lat = np.array(r['latency'])
                row = (np.median(lat), np.percentile(lat, 99), lat.max(), r['commanded'] / r['samples'],
                       r['in_time'] / r['samples'])
                rows.append(row)
                print(f'| {load} | {i + 1} | {1e3 * row[0]:.2f} | {1e3 * row[1]:.2f} | {1e3 * row[2]:.2f} | '
                      f'{100 * row[3]:.2f} | {100 * row[4]:.2f} |', flush=True)
        finally:
            for worker in workers:
                worker.kill()
                worker.wait()
        med = np.median(np.array(rows), axis=0)
        print(f'| {load} | median | {1e3 * med[0]:.2f} | {1e3 * med[1]:.2f} | {1e3 * med[2]:.2f} | '
              f'{100 * med[3]:.2f} | {100 * med[4]:.2f} |', flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
