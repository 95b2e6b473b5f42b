"""cdsm_core.analysis against values computed independently on a synthetic bag with known errors."""
import json
import math
from pathlib import Path

import numpy as np
import pytest

from cdsm_core import load_robot
from cdsm_core.analysis import analyze_bag, analyze_main, compute_metrics, format_table, load_run, plot_runs
from cdsm_core.bag import BagWriter, qos_profile

ROOT = Path(__file__).resolve().parent.parent
ROBOT = ROOT / 'config' / 'robot.yaml'
DT = 0.004
T_END = 10.0
JOINTS = ['joint_1', 'joint_2', 'joint_3']
CABLES = [f'cable_{i + 1}' for i in range(6)]
MOTORS = [f'motor_{i + 1}' for i in range(6)]
A1, A2 = 0.02, 0.004          # joint error amplitude before / after the 5 s switch [rad]
EE_OFFSET, EE_HOLD_OFFSET = 0.003, 0.002   # [m]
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
    offset = np.where((t < 9.0)[:, None], [EE_OFFSET, 0, 0], [0, 0, EE_HOLD_OFFSET])
    p = p_ref + offset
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
        bag.poses('/end_effector', stamps, p, np.tile([0, 0, 0, 1.0], (t.size, 1)))
        bag.poses('/end_effector_reference', stamps, p_ref)
        bag.joint_states('/cable_tensions', stamps, CABLES, effort=measured)
        bag.joint_trajectories('/tension_setpoint', stamps[sp_rows], CABLES, planned[sp_rows])
        bag.joint_states('/motor_command', stamps[got_cmd], MOTORS, effort=np.zeros((got_cmd.sum(), 6)),
                         log_time=(js_log + lat_ns)[got_cmd])
        bag.named_values_batch('/high_level_controller/state', stamps,
                               {'sigma_q': np.zeros((t.size, 3)), 'pi_hat': pi_hat, 'zeta_hat': zeta,
                                'status': status})
    expected = {
        't': t, 'e1': e1, 'ee_err': np.linalg.norm(offset, axis=1), 'track': track, 'measured': measured,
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
    assert m.ee_max == pytest.approx(EE_OFFSET, rel=1e-9)
    assert m.ee_final == pytest.approx(EE_HOLD_OFFSET, rel=1e-9)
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
