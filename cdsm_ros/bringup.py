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

Here: the command, the headless comparison and the summary; what each process is given in
bringup_parameters.py, one law-run's processes in bringup_graph.py, the bring-up's own node
(progress, lifecycle manager) in bringup_monitor.py.
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
from pathlib import Path

from cdsm_core.control import registry

from .bringup_graph import LawRun, run_law
from .bringup_monitor import Monitor
from .bringup_parameters import run_files
from .parameters import config_path
from .realtime import parse_cpus
from .spin import _STOP

LAWS = registry.names(registry.HIGH)                                    # what --law takes
COMPARISON = registry.names(registry.HIGH, comparison_only=True)         # what --law all runs


def experiment_setup(args):
    """The experiment the graph runs (the run's config files, bringup_parameters.run_files),
    loaded once for the headless runs of the bring-up: the capacity probe and the comparison."""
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
