"""Bring-up without ros2 launch: `cdsm run --law {theorem1,theorem2,pid,all} --out DIR`.

Per law: starts the recorder, hardware_node, low_level_controller, high_level_controller and
trajectory_publisher as separate processes (``python -m cdsm_ros.<node>`` with this
interpreter, each in its own session so a Ctrl-C reaches only the bring-up), with
config/nodes.yaml; the trajectory publisher starts the experiment once every node and the
recorder are up (its readiness gate).  Progress comes from trajectory_publisher/state and
the hardware's /diagnostics.  After ``--duration`` seconds of experiment time it stops the
processes in order -- trajectory publisher, recorder (the bag closes while the loop still
runs), high level, low level, hardware -- each with SIGINT, then SIGTERM, then SIGKILL.
Then every bag is analysed with cdsm_core.analysis (the headless path's analyzer) and the
comparison table printed.  Logs: DIR/logs/<law>/<node>.log.
"""
from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

from . import common as c

LAWS = ('theorem1', 'theorem2', 'pid')
ORDER = ('trajectory_publisher', 'recorder', 'high_level_controller', 'low_level_controller',
         'hardware_node')   # stop order; start order is the reverse


def stop_process(name: str, proc: subprocess.Popen, timeout: float = 5.0) -> int:
    """SIGINT, then SIGTERM, then SIGKILL, each after ``timeout``; returns the exit code."""
    for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
        if proc.poll() is not None:
            break
        proc.send_signal(sig)
        try:
            proc.wait(wait)
        except subprocess.TimeoutExpired:
            print(f'  {name} did not stop on {sig.name}', flush=True)
    return proc.wait()


class Monitor:
    """A small rclpy node in the bring-up process: experiment time and hardware status."""

    def __init__(self):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.experimental import EventsExecutor
        from rclpy.signals import SignalHandlerOptions
        from sensor_msgs.msg import JointState
        rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('cdsm_bringup')
        self.t = None
        self.hardware = {}
        self.node.create_subscription(JointState, 'trajectory_publisher/state', self.on_state, 10)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self.on_diag, 10)
        self.executor = EventsExecutor()
        self.executor.add_node(self.node)

    def on_state(self, msg) -> None:
        if 'experiment_time' in msg.name:
            self.t = msg.position[list(msg.name).index('experiment_time')]

    def on_diag(self, msg) -> None:
        for status in msg.status:
            if 'hardware_node' in status.name:
                self.hardware = {kv.key: kv.value for kv in status.values}

    def spin(self, seconds: float) -> None:
        c.spin_until(self.executor, self.node, time.monotonic_ns() + int(seconds * 1e9))

    def close(self) -> None:
        import rclpy
        self.node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


# Real-time scheduling (--realtime, on by default): SCHED_FIFO priorities in the order of the
# cascade's urgency -- the drive tick first, then the low level (the motor command is the
# deadline), then the high level -- all pinned to --control-cpus; the recorder (its receive
# times are the bag's latency measurement) gets a lower real-time priority and, with the
# trajectory publisher (points go out 20 ms ahead) and this process, --other-cpus.
PRIORITIES = {'hardware_node': 80, 'low_level_controller': 70, 'high_level_controller': 60,
              'recorder': 40, 'trajectory_publisher': 0}
CONTROL = ('hardware_node', 'low_level_controller', 'high_level_controller')


# A reference bag (--reference): the topics of the comparison metrics, zstd-compressed --
# ~1.3 MB per 10 s law (3.9 MB for the three).  Left out: motor_states and the controllers' ~/state (so the
# reference table has no final ||pi~|| / zeta_hat), diagnostics, markers.
REFERENCE_TOPICS = ('/joint_states', '/cable_tensions', '/joint_reference', '/tension_setpoint',
                    '/motor_command', '/end_effector', '/end_effector_reference')


def scheduling(args) -> dict[str, list[str]]:
    """Per node, the ``-p`` arguments of its realtime_priority and cpu_affinity parameters."""
    out = {}
    for name, priority in PRIORITIES.items():
        cpus = args.control_cpus if name in CONTROL else args.other_cpus
        out[name] = ['-p', f'realtime_priority:={priority if args.realtime else 0}',
                     '-p', f"cpu_affinity:='{cpus}'"]
    return out


def run_law(law: str, bag: Path, args, monitor: Monitor) -> bool:
    logs = Path(args.out) / 'logs' / law
    logs.mkdir(parents=True, exist_ok=True)
    if bag.exists():
        print(f'replacing {bag}', flush=True)
        shutil.rmtree(bag)
    common = ['--ros-args', '--params-file', args.params]
    recorder = ['-p', f'output:={bag}']
    if args.reference:       # small: compressed, the analysed topics only
        recorder += ['-p', 'compress:=true', '-p', 'topics:=[' + ', '.join(REFERENCE_TOPICS) + ']']
    extra = {'recorder': recorder,
             'high_level_controller': ['-p', f'law:={law}'],
             'trajectory_publisher': ['-p', 'wait_for_nodes:=[hardware_node, high_level_controller, '
                                      'low_level_controller, recorder]', '-p', 'min_reference_subscribers:=2',
                                      '-p', 'start_delay:=0.5']}
    for name, sched in scheduling(args).items():
        extra.setdefault(name, []).extend(sched)
    procs: dict[str, subprocess.Popen] = {}
    ok = False
    try:
        for name in reversed(ORDER):
            cmd = [sys.executable, '-m', f'cdsm_ros.{name}'] + common + extra.get(name, [])
            procs[name] = subprocess.Popen(cmd, stdout=open(logs / f'{name}.log', 'w'),
                                           stderr=subprocess.STDOUT, start_new_session=True)
        print(f'[{law}] started {", ".join(f"{n} ({p.pid})" for n, p in procs.items())}; logs in {logs}',
              flush=True)
        started = time.monotonic()
        last_print = 0.0
        while True:
            monitor.spin(0.1)
            if not c.running():
                print(f'[{law}] interrupted', flush=True)
                break
            dead = [n for n, p in procs.items() if p.poll() is not None]
            if dead:
                print(f'[{law}] {", ".join(dead)} exited early (code '
                      f'{[procs[n].returncode for n in dead]}); see {logs}', flush=True)
                break
            now = time.monotonic()
            if monitor.t is None and now - started > args.ready_timeout:
                print(f'[{law}] the graph did not start within {args.ready_timeout:.0f} s', flush=True)
                break
            if now - last_print >= 1.0:
                last_print = now
                hw = monitor.hardware
                t = 'waiting for the graph' if monitor.t is None else f't = {monitor.t:5.2f} / {args.duration:.2f} s'
                print(f'[{law}] {t} | hardware {hw.get("state", "?")}, {hw.get("rate_hz", "?")} Hz, '
                      f'command arrival at the drives p99 {hw.get("latency_p99_ms", "?")} ms', flush=True)
            if monitor.t is not None and monitor.t >= args.duration:
                ok = True
                break
    finally:
        for name in ORDER:
            if name in procs:
                code = stop_process(name, procs[name])
                if code not in (0, -signal.SIGINT):
                    print(f'  {name} exited with {code}', flush=True)
        monitor.t = None
        if bag.is_dir() and not (bag / 'metadata.yaml').exists():
            # The recorder did not close its bag (killed): rebuild it from its flushed chunks.
            from cdsm_core.bag import BagError, recover_bag
            try:
                print(f'  {bag}: recorder did not close the bag; recovered '
                      f'{recover_bag(bag)} messages', flush=True)
            except BagError as exc:
                print(f'  {bag}: {exc}', flush=True)
    return ok


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='cdsm run', description=__doc__.split('\n')[0])
    parser.add_argument('--law', choices=LAWS + ('all',), default='all')
    parser.add_argument('--out', default='bags', help='bags go to OUT/<law>/ (default: bags)')
    parser.add_argument('--duration', type=float, default=None,
                        help='experiment time to run [s] (default: the whole trajectory)')
    parser.add_argument('--params', default=c.config_path('nodes.yaml'), help='node parameter file')
    parser.add_argument('--ready-timeout', type=float, default=60.0)
    parser.add_argument('--no-analysis', action='store_true')
    parser.add_argument('--reference', action='store_true',
                        help='small reference bags: zstd-compressed, only the analysed topics '
                        '(use with --out bags/reference)')
    parser.add_argument('--realtime', action=argparse.BooleanOptionalAction, default=True,
                        help='SCHED_FIFO for the control nodes and the recorder (default on; '
                        'needs root or CAP_SYS_NICE, else a warning and the normal scheduler)')
    parser.add_argument('--control-cpus', default='',
                        help="CPUs of hardware, low and high level, e.g. 1 ('' = any, the default: measured better than pinning the cascade to one core)")
    parser.add_argument('--other-cpus', default='',
                        help="CPUs of recorder, trajectory publisher and this monitor, e.g. 0 ('' = any, the default)")
    args = parser.parse_args(argv)
    if args.other_cpus:
        try:
            os.sched_setaffinity(0, c.parse_cpus(args.other_cpus))
        except (OSError, ValueError) as exc:
            print(f'warning: --other-cpus {args.other_cpus!r} not applied ({exc})', flush=True)
    if args.duration is None:
        from cdsm_core.robot import load_robot
        from cdsm_core.trajectory import load_path
        args.duration = load_path(c.config_path('experiment.yaml'), load_robot(c.config_path('robot.yaml'))).duration
    signal.signal(signal.SIGINT, lambda s, f: c._STOP.append(s))
    signal.signal(signal.SIGTERM, lambda s, f: c._STOP.append(s))
    print(f'ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")}', flush=True)
    monitor = Monitor()
    bags = []
    try:
        for law in (LAWS if args.law == 'all' else (args.law,)):
            bag = Path(args.out) / law
            if not run_law(law, bag, args, monitor):
                return 1
            bags.append(bag)
    finally:
        monitor.close()
    if not args.no_analysis:
        from cdsm_core.analysis import analyze_bags
        analyze_bags(bags, robot_path=c.config_path('robot.yaml'), figures_dir=Path(args.out) / 'figures')
    print(f'bags: {", ".join(str(b) for b in bags)}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
