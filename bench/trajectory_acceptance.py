"""The trajectory acceptance's cost on the paper's trajectory (cdsm_core/control/trajectory_acceptance.py).

The trajectory as the trajectory publisher tabulates it (a point every 4 ms, 2501 points,
times rounded to the ns: what parse_trajectory_cdr hands the high level), checked

* in one call (best of --repeats): per sample and in total, and split into its stages
  (evaluation by HeldTrajectory.at, the tension check);
* in slices as a 4 ms loop would drive it: --budget of work, then the rest of the period
  asleep, until the verdict: the wall time to the verdict, the slices, the longest slice
  and the overrun of the budget (median, 99th percentile, largest).

    python bench/trajectory_acceptance.py [--budget 0.001] [--repeats 3]
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from cdsm_core import load_robot
from cdsm_core.config import CONTROL_PERIOD, load_yaml
from cdsm_core.control.trajectory import load_path
from cdsm_core.control.trajectory_acceptance import TrajectoryAcceptance

ROOT = Path(__file__).resolve().parents[1]
START = 1_800_000_000_000_000_000


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--budget', type=float, default=1e-3, help='work per 4 ms period [s]')
    parser.add_argument('--repeats', type=int, default=3)
    args = parser.parse_args()
    robot = load_robot(ROOT / 'config' / 'robot.yaml')
    acceptance = TrajectoryAcceptance.from_config(robot, load_yaml(ROOT / 'config' / 'controllers.yaml'),
                                                  ROOT / 'config' / 'controllers.yaml', law='theorem1')
    table = load_path(ROOT / 'config' / 'experiment.yaml', robot).table(CONTROL_PERIOD)
    ns = np.array([round(float(t) * 1e9) for t in table['t']], np.int64)
    parsed = {'stamp': START, 'time_from_start': ns * 1e-9, 'positions': table['q'],
              'velocities': table['dq'], 'accelerations': table['ddq']}
    arrival = START - 500_000_000

    whole, evaluate, tensions = [], [], []
    for _ in range(args.repeats):
        job = acceptance.start(parsed, arrival)
        began = time.perf_counter()
        while job._stage != job._check_tensions:          # the points, then the samples (at + limits)
            job._stage(float('inf'))
        evaluated = time.perf_counter()
        job._check_tensions(float('inf'))
        assert job.accepted is parsed
        evaluate.append(evaluated - began)
        tensions.append(time.perf_counter() - evaluated)
        job = acceptance.start(parsed, arrival)
        assert job.advance(float('inf')) is parsed
        whole.append(job.work_s)
    samples = job.samples
    best = min(whole)
    print(f'{len(ns)} points, {samples} samples; one call (best of {args.repeats}): {best * 1e3:.1f} ms, '
          f'{best / samples * 1e6:.1f} us a sample (evaluation and limits {min(evaluate) / samples * 1e6:.1f} us, '
          f'tensions {min(tensions) / samples * 1e6:.1f} us)')

    period = CONTROL_PERIOD
    job = acceptance.start(parsed, arrival)
    slices = []
    began = time.perf_counter()
    tick = began
    verdict = None
    while verdict is None:
        slice_began = time.perf_counter()
        verdict = job.advance(args.budget)
        slices.append(time.perf_counter() - slice_began)
        tick += period
        pause = tick - time.perf_counter()
        if verdict is None and pause > 0:
            time.sleep(pause)
    wall = time.perf_counter() - began
    assert verdict is parsed
    overrun = np.array(slices) - args.budget
    print(f'sliced ({args.budget * 1e3:g} ms of every {period * 1e3:g} ms): verdict after {wall * 1e3:.0f} ms wall, '
          f'{len(slices)} slices, {sum(slices) * 1e3:.1f} ms of work; longest slice {max(slices) * 1e3:.2f} ms; '
          f'overrun median {np.median(overrun) * 1e3:+.3f} ms, p99 {np.percentile(overrun, 99) * 1e3:+.3f} ms, '
          f'largest {overrun.max() * 1e3:+.3f} ms')


if __name__ == '__main__':
    main()
