"""Campaign throughput: N ten-second runs (training realisations, every campaign law in turn)
with 1 and with 2 workers, whole wall time from the pool's start (worker start-up, imports,
numba cache loads and model building included: paid once per worker), and a profile of one
run's hot loop.

    nice -n 19 .venv/bin/python bench/campaign.py --runs 300 --workers 1 2 --backend dask [--profile]

Prints one line per worker count: wall time, runs/s, aggregate real-time factor, per-run wall
time median, the slowest first run of a worker (its start-up) against the median.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cdsm_core.study.campaign import CAMPAIGN_LAWS, CampaignFiles, Task, run_task, run_tasks  # noqa: E402
from cdsm_core.sim.uncertainty import load_uncertainty  # noqa: E402


def files() -> CampaignFiles:
    return CampaignFiles(*(str(ROOT / 'config' / f'{name}.yaml') for name in
                           ('robot', 'experiment', 'controllers', 'plant', 'uncertainty')))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--runs', type=int, default=300)
    parser.add_argument('--workers', type=int, nargs='+', default=[1, 2])
    parser.add_argument('--backend', choices=('processes', 'dask'), default='dask')
    parser.add_argument('--profile', action='store_true', help='profile one run (cProfile, top 15)')
    args = parser.parse_args()
    f = files()
    # training seeds: the speed does not depend on which, and a held-out realisation is looked
    # at only by an evaluation (bench/campaign/seed_ledger.yaml)
    seeds = list(load_uncertainty(f.uncertainty).seeds.training.seeds)
    laws = CAMPAIGN_LAWS
    tasks = [Task(laws[i % len(laws)], seeds[i // len(laws) % len(seeds)]) for i in range(args.runs)]
    if args.profile:
        import cProfile
        import pstats
        run_task(f, Task('theorem1', seeds[0], duration=0.5))        # compile / load caches first
        profile = cProfile.Profile()
        profile.enable()
        row = run_task(f, Task('theorem1', seeds[1]))
        profile.disable()
        print(f'one run: {row["wall_time"]:.2f} s wall for 10 s simulated')
        pstats.Stats(profile).sort_stats('tottime').print_stats(15)
    for workers in args.workers:
        start = time.perf_counter()
        rows = run_tasks(f, tasks, workers=workers, backend=args.backend if workers > 1 else 'processes',
                         progress=False) if workers > 1 else run_tasks(f, tasks, workers=1, backend='serial',
                                                                      progress=False)
        wall = time.perf_counter() - start
        per_run = [r['wall_time'] for r in rows]
        first = {}
        for r in rows:
            first.setdefault(r['pid'], r['wall_time'])
        failed = sum(r['failed'] for r in rows)
        print(f'{workers} worker(s), {args.backend if workers > 1 else "in process"}: {len(rows)} runs in '
              f'{wall:.1f} s wall = {len(rows) / wall:.2f} runs/s, {10.0 * len(rows) / wall:.1f}x real time in '
              f'aggregate; per run median {statistics.median(per_run):.2f} s; first run of a worker '
              f'{max(first.values()):.2f} s; {failed} failed', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
