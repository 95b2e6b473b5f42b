"""``cdsm analyze BAG... [--out DIR] [--robot PATH]`` (:func:`analyze_main`), and
:func:`analyze_bags`, what ``cdsm sim`` and ``cdsm run`` call after a run: read the bags,
print the table, write the figures.
"""
from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from cdsm_core.config import config_file
from cdsm_core.io.analysis.figures import plot_runs
from cdsm_core.io.analysis.metrics import RunMetrics, compute_metrics
from cdsm_core.io.analysis.run import Run, load_run
from cdsm_core.io.analysis.table import print_table
from cdsm_core.io.bag_format import BagError

__all__ = ['analyze_bags', 'analyze_main']

DEFAULT_ROBOT = config_file('robot.yaml')      # the nominal model, where no bag names one


def analyze_bags(bags: Sequence[str | Path], robot_path: str | Path | None = DEFAULT_ROBOT,
                 figures_dir: str | Path | None = None, switch_time: float | None = None,
                 file=None, robot=None) -> list[RunMetrics]:
    """Read ``bags``, print the comparison table, write the figures into ``figures_dir`` (if
    given) and return the metrics — what ``cdsm sim`` and ``cdsm run`` call after a run.
    ``robot``: the nominal model already built (else built from ``robot_path``)."""
    if robot is None and robot_path is not None:
        from cdsm_core.model.robot_file import load_robot
        robot = load_robot(robot_path)
    runs = _load_runs(bags)
    metrics = [compute_metrics(r, switch_time, robot) for r in runs]
    print_table(metrics, file=file)
    if figures_dir is not None:
        written = plot_runs(runs, figures_dir, robot, switch_time)
        print(f'{len(written)} figures in {figures_dir}/', file=file or sys.stdout)
    return metrics


def _load_runs(bags: Sequence[str | Path]) -> list[Run]:
    runs: list[Run] = []
    labels: set[str] = set()
    for bag in bags:
        run = load_run(bag)
        if run.label in labels:
            run.label = f'{run.label}({Path(bag).name})'
        labels.add(run.label)
        runs.append(run)
    return runs


def _default_out(bags: Sequence[str]) -> Path:
    if len(bags) == 1:
        return Path(bags[0]) / 'figures'
    parents = {Path(b).resolve().parent for b in bags}
    return (parents.pop() if len(parents) == 1 else Path.cwd()) / 'figures'


def analyze_main(argv: Sequence[str] | None = None) -> int:
    """``cdsm analyze BAG... [--out DIR] [--robot PATH]``: print the table, write the figures.

    Returns the exit status (0, or 2 when a path is not a readable bag)."""
    parser = argparse.ArgumentParser(
        prog='cdsm analyze',
        description='Metrics table and the paper\'s figures (7-18) from one or more run bags.')
    parser.add_argument('bags', nargs='+', metavar='BAG', help='rosbag2 bag directories (one per law)')
    parser.add_argument('--out', help='directory for the PNG figures (default: BAG/figures for one bag, '
                                      'else <common parent>/figures)')
    parser.add_argument('--robot', default=str(DEFAULT_ROBOT),
                        help='robot config giving the true parameters pi (default: config/robot.yaml)')
    parser.add_argument('--switch-time', type=float, default=None,
                        help='start [s] of the "after" metrics (default: from each bag\'s path: the '
                             'arc-to-line switch, 5 s on the paper\'s; a via-point path\'s last via point)')
    parser.add_argument('--no-figures', action='store_true', help='print the table only')
    parser.add_argument('--json', help='also write the metrics as JSON to this file')
    args = parser.parse_args(argv)

    robot = None
    if args.robot:
        try:
            from cdsm_core.model.robot_file import load_robot
            robot = load_robot(args.robot)
        except Exception as err:     # figures still work without pi
            print(f'cdsm analyze: warning: cannot load robot {args.robot}: {err} '
                  '(no ||pi~|| figure)', file=sys.stderr)
    try:
        runs = _load_runs(args.bags)
    except BagError as err:
        print(f'cdsm analyze: error: {err}', file=sys.stderr)
        return 2
    metrics = [compute_metrics(r, args.switch_time, robot) for r in runs]
    print_table(metrics)
    if args.json:
        Path(args.json).write_text(json.dumps([m.as_dict() for m in metrics], indent=2, default=float))
    if not args.no_figures:
        out = Path(args.out) if args.out else _default_out(args.bags)
        written = plot_runs(runs, out, robot, args.switch_time)
        print(f'\n{len(written)} figures in {out}/: ' + ', '.join(p.name for p in written))
    return 0


if __name__ == '__main__':      # python -m cdsm_core.io.analysis.cli BAG...
    sys.exit(analyze_main())
