"""docs/CAMPAIGN.md's figures are the stored results': its held-out table and its Spearman
sentence recomputed here from bench/campaign/results.csv (numpy and scipy directly, not the
report's formatting) must equal what the page prints, to the digits it prints."""
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import spearmanr

from cdsm_core.study.campaign import read_csv

ROOT = Path(__file__).resolve().parents[2]
PAGE = (ROOT / 'docs' / 'CAMPAIGN.md').read_text()
ROWS = read_csv(ROOT / 'bench' / 'campaign' / 'results.csv')
COLUMNS = ('theorem1', 'theorem2', 'pid', 'pd_gravity', 'theorem1_fixed', 'theorem1_no_robust')


def runs(law):
    return [r for r in ROWS if r['law'] == law and not r['failed']]


def table_row(label):
    line = next(line for line in PAGE.splitlines() if line.startswith(f'| {label}'))
    cells = [c.strip().replace('**', '') for c in re.split(r'(?<!\\)\|', line.strip().strip('|'))[1:]]
    assert len(cells) == len(COLUMNS), line
    return [cell.split(' / ') for cell in cells]


def agrees(printed: str, value: float) -> bool:
    """``printed`` (as the page writes it) is ``value`` rounded to the digits printed."""
    decimals = len(printed.split('.')[1]) if '.' in printed else 0
    return abs(float(printed) - value) <= 0.5 * 10 ** -decimals + 1e-12


@pytest.mark.parametrize('label, key', [
    ('RMS \\|\\|q~\\|\\| whole run [rad], median / p90 / worst', 'rms_q'),
    ('RMS \\|\\|q~\\|\\| after 5 s [rad], median / p90 / worst', 'rms_q_after5'),
    ('plug error at P2 [mm], median / p90 / worst', 'plug_error_mm')])
def test_the_distribution_rows(label, key):
    for law, printed in zip(COLUMNS, table_row(label)):
        v = np.array([r[key] for r in runs(law)], float)
        v = v[np.isfinite(v)]
        for p, value in zip(printed, (np.median(v), np.quantile(v, 0.9), v.max())):
            assert agrees(p, value), (law, key, p, value)


@pytest.mark.parametrize('label, keys', [
    ('runs with a cable below 20 N / slack / above 800 N', ('below_min_samples', 'slack_samples', 'over_max_samples')),
    ('runs with infeasible cycles / a drive trip', ('infeasible_cycles', 'trips'))])
def test_the_count_rows(label, keys):
    for law, printed in zip(COLUMNS, table_row(label)):
        assert [int(p) for p in printed] == [sum(r[k] > 0 for r in runs(law)) for k in keys], (law, label)


def test_the_total_tension_row():
    for law, (printed,) in zip(COLUMNS, table_row('mean total tension, median [N]')):
        assert agrees(printed, np.median([r['mean_total_tension'] for r in runs(law)])), law


def test_the_spearman_sentence():
    def rho(law, param):
        good = runs(law)
        return spearmanr([r[f'draw_{param}'] for r in good], [r['rms_q_after5'] for r in good]).statistic
    text = ' '.join(PAGE.split())
    sentence = text[text.index('follows the true capstan coefficient'):text.index('(the loss rate')]
    printed = re.findall(r'-?\d\.\d\d', sentence)
    expected = [rho('theorem1', 'capstan_friction'), rho('theorem1_no_robust', 'capstan_friction'),
                rho('theorem2', 'capstan_friction'), rho('theorem1_fixed', 'capstan_friction'),
                rho('pd_gravity', 'capstan_friction'), rho('pd_gravity', 'payload_mass')]
    assert len(printed) == len(expected) + 1, sentence
    assert all(agrees(p, e) for p, e in zip(printed, expected)), (printed, expected)
    pid = {k[len('draw_'):]: rho('pid', k[len('draw_'):]) for k in runs('pid')[0] if k.startswith('draw_')}
    strongest = max(pid, key=lambda k: abs(pid[k]))
    assert strongest == 'loss' and agrees(printed[-1], abs(pid[strongest]))
    assert f'(the loss rate, {pid[strongest]:.2f})' in text


def test_the_default_plant_sentence():
    """The tuned gains on the default plant: the page quotes bench/campaign/default_plant.csv."""
    runs_ = {(r['law'], r['capstan_direction']): r for r in read_csv(ROOT / 'bench' / 'campaign' / 'default_plant.csv')}
    text = ' '.join(PAGE.split())
    sentence = text[text.index('tuned Theorem 1 trips the drives at'):text.index('without a trip')]
    found = re.search(r'trips the drives at (\d+\.\d) s \((\d+) N\) and tuned PID oscillates \(RMS \|\|q~\|\| '
                      r'(\d\.\d\d) rad\); with sliding friction on the same plant they run at (\d\.\d+) and '
                      r'(\d\.\d+) rad', sentence)
    assert found, sentence
    t1, pid = runs_[('theorem1', 'fixed')], runs_[('pid', 'fixed')]
    assert agrees(found[1], t1['trip_time']) and agrees(found[2], t1['tension_max']) and t1['trips'] >= 1
    assert agrees(found[3], pid['rms_q']) and pid['trips'] == 0
    for law, printed in (('theorem1', found[4]), ('pid', found[5])):
        run = runs_[(law, 'sliding')]
        assert agrees(printed, run['rms_q']) and run['trips'] == 0


def test_the_optima_at_the_edge_are_the_ones_the_page_names():
    import yaml
    from cdsm_core.study.campaign_report import at_the_edge
    tuned = yaml.safe_load((ROOT / 'bench' / 'campaign' / 'tuned_gains.yaml').read_text())
    flagged = {(law, name) for law, entry in tuned.items() for name in at_the_edge(entry['multipliers'])}
    lambdas = {law for law, entry in tuned.items() if 'Lambda' in entry['multipliers']}
    assert flagged == {(law, 'Lambda') for law in lambdas} | {('theorem1', 'rho'), ('pid', 'K_I')}
    values = [tuned[law]['multipliers']['Lambda'] for law in lambdas]
    text = ' '.join(PAGE.split())
    assert f'({min(values):.2f}-{max(values):.2f} of at most 4)' in text
    assert f"Theorem 1's rho ({tuned['theorem1']['multipliers']['rho']:.2f})" in text
    assert f"PID's K_I ({tuned['pid']['multipliers']['K_I']:.3f} of at least 0.25)" in text


def test_the_edge_rule_on_known_multipliers():
    from cdsm_core.study.campaign_report import at_the_edge
    # 16 ** 0.05 = 1.1487: 4 / 1.1487 = 3.482, 0.25 * 1.1487 = 0.2872
    assert at_the_edge({'a': 3.49, 'b': 3.47, 'c': 0.287, 'd': 0.288, 'e': 1.0}) == {'a': 'upper', 'c': 'lower'}
