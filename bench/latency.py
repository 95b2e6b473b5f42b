"""Latency and loop-period benchmark of the ROS 2 graph, with a plain sleep loop for scale.

    PYTHONPATH=. .venv/bin/python bench/latency.py [--law theorem1] [--duration 10]
        [--no-realtime] [--control-cpus 1] [--other-cpus 0] [--sleep-seconds 20] [--keep DIR]

1. Runs the bring-up (four nodes + recorder, one law, ``--duration`` s of experiment time)
   into a temporary directory and reads the bag:
   * sample -> command latency at the drive (the hardware's command receipts: arrival of
     the command there minus the sample's stamp; what cdsm_core.io.analysis reports) and, for
     comparison, from the recorder's receive times;
   * the hardware's tick period: scheduled stamp + how late the loop woke
     (``hardware_node/state`` tick_late), consecutive differences;
   * the fraction of samples that got a command carrying their stamp, stale-hold events.
2. Runs a plain Python absolute-deadline ``time.sleep`` loop at 4 ms for ``--sleep-seconds``
   on the same machine (nothing else of ours running) and reports the same period figures,
   and how often it stalled over 35 ms.
Prints one table.  ROS_DOMAIN_ID defaults to 101 here (set it to run beside others).
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from cdsm_core.control import registry  # noqa: E402

PERIOD = 0.004


def sleep_loop(seconds: float, period: float = PERIOD) -> np.ndarray:
    """Periods [s] of an absolute-deadline sleep loop (it catches up after a stall)."""
    period_ns = int(period * 1e9)
    deadline = time.monotonic_ns()
    end = deadline + int(seconds * 1e9)
    starts = []
    while deadline < end:
        deadline += period_ns
        remaining = deadline - time.monotonic_ns()
        if remaining > 0:
            time.sleep(remaining * 1e-9)
        starts.append(time.monotonic_ns())
    return np.diff(np.array(starts)) * 1e-9


def period_stats(periods: np.ndarray) -> dict:
    return {'p50': np.median(periods), 'p99': np.percentile(periods, 99), 'max': periods.max(),
            'over6': float(np.mean(periods > 0.006)), 'stalls35': int(np.sum(periods > 0.035)),
            'n': periods.size}


def graph_run(args, out: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    env.setdefault('ROS_DOMAIN_ID', '101')
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    cmd = [sys.executable, '-m', 'cdsm_ros.bringup', '--law', args.law, '--out', str(out),
           '--duration', str(args.duration), '--no-analysis',
           '--realtime' if args.realtime else '--no-realtime']
    if args.control_cpus is not None:
        cmd += ['--control-cpus', args.control_cpus]
    if args.other_cpus is not None:
        cmd += ['--other-cpus', args.other_cpus]
    print('running:', ' '.join(cmd), flush=True)
    proc = subprocess.run(cmd, env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          text=True, timeout=args.duration + 120)
    if proc.returncode != 0:
        print(proc.stdout[-3000:])
        raise SystemExit(f'bring-up failed ({proc.returncode})')

    from cdsm_core.io.analysis.health import command_receipts, recorder_latency
    from cdsm_core.io.analysis.run import load_run
    run = load_run(out / args.law)
    bag = recorder_latency(run)
    drive = command_receipts(run)
    state = run.get('/hardware_node/state')
    names = list(state.names)
    values = state.position
    keep = (state.stamp >= run.t0) & (state.stamp <= run.t1)
    col = {n: values[keep, names.index(n)] for n in ('tick_late', 'stale_events')}
    started = state.stamp_ns[keep] + (col['tick_late'] * 1e9).astype(np.int64)
    periods = np.diff(started) * 1e-9
    return {'bag_latency': bag, 'drive': drive, 'periods': periods,
            'stale_events': int(col['stale_events'].max() - col['stale_events'].min())}


def fmt_ms(x: float) -> str:
    return f'{1e3 * x:8.2f}'


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--law', default='theorem1', choices=registry.names(registry.HIGH))
    parser.add_argument('--duration', type=float, default=10.0)
    parser.add_argument('--realtime', action=argparse.BooleanOptionalAction, default=True)
    parser.add_argument('--control-cpus', default=None)
    parser.add_argument('--other-cpus', default=None)
    parser.add_argument('--sleep-seconds', type=float, default=20.0)
    parser.add_argument('--keep', default=None, help='keep the bag under this directory')
    args = parser.parse_args(argv)

    with tempfile.TemporaryDirectory(prefix='cdsm_latency_') as tmp:
        out = Path(args.keep) if args.keep else Path(tmp)
        g = graph_run(args, out)
    print(f'sleep loop: {args.sleep_seconds:.0f} s at {PERIOD * 1e3:.0f} ms ...', flush=True)
    s = period_stats(sleep_loop(args.sleep_seconds))
    hw = period_stats(g['periods'])
    bag, drive = g['bag_latency'], g['drive']

    mode = ('SCHED_FIFO' if args.realtime else 'normal scheduler') + \
        (f', control cpus {args.control_cpus}' if args.control_cpus is not None else '')
    print(f'\n{args.law}, {args.duration:.0f} s through the graph with the recorder ({mode})')
    print(f'{"":44s} {"p50 ms":>8s} {"p99 ms":>8s} {"max ms":>8s}')
    print(f'{"latency sample->command, at the drive":44s} {fmt_ms(drive["p50"])} {fmt_ms(drive["p99"])} '
          f'{fmt_ms(drive["max"])}')
    print(f'{"latency sample->command, recorder receive times":44s} {fmt_ms(bag["p50"])} '
          f'{fmt_ms(bag["p99"])} {fmt_ms(bag["max"])}')
    for label, st in (('hardware tick period', hw), (f'plain sleep loop period ({args.sleep_seconds:.0f} s)', s)):
        print(f'{label:44s} {fmt_ms(st["p50"])} {fmt_ms(st["p99"])} {fmt_ms(st["max"])}   '
              f'>6 ms: {100 * st["over6"]:.2f} %, >35 ms: {st["stalls35"]} of {st["n"]}')
    print(f'samples with a command carrying their stamp at the drive: {100 * drive["fraction"]:.2f} % of '
          f'{drive["samples"]}, in time {100 * drive["in_time_fraction"]:.2f} %; '
          f'stale-hold events: {g["stale_events"]}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
