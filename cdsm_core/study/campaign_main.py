"""`cdsm campaign`: tune every law on training realisations, evaluate on held-out ones, report.

Stages (``--stage``, default all):

* ``tune``: cdsm_core/study/tuning.py, the same budget for every law (``--trials`` x
  ``--realisations`` training runs); the studies go to ``OUT/tuning.db`` (Optuna SQLite),
  the trials to ``OUT/tuning_trials.csv``, the chosen sections to ``OUT/tuned_gains.yaml``;
* ``evaluate``: every law with its tuned gains on ``--runs`` held-out realisations ->
  ``OUT/results.csv`` (one row per run; failed runs recorded with their seed);
* ``report``: ``OUT/report.md`` and ``OUT/figures/`` from results.csv (campaign_report.py);
* ``adopt`` (alone): the tuned gains written into ``--controllers`` in place, its comments kept
  (tuning.py ``adopt``), so the config's defaults are the tuned gains.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import yaml

from cdsm_core.control import registry
from cdsm_core.study.campaign import CAMPAIGN_LAWS, CampaignFiles, NoWorkers, Task, run_task, run_tasks, write_csv
from cdsm_core.study.seed_ledger import EvaluationRefused


def _files(args) -> CampaignFiles:
    return CampaignFiles(str(args.robot), str(args.experiment), str(args.controllers), str(args.plant),
                         str(args.uncertainty))


def tune_stage(args, files, laws, out: Path) -> dict:
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from cdsm_core.study import tuning
    from cdsm_core.study.campaign import _init_worker
    from cdsm_core.sim.uncertainty import load_uncertainty
    seeds = list(load_uncertainty(files.uncertainty).seeds.training.seeds)[:args.realisations]
    storage = f'sqlite:///{out / "tuning.db"}'
    pool = ProcessPoolExecutor(args.workers, mp_context=multiprocessing.get_context('spawn'),
                               initializer=_init_worker, initargs=(files,))

    def run_batch(tasks):
        return [f.result() for f in [pool.submit(run_task, files, t) for t in tasks]]

    try:
        for law in laws:
            base = registry.load_section(files.controllers, law)
            start = time.perf_counter()
            study = tuning.tune_law(law, base, seeds, run_batch, args.trials, storage)
            spent = sum(int(t.user_attrs.get('runs', 0)) for t in study.trials)
            print(f'{law}: best median training cost {study.best_value:.4f} (trial {study.best_trial.number}, '
                  f'{study.best_params}), {spent} runs, {time.perf_counter() - start:.0f} s', flush=True)
    finally:
        pool.shutdown()
    # the gains file and the trials table from every study stored so far (a later call for
    # some laws keeps the others')
    import optuna
    tuned, trials_rows = {}, []
    stored = {s.study_name for s in optuna.get_all_study_summaries(storage)}
    for law in [name for name in CAMPAIGN_LAWS if name in stored]:
        study = optuna.load_study(study_name=law, storage=storage)
        base = registry.load_section(files.controllers, law)
        section = tuning.best_section(law, base, study)
        section.pop('paper', None)
        spent = sum(int(t.user_attrs.get('runs', 0)) for t in study.trials)
        tuned[law] = {'section': section, 'trial': study.best_trial.number,
                      'training_cost': float(study.best_value), 'runs': spent,
                      'multipliers': {k: float(v) for k, v in study.best_params.items()}}
        for t in study.trials:
            trials_rows.append({'law': law, 'trial': t.number, 'state': t.state.name,
                                'value': t.value if t.value is not None else '',
                                'runs': t.user_attrs.get('runs', 0),
                                'failed_seeds': ' '.join(map(str, t.user_attrs.get('failed_seeds', []))),
                                **{f'x_{k}': v for k, v in t.params.items()}})
    write_csv(trials_rows, out / 'tuning_trials.csv')
    text = ('# Gains chosen by `cdsm campaign --stage tune` (cdsm_core/study/tuning.py): for each law the\n'
            f'# best trial of its study in tuning.db (TPE + median pruning, {args.trials} trials x\n'
            f'# {args.realisations} training realisations at most, the same for every law); `section` is the\n'
            '# law\'s controllers.yaml section with the multipliers applied.\n')
    (out / 'tuned_gains.yaml').write_text(text + yaml.safe_dump(_plain(tuned), sort_keys=False))
    return tuned


def _plain(value):
    import numpy as np
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def evaluate_stage(args, files, laws, out: Path, gains_file: Path | None) -> Path:
    from cdsm_core.study import seed_ledger
    from cdsm_core.sim.uncertainty import load_uncertainty
    protocol = Path(args.protocol) if args.protocol else out / 'protocol.md'
    if not protocol.exists():
        raise seed_ledger.EvaluationRefused(
            f'no evaluation protocol at {protocol}: write it down before the first look at held-out data '
            '(laws, budgets, objective, seeds, metrics, tests; bench/campaign/protocol.md is one), or name it '
            'with --protocol PATH')
    ledger = out / 'seed_ledger.yaml'
    held_out = load_uncertainty(files.uncertainty).seeds.held_out.seeds
    chosen, reused = seed_ledger.choose(held_out, seed_ledger.load(ledger), args.runs, args.held_out_start,
                                        args.reuse_held_out)
    if reused:
        print('WARNING: evaluating on held-out seeds consumed already: '
              + '; '.join(e.describe() for e in reused), file=sys.stderr, flush=True)
    seeds = list(chosen)
    tuned = {}
    if gains_file is not None and gains_file.exists():
        tuned = yaml.safe_load(gains_file.read_text()) or {}
    tasks = [Task(law, s, tuned.get(law, {}).get('section'), tag='held_out') for law in laws for s in seeds]
    start = time.perf_counter()
    rows = run_tasks(files, tasks, workers=args.workers, backend=args.backend, scheduler=args.scheduler,
                     worker_timeout=args.worker_timeout)
    wall = time.perf_counter() - start
    failed = sum(r['failed'] for r in rows)
    print(f'{len(rows)} runs ({len(laws)} laws x {len(seeds)} held-out realisations, seeds {chosen.start}..'
          f'{chosen.stop - 1}) in {wall:.0f} s wall, {failed} failed', flush=True)
    path = write_csv(rows, out / 'results.csv')
    seed_ledger.record(ledger, chosen, seed_ledger.protocol_id(protocol), laws, bool(reused),
                       note=f'{len(rows)} runs, {failed} failed')
    return path


def campaign_main(args) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    files = _files(args)
    laws = CAMPAIGN_LAWS if args.law == 'all' else tuple(args.law.split(','))
    for law in laws:
        registry.get(law, registry.HIGH)
    gains = None if args.gains == 'config' else Path(args.gains) if args.gains else out / 'tuned_gains.yaml'
    if args.stage in ('tune', 'all'):
        tune_stage(args, files, laws, out)
    if args.stage == 'adopt':
        from cdsm_core.study.tuning import adopt
        tuned = yaml.safe_load((gains or out / 'tuned_gains.yaml').read_text()) or {}
        path = Path(args.controllers)
        path.write_text(adopt(path.read_text(), tuned))
        print(f'{path}: the tuned gains of {", ".join(tuned)} written in')
    if args.stage in ('evaluate', 'all'):
        try:
            evaluate_stage(args, files, laws, out, gains)
        except NoWorkers as exc:
            print(f'cdsm campaign: {exc}', file=sys.stderr, flush=True)
            return 3
        except EvaluationRefused as exc:
            print(f'cdsm campaign: {exc}', file=sys.stderr, flush=True)
            return 4
    if args.stage in ('report', 'all'):
        from cdsm_core.study.campaign_report import write_report
        write_report(out / 'results.csv', out, tuning_dir=out)
    return 0


def add_parser(sub, default_config) -> None:
    """The `campaign` subcommand's options (cdsm_core/cli.py adds the subparser)."""
    p = sub.add_parser('campaign', help='Monte-Carlo campaign: tune on training, evaluate on held-out realisations')
    p.add_argument('--stage', choices=('tune', 'evaluate', 'report', 'all', 'adopt'), default='all',
                   help='adopt (not part of all): write the tuned gains into --controllers in place, '
                        'comments kept')
    p.add_argument('--law', default='all', help=f'all ({", ".join(CAMPAIGN_LAWS)}) or a comma-separated list')
    p.add_argument('--runs', type=int, default=200, help='held-out realisations per law')
    p.add_argument('--held-out-start', type=int, default=None,
                   help='first held-out seed (default: the first one OUT/seed_ledger.yaml has not consumed)')
    p.add_argument('--reuse-held-out', action='store_true',
                   help='evaluate on held-out seeds consumed before (refused otherwise; the report says so)')
    p.add_argument('--protocol', default=None,
                   help='the evaluation protocol the run follows (default OUT/protocol.md; required)')
    p.add_argument('--trials', type=int, default=12, help='tuning trials per law (equal budget)')
    p.add_argument('--realisations', type=int, default=8, help='training realisations per trial')
    p.add_argument('--workers', type=int, default=2)
    p.add_argument('--backend', choices=('processes', 'dask', 'serial'), default='dask')
    p.add_argument('--scheduler', default=None, help='Dask scheduler ADDRESS for the evaluate stage (default: a LocalCluster)')
    p.add_argument('--worker-timeout', type=float, default=60.0,
                   help='with --scheduler: seconds to wait for a first worker before giving up (exit 3)')
    p.add_argument('--gains', default=None, help="tuned gains file (default OUT/tuned_gains.yaml); "
                                                 "'config': evaluate the controllers file's own sections")
    p.add_argument('--out', default='bench/campaign')
    for name in ('robot', 'experiment', 'controllers', 'plant', 'uncertainty'):
        p.add_argument(f'--{name}', default=str(default_config(f'{name}.yaml')))
