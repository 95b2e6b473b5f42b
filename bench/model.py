#!/usr/bin/env python3
"""Median microseconds per call of M, C, g, Phi and J for the prototype and the generated arms.

Usage: python bench/model.py [--repeat N]
Targets: Phi + J under 50 us at n = 3, under 1 ms at n = 24.
"""
import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from cdsm_core import generated_robot, load_robot  # noqa: E402


def median_us(function, repeat: int, inner: int = 20) -> float:
    function()  # warm up (compiles the cable kernel on first use)
    samples = []
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(inner):
            function()
        samples.append((time.perf_counter() - start) / inner * 1e6)
    return float(np.median(samples))


def bench(robot, repeat: int) -> dict:
    rng = np.random.default_rng(0)
    # A fresh configuration every call, as in a control loop (J caches the last q's kinematics).
    states = [tuple(rng.uniform(-0.5, 0.5, robot.n) for _ in range(4)) for _ in range(64)]
    counter = iter(range(10 ** 12))

    def state():
        return states[next(counter) % len(states)]

    def regressor():
        q, dq, dq_r, ddq_r = state()
        return robot.regressor(q, dq, dq_r, ddq_r)
    return {
        'M': median_us(lambda: robot.mass_matrix(state()[0]), repeat),
        'C': median_us(lambda: robot.coriolis_matrix(*state()[:2]), repeat),
        'g': median_us(lambda: robot.gravity(state()[0]), repeat),
        'Phi': median_us(regressor, repeat),
        'J': median_us(lambda: robot.structure_matrix(state()[0]), repeat),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeat', type=int, default=50)
    args = parser.parse_args()
    rows = [('prototype n=3 (30 segments)', load_robot(Path(__file__).resolve().parents[1] / 'config' / 'robot.yaml'))]
    rows += [(f'generated n={n} ({generated_robot(n).cables.n_segments} segments)', generated_robot(n))
             for n in (3, 6, 12, 24)]
    print(f'{"robot":34s} {"M":>8s} {"C":>8s} {"g":>8s} {"Phi":>8s} {"J":>8s} {"Phi+J":>8s}   (median us/call)')
    for label, robot in rows:
        r = bench(robot, args.repeat)
        print(f'{label:34s} {r["M"]:8.1f} {r["C"]:8.1f} {r["g"]:8.1f} {r["Phi"]:8.1f} {r["J"]:8.1f} '
              f'{r["Phi"] + r["J"]:8.1f}')


if __name__ == '__main__':
    main()
