"""One held-out realisation through the ROS graph and headless, every campaign law, tuned gains.

    .venv/bin/python bench/graph_realisations.py [--seed 100000] [--gains bench/campaign/tuned_gains.yaml]
                                                 [--laws theorem1 pid] [--duration 10] [--out DIR]

For each law of cdsm_core/study/campaign.py CAMPAIGN_LAWS, one at a time:

* graph: `cdsm run` (cdsm_ros/bringup.py, ``--no-analysis``) with a parameter file that points
  the nodes at files written to OUT/config: controllers.yaml with the law sections of
  ``--gains`` merged in, a copy of experiment.yaml whose ``initial_offset`` is the
  realisation's, and a hardware_config naming the realisation (``uncertainty_config``,
  ``realisation``, ``held_out: true``: the plant backend builds the campaign's plant for the
  seed, cdsm_core/sim/plant_backend.py).  The truth comes from the bag's
  /hardware_node/truth, the measured q from /joint_states, q_d from /joint_reference.
* headless: run_law (cdsm_core/sim/experiment.py) as the campaign's run_task runs it -- the
  realisation's plant, its modelled loop (delay, jitter, loss), its initial offset, the same
  gains -- with ``truth=True`` (Recording.q_true).

So both use the realisation's initial offset; they differ in the loop only (the graph's is
real, the headless one the realisation's model of it).  Printed: per law RMS ||q~|| over the
run from the truth and from the measured q, graph and headless, each law's rank (1 = lowest
RMS) and whether the rankings agree.  Exit code 1 if a graph run failed: the bring-up's own
verdict (a dead node, the drives not running at the end, not completed) or the analysis's
(cdsm_core.io.analysis.metrics.run_problems: a trip, too few samples commanded, no samples).

The graph runs on a ROS_DOMAIN_ID of its own (the environment's if set, else one claimed as
the ROS tests claim theirs, test/ros/ros_domains.py) with localhost discovery.
"""
from __future__ import annotations

import argparse
import copy
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cdsm_core.config import load_yaml  # noqa: E402
from cdsm_core.control import registry  # noqa: E402
from cdsm_core.io import topics as T  # noqa: E402
from cdsm_core.study.campaign import CAMPAIGN_LAWS  # noqa: E402
from cdsm_core.sim.uncertainty import draw, load_uncertainty  # noqa: E402

CONFIG = ROOT / 'config'


def write_configs(out: Path, real, uncertainty_path: Path, tuned: dict, laws) -> tuple[Path, list[str]]:
    """OUT/config/{controllers,experiment,hardware,nodes}.yaml; returns the parameter file and
    the laws that kept controllers.yaml's gains (not in --gains)."""
    folder = out / 'config'
    folder.mkdir(parents=True, exist_ok=True)
    controllers = load_yaml(CONFIG / 'controllers.yaml')
    untuned = []
    for law in laws:
        entry = tuned.get(law)
        if isinstance(entry, dict) and isinstance(entry.get('section'), dict):
            controllers[registry.get(law).section] = copy.deepcopy(entry['section'])
        else:
            untuned.append(law)
    experiment = load_yaml(CONFIG / 'experiment.yaml')
    experiment['trajectory']['initial_offset'] = [float(v) for v in real.initial_offset]
    hardware = {'uncertainty_config': str(uncertainty_path.resolve()), 'realisation': int(real.seed),
                'held_out': True}
    files = {'controllers': controllers, 'experiment': experiment, 'hardware': hardware}
    paths = {}
    for name, data in files.items():
        paths[name] = folder / f'{name}.yaml'
        paths[name].write_text(yaml.safe_dump(data, sort_keys=False))
    nodes = load_yaml(CONFIG / 'nodes.yaml')
    for section in nodes.values():
        params = section['ros__parameters']
        for key, name in (('controller_config', 'controllers'), ('experiment_config', 'experiment'),
                          ('hardware_config', 'hardware')):
            if key in params:
                params[key] = str(paths[name].resolve())
    params_file = folder / 'nodes.yaml'
    params_file.write_text(yaml.safe_dump(nodes, sort_keys=False))
    return params_file, untuned


def rms(error: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum(error ** 2, axis=1)))) if error.size else math.nan


def graph_rms(bag: Path) -> tuple[float, float, int]:
    """(RMS ||q~|| from the truth, from the measured q, samples) over the run window (the
    joint_reference stamps), at the samples that have both a truth and a measurement."""
    from cdsm_core.io.bag_reader import read_bag
    data = read_bag(bag)
    missing = [t for t in (T.TRUTH, T.JOINT_STATES, T.JOINT_REFERENCE) if t not in data]
    if missing:
        raise RuntimeError(f'{bag}: no {", ".join(missing)} in the bag')
    truth, measured, ref = data[T.TRUTH], data[T.JOINT_STATES], data[T.JOINT_REFERENCE]
    if not (list(truth.names) == list(measured.names) == list(ref.names)):
        raise RuntimeError(f'{bag}: joint names differ: {truth.names}, {measured.names}, {ref.names}')
    stamps, a, b = np.intersect1d(truth.stamp_ns, measured.stamp_ns, return_indices=True)
    keep = (stamps >= ref.stamp_ns.min()) & (stamps <= ref.stamp_ns.max())
    stamps, a, b = stamps[keep], a[keep], b[keep]
    order = np.argsort(ref.stamp_ns)
    t_ref = (ref.stamp_ns[order] - ref.stamp_ns.min()) * 1e-9
    t = (stamps - ref.stamp_ns.min()) * 1e-9
    q_d = np.column_stack([np.interp(t, t_ref, ref.position[order, j]) for j in range(ref.position.shape[1])])
    return rms(q_d - truth.position[a]), rms(q_d - measured.position[b]), int(stamps.size)


def run_graph(law: str, params: Path, out: Path, duration: float, env: dict) -> tuple[int, list[str]]:
    """One `cdsm run --law LAW`; (exit code, its FAILED lines)."""
    log = out / 'graph' / f'{law}.log'
    log.parent.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, '-m', 'cdsm_ros.bringup', '--law', law, '--out', str(out / 'graph'),
           '--params', str(params), '--duration', str(duration), '--no-analysis']
    with open(log, 'w') as fh:
        proc = subprocess.run(cmd, cwd=ROOT, env=env, stdout=fh, stderr=subprocess.STDOUT)
    prefix = f'FAILED {law}: '
    failed = [line[len(prefix):] if line.startswith(prefix) else line
              for line in log.read_text().splitlines() if line.startswith('FAILED')]
    return proc.returncode, failed


def ranks(values: dict[str, float]) -> dict[str, int]:
    """1 = the lowest value; a NaN ranks last."""
    order = sorted(values, key=lambda k: (math.isnan(values[k]), values[k]))
    return {law: i + 1 for i, law in enumerate(order)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seed', type=int, default=None,
                        help='a held-out seed of config/uncertainty.yaml (default: the first)')
    parser.add_argument('--gains', default=str(ROOT / 'bench' / 'campaign' / 'tuned_gains.yaml'),
                        help='tuned gains, <law>: {section: {...}} (cdsm campaign --stage tune)')
    parser.add_argument('--laws', nargs='+', default=list(CAMPAIGN_LAWS), choices=CAMPAIGN_LAWS)
    parser.add_argument('--duration', type=float, default=None, help='experiment time [s] (default: all)')
    parser.add_argument('--out', default=str(ROOT / 'bags' / 'graph_realisations'),
                        help='graph bags, logs and the run configs go here')
    parser.add_argument('--skip-graph', action='store_true', help='headless only (no ROS)')
    args = parser.parse_args(argv)

    from cdsm_core.io.analysis.metrics import analyze_bag, run_problems
    from cdsm_core.sim.experiment import ExperimentFiles, ExperimentSetup, rms_joint_error, run_law
    from cdsm_core.sim.loop_model import LoopModel
    from cdsm_core.sim.plant import Plant

    uncertainty_path = CONFIG / 'uncertainty.yaml'
    uncertainty = load_uncertainty(uncertainty_path)
    held_out = uncertainty.seeds.held_out.seeds
    seed = held_out.start if args.seed is None else args.seed
    if seed not in held_out:
        parser.error(f'--seed {seed} is not a held-out seed ({held_out.start}..{held_out.stop - 1})')
    files = ExperimentFiles(CONFIG / 'robot.yaml', CONFIG / 'experiment.yaml', CONFIG / 'controllers.yaml',
                            CONFIG / 'plant.yaml')
    setup = ExperimentSetup.load(files)
    real = draw(uncertainty, seed, setup.robot_data, setup.plant_data, setup.robot.plane_axes)
    duration = setup.trajectory.duration if args.duration is None else args.duration
    tuned = load_yaml(args.gains)
    out = Path(args.out)
    params, untuned = write_configs(out, real, uncertainty_path, tuned, args.laws)
    print(f'realisation {seed} (held out): initial offset {real.initial_offset[0]:.4f} rad, '
          + ', '.join(f'{k} {v:.4g}' for k, v in real.drawn.items() if k != 'initial_offset'), flush=True)
    if untuned:
        print(f'not in {args.gains}: {", ".join(untuned)} (controllers.yaml gains)', flush=True)

    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get('PYTHONPATH', ''),
               PYTHONUNBUFFERED='1')
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    lock = None
    if 'ROS_DOMAIN_ID' not in os.environ and not args.skip_graph:
        sys.path.insert(0, str(ROOT / 'test' / 'ros'))
        from ros_domains import claim_domain
        domain, lock = claim_domain()
        env['ROS_DOMAIN_ID'] = str(domain)

    rows: dict[str, dict] = {}
    failures = []
    try:
        for law in args.laws:
            row = rows.setdefault(law, {})
            plant = Plant.from_config(real.robot_data, real.plant_data, plant_path=files.plant, nominal=setup.robot)
            loop = LoopModel.from_config(real.plant_data, files.plant)
            section = tuned.get(law, {}).get('section') if law not in untuned else None
            rec = run_law(law, setup, duration=duration, loop=loop, plant=plant,
                          initial_offset=real.initial_offset, high_section=section, truth=True)
            a = rec.arrays()
            row['headless_truth'] = rms(a['q_d'] - a['q_true'])
            row['headless_measured'] = rms_joint_error(rec)
            row['headless_trips'] = int(rec.drive('trips')[-1])
            print(f'[{law}] headless: RMS ||q~|| truth {row["headless_truth"]:.4e}, measured '
                  f'{row["headless_measured"]:.4e} rad, trips {row["headless_trips"]}', flush=True)
            if args.skip_graph:
                continue
            code, failed = run_graph(law, params, out, duration, env)
            bag = out / 'graph' / law
            problems = list(failed) + ([f'cdsm run exited {code}'] if code and not failed else [])
            if (bag / 'metadata.yaml').is_file():
                problems += run_problems(analyze_bag(bag, robot=setup.robot), require_hardware_topics=True)
                try:
                    row['graph_truth'], row['graph_measured'], row['graph_samples'] = graph_rms(bag)
                except RuntimeError as exc:
                    problems.append(str(exc))
            else:
                problems.append(f'no bag at {bag}')
            row['problems'] = problems
            failures += [f'{law}: {p}' for p in problems]
            print(f'[{law}] graph: RMS ||q~|| truth {row.get("graph_truth", math.nan):.4e}, measured '
                  f'{row.get("graph_measured", math.nan):.4e} rad'
                  + (f'; PROBLEMS: {"; ".join(problems)}' if problems else ''), flush=True)
    finally:
        if lock is not None:
            lock.close()

    columns = ['headless_truth', 'headless_measured'] + ([] if args.skip_graph else ['graph_truth', 'graph_measured'])
    rank = {c: ranks({law: rows[law].get(c, math.nan) for law in rows}) for c in columns}
    print(f'\nrealisation {seed}, {duration:g} s, gains {args.gains}; RMS ||q~|| [rad] over the run (rank)')
    header = f'{"law":<20}' + ''.join(f'{c:>22}' for c in columns) + ('' if args.skip_graph else '  graph run')
    print(header)
    for law in rows:
        status = '' if args.skip_graph else '  ' + ('ok' if not rows[law]['problems'] else 'FAILED (below)')
        print(f'{law:<20}' + ''.join(f'{rows[law].get(c, math.nan):>17.4e} ({rank[c][law]})' for c in columns)
              + status)
    pairs = [('headless_truth', 'headless_measured')]
    if not args.skip_graph:
        pairs += [('graph_truth', 'headless_truth'), ('graph_measured', 'headless_measured'),
                  ('graph_truth', 'graph_measured')]
    for x, y in pairs:
        same = all(rank[x][law] == rank[y][law] for law in rows)
        print(f'rankings {x} vs {y}: {"agree" if same else "DIFFER"}')
    for line in failures:
        print(f'FAILED {line}', file=sys.stderr)
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
