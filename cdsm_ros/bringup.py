"""Bring-up without ros2 launch: `cdsm run --law {a high-level law of cdsm_core/control/registry.py,all} --out DIR`.

Per law: starts the low level, high level, hardware, robot-state node, recorder and trajectory
publisher as separate processes (``python -m cdsm_ros.<node>`` with this interpreter, each in
its own session so a Ctrl-C reaches only the bring-up; ``--deployment composed``: the four
nodes in one process, beside the recorder and the robot-state node), with config/nodes.yaml
and a second parameter file of per-node overrides (scheduling, the law, the readiness gate,
the config files and the hardware backend).  The robot, experiment, controllers and plant
are the files given (``--robot``, ``--experiment``, ``--controllers``, ``--plant``; each the
prototype's by default, as for `cdsm sim`): every node, the run's duration, the analysis and
the headless comparison take them, so another robot runs through the graph as it runs
headless.  ``--hardware-backend`` names the drives' class (the hardware node's
``hardware_backend``, e.g. your own driver; default: nodes.yaml's, the simulated plant).
The trajectory publisher sends the trajectory once every node and the recorder are up.
Experiment time is read from the trajectory's own start stamp (``joint_trajectory``,
transient local), so it keeps counting if the trajectory publisher dies; the hardware's
/diagnostics give the progress line.  After ``--duration`` seconds it stops the processes in
order -- recorder (the bag closes while the loop still runs), robot-state node, trajectory
publisher, hardware, high level, low level -- each with SIGINT, then SIGTERM, then SIGKILL.
Every bag is then analysed with cdsm_core.io.analysis and each law-run judged
(cdsm_core.io.analysis.metrics.run_problems, against the headless run of the same law): the exit code
is non-zero, with one line per bad law-run, if any failed.  Logs: DIR/logs/<law>/<node>.log;
what was seen: DIR/summary.json.
"""
from __future__ import annotations

import argparse
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from cdsm_core.control import registry
from cdsm_core.io import topics as T

from .parameters import config_path
from .qos import qos_profiles
from .realtime import parse_cpus
from .spin import _STOP, init_rclpy, running, spin_until

LAWS = registry.names(registry.HIGH)                                    # what --law takes
COMPARISON = registry.names(registry.HIGH, comparison_only=True)         # what --law all runs
# Stop order (start order is the reverse): the recorder closes its bag while the loop still
# runs (so the bag ends on a running graph, not on its orderly stop); then the hardware, so
# its drives never see their controllers vanish (an orderly stop is not a watchdog trip);
# then the controllers, which by then have nothing to do.  The robot-state node (end_effector,
# robot_markers) is outside the cycle: it goes right after the recorder.
ORDER = ('recorder', 'robot_state_node', 'trajectory_publisher', 'hardware_node', 'high_level_controller',
         'low_level_controller')
# Managed (lifecycle) nodes, configured and activated in this order by the bring-up: the
# drives first (they hold q(0) and publish samples), then the low level, then the high level.
MANAGED = ('hardware_node', 'low_level_controller', 'high_level_controller')
# Always their own processes, in either deployment (the composed process holds the four others)
SEPARATE = ('recorder', 'robot_state_node')
# Dead after the start, these are noted and the run goes on: the high level holds the
# trajectory; nothing in the cycle or the analysis reads the robot-state node's topics.
OPTIONAL = {'trajectory_publisher': 'the run went on with the trajectory the high level holds',
            'robot_state_node': 'the run went on without end_effector and robot_markers (the '
                                'analysis computes the plug pose from joint_states)'}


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
    """A small rclpy node in the bring-up process: experiment time (from the start stamp of
    the trajectory the high level holds, so it keeps counting if the trajectory publisher
    dies) and the hardware's status."""

    def __init__(self):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.experimental import EventsExecutor
        from trajectory_msgs.msg import JointTrajectory
        init_rclpy([])
        self.node = rclpy.create_node('cdsm_bringup')
        self.clients = {}
        self.start_ns = None
        self.hardware = {}
        self.hardware_message = ''
        self.node.create_subscription(JointTrajectory, T.relative(T.JOINT_TRAJECTORY_TOPIC), self.on_trajectory,
                                      qos_profiles()['trajectory'])
        self.node.create_subscription(DiagnosticArray, T.DIAGNOSTICS, self.on_diag,
                                      qos_profiles()['status_sub'])
        self.executor = EventsExecutor()
        self.executor.add_node(self.node)

    def reset(self) -> None:
        self.start_ns, self.hardware, self.hardware_message = None, {}, ''

    @property
    def t(self) -> float | None:
        return None if self.start_ns is None else (time.time_ns() - self.start_ns) * 1e-9

    def on_trajectory(self, msg) -> None:
        self.start_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec

    def on_diag(self, msg) -> None:
        for status in msg.status:
            if 'hardware_node' in status.name:
                self.hardware = {kv.key: kv.value for kv in status.values}
                self.hardware_message = status.message

    # ------------------------------------------------------------------ lifecycle manager
    def lifecycle_client(self, node: str):
        from lifecycle_msgs.srv import ChangeState
        if node not in self.clients:
            self.clients[node] = self.node.create_client(ChangeState, f'/{node}/change_state')
        return self.clients[node]

    def transition(self, nodes, label: str, timeout: float, alive) -> str:
        """Take every node in ``nodes`` through transition ``label`` (lifecycle_msgs
        ChangeState), in parallel; '' when all succeeded, else why not.  ``alive()`` is ''
        while the processes live, else which died."""
        from lifecycle_msgs.srv import ChangeState
        deadline = time.monotonic() + timeout
        pending = list(nodes)
        while pending:                               # the services must be there first
            self.spin(0.05)
            pending = [n for n in pending if not self.lifecycle_client(n).service_is_ready()]
            if alive() or not running() or time.monotonic() > deadline:
                return alive() or f'{label}: no lifecycle service from {", ".join(pending)}'
        futures = {}
        for node in nodes:
            request = ChangeState.Request()
            request.transition.label = label
            futures[node] = self.lifecycle_client(node).call_async(request)
        while not all(f.done() for f in futures.values()):
            self.spin(0.05)
            if alive() or not running() or time.monotonic() > deadline:
                late = [n for n, f in futures.items() if not f.done()]
                return alive() or f'{label}: no answer from {", ".join(late)} within {timeout:.0f} s'
        failed = [n for n, f in futures.items() if not f.result().success]
        return f'{label} failed on {", ".join(failed)} (see its log)' if failed else ''

    def spin(self, seconds: float) -> None:
        spin_until(self.executor, self.node, time.monotonic_ns() + int(seconds * 1e9))

    def close(self) -> None:
        import rclpy
        self.node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


def exit_reason(code: int) -> str:
    return f'killed by {signal.Signals(-code).name}' if code < 0 else f'exit code {code}'


# Real-time scheduling (--realtime, on by default): SCHED_FIFO priorities in the order the
# cycle runs through the stages -- the drive tick first, then the high level (everything
# after it waits for its set-point; below the low level, the low level's handling of the
# samples it only stores preempted it: measured stamp -> high level 1.06 -> 0.82 ms and
# sample -> drive p50 2.35 -> 2.1 ms with the swap), then the low level; the recorder
# gets a lower real-time priority (it must keep up, nothing waits for it); the trajectory
# publisher and the robot-state node are not in the cycle and stay on the normal scheduler.
PRIORITIES = {'hardware_node': 80, 'low_level_controller': 70, 'high_level_controller': 75,
              'recorder': 40, 'trajectory_publisher': 0, 'robot_state_node': 0}
CONTROL = ('hardware_node', 'low_level_controller', 'high_level_controller')


# A reference bag (--reference): the topics of the comparison metrics, zstd-compressed --
# ~1.3 MB per 10 s law (3.9 MB for the three).  Left out: motor_states and the controllers' ~/state (so the
# reference table has no final ||pi~|| / zeta_hat), diagnostics, markers.
REFERENCE_TOPICS = (T.JOINT_STATES, T.CABLE_TENSIONS, T.JOINT_REFERENCE, T.TENSION_SETPOINT, T.DIAGNOSTICS,
                    T.HARDWARE_STATE, T.COMMAND_RECEIPTS,
                    T.MOTOR_COMMAND, T.END_EFFECTOR, T.END_EFFECTOR_REFERENCE)


#: the config-file parameters of each node (cdsm_core/node_parameters.py) -> the run_files field
CONFIG_PARAMETERS = {
    'trajectory_publisher': {'robot_config': 'robot', 'experiment_config': 'experiment'},
    'high_level_controller': {'robot_config': 'robot', 'controller_config': 'controllers'},
    'low_level_controller': {'robot_config': 'robot', 'controller_config': 'controllers'},
    'hardware_node': {'robot_config': 'robot', 'plant_config': 'plant', 'experiment_config': 'experiment'},
    'robot_state_node': {'robot_config': 'robot'},
}


def run_files(args):
    """The run's config files (cdsm_core.sim.experiment.ExperimentFiles), absolute (the nodes
    run from any directory): ``--robot`` etc., or the prototype's where not given (bench
    scripts that build their own ``args``)."""
    from cdsm_core.sim.experiment import ExperimentFiles
    return ExperimentFiles(*(Path(getattr(args, key, None) or config_path(f'{key}.yaml')).resolve()
                             for key in ('robot', 'experiment', 'controllers', 'plant')))


def overlay(law: str, args, path: Path) -> Path:
    """A second parameter file, loaded after ``--params``: per node, its scheduling, the law,
    the config files of the run (:func:`run_files`), the hardware backend if given, and the
    trajectory publisher's readiness gate -- per-node sections, so one file serves separate
    processes and the composed one alike."""
    import yaml
    sections = {}
    files = run_files(args)
    for name, priority in PRIORITIES.items():
        cpus = args.control_cpus if name in CONTROL else args.other_cpus
        sections[name] = {'realtime_priority': priority if args.realtime else 0, 'cpu_affinity': str(cpus)}
        sections[name].update({param: str(getattr(files, key)) for param, key in CONFIG_PARAMETERS.get(name, {}).items()})
    if getattr(args, 'hardware_backend', None):
        sections['hardware_node']['hardware_backend'] = args.hardware_backend
    sections['high_level_controller']['law'] = law
    for name in MANAGED:                 # the bring-up drives their transitions (run_law)
        sections[name]['autostart'] = False
    recorded = REFERENCE_TOPICS if args.reference else REFERENCE_TOPICS + (
        T.MOTOR_STATES, T.HIGH_STATE, T.LOW_STATE)
    sections['trajectory_publisher'].update(
        # the managed nodes are active before it starts (their lifecycle, driven here), and
        # wait_for_inputs has them receive; the others are only in the graph
        wait_for_nodes=['recorder', 'robot_state_node'],
        min_subscribers=2, wait_for_recorded_topics=[t for t in recorded if t != T.DIAGNOSTICS])
    path.write_text(yaml.safe_dump({name: {'ros__parameters': v} for name, v in sections.items()}))
    return path


@dataclass
class LawRun:
    """What the bring-up saw of one law-run; ``problems`` are one-line reasons it is bad."""
    law: str
    bag: Path
    completed: bool = False
    problems: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    cpu: dict = field(default_factory=dict)    # node -> CPU seconds used (user + system)
    wall: float = math.nan                     # seconds from the start of the processes
    hardware_problem: str = ''                 # the drives' last /diagnostics, if not running


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a live process [s] (/proc/<pid>/stat), NaN if unreadable."""
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')
    except (OSError, ValueError, IndexError):
        return math.nan


def run_law(law: str, bag: Path, args, monitor: Monitor, inject=None) -> LawRun:
    """Start the graph for ``law``, run the experiment, stop it in order.

    A dead process is reported, never hidden: the trajectory publisher after it sent the
    trajectory is not fatal (the high level holds it; the run goes on and the loss is
    noted); a dead controller is left for the hardware's watchdog to catch (the run goes
    on ``--grace`` seconds so the trip is recorded), then everything stops; a dead hardware
    node or recorder stops the run at once.  ``inject(t, procs, monitor)``, if given, is
    called on every pass of the loop once the experiment has started (bench/faults.py)."""
    result = LawRun(law, bag)
    logs = Path(args.out) / 'logs' / law
    logs.mkdir(parents=True, exist_ok=True)
    if bag.exists():
        print(f'replacing {bag}', flush=True)
        shutil.rmtree(bag)
    common = ['--ros-args', '--params-file', args.params, '--params-file',
              str(overlay(law, args, logs / 'parameters.yaml'))]
    recorder = ['-p', f'output:={bag}']
    if args.reference:       # small: compressed, the analysed topics only
        recorder += ['-p', 'compress:=true', '-p', 'topics:=[' + ', '.join(REFERENCE_TOPICS) + ']']
    processes = [n for n in reversed(ORDER) if args.deployment == 'processes' or n in SEPARATE]
    if args.deployment == 'composed':
        processes.append('composed')
    procs: dict[str, subprocess.Popen] = {}
    deaths: dict[str, str] = {}
    monitor.reset()
    stop_at = None
    started = time.monotonic()
    try:
        for name in processes:
            cmd = [sys.executable, '-m', f'cdsm_ros.{name}'] + common + (recorder if name == 'recorder' else [])
            procs[name] = subprocess.Popen(cmd, stdout=open(logs / f'{name}.log', 'w'),
                                           stderr=subprocess.STDOUT, start_new_session=True)
        print(f'[{law}] started {", ".join(f"{n} ({p.pid})" for n, p in procs.items())}; logs in {logs}',
              flush=True)

        def dead() -> str:
            for name, proc in procs.items():
                if proc.poll() is not None:
                    return f'{name} died before the start ({exit_reason(proc.returncode)}); log {logs / (name + ".log")}'
            return ''
        # the lifecycle manager: configure all (in parallel: each compiles its paths), then
        # activate one by one, the drives first
        managed = [n for n in MANAGED]
        problem = monitor.transition(managed, 'configure', args.ready_timeout, dead)
        for name in managed:
            if problem:
                break
            problem = monitor.transition([name], 'activate', 30.0, dead)
        if problem:
            result.problems.append(problem)
            print(f'[{law}] {problem}', flush=True)
            return result
        print(f'[{law}] {", ".join(managed)}: configured and active', flush=True)
        last_print = 0.0
        while True:
            monitor.spin(0.1)
            if not running():
                result.problems.append('interrupted')
                print(f'[{law}] interrupted', flush=True)
                break
            t = monitor.t
            if inject is not None and t is not None and t >= 0.0:
                inject(t, procs, monitor)
            for name, proc in procs.items():
                if name in deaths or proc.poll() is None:
                    continue
                when = 'before the start' if t is None or t < 0 else f'at t = {t:.2f} s'
                deaths[name] = f'{name} died {when} ({exit_reason(proc.returncode)}); log {logs / (name + ".log")}'
                if name in OPTIONAL and monitor.start_ns is not None:
                    result.notes.append(f'{deaths[name]}; {OPTIONAL[name]}')
                else:
                    result.problems.append(deaths[name])
                print(f'[{law}] {deaths[name]}', flush=True)
                if name in ('high_level_controller', 'low_level_controller') and monitor.start_ns is not None:
                    stop_at = min(stop_at or math.inf, time.monotonic() + args.grace)
                elif name not in OPTIONAL or monitor.start_ns is None:
                    stop_at = time.monotonic()
            now = time.monotonic()
            if stop_at is not None and now >= stop_at:
                break
            if monitor.start_ns is None and now - started > args.ready_timeout:
                result.problems.append(f'the graph did not start within {args.ready_timeout:.0f} s')
                print(f'[{law}] {result.problems[-1]}', flush=True)
                break
            if now - last_print >= 1.0:
                last_print = now
                hw = monitor.hardware
                when = 'waiting for the graph' if t is None else f't = {t:5.2f} / {args.duration:.2f} s'
                print(f'[{law}] {when} | hardware {monitor.hardware_message or "?"}, {hw.get("rate_hz", "?")} Hz, '
                      f'command latency at the drives p99 {hw.get("latency_p99_ms", "?")} ms', flush=True)
            if t is not None and t >= args.duration:
                result.completed = stop_at is None
                break
    finally:
        hardware_status = monitor.hardware_message
        result.cpu = {name: cpu_seconds(proc.pid) for name, proc in procs.items() if proc.poll() is None}
        result.wall = time.monotonic() - started
        for name in ORDER[:3] + ('composed',) + ORDER[3:]:
            if name in procs:
                code = stop_process(name, procs[name])
                if code not in (0, -signal.SIGINT) and name not in deaths:
                    print(f'  {name} exited with {code}', flush=True)
        if bag.is_dir() and not (bag / 'metadata.yaml').exists():
            # The recorder did not close its bag (killed): rebuild it from its flushed chunks.
            from cdsm_core.io.bag_format import BagError
            from cdsm_core.io.bag_recovery import recover_bag
            try:
                print(f'  {bag}: recorder did not close the bag; recovered '
                      f'{recover_bag(bag)} messages', flush=True)
            except BagError as exc:
                result.problems.append(f'bag unreadable: {exc}')
    if hardware_status and not hardware_status.startswith(('running', 'waiting')):
        result.hardware_problem = f'hardware {hardware_status}'
        result.problems.append(result.hardware_problem)
    return result


def experiment_setup(args):
    """The experiment the graph runs (the run's config files, :func:`run_files`), loaded once
    for the headless runs of the bring-up: the capacity probe and the comparison."""
    from cdsm_core.sim import experiment
    return experiment.ExperimentSetup.load(run_files(args))


def headless_rms(laws, duration: float, setup) -> dict[str, float]:
    """RMS ||q~|| of each law's headless run (the modelled loop): what the graph must match."""
    from cdsm_core.sim import experiment
    return {law: experiment.rms_joint_error(experiment.run_law(law, setup, duration=duration))
            for law in laws}


def check_capacity(setup):
    """Probe this machine before the graph starts (cdsm_core.sim.capacity, ~4 s) and say
    loudly if the 250 Hz graph will not fit on it: its runs would trip for want of CPU."""
    from cdsm_core.sim import capacity
    found = capacity.probe(setup)
    if found.enough:
        print(f'capacity: {found.describe()}', flush=True)
    else:
        print(f'WARNING capacity: {found.describe()}; expect late commands and watchdog trips',
              file=sys.stderr, flush=True)
    return found


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='cdsm run', description=__doc__.split('\n')[0])
    parser.add_argument('--law', choices=LAWS + ('all',), default='all',
                        help=f"high-level law (all: the paper's comparison, {', '.join(COMPARISON)})")
    parser.add_argument('--out', default='bags', help='bags go to OUT/<law>/ (default: bags)')
    parser.add_argument('--duration', type=float, default=None,
                        help='experiment time to run [s] (default: the whole trajectory)')
    parser.add_argument('--params', default=config_path('nodes.yaml'), help='node parameter file')
    parser.add_argument('--robot', default=None, help='robot config (default: the prototype\'s config/robot.yaml)')
    parser.add_argument('--experiment', default=None, help='experiment config (default: config/experiment.yaml)')
    parser.add_argument('--controllers', default=None, help='controllers config (default: config/controllers.yaml)')
    parser.add_argument('--plant', default=None, help='simulated plant config (default: config/plant.yaml)')
    parser.add_argument('--hardware-backend', default=None,
                        help='the drives: package.module:ClassName implementing '
                        'cdsm_core.runtime.hardware_interface.HardwareInterface (default: nodes.yaml\'s)')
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
    parser.add_argument('--deployment', choices=('processes', 'composed'), default='processes',
                        help='each node its own process, or the four nodes in one (cdsm_ros.composed); '
                        'the recorder is always its own process')
    parser.add_argument('--discovery', choices=('LOCALHOST', 'SUBNET', 'SYSTEM_DEFAULT'), default=None,
                        help='ROS_AUTOMATIC_DISCOVERY_RANGE of the graph (default: the environment\'s, '
                        'else LOCALHOST: no other machine sees the graph or can publish to it)')
    parser.add_argument('--grace', type=float, default=1.0,
                        help='after a controller dies, keep the graph up this long so the '
                        "hardware's watchdog trip is recorded [s]")
    parser.add_argument('--min-commanded', type=float, default=0.995,
                        help='a law-run with fewer samples commanded at the hardware fails')
    parser.add_argument('--rms-tolerance', type=float, default=0.10,
                        help="a law-run whose RMS ||q~|| is further than this (relative) from "
                        "the headless run's (the modelled loop) fails")
    args = parser.parse_args(argv)
    if args.other_cpus:
        try:
            os.sched_setaffinity(0, parse_cpus(args.other_cpus))
        except (OSError, ValueError) as exc:
            print(f'warning: --other-cpus {args.other_cpus!r} not applied ({exc})', flush=True)
    from cdsm_core.config import ConfigError
    try:
        setup = experiment_setup(args)      # every config file read and checked before any motion
    except ConfigError as exc:
        print(f'cdsm run: configuration error: {exc}', file=sys.stderr, flush=True)
        return 2
    if args.duration is None:
        args.duration = setup.trajectory.duration
    signal.signal(signal.SIGINT, lambda s, f: _STOP.append(s))
    signal.signal(signal.SIGTERM, lambda s, f: _STOP.append(s))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = (args.discovery or os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE')
                                                   or 'LOCALHOST')
    print(f'ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")}, discovery range '
          f'{os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"]}', flush=True)
    capacity = check_capacity(setup)
    monitor = Monitor()
    results: list[LawRun] = []
    try:
        for law in (COMPARISON if args.law == 'all' else (args.law,)):
            results.append(run_law(law, Path(args.out) / law, args, monitor))
            if 'interrupted' in results[-1].problems:
                break
    finally:
        monitor.close()
    metrics = {}
    readable = [r for r in results if (r.bag / 'metadata.yaml').exists()]
    if not args.no_analysis and readable:
        from cdsm_core.io.analysis.cli import analyze_bags
        from cdsm_core.io.analysis.metrics import run_problems
        analysed = analyze_bags([r.bag for r in readable], robot=setup.robot,
                                figures_dir=Path(args.out) / 'figures')
        reference = headless_rms([r.law for r in readable], args.duration, setup)
        for r, m in zip(readable, analysed):
            metrics[r.law] = m
            if m.trip_state and r.hardware_problem in r.problems:   # the analysis says it with its time
                r.problems.remove(r.hardware_problem)
            r.problems.extend(p for p in run_problems(m, min_commanded=args.min_commanded,
                                                      reference_rms=reference[r.law],
                                                      rms_tolerance=args.rms_tolerance,
                                                      require_hardware_topics=True)
                              if p not in r.problems)
            r.notes.append(f'RMS ||q~|| {m.q_rms:.4g} rad vs headless {reference[r.law]:.4g} rad')
    write_summary(Path(args.out) / 'summary.json', results, metrics)
    print(f'bags: {", ".join(str(r.bag) for r in results)}', flush=True)
    bad = [r for r in results if r.problems or not r.completed]
    for r in results:
        for note in r.notes:
            print(f'{r.law}: {note}', flush=True)
    if bad and not capacity.enough:
        print(f'capacity: {capacity.describe()}', file=sys.stderr, flush=True)
    for r in bad:
        reasons = r.problems or ['did not complete']
        print(f'FAILED {r.law}: ' + '; '.join(reasons), file=sys.stderr, flush=True)
    return 1 if bad else 0


def write_summary(path: Path, results, metrics) -> None:
    """OUT/summary.json: per law-run what the bring-up saw and the analysis measured."""
    import json
    path.parent.mkdir(parents=True, exist_ok=True)
    out = []
    for r in results:
        m = metrics.get(r.law)
        out.append({'law': r.law, 'bag': str(r.bag), 'completed': r.completed, 'problems': r.problems,
                    'notes': r.notes, 'cpu_seconds': r.cpu, 'wall_seconds': r.wall,
                    'metrics': m.as_dict() if m is not None else None})
    def clean(value):        # NaN (not measured) -> null: strict JSON
        if isinstance(value, float) and value != value:
            return None
        if isinstance(value, dict):
            return {k: clean(v) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return [clean(v) for v in value]
        return value
    path.write_text(json.dumps(clean(out), indent=1, default=float))


if __name__ == '__main__':
    sys.exit(main())
