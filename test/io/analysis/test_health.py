"""cdsm_core.io.analysis health and metrics: the health of a run (trips, command receipts,
stale holds, infeasible cycles, diagnostics counters), its health lines under the table and
run_problems, on synthetic ROS-graph-like bags."""
import math

import numpy as np
import pytest
from synthetic_bags import (DT, H_N, H_TICKS, INFEASIBLE, JOINTS, LATE, MISSING, STALE_SPANS, T0, TRIP_REASON,
                            TRIP_TICK, truth)

from cdsm_core.io.analysis.health import command_receipts, health_spans
from cdsm_core.io.analysis.metrics import analyze_bag, run_problems
from cdsm_core.io.analysis.run import load_run
from cdsm_core.io.analysis.table import format_table
from cdsm_core.io.bag_writer import BagWriter


def test_receipts_give_exact_coverage_and_latency(unhealthy):
    path, x = unhealthy
    m = analyze_bag(path)
    window, per_sample = x['window'], x['per_sample']
    assert m.samples == len(window) == H_N
    # independently: a sample is commanded when any entry names it, in time when one was reported
    # at the very next tick; its latency is its first arrival
    commanded = [j for j in window if j in per_sample]
    in_time = [j for j in commanded if any(tick == j + 1 for tick, _ in per_sample[j])]
    first = np.array([min(lat for _, lat in per_sample[j]) for j in commanded])
    assert m.receipts_recorded and m.latency_source == 'drive'
    assert m.commanded == pytest.approx(len(commanded) / len(window), abs=1e-12)
    assert m.commanded == pytest.approx(1 - len(MISSING) / H_N, abs=1e-12)
    assert m.in_time == pytest.approx(len(in_time) / len(window), abs=1e-12)
    assert len(in_time) == len(commanded) - len(LATE)      # sample 60's duplicate came late, its first in time
    assert m.latency_p50 == pytest.approx(np.percentile(first, 50), abs=1e-12)
    assert m.latency_p99 == pytest.approx(np.percentile(first, 99), abs=1e-12)
    assert m.latency_max == pytest.approx(first.max(), abs=1e-12)
    assert math.isnan(m.command_fraction)              # the recorder figure only without receipts
    rc = command_receipts(load_run(path))
    np.testing.assert_array_equal(rc['commanded'], [j in per_sample for j in window])


def test_trip_stale_holds_infeasible_and_counters(unhealthy):
    path, _ = unhealthy
    m = analyze_bag(path)
    assert m.hardware_state_recorded
    assert m.trip_state == 'safe' and m.trip_time == pytest.approx(TRIP_TICK * DT, abs=1e-9)
    assert m.trip_reason == TRIP_REASON                # the status sent at the trip, not the later one
    assert m.stale_holds == len(STALE_SPANS)
    assert m.stale_time == pytest.approx(sum(b - a for a, b in STALE_SPANS) * DT, abs=1e-9)
    assert m.infeasible == len(INFEASIBLE)
    assert (m.no_reference, m.setpoint_stale, m.setpoint_late) == (4, 6, 0)   # last in the window
    spans = health_spans(load_run(path))
    np.testing.assert_allclose(spans['stale'], [(a * DT, b * DT) for a, b in STALE_SPANS], atol=1e-9)
    np.testing.assert_allclose(spans['infeasible'], [(100 * DT, 105 * DT), (400 * DT, 401 * DT)], atol=1e-9)
    # a trip lasts to the end of the bag, past the last reference (a dead high level ends those)
    np.testing.assert_allclose(spans['tripped'], [(TRIP_TICK * DT, (H_TICKS.max() + 1) * DT)], atol=1e-9)
    assert m.health == [
        f'hardware safe from t = 1.20 s: {TRIP_REASON}',
        'drives held stale commands 3 times (0.08 s in all)',
        '6 infeasible tension-distribution cycles',
        f'{100 * (1 - len(MISSING) / H_N):.2f} % of samples commanded (threshold 99.5 %)',
        f'{100 * (H_N - len(MISSING) - len(LATE)) / H_N:.2f} % of samples commanded in time, '
        'before the next tick (threshold 98 %)',
        'high level had no reference 4 times (no_reference)',
        'low level found its set-point stale 6 times (setpoint_stale)']


def test_table_prints_health_under_it(unhealthy, clean):
    metrics = [analyze_bag(unhealthy[0]), analyze_bag(clean[0])]
    text = format_table(metrics)
    lines = text.splitlines()
    assert lines[0].split() == ['metric', 'theorem1', 'pid']
    health = lines[lines.index('') + 1:]
    assert health[0] == f'theorem1 health: hardware safe from t = 1.20 s: {TRIP_REASON}'
    assert health[-1] == 'pid health: ok' and len(health) == len(metrics[0].health) + 1
    row = next(line for line in lines if line.startswith('samples commanded at the drive'))
    assert row.split()[-2:] == [f'{100 * (1 - len(MISSING) / H_N):.2f}', '100.00']
    assert any(line.startswith('latency sample->drive p99') for line in lines)
    assert not any('recorder' in line for line in lines)


def test_clean_run_has_no_problems(clean):
    path, x = clean
    m = analyze_bag(path)
    assert m.health == [] and m.commanded == 1.0 and m.in_time == 1.0
    assert m.stale_holds == 0 and m.infeasible == 0 and m.trip_state == '' and math.isnan(m.trip_time)
    assert run_problems(m) == []
    assert m.q_rms == pytest.approx(x['q_rms'], rel=1e-9)
    assert run_problems(m, reference_rms=1.05 * m.q_rms) == []
    assert run_problems([m], reference_rms={'pid': 0.95 * m.q_rms}, require_hardware_topics=True) == []


def test_run_problems_flags_each_case(unhealthy, clean):
    bad, good = analyze_bag(unhealthy[0]), analyze_bag(clean[0])
    problems = run_problems(bad)
    assert problems == [f'hardware safe from t = 1.20 s: {TRIP_REASON}',
                        f'{100 * (1 - len(MISSING) / H_N):.2f} % of samples commanded (threshold 99.5 %)']
    assert len(run_problems(bad, min_commanded=0.9)) == 1            # the trip alone
    rms = run_problems(good, reference_rms=good.q_rms / 1.2)
    assert len(rms) == 1 and rms[0].startswith('RMS ||q~||') and '+20.0 % off' in rms[0]
    assert '-13.0 % off' in run_problems(good, reference_rms=good.q_rms * 1.15)[0]   # too good is off too
    assert run_problems(good, reference_rms=good.q_rms / 1.2, rms_tolerance=0.25) == []
    several = run_problems([bad, good], reference_rms={'pid': good.q_rms * 2})
    assert [line.split(':')[0] for line in several] == ['theorem1', 'theorem1', 'pid']


def test_run_without_hardware_topics_is_not_reported_healthy(tmp_path, synthetic):
    path, _, _ = synthetic                      # ROS-like receive times, but no receipts or state
    m = analyze_bag(path)
    assert not m.receipts_recorded and math.isnan(m.commanded) and m.latency_source == 'recorder'
    assert any('commands at the drive not checked' in e for e in m.health)
    assert any('trips and stale holds not checked' in e for e in m.health)
    text = format_table([m])
    assert 'theorem2 health: ok' not in text
    row = next(line for line in text.splitlines() if line.startswith('samples commanded at the drive'))
    assert row.split()[-2:] == ['no', 'receipts']
    assert any(line.startswith('latency at the recorder p50') for line in text.splitlines())
    assert run_problems(m) == []                # judged on what it has...
    assert len(run_problems(m, require_hardware_topics=True)) == 2     # ...unless the run must have them


def test_a_bag_without_receipts_reads_with_coverage_unavailable(tmp_path):
    """A bag recorded before the hardware published its receipts (or by another driver):
    coverage is reported as not checked, never as 100 %."""
    t = np.arange(0, 1.0, DT)
    q_d, e1 = truth(t)
    with BagWriter(tmp_path / 'old') as bag:
        bag.joint_states('/joint_states', T0 + t, JOINTS, q_d - np.column_stack([e1, 0 * t, 0 * t]))
        bag.joint_trajectories('/joint_reference', T0 + t, JOINTS, q_d)
    m = analyze_bag(tmp_path / 'old')
    assert not m.receipts_recorded and math.isnan(m.commanded) and math.isnan(m.in_time)
    assert any(e.startswith('commands at the drive not checked') for e in m.health)
    assert any('not checked' in p for p in run_problems(m, require_hardware_topics=True))
