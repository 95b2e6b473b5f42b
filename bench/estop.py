"""How soon `cdsm estop` and `cdsm reset` act on the running graph, as the drives report it.

    PYTHONPATH=. .venv/bin/python bench/estop.py [--n 20] [--load] [--law pid] [--cdsm CMD]
        [--service] [--domain 103]

1. Start-up of the client alone, no graph: `cdsm estop` against a stand-in local control
   server in this process (it answers at once), each ``--startup`` times, with the ROS
   wheels' re-execution of every Python process (the ``ros_wheels_bootstrapper.pth`` that
   sets LD_LIBRARY_PATH and execs the interpreter again) and without it
   (_ROS_WHEELS_BOOTSTRAP_COMPLETE=1 and CDSM_SKIPPED_BOOTSTRAP=1 set beforehand, as a
   wrapper would: cdsm_ros/ctl_drives.py re-executes itself with the bootstrap before it needs ROS); a bare
   ``python -c pass`` both ways for scale; and the server's ``poll()`` with nothing waiting
   (what the hardware node pays every tick).
2. Starts the graph (`cdsm run --law LAW --no-analysis`, the bring-up, SCHED_FIFO as it
   sets it), optionally with two normal-priority busy loops beside it (``--load``, as
   bench/soak.py), waits until the drives run, then ``--n`` times, at random points of the
   run: calls `cdsm estop` as a user would (a shell runs CMD), waits for the drives' e-stop
   state, holds a random 0.5-1.5 s, calls `cdsm reset`, waits for the drives to leave it
   (waiting, then running on the controllers' next command), and waits a random 1-3 s.
   Each is timed from the call (wall clock just before the shell starts) to the drives'
   state as the hardware itself reports it: the stamp of the first ``hardware_node/state``
   sample (the hardware stamps its ticks with wall time) or /diagnostics (sent at once on a
   state change) that shows it, whichever is earlier -- not when this process heard it (a
   normal-priority process beside the SCHED_FIFO graph may hear it late, or miss a sample).

Prints a table: median, p90, p99 and max of both, the wall time of the `cdsm` process itself,
and which path each call took (the local control socket or the ROS service, as `cdsm`
printed).  CMD defaults to the `cdsm` beside this interpreter, run with PYTHONPATH=ROOT (the
source tree; `make install-self` makes the script's entry point current).  ROS_DOMAIN_ID
defaults to 103 here.  Timing: run nothing else meanwhile.
"""
from __future__ import annotations

import argparse
import os
import random
import shlex
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

ESTOP, WAITING, RUNNING = 3.0, 0.0, 1.0
STATE_NAMES = {0.0: 'waiting', 1.0: 'running', 2.0: 'safe', 3.0: 'estop', 4.0: 'inactive'}


def default_cdsm() -> str:
    return str(Path(sys.executable).parent / 'cdsm')


def script_is_current(command: str) -> str:
    """'' if CMD's first word is a console script entering at cdsm_ros.ctl:console (or not a
    script at all), else a warning."""
    first = Path(shlex.split(command)[0])
    try:
        text = first.read_text(errors='replace')[:2000]
    except OSError:
        return ''
    if 'cdsm_core.cli import main' in text:
        return (f'{first} enters at cdsm_core.cli:main (an install from before the fast path: it imports '
                'cdsm_core, ~1.3 s, then runs cdsm_ros.ctl in a second process); make install-self updates it')
    return ''


def client_env(env: dict, cache: Path) -> dict:
    """``env`` for the `cdsm` calls, their bytecode cached in ``cache``: an installed cdsm has
    its .pyc files (pip compiles them); a source tree run with PYTHONDONTWRITEBYTECODE (as
    here) compiles every module again on each start."""
    out = dict(env, PYTHONPYCACHEPREFIX=str(cache))
    out.pop('PYTHONDONTWRITEBYTECODE', None)
    return out


def stats(values) -> dict:
    a = np.asarray([v for v in values if v is not None], float)
    if not a.size:
        return {'n': 0, 'median': float('nan'), 'p90': float('nan'), 'p99': float('nan'), 'max': float('nan')}
    return {'n': int(a.size), 'median': float(np.median(a)), 'p90': float(np.percentile(a, 90)),
            'p99': float(np.percentile(a, 99)), 'max': float(a.max())}


def row(name: str, values, unit_scale: float = 1e3) -> str:
    s = stats(values)
    return (f'| {name} | {s["n"]} | {s["median"] * unit_scale:.1f} | {s["p90"] * unit_scale:.1f} | '
            f'{s["p99"] * unit_scale:.1f} | {s["max"] * unit_scale:.1f} |')


# ---------------------------------------------------------------------- 1. start-up
def startup(command: str, repeats: int) -> list[str]:
    """Wall times of the client against a stand-in server, and of a bare interpreter."""
    from cdsm_ros.ctl_drives import local_control
    lc = local_control()
    domain = 250 + os.getpid() % 5     # a domain of its own: only the stand-in serves it
    server = lc.LocalControlServer('/hardware_node', domain)
    stop = threading.Event()

    def serve():
        while not stop.is_set():
            for request in server.poll():
                request.answer('ok', 'estop', 'drives estop (stand-in)')
            time.sleep(0.0005)
    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    polls = []
    lines = []
    try:
        env = client_env(dict(os.environ, PYTHONPATH=str(ROOT), ROS_DOMAIN_ID=str(domain)),
                         Path(tempfile.mkdtemp(prefix='bench_estop_pyc_')))
        env.pop('_ROS_WHEELS_BOOTSTRAP_COMPLETE', None)
        env.pop('LD_LIBRARY_PATH', None)
        fast = dict(env, _ROS_WHEELS_BOOTSTRAP_COMPLETE='1', CDSM_SKIPPED_BOOTSTRAP='1')   # as a wrapper would
        times = {}
        subprocess.run(shlex.split(command) + ['estop'], env=env, capture_output=True)   # writes the .pyc
        for label, cmd, environ in (
                ('python -c pass (with the .pth re-exec)', [sys.executable, '-c', 'pass'], env),
                ('python -c pass (without)', [sys.executable, '-c', 'pass'], fast),
                ('cdsm estop, stand-in server (with the .pth re-exec)', shlex.split(command) + ['estop'], env),
                ('cdsm estop, stand-in server (without)', shlex.split(command) + ['estop'], fast)):
            times[label] = []
            for _ in range(repeats):
                start = time.perf_counter()
                done = subprocess.run(cmd, env=environ, capture_output=True, text=True)
                times[label].append(time.perf_counter() - start)
                if cmd[-1] == 'estop' and 'local control socket' not in done.stdout:
                    raise SystemExit(f'{command} estop did not take the local path: {done.stdout}{done.stderr}')
        stop.set()
        thread.join(1)
        for _ in range(20000):             # nothing waiting: what every tick pays
            start = time.perf_counter()
            server.poll()
            polls.append(time.perf_counter() - start)
        lines.append('| start-up [ms] | n | median | p90 | p99 | max |')
        lines.append('| --- | --- | --- | --- | --- | --- |')
        lines += [row(label, values) for label, values in times.items()]
        lines.append(row('LocalControlServer.poll(), nothing waiting [us]', polls, 1e6))
    finally:
        stop.set()
        server.close()
    return lines


# ---------------------------------------------------------------------- 2. the graph
class Watch:
    """hardware_node/state and /diagnostics, with the hardware's own stamps."""

    def __init__(self, domain: int):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.experimental import EventsExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node('bench_estop', context=self.context)
        self.samples: list[tuple[int, float]] = []       # (stamp ns, state code)
        qos = QoSProfile(depth=200, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.node.create_subscription(JointState, '/hardware_node/state', self.on_state, qos)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self.on_diag,
                                      QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)

    def on_state(self, msg) -> None:
        names = list(msg.name)
        if 'state' in names:
            stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            self.samples.append((stamp, msg.position[names.index('state')]))

    def on_diag(self, msg) -> None:
        stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        for status in msg.status:
            if status.name.endswith('hardware_node: loop'):
                state = {kv.key: kv.value for kv in status.values}.get('state')
                code = {v: k for k, v in STATE_NAMES.items()}.get(state)
                if code is not None:
                    self.samples.append((stamp, code))

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.01, max(0.0, end - time.monotonic())))

    def first(self, after_ns: int, codes) -> int | None:
        stamps = [s for s, code in self.samples if s >= after_ns and code in codes]
        return min(stamps) if stamps else None

    def latest(self) -> float | None:
        return max(self.samples)[1] if self.samples else None

    def close(self) -> None:
        self.node.destroy_node()
        self.context.try_shutdown()


def call(command: str, what: str, env: dict, watch: Watch, codes, timeout: float):
    """(latency to the drives' state [s] or None, the cdsm process's wall time [s], path, output)."""
    shell = f'{command} {what}'
    t_call = time.time_ns()
    start = time.perf_counter()
    proc = subprocess.Popen(shell, shell=True, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    wall = None
    give_up = time.monotonic() + timeout
    while time.monotonic() < give_up:
        watch.spin(0.01)
        if wall is None and proc.poll() is not None:
            wall = time.perf_counter() - start
        if wall is not None and watch.first(t_call, codes) is not None:
            break
    if proc.poll() is None:
        proc.kill()
    out = proc.communicate()[0]
    seen = watch.first(t_call, codes)
    path = ('local' if 'local control socket' in out else 'service' if 'ROS service' in out else 'failed')
    return (None if seen is None else (seen - t_call) * 1e-9), wall, path, out.strip()


def graph_run(args) -> list[str]:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    env.setdefault('ROS_DOMAIN_ID', str(args.domain))
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    domain = int(env['ROS_DOMAIN_ID'])
    out = Path(tempfile.mkdtemp(prefix='bench_estop_'))
    duration = 86400.0                 # stopped (SIGINT) when the calls are done
    bringup = subprocess.Popen([sys.executable, '-m', 'cdsm_ros.bringup', '--law', args.law, '--duration',
                                str(duration), '--out', str(out), '--no-analysis'], env=env, cwd=ROOT,
                               stdout=open(out / 'bringup.log', 'w'), stderr=subprocess.STDOUT)
    workers = ([subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(2)]
               if args.load else [])
    # this process above the normal ones (it reads the hardware's stamps, but a starved reader
    # misses samples); its children, the shells running cdsm, start on the normal scheduler,
    # as a user's do
    from cdsm_ros.ctl_drives import above_normal_processes
    above_normal_processes()
    watch = Watch(domain)
    rng = random.Random(args.seed)
    command = args.cdsm + (' --service' if args.service else '')
    env = client_env(env, out / 'pyc')
    estops, resets = [], []
    try:
        def until_running(seconds: float) -> bool:
            """Wait for the drives to run; a trip (safe) on the way is reset (and said)."""
            give_up = time.monotonic() + seconds
            while time.monotonic() < give_up:
                watch.spin(0.1)
                if bringup.poll() is not None:
                    raise SystemExit(f'the bring-up ended ({bringup.returncode}): {out / "bringup.log"}')
                if watch.latest() == RUNNING:
                    return True
                if watch.latest() == 2.0:
                    print('   the drives tripped (safe; see the hardware log): reset', flush=True)
                    subprocess.run(f'{command} reset', shell=True, env=env, capture_output=True)
                    watch.spin(1.0)
            return False
        if not until_running(180):
            raise SystemExit(f'the drives never ran within 180 s: {out / "bringup.log"}')
        watch.spin(2.0)
        for i in range(args.n):
            watch.spin(rng.uniform(1.0, 3.0))
            if watch.latest() != RUNNING and not until_running(30):   # the controllers resume first
                print('   the drives did not run again within 30 s: measuring from where they are', flush=True)
            estops.append(call(command, 'estop', env, watch, (ESTOP,), args.timeout))
            watch.spin(rng.uniform(0.5, 1.5))
            resets.append(call(command, 'reset', env, watch, (WAITING, RUNNING), args.timeout))
            e, r = estops[-1], resets[-1]
            print(f'{i + 1}/{args.n}: estop {e[0] * 1e3 if e[0] is not None else float("nan"):.1f} ms ({e[2]}), '
                  f'reset {r[0] * 1e3 if r[0] is not None else float("nan"):.1f} ms ({r[2]})', flush=True)
            for what, result in (('estop', e), ('reset', r)):
                if result[0] is None:
                    print(f'   {what}: the drives never reported it within {args.timeout:g} s; cdsm said: '
                          f'{result[3][-300:]}', flush=True)
    finally:
        watch.close()
        for worker in workers:
            worker.kill()
            worker.wait()
        if bringup.poll() is None:
            bringup.send_signal(signal.SIGINT)
            try:
                bringup.wait(90)
            except subprocess.TimeoutExpired:
                bringup.kill()
                bringup.wait()
    paths = {what: {p: sum(1 for r in results if r[2] == p) for p in ('local', 'service', 'failed')}
             for what, results in (('estop', estops), ('reset', resets))}
    lines = [f'graph: cdsm run --law {args.law}, load {"two busy loops" if args.load else "none"}, '
             f'{args.n} x estop + reset, `{command}`; bring-up log {out / "bringup.log"}', '',
             '| call -> drives\' state [ms] | n | median | p90 | p99 | max |', '| --- | --- | --- | --- | --- | --- |',
             row('estop -> estop', [r[0] for r in estops]), row('reset -> waiting/running', [r[0] for r in resets]),
             row('cdsm estop process wall time', [r[1] for r in estops]),
             row('cdsm reset process wall time', [r[1] for r in resets]), '']
    for what, count in paths.items():
        missed = sum(1 for r in (estops if what == 'estop' else resets) if r[0] is None)
        lines.append(f'{what}: path local socket {count["local"]}, ROS service {count["service"]}, '
                     f'failed {count["failed"]}; never reported by the drives within {args.timeout:g} s: {missed}')
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--n', type=int, default=20, help='e-stop + reset pairs')
    parser.add_argument('--load', action='store_true', help='two busy loops beside the graph')
    parser.add_argument('--law', default='pid')
    parser.add_argument('--cdsm', default=default_cdsm(), help='the command a user types for `cdsm`')
    parser.add_argument('--service', action='store_true', help='the ROS service path only (cdsm ... --service)')
    parser.add_argument('--domain', type=int, default=103, help='ROS_DOMAIN_ID unless set')
    parser.add_argument('--timeout', type=float, default=30.0, help='longest wait for the drives\' state [s]')
    parser.add_argument('--startup', type=int, default=10, help='start-up repeats (0: skip part 1)')
    parser.add_argument('--no-graph', action='store_true', help='part 1 only')
    parser.add_argument('--seed', type=int, default=1)
    args = parser.parse_args(argv)
    warning = script_is_current(args.cdsm)
    if warning:
        print(f'warning: {warning}', file=sys.stderr)
    lines = startup(args.cdsm, args.startup) if args.startup > 0 else []
    if lines:
        print('\n'.join(lines) + '\n', flush=True)
    if not args.no_graph:
        print('\n'.join(graph_run(args)))
    return 0


if __name__ == '__main__':
    sys.exit(main())
