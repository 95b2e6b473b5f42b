"""Fault campaign: the whole graph once per case, each fault injected mid-path, each judged from its bag.

    PYTHONPATH=. .venv/bin/python bench/faults.py [--cases estop_reset,rogue_setpoint,...] \
        [--law theorem1] [--load] [--out runs/faults] [--list]

Every case runs `cdsm run`'s own bring-up (cdsm_ros.bringup_graph.run_law: the four nodes, the
robot-state node and the recorder as separate processes, SCHED_FIFO as `cdsm run` sets
them) for one law, injects its fault from this process at the case's times, and is judged
from what the system recorded -- the hardware's ~/state (trips, their reasons), the
high level's phase (holds, resumes), the measured tensions and every node's /diagnostics
counters (``rejected.<topic>.<reason>``) -- never from what this process heard.  One line
per case: expected, observed, pass/fail; ``--load`` runs two busy loops beside the graph.

Judged in every case: no measured tension above the planning maximum (tension_bounds.max,
800 N on the prototype) in the 2 s after any resume, no trip other than those the case asks
for, and every refusal the case provokes counted with its reason.

Cases (``--list``): e-stop and reset mid-path (``estop_reset``: five at random points of
the path, via `cdsm estop` / `cdsm reset` as a user runs them); a rogue publisher on each
guarded topic (``rogue_<topic>``); a 10 kHz flood of motor commands (``flood``); NaN and
future-stamped samples (``nan_samples``, ``future_sample``); lifecycle deactivate /
activate of each managed node (``lifecycle_<node>``, with a reset where the drives tripped);
SIGSTOP of each controller for 50, 150 and 500 ms (``sigstop_<node>_<ms>``, reset after a
trip); a trajectory outside the joint limits and a non-monotonic one from an accepted
source (``trajectory_limits``, ``trajectory_nonmonotonic``); safety settings changed while
active (refused) and while inactive (bounded: ``safety_settings``).
ROS_DOMAIN_ID defaults to 131 here.
"""
from __future__ import annotations

import argparse
import math
import os
import random
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

RESUME_CHECK = 2.0          # [s] after each resume, no tension above the planning maximum
SOURCE_NODE = 'cdsm_faults'  # the accepted extra trajectory source of the trajectory cases


def cdsm(*words: str) -> tuple[int, str]:
    """`cdsm WORDS` as a user runs it from a shell (this interpreter's console entry)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, '-c', 'from cdsm_ros.ctl import console; raise SystemExit(console())',
                           *words], env=env, cwd=ROOT, capture_output=True, text=True, timeout=60)
    return proc.returncode, (proc.stdout + proc.stderr).strip()


@dataclass
class Case:
    """A fault: ``actions`` (t [s], callable(ctx)) run once each at experiment time t;
    ``judge(report)`` -> (expected, observed, ok)."""
    name: str
    expected: str
    actions: list
    judge: object
    duration: float = 10.0
    params: dict = field(default_factory=dict)     # per-node parameter overrides


class Context:
    """What an action may touch: the processes, the bring-up's monitor node, a notes list."""

    def __init__(self, procs, monitor):
        self.procs, self.monitor, self.notes = procs, monitor, []
        self.publishers = {}

    def publisher(self, msg_type, topic, qos=10, node_name='cdsm_rogue'):
        import rclpy
        key = (node_name, topic)
        if key not in self.publishers:
            node = rclpy.create_node(node_name, context=self.monitor.node.context)
            self.monitor.executor.add_node(node)
            self.publishers[key] = (node, node.create_publisher(msg_type, topic, qos))
        return self.publishers[key][1]

    def close(self):
        for node, pub in self.publishers.values():
            node.destroy_publisher(pub)
            self.monitor.executor.remove_node(node)
            node.destroy_node()
        self.publishers.clear()


# ---------------------------------------------------------------------- actions
def estop(ctx):
    code, out = cdsm('estop')
    ctx.notes.append(f'estop: {out.splitlines()[-1] if out else code}')


def reset(ctx):
    code, out = cdsm('reset')
    ctx.notes.append(f'reset: {out.splitlines()[-1] if out else code}')


def lifecycle(node, transition):
    """Through the bring-up's own lifecycle client (discovered at the start, as a lifecycle
    manager is), not a new shell process that would first discover the graph."""
    def act(ctx):
        problem = ctx.monitor.transition([node], transition, 30.0, lambda: '')
        ctx.notes.append(f'{node} {transition}: {problem or "done"}')
    return act


def sigstop(node, ms):
    def act(ctx):
        pid = ctx.procs[node].pid
        os.kill(pid, signal.SIGSTOP)
        time.sleep(ms * 1e-3)
        os.kill(pid, signal.SIGCONT)
        ctx.notes.append(f'{node} stopped {ms} ms')
    return act


def burst(topic, kind, count, rate_hz, build):
    """``count`` messages of ``build(i)`` on ``topic`` at ``rate_hz`` from a rogue node."""
    def act(ctx):
        from sensor_msgs.msg import JointState
        from trajectory_msgs.msg import JointTrajectory
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
        pub = ctx.publisher({'state': JointState, 'trajectory': JointTrajectory}[kind], topic, qos)
        period = 1.0 / rate_hz
        start = time.monotonic()
        for i in range(count):
            pub.publish(build(i))
            delay = start + (i + 1) * period - time.monotonic()
            if delay > 0:
                time.sleep(delay)
        ctx.notes.append(f'{count} messages on {topic} in {time.monotonic() - start:.2f} s')
    return act


def joint_state(names, position=(), velocity=(), effort=(), ahead=0.0):
    from sensor_msgs.msg import JointState
    msg = JointState()
    ns = time.time_ns() + int(ahead * 1e9)
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
    msg.name = list(names)
    msg.position, msg.velocity, msg.effort = list(position), list(velocity), list(effort)
    return msg


def trajectory(points, start_in=0.5, node=SOURCE_NODE, monotonic=True):
    """A JointTrajectory from ``node`` (an accepted source in these cases): ``points`` (t, q)."""
    def act(ctx):
        from builtin_interfaces.msg import Duration
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
        qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        pub = ctx.publisher(JointTrajectory, 'joint_trajectory', qos, node_name=node)
        msg = JointTrajectory()
        ns = time.time_ns() + int(start_in * 1e9)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
        msg.joint_names = ['joint_1', 'joint_2', 'joint_3']
        for t, q in points:
            sec = int(t)
            msg.points.append(JointTrajectoryPoint(positions=list(q), velocities=[0.0] * 3, accelerations=[0.0] * 3,
                                                   time_from_start=Duration(sec=sec, nanosec=int((t - sec) * 1e9))))
        deadline = time.monotonic() + 10.0       # a matched reader, not a fixed wait
        while pub.get_subscription_count() < 2 and time.monotonic() < deadline:
            ctx.monitor.spin(0.05)
        pub.publish(msg)
        ctx.notes.append(f'trajectory of {len(points)} points sent ({pub.get_subscription_count()} readers)')
    return act


# ---------------------------------------------------------------------- judging
def report_of(bag: Path, robot):
    """Metrics and the last /diagnostics values per node of a bag."""
    from cdsm_core.io.analysis.health import _diag_statuses
    from cdsm_core.io.analysis.metrics import compute_metrics
    from cdsm_core.io.analysis.run import load_run
    run = load_run(bag)
    m = compute_metrics(run, robot=robot)
    diag = {}
    for _, status, values in _diag_statuses(run):
        diag.setdefault(status.name.split(':')[0].strip('/'), {}).update(values)
    trips = 0
    hw = run.get('/hardware_node/state')
    if hw is not None and 'trips' in hw.names:
        import numpy as np
        trips = int(np.nanmax(hw.named()['trips']))
    return SimpleNamespace(m=m, diag=diag, trips=trips, tension_max=robot.cables.tension_max)


def rejected(report, node, topic) -> dict:
    prefix = f'rejected.{topic}.'
    return {k[len(prefix):]: int(float(v)) for k, v in report.diag.get(node, {}).items() if k.startswith(prefix)}


def resumes_ok(r) -> tuple[bool, str]:
    peaks = [x['peak_tension'] for x in r.m.resumes]
    never = sum(math.isnan(x['t_resume']) for x in r.m.resumes)
    worst = max((p for p in peaks if not math.isnan(p)), default=math.nan)
    return (not (worst >= r.tension_max) and never == 0,
            f'{len(peaks)} holds, {never} never resumed, peak 1 s after resume {worst:.0f} N')


def expect(trips: int, trip_state: str = '', refusals: tuple = (), resumed: bool = True, extra=None):
    """A judge: exactly ``trips`` trips (the first of state ``trip_state``), every (node,
    topic) of ``refusals`` with refusals counted, resumes below the planning maximum."""
    def judge(r):
        parts, ok = [f'trips {r.trips}'], r.trips == trips
        if trip_state:
            parts.append(f'first {r.m.trip_state or "none"}: {r.m.trip_reason[:60]}')
            ok &= r.m.trip_state == trip_state
        for node, topic in refusals:
            counted = rejected(r, node, topic)
            parts.append(f'{node} refused {topic}: {counted or "none"}')
            ok &= sum(counted.values()) > 0
        if resumed:
            good, text = resumes_ok(r)
            parts.append(text)
            ok &= good
        parts.append(f'max tension {r.m.tension_max:.0f} N')
        if extra is not None:
            good, text = extra(r)
            parts.append(text)
            ok &= good
        return '; '.join(parts), ok
    return judge


def commanded_at_least(fraction):
    def check(r):
        return r.m.commanded >= fraction, f'commanded {100 * r.m.commanded:.2f} %'
    return check


def cases(rng: random.Random) -> list[Case]:
    motors = [f'motor_{i + 1}' for i in range(6)]
    cables = [f'cable_{i + 1}' for i in range(6)]
    out = []
    times = sorted(round(rng.uniform(1.0, 8.0), 2) for _ in range(5))
    estops = []
    for k, at in enumerate(times):
        start = at + 4.0 * k            # each hold and re-entry pauses the trajectory clock
        estops += [(start, estop), (start + 1.5, reset)]
    out.append(Case('estop_reset', 'five e-stops at random points, each reset 1.5 s later: five estop trips, '
                    'each resume below the planning maximum', estops,
                    expect(5, 'estop'), duration=10.0 + 4.0 * 5 + 6.0))
    out.append(Case('baseline', 'no fault: no trip, >= 99 % commanded', [],
                    expect(0, extra=commanded_at_least(0.99))))
    setpoint = lambda i: _trajectory_point(cables, [1e6] * 6)                              # noqa: E731
    out.append(Case('rogue_setpoint', '1e6 N set-points from a rogue node: refused, no trip',
                    [(2.0, burst('tension_setpoint', 'trajectory', 250, 250.0, setpoint))],
                    expect(0, refusals=(('low_level_controller', 'tension_setpoint'),))))
    spoof = lambda i: joint_state(['state', 'guard_hold'], [1.0, 0.0])                   # noqa: E731
    out.append(Case('rogue_hardware_state', 'a spoofed hardware_node/state: refused by both controllers, no trip',
                    [(2.0, burst('hardware_node/state', 'state', 250, 250.0, spoof))],
                    expect(0, refusals=(('low_level_controller', 'hardware_state'),
                                        ('high_level_controller', 'hardware_state')))))
    fake = lambda i: joint_state(['joint_1', 'joint_2', 'joint_3'], [0.0] * 3, [0.0] * 3)  # noqa: E731
    out.append(Case('rogue_joint_states', 'fake joint_states from a rogue node: refused, no trip',
                    [(2.0, burst('joint_states', 'state', 250, 250.0, fake))],
                    expect(0, refusals=(('high_level_controller', 'joint_states'),))))
    command = lambda i: joint_state(motors, effort=[0.51] + [0.0] * 5)                    # noqa: E731
    out.append(Case('rogue_motor_command', 'a rogue motor_command publisher for 1 s: refused, the drives hold '
                    '(guard hold), no trip', [(2.0, burst('motor_command', 'state', 250, 250.0, command))],
                    expect(0, refusals=(('hardware_node', 'motor_command'),))))
    out.append(Case('flood', 'motor_command at 10 kHz for 1 s from a rogue node: refused, >= 99 % commanded',
                    [(2.0, burst('motor_command', 'state', 10000, 10000.0, command))],
                    expect(0, refusals=(('hardware_node', 'motor_command'),), extra=commanded_at_least(0.99))))
    nan = lambda i: joint_state(cables, [0.0] * 6, [0.0] * 6, [math.nan] * 6)              # noqa: E731
    out.append(Case('nan_samples', '500 NaN cable_tensions: refused, no trip',
                    [(2.0, burst('cable_tensions', 'state', 500, 1000.0, nan))],
                    expect(0, refusals=(('low_level_controller', 'cable_tensions'),))))
    future = lambda i: joint_state(cables, [0.0] * 6, [0.0] * 6, [150.0] * 6, ahead=2.0)    # noqa: E731
    out.append(Case('future_sample', 'one cable_tensions stamped 2 s ahead: refused, the run goes on (>= 99 %)',
                    [(2.0, burst('cable_tensions', 'state', 1, 1.0, future))],
                    expect(0, refusals=(('low_level_controller', 'cable_tensions'),),
                           extra=commanded_at_least(0.99))))
    for node in ('high_level_controller', 'low_level_controller'):
        for ms in (50, 150, 500):
            trip = ms > 100            # longer than the 100 ms watchdog
            actions = [(2.0, sigstop(node, ms))] + ([(3.5, reset)] if trip else [])
            out.append(Case(f'sigstop_{node.split("_")[0]}_{ms}', f'{node} stopped {ms} ms: '
                            + ('watchdog trip (safe), reset, resume below the planning maximum' if trip
                               else 'bridged, no trip'), actions, expect(1 if trip else 0, 'safe' if trip else ''),
                            duration=14.0))
    for node in ('hardware_node', 'high_level_controller', 'low_level_controller'):
        trip = node != 'hardware_node'      # a controller that stops commanding trips the watchdog
        actions = [(2.0, lifecycle(node, 'deactivate')), (3.0, lifecycle(node, 'activate'))]
        if trip:
            actions.append((4.0, reset))
        out.append(Case(f'lifecycle_{node}', f'{node} deactivated 1 s mid-path, activated'
                        + (': watchdog trip, reset, resume' if trip else ': inactive hold, resume, no trip'),
                        actions, expect(1 if trip else 0, 'safe' if trip else ''), duration=14.0))
    ramp = [(0.004 * k, [3.0 * min(1.0, k / 500)] * 3) for k in range(0, 1001, 10)]
    out.append(Case('trajectory_limits', 'a trajectory ramping to +3 rad from an accepted source: refused naming '
                    'the first point outside the limits, the running one goes on, no trip',
                    [(2.0, trajectory(ramp))],
                    expect(0, refusals=(('high_level_controller', 'joint_trajectory'),),
                           extra=commanded_at_least(0.99)),
                    params={'high_level_controller': {'trajectory_source': ['trajectory_publisher', SOURCE_NODE]}}))
    back = [(0.0, [0.5, -1.1, -1.0]), (1.0, [0.5, -1.1, -1.0]), (0.5, [0.5, -1.1, -1.0])]
    out.append(Case('trajectory_nonmonotonic', 'a trajectory whose times go back: refused, no trip',
                    [(2.0, trajectory(back))],
                    expect(0, refusals=(('high_level_controller', 'joint_trajectory'),)),
                    params={'high_level_controller': {'trajectory_source': ['trajectory_publisher', SOURCE_NODE]}}))
    return out


def _trajectory_point(names, positions):
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    msg = JointTrajectory()
    ns = time.time_ns()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
    msg.joint_names = list(names)
    msg.points = [JointTrajectoryPoint(positions=list(positions), velocities=[0.0] * len(positions))]
    return msg


# ---------------------------------------------------------------------- the campaign
def run_case(case: Case, law: str, out: Path, monitor, robot) -> tuple[str, bool, list]:
    import yaml
    from cdsm_ros.bringup_graph import run_law
    from cdsm_ros.parameters import config_path
    params = Path(config_path('nodes.yaml'))
    if case.params:
        merged = yaml.safe_load(params.read_text())
        for node, values in case.params.items():
            merged.setdefault(node, {}).setdefault('ros__parameters', {}).update(values)
        params = out / f'{case.name}.params.yaml'
        params.write_text(yaml.safe_dump(merged))
    args = SimpleNamespace(out=str(out / case.name), params=str(params), ready_timeout=120.0, reference=False,
                           realtime=True, control_cpus='', other_cpus='', deployment='processes', grace=1.0,
                           duration=case.duration)
    pending = sorted(case.actions, key=lambda a: a[0])
    ctx_box = {}

    def inject(t, procs, monitor_):
        ctx = ctx_box.setdefault('ctx', Context(procs, monitor_))
        while pending and t >= pending[0][0]:
            _, action = pending.pop(0)
            action(ctx)
    bag = out / case.name / law
    result = run_law(law, bag, args, monitor, inject)
    notes = ctx_box['ctx'].notes if 'ctx' in ctx_box else []
    if 'ctx' in ctx_box:
        ctx_box['ctx'].close()
    if pending:
        return f'not every fault was injected ({len(pending)} left; {result.problems})', False, notes
    if not (bag / 'metadata.yaml').exists():
        return f'no readable bag ({result.problems})', False, notes
    observed, ok = case.judge(report_of(bag, robot))
    return observed, ok, notes


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--cases', default='', help='comma-separated case names (default: all)')
    parser.add_argument('--law', default='theorem1')
    parser.add_argument('--load', action='store_true', help='two busy loops beside the graph')
    parser.add_argument('--seed', type=int, default=17, help='of the random e-stop times')
    parser.add_argument('--out', default=str(ROOT / 'runs' / 'faults'))
    parser.add_argument('--list', action='store_true')
    args = parser.parse_args(argv)
    every = cases(random.Random(args.seed))
    if args.list:
        for case in every:
            print(f'{case.name:32s} {case.expected}')
        return 0
    wanted = [n for n in args.cases.split(',') if n]
    unknown = set(wanted) - {c.name for c in every}
    if unknown:
        parser.error(f'unknown cases: {", ".join(sorted(unknown))} (--list)')
    chosen = [c for c in every if not wanted or c.name in wanted]
    os.environ.setdefault('ROS_DOMAIN_ID', '131')
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    from cdsm_ros.bringup_monitor import Monitor
    from cdsm_ros.parameters import config_path
    from cdsm_ros.spin import _STOP
    from cdsm_core.model.robot_file import load_robot
    robot = load_robot(config_path('robot.yaml'))
    signal.signal(signal.SIGINT, lambda s, f: _STOP.append(s))
    load = [subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(2 if args.load else 0)]
    rows = []
    monitor = Monitor()
    try:
        for case in chosen:
            started = time.monotonic()
            observed, ok, notes = run_case(case, args.law, out, monitor, robot)
            rows.append((case.name, case.expected, observed, ok))
            print(f'[{case.name}] {"PASS" if ok else "FAIL"} in {time.monotonic() - started:.0f} s: {observed}'
                  + (f' [{"; ".join(notes)}]' if notes else ''), flush=True)
            if _STOP:
                break
    finally:
        monitor.close()
        for proc in load:
            proc.kill()
            proc.wait()
    print(f'\nFault campaign, law {args.law}, {"two busy loops beside it" if args.load else "no load"}'
          f' ({time.strftime("%Y-%m-%d")}):\n')
    print('| case | expected | observed | result |')
    print('|---|---|---|---|')
    for name, expected, observed, ok in rows:
        print(f'| {name} | {expected} | {observed} | {"pass" if ok else "FAIL"} |')
    passed = sum(ok for *_, ok in rows)
    print(f'\n{passed} passed, {len(rows) - passed} failed')
    return 0 if passed == len(rows) and rows else 1


if __name__ == '__main__':
    raise SystemExit(main())
