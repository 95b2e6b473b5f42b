"""Equal-budget tuning of every campaign law with Optuna (TPE sampler, median pruning).

Every law gets the same budget counted in simulated runs (``trials`` x ``realisations``
training runs at most; a pruned trial spends less) and a search space of at most six scalar
multipliers on its documented per-joint gains (config/controllers.yaml keeps the per-joint
ratios and their reasons), each log-uniform on [1/4, 4].  One objective for all laws: the
median over the same training realisations of :func:`cdsm_core.study.campaign.cost` (RMS
||q~|| plus penalties for tensions outside [20, 800] N, slack, infeasible cycles, trips,
failures).  Only training seeds are ever used here (uncertainty.yaml ``seeds.training``).

The study is stored in Optuna's SQLite storage (one study per law, resumable); its trials
are exported as CSV.  Reproducibility: the sampler is seeded and trials run one after the
other (the runs *inside* a trial run in parallel, and their result does not depend on the
worker), so the same budget gives the same study.  Running trials in parallel would make
TPE's suggestions depend on completion order.
"""
from __future__ import annotations

import copy
import statistics

import numpy as np

from cdsm_core.study.campaign import Task, cost

LOW, HIGH = 0.25, 4.0


def space(section: dict) -> tuple[str, ...]:
    """The multipliers tuned for a law: its section's ``tuning`` list (config/controllers.yaml,
    validated by the law's schema: at most six of its own gains)."""
    return tuple(section.get('tuning', ()))


def apply(section: dict, multipliers: dict) -> dict:
    """The law's section with each multiplier applied to its documented gains.

    K_pi: the multiplier scales the adaptation *speed*, K_pi^-1 (so K_pi is divided);
    zeta_max also scales zeta_hat(0) (kept inside [zeta_min, zeta_max])."""
    out = copy.deepcopy(section)
    for name, factor in multipliers.items():
        value = out[name]
        if name == 'K_pi':
            out[name] = [float(v) / factor for v in value]
        elif isinstance(value, list):
            out[name] = [float(v) * factor for v in value]
        else:
            out[name] = float(value) * factor
        if name == 'zeta_max':
            out['zeta_hat0'] = float(out['zeta_hat0']) * factor
    return out


def tune_law(law: str, base_section: dict, seeds, run_batch, trials: int, storage: str,
             chunk: int = 4, sampler_seed: int = 9):
    """Optimise ``law`` for ``trials`` trials on the training ``seeds`` (each trial runs them
    in chunks of ``chunk``; after each chunk the running median is reported, and the median
    pruner stops trials that are worse than the median of earlier trials at that step).
    ``run_batch(tasks) -> rows``.  Resumes a stored study: only the missing trials run."""
    import optuna
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.TPESampler(seed=sampler_seed, n_startup_trials=min(10, trials))
    pruner = optuna.pruners.MedianPruner(n_startup_trials=4, n_warmup_steps=0)
    study = optuna.create_study(study_name=law, storage=storage, direction='minimize',
                                sampler=sampler, pruner=pruner, load_if_exists=True)
    if 'base_section' not in study.user_attrs:
        # the section the multipliers scale, kept with the study: after `--stage adopt` the
        # controllers file holds the tuned gains, and scaling those again would be wrong
        study.set_user_attr('base_section', base_section)
    base_section = study.user_attrs['base_section']
    names = space(base_section)
    if not names:
        raise ValueError(f'{law}: its controllers.yaml section has no `tuning` list')
    seeds = list(seeds)

    def objective(trial):
        multipliers = {name: trial.suggest_float(name, LOW, HIGH, log=True) for name in names}
        section = apply(base_section, multipliers)
        costs = []
        for step, start in enumerate(range(0, len(seeds), chunk)):
            rows = run_batch([Task(law, s, section, tag=f'{law}:{trial.number}') for s in seeds[start:start + chunk]])
            costs += [cost(r) for r in rows]
            trial.set_user_attr('runs', len(costs))
            failed = [int(r['seed']) for r in rows if r.get('failed')]
            if failed:      # a crashed run keeps its seed with the trial (and in the trials CSV)
                trial.set_user_attr('failed_seeds', trial.user_attrs.get('failed_seeds', []) + failed)
            median = statistics.median(costs)
            trial.report(median, step)
            if trial.should_prune():
                raise optuna.TrialPruned()
        return statistics.median(costs)

    done = len([t for t in study.trials if t.state.is_finished()])
    if done < trials:
        study.optimize(objective, n_trials=trials - done)
    return study


def best_section(law: str, base_section: dict, study) -> dict:
    """The best trial's section: its multipliers on the section the study tuned from (kept with
    the study; ``base_section`` only for a study stored without it), each multiplied gain to 4
    significant digits -- what a config file carries (:func:`adopt`), so the gains file, the
    adopted config and the held-out runs of either are the same numbers."""
    base = study.user_attrs.get('base_section', base_section)
    section = apply(base, study.best_params)
    changed = set(study.best_params) | ({'zeta_hat0'} if 'zeta_max' in study.best_params else set())
    for key in changed:
        section[key] = _round(section[key])
    return section


def _round(value):
    if isinstance(value, (list, tuple)):
        return [_round(v) for v in value]
    return float(f'{float(value):.4g}')


def convergence(study) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(runs spent so far, best completed value so far, value) per finished trial, in order."""
    import optuna
    spent, best, values = [], [], []
    total, current = 0, np.inf
    for t in study.trials:
        if not t.state.is_finished():
            continue
        total += int(t.user_attrs.get('runs', 0))
        if t.state == optuna.trial.TrialState.COMPLETE:
            current = min(current, t.value)
            values.append(t.value)
        else:
            values.append(np.nan)
        spent.append(total)
        best.append(current)
    return np.array(spent), np.array(best), np.array(values)


def _flow(value) -> str:
    """A gain as controllers.yaml writes it: 4 significant digits, lists in flow style."""
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(_flow(v) for v in value) + ']'
    return f'{float(value):.4g}'


def adopt(text: str, tuned: dict) -> str:
    """controllers.yaml's text with every tuned law's multiplied gains written in (4
    significant digits), each under its start line (commented out, its reason kept) and a
    comment naming the multiplier and the trial; every other line is kept (a second adopt
    replaces the tuned comment and value it wrote).  ``tuned``: tuned_gains.yaml's mapping (law ->
    section, multipliers, trial)."""
    out, law = [], None
    for line in text.splitlines(keepends=True):
        if line and not line[0].isspace() and line.rstrip().endswith(':') and not line.startswith('#'):
            law = line.rstrip()[:-1]
        entry = tuned.get(law)
        key = line[2:].split(':', 1)[0] if line.startswith('  ') and not line.startswith('   ') else None
        if entry and key and key != 'tuning':
            changed = dict(entry['multipliers'])
            if 'zeta_max' in changed:
                changed['zeta_hat0'] = changed['zeta_max']        # apply() scales it with zeta_max
            if key in changed:
                factor = changed[key]
                how = f'K_pi / {factor:.3g}' if key == 'K_pi' else f'x {factor:.3g}'
                if out and out[-1].startswith('  # tuned: '):
                    out.pop()
                else:
                    out.append('  # start: ' + line[2:])     # the start and its reason, kept
                out.append(f'  # tuned: {how} (`cdsm campaign`: bench/campaign/tuned_gains.yaml, '
                           f'trial {entry["trial"]})\n')
                line = f'  {key}: {_flow(entry["section"][key])}\n'
        out.append(line)
    return ''.join(out)
