"""cdsm_core.io.analysis against values computed independently on synthetic bags with known errors
(tracking, and the health of a run: trips, command receipts, stale holds, infeasible cycles)."""
import json
import math
from pathlib import Path

import numpy as np
import pytest

from cdsm_core import load_robot
from cdsm_core.io.analysis import (COMMAND_RECEIPTS, HARDWARE_STATE, analyze_bag, analyze_main, command_receipts,
                                compute_metrics, format_table, health_spans, load_run, plot_runs, plug_pose,
                                run_problems)
from cdsm_core.io.bag_format import qos_profile
from cdsm_core.io.bag_writer import BagWriter

ROOT = Path(__file__).resolve().parents[2]
ROBOT = ROOT / 'config' / 'robot.yaml'
DT = 0.004
T_END = 10.0
JOINTS = ['joint_1', 'joint_2', 'joint_3']
CABLES = [f'cable_{i + 1}' for i in range(6)]
MOTORS = [f'motor_{i + 1}' for i in range(6)]
A1, A2 = 0.02, 0.004          # joint error amplitude before / after the 5 s switch [rad]
T0 = 100.0                    # the run starts at stamp 100 s (not 0): metrics use t - t0


def truth(t):
    """The synthetic run: q_d linear in time (so interpolation between reference stamps is
    exact), q = q_d - e with a sine error on joint 1 only, so ||q~|| = |e1|."""
    q_d = np.column_stack([0.5 + 0.1 * t, -1.0 - 0.05 * t, -1.0 + 0.02 * t])
    e1 = np.where(t < 5.0, A1, A2) * np.sin(2 * np.pi * t)
    return q_d, e1


@pytest.fixture(scope='module')
def synthetic(tmp_path_factory):
    robot = load_robot(ROBOT)
    pi = robot.parameters()
    path = tmp_path_factory.mktemp('analysis') / 'theorem2'
    k = np.arange(int(round(T_END / DT)) + 1)
    t = k * DT                                    # 0 .. 10 s, 2501 samples
    stamps = T0 + t
    q_d, e1 = truth(t)
    q = q_d.copy()
    q[:, 0] -= e1
    ref_rows = k[::2]                             # reference every 8 ms only
    # end effector: reference moves until 9 s, then holds at P2
    p_ref = np.column_stack([0.3 + 0.01 * np.minimum(t, 9.0), np.zeros_like(t), -0.5 + 0.02 * np.minimum(t, 9.0)])
    # the plug pose the metrics use: the measured joints through the nominal kinematics
    # (Pinocchio here, the compiled kernel in the analysis); /end_effector is recorded as a
    # starved viewer-side node would leave it -- every 10th sample, 1 m off -- and must not count
    p = np.array([robot.end_effector_placement(qk).translation for qk in q])
    viewer = k % 10 == 0
    # tensions: planned 100 + 10 sin, measured = planned + 2 sin(6 pi t + j)
    planned = 100 + 10 * np.sin(t[:, None] + np.arange(6))
    track = 2.0 * np.sin(6 * np.pi * t[:, None] + np.arange(6))
    measured = planned + track
    sp_rows = k[k % 10 != 3]                      # 10 % of set-points missing
    status = np.zeros(t.size)
    status[[100, 200, 300]] = 1.0
    zeta = 15.0 + 0.1 * t
    pi_hat = np.tile(0.9 * pi, (t.size, 1))
    # receive times: joint_states 0.1 ms after its stamp, command L after that, 2 % dropped
    js_log = np.rint(stamps * 1e9).astype(np.int64) + 100_000
    lat_ns = 400_000 + (k % 7) * 50_000 + np.where(k % 97 == 0, 3_000_000, 0)
    got_cmd = k % 50 != 0
    with BagWriter(path, qos={'/cable_tensions': qos_profile('best_effort', 5)}) as bag:
        bag.joint_states('/joint_states', stamps, JOINTS, q, np.zeros_like(q), log_time=js_log)
        bag.joint_trajectories('/joint_reference', stamps[ref_rows], JOINTS, q_d[ref_rows])
        bag.poses('/end_effector', stamps[viewer], p[viewer] + 1.0, np.tile([0, 0, 0, 1.0], (viewer.sum(), 1)))
        bag.poses('/end_effector_reference', stamps, p_ref)
        bag.joint_states('/cable_tensions', stamps, CABLES, effort=measured)
        bag.joint_trajectories('/tension_setpoint', stamps[sp_rows], CABLES, planned[sp_rows])
        bag.joint_states('/motor_command', stamps[got_cmd], MOTORS, effort=np.zeros((got_cmd.sum(), 6)),
                         log_time=(js_log + lat_ns)[got_cmd])
        bag.named_values_batch('/high_level_controller/state', stamps,
                               {'sigma_q': np.zeros((t.size, 3)), 'pi_hat': pi_hat, 'zeta_hat': zeta,
                                'status': status})
    expected = {
        't': t, 'e1': e1, 'ee_err': np.linalg.norm(p - p_ref, axis=1), 'track': track, 'measured': measured,
        'sp_rows': sp_rows, 'lat': (lat_ns * 1e-9)[got_cmd], 'pi': pi, 'zeta_end': zeta[-1],
    }
    return path, robot, expected


def test_metrics_match_independent_values(synthetic):
    path, robot, x = synthetic
    m = analyze_bag(path, robot=robot)
    t, e1 = x['t'], x['e1']
    abs_e = np.abs(e1)
    assert m.label == 'theorem2' and m.samples == t.size
    assert m.duration == pytest.approx(T_END, abs=1e-9)
    assert m.q_rms == pytest.approx(np.sqrt(np.mean(e1 ** 2)), rel=1e-9)
    assert m.q_max == pytest.approx(abs_e.max(), rel=1e-9)
    assert m.q_rms_after_1s == pytest.approx(np.sqrt(np.mean(e1[t >= 1.0] ** 2)), rel=1e-9)
    assert m.q_rms_after_switch == pytest.approx(np.sqrt(np.mean(e1[t >= 5.0] ** 2)), rel=1e-9)
    assert m.q_max_after_switch == pytest.approx(abs_e[t >= 5.0].max(), rel=1e-9)
    # closed forms of a sine over whole periods: A / sqrt(2)
    assert m.q_rms_after_switch == pytest.approx(A2 / math.sqrt(2), rel=2e-3)
    assert m.q_rms == pytest.approx(math.sqrt((A1 ** 2 + A2 ** 2) / 4), rel=2e-3)
    # end effector
    assert m.ee_rms == pytest.approx(np.sqrt(np.mean(x['ee_err'] ** 2)), rel=1e-9)
    assert m.ee_max == pytest.approx(x['ee_err'].max(), rel=1e-9)
    assert m.ee_final == pytest.approx(x['ee_err'][t >= 9.0 - 1e-9].mean(), rel=1e-9)
    assert m.ee_hold_duration == pytest.approx(1.0, abs=1e-9)
    # tensions: error only where a set-point exists; min/max/total over all measurements
    err = x['track'][x['sp_rows']]
    assert m.tension_rms == pytest.approx(np.sqrt(np.mean(err ** 2)), rel=1e-9)
    assert m.tension_rms == pytest.approx(2.0 / math.sqrt(2), rel=5e-3)
    assert m.tension_min == pytest.approx(x['measured'].min())
    assert m.tension_max == pytest.approx(x['measured'].max())
    assert m.tension_total_mean == pytest.approx(x['measured'].sum(axis=1).mean(), rel=1e-12)
    assert m.infeasible == 3
    assert m.pi_error_final == pytest.approx(0.1 * np.linalg.norm(x['pi']), rel=1e-9)
    assert m.zeta_hat_final == pytest.approx(x['zeta_end'])
    # latency
    assert m.command_fraction == pytest.approx(1 - np.mean(np.arange(t.size) % 50 == 0))
    assert m.latency_p50 == pytest.approx(np.percentile(x['lat'], 50), abs=1e-9)
    assert m.latency_p99 == pytest.approx(np.percentile(x['lat'], 99), abs=1e-9)
    assert m.latency_max == pytest.approx(x['lat'].max(), abs=1e-9)
    assert m.rates['/joint_states'] == pytest.approx(250.0, rel=1e-9)
    assert m.rates['/joint_reference'] == pytest.approx(125.0, rel=1e-9)


def test_headless_bag_has_no_latency_and_missing_topics_are_dashes(tmp_path):
    path = tmp_path / 'pid'
    t = np.arange(0, 2.0, DT)
    q_d, e1 = truth(t)
    with BagWriter(path) as bag:
        bag.joint_states('/joint_states', t, JOINTS, q_d - np.column_stack([e1, 0 * t, 0 * t]))
        bag.joint_trajectories('/joint_reference', t, JOINTS, q_d)
        bag.joint_states('/motor_command', t, MOTORS, effort=np.zeros((t.size, 6)))
    m = analyze_bag(path)
    assert math.isnan(m.latency_p50) and math.isnan(m.command_fraction)
    assert math.isnan(m.ee_rms) and m.infeasible is None
    assert m.q_rms == pytest.approx(np.sqrt(np.mean(e1 ** 2)), rel=1e-9)
    table = format_table([m])
    assert 'RMS ||q~||' in table and 'latency' not in table and 'tension' not in table


def test_plug_pose_is_the_nominal_kinematics_of_the_joints_matched_by_name(tmp_path):
    """plug_pose: at every /joint_states stamp, Pinocchio's end-effector placement of those
    joints, whatever order the bag names them in; the recorded /end_effector plays no part."""
    import pinocchio as pin
    robot = load_robot(ROBOT)
    t = np.arange(0.0, 0.4, DT)
    q = np.column_stack([0.5 + t, -1.0 - 0.5 * t, -1.0 + 0.2 * t])
    order = [2, 0, 1]
    with BagWriter(tmp_path / 'pid') as bag:
        bag.joint_states('/joint_states', t, [JOINTS[i] for i in order], np.ascontiguousarray(q[:, order]))
        bag.poses('/end_effector', t, np.zeros((t.size, 3)))
    run = load_run(tmp_path / 'pid')
    pose = plug_pose(run, robot)
    assert np.array_equal(pose.stamp_ns, run.get('/joint_states').stamp_ns)
    for k in range(t.size):
        placement = robot.end_effector_placement(q[k])
        assert np.allclose(pose.position[k], placement.translation, atol=1e-12)
        quat = pin.Quaternion(placement.rotation)
        expected = np.array([quat.x, quat.y, quat.z, quat.w])
        assert min(np.abs(pose.orientation[k] - expected).max(),
                   np.abs(pose.orientation[k] + expected).max()) < 1e-12


def test_figures_and_cli(synthetic, tmp_path, capsys):
    path, robot, _ = synthetic
    other = tmp_path / 'theorem1'
    t = np.arange(0, T_END + DT / 2, DT)
    q_d, e1 = truth(t)
    with BagWriter(other, custom_data={'cdsm.law': 'theorem1'}) as bag:
        bag.joint_states('/joint_states', T0 + t, JOINTS, q_d - np.column_stack([0.5 * e1, 0 * t, 0 * t]))
        bag.joint_trajectories('/joint_reference', T0 + t, JOINTS, q_d)
    out = tmp_path / 'figs'
    js = tmp_path / 'm.json'
    rc = analyze_main([str(path), str(other), '--out', str(out), '--robot', str(ROBOT), '--json', str(js)])
    assert rc == 0
    text = capsys.readouterr().out
    header = text.splitlines()[0].split()
    assert header == ['metric', 'theorem2', 'theorem1']
    row = next(line for line in text.splitlines() if line.startswith('RMS ||q~|| whole run'))
    rms2, rms1 = (float(v) for v in row.split()[-2:])
    assert rms2 == pytest.approx(2 * rms1, rel=1e-3)
    names = {p.name for p in out.iterdir()}
    assert {'paths.png', 'joint_error.png', 'parameter_error.png', 'zeta_hat.png', 'trajectories.png',
            'tensions_theorem2.png'} <= names
    for name in names:
        data = (out / name).read_bytes()
        assert data[:8] == b'\x89PNG\r\n\x1a\n' and len(data) > 10_000
    metrics = json.loads(js.read_text())
    assert [m['label'] for m in metrics] == ['theorem2', 'theorem1']


def test_parameter_error_figure_states_identifiability(synthetic, tmp_path, monkeypatch):
    path, robot, _ = synthetic
    titles = []
    import matplotlib.axes
    original = matplotlib.axes.Axes.set_title

    def spy(self, label, *args, **kwargs):
        titles.append(label)
        return original(self, label, *args, **kwargs)
    monkeypatch.setattr(matplotlib.axes.Axes, 'set_title', spy)
    plot_runs([load_run(path)], tmp_path, robot)
    rank = robot.identifiability()['rank']
    assert any(f'only {rank} of {robot.n_parameters} combinations are identifiable' in s for s in titles)
    assert rank == 10 and robot.n_parameters == 13


def test_cli_rejects_a_path_that_is_not_a_bag(tmp_path, capsys):
    (tmp_path / 'empty').mkdir()
    assert analyze_main([str(tmp_path / 'empty'), '--no-figures']) == 2
    err = capsys.readouterr().err
    assert 'is not a rosbag2 bag' in err and 'empty' in err
    assert analyze_main([str(tmp_path / 'missing'), '--no-figures']) == 2
    assert 'no such bag' in capsys.readouterr().err


def test_namespaced_topics_are_found(tmp_path):
    path = tmp_path / 'ns'
    t = np.arange(0, 1.0, DT)
    q_d, e1 = truth(t)
    with BagWriter(path) as bag:
        bag.joint_states('/robot1/joint_states', t, JOINTS, q_d - np.column_stack([e1, 0 * t, 0 * t]))
        bag.joint_trajectories('/robot1/joint_reference', t, JOINTS, q_d)
    m = compute_metrics(load_run(path))
    assert m.q_rms == pytest.approx(np.sqrt(np.mean(e1 ** 2)), rel=1e-9)


# ----------------------------------------------------------------------------- run health

H_TICKS = np.arange(-5, 505)                # hardware ticks; the run window is ticks 0..499
H_N = 500
TRIP_TICK = 300                             # hardware safe from here: t = 1.2 s
TRIP_REASON = 'watchdog: no motor command for 104 ms'
STALE_SPANS = [(50, 55), (120, 130), (200, 205)]     # [first, end) ticks: 20 ticks = 0.08 s
INFEASIBLE = [100, 101, 102, 103, 104, 400]          # samples with status != 0
MISSING = set(range(274, 300)) | {10, 11, 420}       # samples whose command never came
LATE = {30: 2, 31: 2, 77: 3, 250: 2}                 # sample -> reported at this many ticks later


def _receipt_plan(ticks, missing, late, rng):
    """Per sample: (report tick, latency [s]) entries; per tick: the entries reported there."""
    per_sample, per_tick = {}, {}
    for j in ticks:
        if j in missing:
            continue
        delay = late.get(j, 1)
        lat = (delay - 1) * DT + rng.uniform(0.3e-3, 3.7e-3)
        per_sample[j] = [(j + delay, lat)]
        if j == 60:          # a duplicate command for one sample, arriving late: first one counts
            per_sample[j].append((j + 2, DT + 1.5e-3))
    for j, entries in per_sample.items():
        for tick, lat in entries:
            per_tick.setdefault(tick, []).append((lat, (tick - j) * DT))
    return per_sample, per_tick


def _write_hardware_run(path, *, law, missing=(), late=None, trip_tick=None, stale=(), infeasible=(),
                        counters=None, error=0.01):
    """A ROS-graph-like bag: samples every 4 ms at stamps T0 + k DT (the run window k = 0..499),
    hardware state, receipts, diagnostics, high-level status."""
    rng = np.random.default_rng(7)
    late = late or {}
    ticks = H_TICKS
    t = ticks * DT
    stamps = T0 + t
    q_d, e1 = truth(t)
    q = q_d - np.column_stack([error * e1 / A1, 0 * t, 0 * t])
    win = (ticks >= 0) & (ticks < H_N)
    state = np.where(ticks < 0, 0.0, 1.0)
    if trip_tick is not None:
        state[ticks >= trip_tick] = 2.0
    stale_flag = np.zeros(ticks.size)
    stale_flag[ticks == -3] = 1.0                       # before the window: not counted
    for a, b in stale:
        stale_flag[(ticks >= a) & (ticks < b)] = 1.0
    status = np.zeros(ticks.size)
    status[np.isin(ticks, list(infeasible))] = 1.0
    per_sample, per_tick = _receipt_plan(ticks, set(missing), late, rng)
    with BagWriter(path, custom_data={'cdsm.law': law}) as bag:
        bag.joint_states('/joint_states', stamps, JOINTS, q, np.zeros_like(q))
        bag.joint_trajectories('/joint_reference', stamps[win], JOINTS, q_d[win])
        bag.named_values_batch(HARDWARE_STATE, stamps, {
            'state': state, 'trips': (state == 2).astype(float), 'stale': stale_flag,
            'stale_events': np.cumsum(np.diff(stale_flag, prepend=0) > 0).astype(float),
            'command_latency': np.full(ticks.size, 1e-3), 'applied_torque': np.zeros((ticks.size, 6))})
        for k in ticks:
            entries = per_tick.get(int(k), [])
            bag.joint_state(COMMAND_RECEIPTS, T0 + k * DT, [f'command_{i + 1}' for i in range(len(entries))],
                            [e[0] for e in entries], [e[1] for e in entries])
        bag.named_values_batch('/high_level_controller/state', stamps, {'status': status,
                                                                       'zeta_hat': np.ones(ticks.size)})
        counters = counters or {}
        for second in (0.5, 1.0, 1.5, 2.0):          # periodic, the last one at the window's end is 1.996 s
            s = min(second, (H_N - 1) * DT)
            hw_state = 'safe' if trip_tick is not None and s >= trip_tick * DT else 'running'
            # the periodic restatements word it differently: the reason must come from the nearest
            reason = 'watchdog: periodic restatement' if hw_state == 'safe' else 'commanded'
            scale = second / 2.0
            bag.diagnostics(T0 + s, [
                {'name': '/hardware_node: loop', 'level': 2 if hw_state == 'safe' else 0,
                 'message': f'{hw_state}: {reason}',
                 'values': {'state': hw_state, 'trips': int(hw_state == 'safe')}},
                {'name': '/high_level_controller: loop', 'message': 'ok',
                 'values': {'no_reference': int(counters.get('no_reference', 0) * scale),
                            'infeasible': len(infeasible), 'trajectory_publisher': 'alive'}},
                {'name': '/low_level_controller: loop', 'message': 'ok',
                 'values': {'setpoint_stale': int(counters.get('setpoint_stale', 0) * scale),
                            'setpoint_late': 0}}])
        if trip_tick is not None:                    # published at once on the trip, just after the tick
            # stamped by the node's clock, which may read a little behind the drive's time base
            bag.diagnostics(T0 + trip_tick * DT - 0.0003, [{
                'name': '/hardware_node: loop', 'level': 2, 'message': f'safe: {TRIP_REASON}',
                'values': {'state': 'safe', 'reason': TRIP_REASON, 'trips': 1}}])
        # after the window: larger counters that must not be read
        bag.diagnostics(T0 + 3.0, [{'name': '/high_level_controller: loop', 'message': 'ok',
                                     'values': {'no_reference': 999}}])
    window = [j for j in ticks.tolist() if 0 <= j < H_N]
    return {'per_sample': per_sample, 'window': window, 'q_rms': float(np.sqrt(np.mean((error * e1[win] / A1) ** 2)))}


@pytest.fixture(scope='module')
def unhealthy(tmp_path_factory):
    path = tmp_path_factory.mktemp('health') / 'theorem1'
    x = _write_hardware_run(path, law='theorem1', missing=MISSING, late=LATE, trip_tick=TRIP_TICK,
                            stale=STALE_SPANS, infeasible=INFEASIBLE,
                            counters={'no_reference': 4, 'setpoint_stale': 6})
    return path, x


@pytest.fixture(scope='module')
def clean(tmp_path_factory):
    path = tmp_path_factory.mktemp('health') / 'pid'
    return path, _write_hardware_run(path, law='pid')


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


def test_metrics_do_not_depend_on_time_from_start(tmp_path):
    """Older bags put the experiment time in time_from_start, newer ones 0: the same metrics."""
    t = np.arange(0, 1.0, DT)
    q_d, e1 = truth(t)
    planned = 100 + 10 * np.sin(t[:, None] + np.arange(6))
    out = []
    for name, tfs in (('old', t), ('new', 0 * t)):
        path = tmp_path / name
        with BagWriter(path) as bag:
            bag.joint_states('/joint_states', T0 + t, JOINTS, q_d - np.column_stack([e1, 0 * t, 0 * t]))
            bag.joint_states('/cable_tensions', T0 + t, CABLES, effort=planned + 1.0)
            for i in range(t.size):
                bag.joint_trajectory('/joint_reference', T0 + t[i], JOINTS, q_d[i], time_from_start=tfs[i])
                bag.joint_trajectory('/tension_setpoint', T0 + t[i], CABLES, planned[i], time_from_start=tfs[i])
        out.append(analyze_bag(path))
    old, new = out
    assert old.q_rms == new.q_rms and old.tension_rms == new.tension_rms == pytest.approx(1.0)
    assert old.duration == new.duration and old.samples == new.samples == t.size


def test_figures_shade_unhealthy_spans_only(unhealthy, clean, tmp_path, monkeypatch):
    import matplotlib.axes
    calls = []
    original = matplotlib.axes.Axes.axvspan

    def spy(self, a, b, *args, **kwargs):
        calls.append((a, b, kwargs.get('label'), kwargs.get('color')))
        return original(self, a, b, *args, **kwargs)
    monkeypatch.setattr(matplotlib.axes.Axes, 'axvspan', spy)
    plot_runs([load_run(clean[0])], tmp_path / 'clean')
    assert calls == []
    written = plot_runs([load_run(unhealthy[0])], tmp_path / 'bad')
    names = {p.name for p in written}
    assert {'joint_error.png', 'zeta_hat.png', 'trajectories.png'} <= names
    labels = {label for _, _, label, _ in calls if label}
    assert labels == {'hardware safe / e-stop', 'stale-command hold', 'infeasible tension distribution'}
    # joint_error (2 axes) + zeta_hat (1) + trajectories (3 x 2): each shades every span once
    per_axes = 1 + len(STALE_SPANS) + 2
    assert len(calls) == per_axes * (2 + 1 + 6)
    assert (TRIP_TICK * DT, (H_TICKS.max() + 1) * DT) == pytest.approx(next((a, b) for a, b, lab, _ in calls
                                                            if lab == 'hardware safe / e-stop'))
