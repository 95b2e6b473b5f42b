"""The campaign's report: per-law statistics, paired comparisons, figures (from results.csv).

Per law over its held-out runs: median, p90 and worst of RMS ||q~|| over the run and after
the 5 s switch and of the plug error at P2 (the plant's true plug, true kinematics), the
lowest and highest measured tension, how many runs had a slack cable / a tension outside
[20, 800] N / an infeasible cycle / a drive trip / failed, the median mean total tension
(the paper's energy claim), and the theory checks (||eta|| against rho, zeta_hat).
Paired comparisons use the same realisations: the difference per seed, the win rate
(fraction of seeds where the first law has the smaller value) and a bootstrap 95 %
confidence interval of the median difference (2000 resamples, seeded).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from cdsm_core.study.campaign import CAMPAIGN_LAWS, read_csv

def pairs(laws) -> list[tuple[str, str]]:
    """Every pair of laws, in registry order (A before B)."""
    laws = list(laws)
    return [(a, b) for i, a in enumerate(laws) for b in laws[i + 1:]]


BOOTSTRAP = 2000


def _by_law(rows):
    laws = [law for law in CAMPAIGN_LAWS if any(r['law'] == law for r in rows)]
    laws += sorted({r['law'] for r in rows} - set(laws))
    return {law: [r for r in rows if r['law'] == law] for law in laws}


def _values(runs, key):
    return np.array([r.get(key, math.nan) for r in runs if not r['failed']], float)


def _fmt(x, digits=3):
    if x is None or not np.isfinite(x):
        return '-'
    if abs(x) >= 100:
        return f'{x:.0f}'
    if abs(x) >= 1:
        return f'{x:.2f}'
    return f'{x:.{digits}g}'


def paired(rows, a: str, b: str, key: str = 'rms_q', seed: int = 0):
    """(n, median difference a - b, 95 % bootstrap CI, win rate of a) on the seeds both ran."""
    va = {int(r['seed']): r.get(key, math.nan) for r in rows if r['law'] == a and not r['failed']}
    vb = {int(r['seed']): r.get(key, math.nan) for r in rows if r['law'] == b and not r['failed']}
    seeds = sorted(set(va) & set(vb))
    d = np.array([va[s] - vb[s] for s in seeds], float)
    d = d[np.isfinite(d)]
    if d.size == 0:
        return 0, math.nan, (math.nan, math.nan), math.nan
    rng = np.random.default_rng(seed)
    boot = np.median(d[rng.integers(0, d.size, (BOOTSTRAP, d.size))], axis=1)
    return d.size, float(np.median(d)), (float(np.quantile(boot, 0.025)), float(np.quantile(boot, 0.975))), \
        float(np.mean(d < 0))


def summary_table(rows) -> str:
    groups = _by_law(rows)
    laws = list(groups)
    lines = ['| metric | ' + ' | '.join(f'`{law}`' for law in laws) + ' |',
             '|---|' + '---|' * len(laws)]

    def row(label, cells):
        lines.append(f'| {label} | ' + ' | '.join(cells) + ' |')

    row('held-out runs (failed)', [f'{len(g)} ({int(sum(r["failed"] for r in g))})' for g in groups.values()])
    for key, label, scale in (('rms_q', 'RMS \\|\\|q~\\|\\| whole run [rad]', 1.0),
                              ('rms_q_after5', 'RMS \\|\\|q~\\|\\| after 5 s [rad]', 1.0),
                              ('plug_error_mm', 'plug error at P2, true pose [mm]', 1.0)):
        cells = []
        for g in groups.values():
            v = _values(g, key) * scale
            v = v[np.isfinite(v)]
            cells.append(' / '.join(_fmt(x) for x in (np.median(v), np.quantile(v, 0.9), v.max())) if v.size else '-')
        row(label + ' median / p90 / worst', cells)
    row('lowest / highest measured tension [N]',
        [f'{_fmt(np.min(_values(g, "tension_min")))} / {_fmt(np.max(_values(g, "tension_max")))}' for g in groups.values()])
    for key, label in (('slack_samples', 'runs with a slack cable'),
                       ('below_min_samples', 'runs below 20 N'),
                       ('over_max_samples', 'runs above 800 N'),
                       ('infeasible_cycles', 'runs with infeasible cycles'),
                       ('trips', 'runs with a drive trip')):
        row(label, [str(int(np.sum(_values(g, key) > 0))) for g in groups.values()])
    row('mean total tension, median [N]', [_fmt(np.median(_values(g, 'mean_total_tension'))) for g in groups.values()])
    row('\\|\\|eta\\|\\| mean, median over runs [N m]', [_fmt(np.median(_values(g, 'eta_mean'))) for g in groups.values()])
    row('time with \\|\\|eta\\|\\| > rho, median', [_fmt(np.median(_values(g, 'eta_above_rho'))) if any('eta_above_rho' in r for r in g) else '-'
                                                for g in groups.values()])
    row('time with \\|\\|eta\\|\\| > zeta_hat, median', [_fmt(np.median(_values(g, 'eta_above_zeta_hat'))) if any('eta_above_zeta_hat' in r for r in g) else '-'
                                                     for g in groups.values()])
    return '\n'.join(lines)


def spearman(rows, key: str = 'rms_q_after5') -> dict:
    """Per law, the Spearman rank correlation of ``key`` with each drawn plant parameter
    (the ``draw_*`` columns) over its runs that did not fail."""
    from scipy.stats import spearmanr
    out = {}
    for law, group in _by_law(rows).items():
        good = [r for r in group if not r['failed'] and math.isfinite(r.get(key, math.nan))]
        draws = [k for k in (good[0] if good else {}) if k.startswith('draw_')]
        y = np.array([r[key] for r in good], float)
        out[law] = {k[len('draw_'):]: float(spearmanr(np.array([r[k] for r in good], float), y).statistic)
                    for k in draws}
    return out


def spearman_table(rows, key: str = 'rms_q_after5') -> str:
    table = spearman(rows, key)
    laws = list(table)
    params = list(dict.fromkeys(p for law in laws for p in table[law]))
    lines = ['| drawn parameter | ' + ' | '.join(f'`{law}`' for law in laws) + ' |', '|---|' + '---|' * len(laws)]
    for p in params:
        lines.append(f'| {p} | ' + ' | '.join(f'{table[law].get(p, math.nan):.2f}' for law in laws) + ' |')
    return '\n'.join(lines)


def paired_table(rows, keys=('rms_q', 'rms_q_after5', 'plug_error_mm')) -> str:
    lines = ['| A vs B | metric | n | median A - B | 95 % CI (bootstrap) | A wins |', '|---|---|---|---|---|---|']
    for a, b in pairs(_by_law(rows)):
        for key in keys:
            n, med, (lo, hi), win = paired(rows, a, b, key)
            lines.append(f'| `{a}` vs `{b}` | {key} | {n} | {_fmt(med)} | [{_fmt(lo)}, {_fmt(hi)}] | '
                         f'{_fmt(100 * win, 3)} % |')
    return '\n'.join(lines)


def figures(rows, out: Path, tuning_db: Path | None = None) -> list[Path]:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    out.mkdir(parents=True, exist_ok=True)
    groups = _by_law(rows)
    laws = list(groups)
    paths = []
    fig, axes = plt.subplots(2, 2, figsize=(12, 8))
    for ax, (key, label, log) in zip(axes.ravel(), (('rms_q', 'RMS ||q~|| whole run [rad]', True),
                                                    ('rms_q_after5', 'RMS ||q~|| after 5 s [rad]', True),
                                                    ('plug_error_mm', 'plug error at P2 [mm]', True),
                                                    ('mean_total_tension', 'mean total tension [N]', False))):
        data = [_values(groups[law], key)[np.isfinite(_values(groups[law], key))] for law in laws]
        ax.boxplot(data, whis=(5, 95), showfliers=True, flierprops={'markersize': 2})
        ax.set_xticks(range(1, len(laws) + 1), laws, rotation=25, fontsize=8)
        ax.set_ylabel(label)
        if log:
            ax.set_yscale('log')
        ax.grid(alpha=0.3)
    fig.suptitle('held-out realisations, one box per law (whiskers 5-95 %)')
    fig.tight_layout()
    paths.append(out / 'campaign_boxes.png')
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    compared = pairs(groups)
    fig, ax = plt.subplots(figsize=(14, 4.5))
    data = []
    for a, b in compared:
        va = {int(r['seed']): r['rms_q'] for r in groups[a] if not r['failed']}
        vb = {int(r['seed']): r['rms_q'] for r in groups[b] if not r['failed']}
        data.append([va[s] - vb[s] for s in sorted(set(va) & set(vb))])
    ax.boxplot(data, whis=(5, 95), flierprops={'markersize': 2})
    ax.axhline(0.0, color='k', lw=0.8)
    ax.set_xticks(range(1, len(compared) + 1), [f'{a}\n- {b}' for a, b in compared], fontsize=6)
    ax.set_ylabel('paired difference of RMS ||q~|| [rad]\n(< 0: first law better)')
    ax.grid(alpha=0.3)
    fig.tight_layout()
    paths.append(out / 'campaign_paired.png')
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    if tuning_db is not None and tuning_db.exists():
        import optuna
        from cdsm_core.study.tuning import convergence
        fig, ax = plt.subplots(figsize=(8, 4.5))
        for summary in optuna.get_all_study_summaries(f'sqlite:///{tuning_db}'):
            study = optuna.load_study(study_name=summary.study_name, storage=f'sqlite:///{tuning_db}')
            spent, best, _ = convergence(study)
            ax.step(spent, best, where='post', label=summary.study_name)
        ax.set_xlabel('simulated training runs spent')
        ax.set_ylabel('best median training cost so far')
        ax.set_yscale('log')
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        paths.append(out / 'tuning_convergence.png')
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    return paths


def tuning_table(tuning_db: Path) -> str:
    """Did the budget suffice?  Per law: trials and runs spent, the best cost and where it was
    found, and how much the second half of the runs spent still gained on the first half."""
    import optuna
    from cdsm_core.study.tuning import convergence
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    lines = ['| law | trials (pruned) | runs spent | best median cost | best found at run | best after half '
             'the runs | gained in the second half |', '|---|---|---|---|---|---|---|']
    for summary in optuna.get_all_study_summaries(f'sqlite:///{tuning_db}'):
        study = optuna.load_study(study_name=summary.study_name, storage=f'sqlite:///{tuning_db}')
        spent, best, values = convergence(study)
        if not len(spent):
            continue
        half = best[np.searchsorted(spent, spent[-1] / 2.0, side='right') - 1]
        found = spent[int(np.argmax(best == best[-1]))]
        pruned = int(np.sum(np.isnan(values)))
        lines.append(f'| `{summary.study_name}` | {len(spent)} ({pruned}) | {int(spent[-1])} | {best[-1]:.4f} | '
                     f'{int(found)} | {half:.4f} | {100.0 * (half - best[-1]) / half:.1f} % |')
    return '\n'.join(lines)


def seeds_section(rows, ledger_path: Path) -> list[str]:
    """The ledger's consumptions, and whether these results' seeds had been consumed before
    the evaluation that produced them (its entry: the last one of their range)."""
    from cdsm_core.study import seed_ledger
    entries = seed_ledger.load(ledger_path)
    if not entries or not rows:
        return []
    seeds = sorted({int(r['seed']) for r in rows})
    span = range(seeds[0], seeds[-1] + 1)
    mine = [i for i, e in enumerate(entries) if e.first == span.start and e.last == span.stop - 1]
    earlier = []
    if mine and entries[mine[-1]].reused:
        earlier = seed_ledger.overlapping(span, entries[:mine[-1]])
    return seed_ledger.report_section(entries, earlier)


def at_the_edge(multipliers: dict, share: float = 0.05) -> dict:
    """The multipliers within ``share`` of the search box's width of an edge, on the box's own
    (log) scale: [1/4, 4] is log-uniform (cdsm_core/study/tuning.py), so 5 % is a factor
    16 ** 0.05 = 1.15 from 1/4 or from 4.  name -> 'upper' / 'lower'."""
    from cdsm_core.study.tuning import HIGH, LOW
    width = math.log(HIGH / LOW)
    out = {}
    for name, value in multipliers.items():
        position = math.log(float(value) / LOW) / width
        if position >= 1.0 - share:
            out[name] = 'upper'
        elif position <= share:
            out[name] = 'lower'
    return out


def edge_table(tuned: dict) -> str:
    lines = ['| law | multipliers (x the start) | within 5 % of an edge of [1/4, 4] (log scale) |', '|---|---|---|']
    for law, entry in tuned.items():
        multipliers = entry.get('multipliers', {})
        edges = at_the_edge(multipliers)
        lines.append(f'| `{law}` | ' + ', '.join(f'{k} {float(v):.3g}' for k, v in multipliers.items()) + ' | '
                     + (', '.join(f'**{k} ({side})**' for k, side in edges.items()) or 'none') + ' |')
    return '\n'.join(lines)


def theorem_table(tuned: dict, friction) -> str:
    """Each tuned Theorem 2 section against its theorem's condition (24)
    (cdsm_core.control.adaptive.condition_24), F the model's viscous friction: what is
    compared is the paper's law only where it holds."""
    from cdsm_core.control.adaptive import condition_24
    lines = ['| law | Lambda | K_D | inside (24)? |', '|---|---|---|---|']
    for law, entry in tuned.items():
        section = entry.get('section', {})
        if 'zeta_max' not in section:           # Theorem 2's sections only (it has the bound estimate)
            continue
        lam, k_d = np.asarray(section['Lambda'], float), np.asarray(section['K_D'], float)
        outside = condition_24(lam, k_d, friction)
        lines.append(f'| {law} | {_fmt(float(lam.max()))} | [{", ".join(_fmt(float(x)) for x in k_d)}] | '
                     + ('yes' if not outside else 'no: ' + '; '.join(outside)) + ' |')
    return '\n'.join(lines)


def write_report(results: Path, out: Path, tuning_dir: Path | None = None) -> Path:
    rows = read_csv(results)
    db = tuning_dir / 'tuning.db' if tuning_dir is not None else None
    paths = figures(rows, out / 'figures', db)
    failed = [r for r in rows if r['failed']]
    text = ['# Campaign report (generated by `cdsm campaign --stage report`)', '',
            f'{len(rows)} held-out runs from `{results.name}`; figures: ' + ', '.join(f'`figures/{p.name}`' for p in paths), '',
            '## Per law', '', summary_table(rows), '',
            '## Paired comparisons (same realisations)', '', paired_table(rows), '',
            '## What the error follows: Spearman rank correlation of RMS ||q~|| after 5 s with each drawn '
            'plant parameter', '', spearman_table(rows), '']
    if db is not None and db.exists():
        text += ['## Tuning budget (training realisations only)', '', tuning_table(db), '']
    gains = tuning_dir / 'tuned_gains.yaml' if tuning_dir is not None else None
    if gains is not None and gains.exists():
        import yaml
        text += ['## Where the optima are', '', 'An optimum at an edge of the search box says the law\'s best lies '
                 'beyond it: its figures are what the box allows.', '',
                 edge_table(yaml.safe_load(gains.read_text()) or {}), '']
        from cdsm_core.config import config_file
        from cdsm_core.model.robot_file import load_robot
        friction = load_robot(config_file('robot.yaml')).viscous_friction
        text += ['## The tuned laws against their theorems', '', 'Theorem 2 holds for gains inside its '
                 'condition (24); outside it the tuned law is a re-parametrised variant, not the paper\'s.', '',
                 theorem_table(yaml.safe_load(gains.read_text()) or {}, friction), '']
    text += seeds_section(rows, out / 'seed_ledger.yaml')
    if failed:
        text += ['## Failed runs', '', '| law | seed | error |', '|---|---|---|']
        text += [f'| {r["law"]} | {int(r["seed"])} | {r["error"]} |' for r in failed[:50]]
        text.append('')
    path = out / 'report.md'
    path.write_text('\n'.join(text))
    print(path.read_text())
    return path
