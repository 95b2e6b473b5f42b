#!/usr/bin/env python3
"""Documented gain search for the PID baseline on the *nominal* model (the best PID can do).

The plant's truth is set equal to the controllers' nominal model (no attachment offsets,
capstan mu 0.2, viscous friction 0.5) so the search measures PID at its best, not PID
against model error.  Sensors, drives, cables and the tension loop are as in the
experiment.  Grid: K_P = s_p * base_P, K_D = s_d * base_D, K_I = r_i * K_P (per joint),
base from config/controllers.yaml.  Score: RMS ||q~|| over the whole run; a run that
slackens a cable or leaves the tension bounds is marked and ranked last.

Usage: python bench/tune_pid.py [--kp S ...] [--kd S ...] [--ki R ...]  (default grid: 125 runs)
"""
import argparse
import copy
import itertools
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from cdsm_core.sim import experiment  # noqa: E402
from cdsm_core.config import load_yaml  # noqa: E402


def nominal_plant(path: Path) -> dict:
    data = load_yaml(path)
    truth = data['plant']['truth']
    truth['attachment_offsets']['range'] = 0.0
    robot = load_yaml(ROOT / 'config' / 'robot.yaml')
    truth['capstan_friction'] = robot['cables']['friction_coefficient']
    truth['viscous_friction'] = robot['robot']['viscous_friction']['coefficients']
    return data


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--kp', type=float, nargs='+', default=[0.5, 1.0, 1.5, 2.0, 4.0],
                        help='K_P scales s_p')
    parser.add_argument('--kd', type=float, nargs='+', default=[0.5, 1.0, 2.0, 3.0, 4.0],
                        help='K_D scales s_d')
    parser.add_argument('--ki', type=float, nargs='+', default=[0.5, 1.0, 2.0, 4.0, 8.0],
                        help='K_I / K_P ratios r_i [1/s]')
    args = parser.parse_args()
    controllers = load_yaml(ROOT / 'config' / 'controllers.yaml')
    base = controllers['pid']
    tmp = Path(tempfile.mkdtemp(prefix='cdsm_pid_'))
    (tmp / 'plant.yaml').write_text(yaml.safe_dump(nominal_plant(ROOT / 'config' / 'plant.yaml')))
    files = experiment.ExperimentFiles(ROOT / 'config' / 'robot.yaml', ROOT / 'config' / 'experiment.yaml',
                                       tmp / 'controllers.yaml', tmp / 'plant.yaml')
    reference = experiment.reference_table(files)
    scales_p, scales_d, ratios_i = args.kp, args.kd, args.ki
    rows = []
    for s_p, s_d, r_i in itertools.product(scales_p, scales_d, ratios_i):
        cfg = copy.deepcopy(controllers)
        K_P = np.array(base['K_P'], float) * s_p
        cfg['pid']['K_P'] = K_P.tolist()
        cfg['pid']['K_D'] = (np.array(base['K_D'], float) * s_d).tolist()
        cfg['pid']['K_I'] = (K_P * r_i).tolist()
        (tmp / 'controllers.yaml').write_text(yaml.safe_dump(cfg))
        try:
            rec = experiment.run_law('pid', files, reference=reference)
            a = rec.arrays()
            e = np.linalg.norm(a['q_d'] - a['q'], axis=1)
            rms = float(np.sqrt(np.mean(e ** 2)))
            t_min, t_max = float(a['tau0'].min()), float(a['tau0'].max())
            ok = t_min >= 20.0 and t_max <= 800.0
        except (FloatingPointError, ValueError):
            rms, t_min, t_max, ok = float('inf'), float('nan'), float('nan'), False
        rows.append((not ok, rms, s_p, s_d, r_i, t_min, t_max))
        print(f's_p={s_p:4.1f} s_d={s_d:4.1f} K_I/K_P={r_i:4.1f}  RMS||q~|| {rms:8.4f} rad  '
              f'tension [{t_min:6.1f}, {t_max:6.1f}] N {"" if ok else "(out of bounds)"}', flush=True)
    rows.sort()
    best = rows[0]
    print(f'\nbest: K_P = {np.round(np.array(base["K_P"]) * best[2], 3).tolist()}, '
          f'K_D = {np.round(np.array(base["K_D"]) * best[3], 3).tolist()}, '
          f'K_I = {np.round(np.array(base["K_P"]) * best[2] * best[4], 3).tolist()}  '
          f'RMS ||q~|| = {best[1]:.4f} rad (nominal model)')


if __name__ == '__main__':
    main()
