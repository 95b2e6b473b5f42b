"""One law-run of `cdsm run` (:func:`run_law`): its processes started, their lifecycle
driven, watched until the experiment ends or a process dies, then stopped in order, and
what was seen (:class:`LawRun`)."""
from __future__ import annotations

import math
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from .bringup_monitor import Monitor
from .bringup_parameters import MANAGED, REFERENCE_TOPICS, overlay
from .spin import running

# Stop order (start order is the reverse): the recorder closes its bag while the loop still
# runs (so the bag ends on a running graph, not on its orderly stop); then the hardware, so
# its drives never see their controllers vanish (an orderly stop is not a watchdog trip);
# then the controllers, which by then have nothing to do.  The robot-state node (end_effector,
# robot_markers) is outside the cycle: it goes right after the recorder.
ORDER = ('recorder', 'robot_state_node', 'trajectory_publisher', 'hardware_node', 'high_level_controller',
         'low_level_controller')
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


def exit_reason(code: int) -> str:
    return f'killed by {signal.Signals(-code).name}' if code < 0 else f'exit code {code}'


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
