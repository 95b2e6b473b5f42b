"""Held-out seeds are looked at once: `cdsm campaign --stage evaluate` takes fresh ones,
records what it consumed, refuses consumed ones unless told, and the report says so."""
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from cdsm_core.study import seed_ledger

ROOT = Path(__file__).resolve().parents[2]
HELD_OUT = range(100000, 101000)


def evaluate(out: Path, *extra):
    return subprocess.run([sys.executable, '-m', 'cdsm_core.cli', 'campaign', '--stage', 'evaluate',
                           '--law', 'pid', '--runs', '1', '--backend', 'serial', '--out', str(out), *extra],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)


def test_without_a_written_protocol_nothing_is_evaluated(tmp_path):
    result = evaluate(tmp_path)
    assert result.returncode == 4, result.stdout + result.stderr
    assert 'no evaluation protocol at' in result.stderr
    assert not (tmp_path / 'results.csv').exists() and not (tmp_path / 'seed_ledger.yaml').exists()


def test_fresh_seeds_then_a_refusal_then_a_reuse_that_the_report_names(tmp_path):
    (tmp_path / 'protocol.md').write_text('# protocol for the test\n')
    first = evaluate(tmp_path)
    assert first.returncode == 0, first.stdout + first.stderr
    entries = seed_ledger.load(tmp_path / 'seed_ledger.yaml')
    assert [(e.first, e.last, e.reused) for e in entries] == [(100000, 100000, False)]
    assert entries[0].protocol.startswith('protocol.md@') and entries[0].laws == ['pid']
    second = evaluate(tmp_path)                       # the next fresh seed, by itself
    assert second.returncode == 0, second.stdout + second.stderr
    assert 'seeds 100001..100001' in second.stdout
    again = evaluate(tmp_path, '--held-out-start', '100000')
    assert again.returncode == 4 and 'were consumed already: 100000..100000' in again.stderr, again.stderr
    assert len(seed_ledger.load(tmp_path / 'seed_ledger.yaml')) == 2        # the refusal consumed nothing
    reused = evaluate(tmp_path, '--held-out-start', '100000', '--reuse-held-out')
    assert reused.returncode == 0 and 'WARNING: evaluating on held-out seeds consumed already' in reused.stderr
    assert seed_ledger.load(tmp_path / 'seed_ledger.yaml')[-1].reused
    from cdsm_core.study.campaign_report import write_report
    text = write_report(tmp_path / 'results.csv', tmp_path).read_text()
    assert '## Held-out seeds consumed' in text and '**These results reuse held-out seeds consumed earlier**' in text


def test_choose_stays_in_the_held_out_range_and_names_every_consumer():
    entries = [seed_ledger.Entry(100000, 100199, 'p@1', '2026-12-16'),
               seed_ledger.Entry(100150, 100299, 'p@2', '2026-12-17', reused=True)]
    assert seed_ledger.first_fresh(HELD_OUT, entries) == 100300
    assert seed_ledger.choose(HELD_OUT, entries, 5) == (range(100300, 100305), [])
    with pytest.raises(seed_ledger.EvaluationRefused, match='p@1.*p@2'):
        seed_ledger.choose(HELD_OUT, entries, 10, start=100190)
    with pytest.raises(seed_ledger.EvaluationRefused, match='not all in the held-out range'):
        seed_ledger.choose(HELD_OUT, entries, 800)
    seeds, hit = seed_ledger.choose(HELD_OUT, entries, 10, start=100190, reuse=True)
    assert seeds == range(100190, 100200) and [e.protocol for e in hit] == ['p@1', 'p@2']


def test_the_projects_ledger_holds_the_three_looks_at_the_first_200_seeds():
    entries = seed_ledger.load(ROOT / 'bench' / 'campaign' / 'seed_ledger.yaml')
    assert [(e.first, e.last) for e in entries] == [(100000, 100199)] * 3
    assert seed_ledger.first_fresh(HELD_OUT, entries) == 100200
    data = yaml.safe_load((ROOT / 'bench' / 'campaign' / 'seed_ledger.yaml').read_text())
    assert all(set(item) >= {'first', 'last', 'protocol', 'date'} for item in data['consumed'])
