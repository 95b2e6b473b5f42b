"""Soak benchmark of the ROS graph: many `cdsm run --law all`, with and without background load.

    PYTHONPATH=. .venv/bin/python bench/soak.py [--runs 10] [--load none busy] \
        [--deployment processes] [--sleep-seconds 20] [--out runs/soak]

For each load condition (``none``: nothing else of ours running; ``busy``: two
normal-priority busy loops, ``python -c 'while True: pass'``, one per core of this 2-core
VM) it first runs a plain Python absolute-deadline sleep loop at 4 ms for
``--sleep-seconds`` (the machine's own jitter, for scale), then ``--runs`` consecutive
``cdsm run --law all`` (each law-run: the four nodes and the recorder, 10 s of experiment,
analysed; bags in OUT/<deployment>-<load>/<i>/).  Every figure comes from the bring-up's
OUT/.../summary.json, i.e. from the hardware's own command receipts and supervisor state:

* trips, and the exit code of `cdsm run` (non-zero = some law-run failed its checks);
* commanded: samples that got a command carrying their stamp at the drive; in time:
  before the hardware's next tick;
* sample -> command latency at the drive, p50 / p99 / max per law-run;
* RMS ||q~|| of the run against the headless run of the same law (the modelled loop).

Prints per condition a markdown table, a per-law table, and where the cycle's time goes
(the controllers' ~/state input_latency / compute_time and the receipts) with each
process's CPU share; `--report DIR` re-prints them from an earlier soak.  Takes ~57 s per
`cdsm run --law all` on the 2-core VM (10 runs x 2 conditions: ~25 min).
ROS_DOMAIN_ID defaults to 102 here.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from bench.latency import period_stats, sleep_loop  # noqa: E402
from cdsm_core.control import registry  # noqa: E402

LAWS = registry.names(registry.HIGH, comparison_only=True)   # what `cdsm run --law all` runs


def busy_loops(count: int) -> list[subprocess.Popen]:
    return [subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(count)]


def one_run(out: Path, deployment: str, duration: float | None) -> tuple[int, list, float]:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    env.setdefault('ROS_DOMAIN_ID', '102')
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    cmd = [sys.executable, '-m', 'cdsm_ros.bringup', '--law', 'all', '--out', str(out),
           '--deployment', deployment]
    if duration is not None:
        cmd += ['--duration', str(duration)]
    started = time.monotonic()
    with open(out.with_suffix('.log'), 'w') as log:
        proc = subprocess.run(cmd, env=env, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT, timeout=900)
    summary = json.loads((out / 'summary.json').read_text()) if (out / 'summary.json').exists() else []
    return proc.returncode, summary, time.monotonic() - started


def condition(args, deployment: str, load: str) -> dict:
    workers = busy_loops(2) if load == 'busy' else []
    try:
        time.sleep(1.0 if workers else 0.0)
        sleep = period_stats(sleep_loop(args.sleep_seconds))
        runs = []
        base = Path(args.out) / f'{deployment}-{load}'
        base.mkdir(parents=True, exist_ok=True)
        for i in range(args.runs):
            out = base / str(i)
            code, summary, wall = one_run(out, deployment, args.duration)
            runs.append({'code': code, 'summary': summary, 'wall': wall})
            bad = [f"{r['law']}: {'; '.join(r['problems'])}" for r in summary if r['problems']]
            print(f'[{deployment}, load {load}] run {i + 1}/{args.runs}: exit {code} in {wall:.0f} s'
                  + (' | ' + ' | '.join(bad) if bad else ''), flush=True)
    finally:
        for worker in workers:
            worker.kill()
            worker.wait()
    return {'deployment': deployment, 'load': load, 'sleep': sleep, 'runs': runs}


def law_rows(result: dict):
    for run in result['runs']:
        for r in run['summary']:
            yield run, r


def reference_rms(r: dict) -> float:
    for note in r['notes']:
        if 'vs headless' in note:
            return float(note.split('vs headless')[1].split()[0])
    return float('nan')


def report(result: dict, tolerance: float) -> str:
    rows = list(law_rows(result))
    metrics = [r['metrics'] or {} for _, r in rows]

    def values(key):
        return np.array([m.get(key) if m.get(key) is not None else np.nan for m in metrics], float)
    commanded, in_time = values('commanded'), values('in_time')
    p50, p99, worst = values('latency_p50'), values('latency_p99'), values('latency_max')
    rms = values('q_rms')
    ref = np.array([reference_rms(r) for _, r in rows])
    within = np.abs(rms - ref) <= tolerance * ref
    trips = sum(1 for m in metrics if m.get('trip_state'))
    failed = sum(1 for run in result['runs'] if run['code'] != 0)
    s = result['sleep']
    lines = [f"### {result['deployment']}, load: {result['load']} ({len(result['runs'])} x `cdsm run --law all`, "
             f'{len(rows)} law-runs)', '',
             '| figure | value |', '|---|---|',
             f"| `cdsm run` exits non-zero | {failed} of {len(result['runs'])} |",
             f'| law-runs tripped | {trips} of {len(rows)} |',
             f'| commanded at the drive, min / median [%] | {100 * np.nanmin(commanded):.2f} / '
             f'{100 * np.nanmedian(commanded):.2f} |',
             f'| law-runs >= 99.5 % commanded | {int(np.sum(commanded >= 0.995))} of {len(rows)} |',
             f'| in time (before the next tick), min / median [%] | {100 * np.nanmin(in_time):.2f} / '
             f'{100 * np.nanmedian(in_time):.2f} |',
             f'| law-runs >= 98 % in time | {int(np.sum(in_time >= 0.98))} of {len(rows)} |',
             f'| latency sample -> drive p50: median (worst) [ms] | {1e3 * np.nanmedian(p50):.2f} '
             f'({1e3 * np.nanmax(p50):.2f}) |',
             f'| latency p99: median (worst) [ms] | {1e3 * np.nanmedian(p99):.2f} ({1e3 * np.nanmax(p99):.2f}) |',
             f'| latency max: median (worst) [ms] | {1e3 * np.nanmedian(worst):.2f} ({1e3 * np.nanmax(worst):.2f}) |',
             f'| RMS within {100 * tolerance:.0f} % of headless | {int(np.sum(within))} of {len(rows)} |',
             f"| plain sleep loop period p50 / p99 / max [ms] | {1e3 * s['p50']:.2f} / {1e3 * s['p99']:.2f} / "
             f"{1e3 * s['max']:.2f} (>6 ms: {100 * s['over6']:.2f} %) |", '',
             '| law | headless RMS [rad] | graph RMS median (min-max) [rad] | commanded min [%] | '
             'p99 median [ms] |', '|---|---|---|---|---|']
    for law in LAWS:
        pick = [i for i, (_, r) in enumerate(rows) if r['law'] == law]
        if not pick:
            continue
        lines.append(f'| {law} | {np.nanmedian(ref[pick]):.4g} | {np.nanmedian(rms[pick]):.4g} '
                     f'({np.nanmin(rms[pick]):.4g}-{np.nanmax(rms[pick]):.4g}) | '
                     f'{100 * np.nanmin(commanded[pick]):.2f} | {1e3 * np.nanmedian(p99[pick]):.2f} |')
    return '\n'.join(lines)


def stages(result: dict) -> str:
    """Where a cycle's time goes (the controllers' ~/state input_latency and compute_time,
    the drive's receipts) and what each process costs (CPU seconds / wall seconds)."""
    from cdsm_core.io.analysis.health import command_receipts
    from cdsm_core.io.analysis.run import load_run
    keys = ('high in', 'high compute', 'low in', 'low compute', 'drive')
    per = {k: [] for k in keys}
    cpu: dict[str, list] = {}
    for _, r in law_rows(result):
        try:
            run = load_run(r['bag'])
        except Exception:        # noqa: BLE001 -- a bag the run left unreadable is counted elsewhere
            continue
        high, low = run.get('/high_level_controller/state'), run.get('/low_level_controller/state')
        receipts = command_receipts(run)
        if high is None or low is None or receipts is None or 'input_latency' not in high.names:
            continue
        h, l_ = dict(zip(high.names, high.position.T)), dict(zip(low.names, low.position.T))
        for key, values in zip(keys, (h['input_latency'], h['compute_time'], l_['input_latency'],
                                      l_['compute_time'], receipts['latency'])):
            per[key].append((np.nanmedian(values), np.nanpercentile(values, 99)))
        for node, seconds in (r.get('cpu_seconds') or {}).items():
            if r.get('wall_seconds'):
                cpu.setdefault(node, []).append(seconds / r['wall_seconds'])
    lines = [f"#### where the cycle goes ({result['deployment']}, load {result['load']}; medians over "
             'law-runs of each run\'s p50 and p99)', '',
             '| from the sample\'s stamp to ... | p50 [ms] | p99 [ms] |', '|---|---|---|']
    labels = {'high in': 'the high level\'s callback', 'high compute': '(high level: its work to the set-point)',
              'low in': 'the low level computing (set-point and sample in)',
              'low compute': '(low level: its work to the command)', 'drive': 'the command at the drive'}
    for key in keys:
        if per[key]:
            a = np.array(per[key])
            lines.append(f'| {labels[key]} | {1e3 * np.median(a[:, 0]):.2f} | {1e3 * np.median(a[:, 1]):.2f} |')
    if cpu:
        lines += ['', '| process | CPU, median over law-runs [% of one core] |', '|---|---|']
        lines += [f'| {node} | {100 * np.median(v):.1f} |' for node, v in sorted(cpu.items())]
    return '\n'.join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--runs', type=int, default=10)
    parser.add_argument('--load', nargs='+', choices=('none', 'busy'), default=['none', 'busy'])
    parser.add_argument('--deployment', nargs='+', choices=('processes', 'composed'), default=['processes'])
    parser.add_argument('--duration', type=float, default=None, help='experiment seconds (default: all)')
    parser.add_argument('--sleep-seconds', type=float, default=20.0)
    parser.add_argument('--tolerance', type=float, default=0.10, help='RMS vs headless, relative')
    parser.add_argument('--out', default=str(ROOT / 'runs' / 'soak'))
    parser.add_argument('--report', default=None, help='only re-print the tables of OUT/soak.json')
    args = parser.parse_args(argv)
    if args.report:
        for result in json.loads((Path(args.report) / 'soak.json').read_text()):
            print(report(result, args.tolerance) + '\n')
            print(stages(result) + '\n')
        return 0
    results = []
    started = time.monotonic()
    for deployment in args.deployment:
        for load in args.load:
            results.append(condition(args, deployment, load))
    Path(args.out).mkdir(parents=True, exist_ok=True)
    (Path(args.out) / 'soak.json').write_text(json.dumps(results, indent=1, default=float))
    print(f'\n{time.monotonic() - started:.0f} s in all\n')
    for result in results:
        print(report(result, args.tolerance) + '\n')
        print(stages(result) + '\n')
    bad = sum(run['code'] != 0 for result in results for run in result['runs'])
    return 1 if bad else 0


if __name__ == '__main__':
    raise SystemExit(main())
