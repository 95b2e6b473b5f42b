"""cdsm_core.io.analysis run, tracking and metrics against values computed independently on
synthetic bags with known errors."""
import math

import numpy as np
import pytest
from synthetic_bags import A1, A2, CABLES, DT, JOINTS, MOTORS, ROBOT, T0, T_END, truth

from cdsm_core import load_robot
from cdsm_core.io.analysis.metrics import analyze_bag, compute_metrics
from cdsm_core.io.analysis.run import JOINT_VIA_POINTS, PLUG_PATH, PathInfo, load_run
from cdsm_core.io.analysis.table import format_table
from cdsm_core.io.analysis.tracking import plug_pose
from cdsm_core.io.bag_format import BagError
from cdsm_core.io.bag_writer import BagWriter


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


def test_namespaced_topics_are_found(tmp_path):
    path = tmp_path / 'ns'
    t = np.arange(0, 1.0, DT)
    q_d, e1 = truth(t)
    with BagWriter(path) as bag:
        bag.joint_states('/robot1/joint_states', t, JOINTS, q_d - np.column_stack([e1, 0 * t, 0 * t]))
        bag.joint_trajectories('/robot1/joint_reference', t, JOINTS, q_d)
    m = compute_metrics(load_run(path))
    assert m.q_rms == pytest.approx(np.sqrt(np.mean(e1 ** 2)), rel=1e-9)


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


def test_the_bag_names_the_path_the_metrics_and_the_table_follow(tmp_path):
    """custom_data names the path (cdsm_core.sim.recording.write_bag): the "after" window
    starts at the paper's switch, or at a via-point path's last via point; only the paper's
    path (also taken for a bag that names none) has P2."""
    t = np.arange(0, 2.0, DT)
    q_d, e1 = truth(t)
    via = PathInfo(JOINT_VIA_POINTS, via_times=(0.0, 0.5, 1.25))
    plug = PathInfo(PLUG_PATH, switch_time=0.75)
    assert PathInfo.from_custom_data(via.custom_data()) == via
    assert PathInfo.from_custom_data(plug.custom_data()) == plug
    assert PathInfo.from_custom_data({}) == PathInfo(PLUG_PATH, switch_time=5.0)
    with pytest.raises(BagError, match='unknown path type'):
        PathInfo.from_custom_data({'cdsm.trajectory': 'spiral'})
    metrics = {}
    for name, info in (('via', via), ('plug', plug), ('unnamed', None)):
        with BagWriter(tmp_path / name, custom_data=info.custom_data() if info else None) as bag:
            bag.joint_states('/joint_states', T0 + t, JOINTS, q_d - np.column_stack([e1, 0 * t, 0 * t]))
            bag.joint_trajectories('/joint_reference', T0 + t, JOINTS, q_d)
            bag.poses('/end_effector', T0 + t, np.zeros((t.size, 3)))
            bag.poses('/end_effector_reference', T0 + t, np.zeros((t.size, 3)))
        metrics[name] = analyze_bag(tmp_path / name)
    for name, start in (('via', 1.25), ('plug', 0.75), ('unnamed', 5.0)):
        m = metrics[name]
        assert m.switch_time == start
        after = t >= start - 1e-9
        expected = np.sqrt(np.mean(e1[after] ** 2)) if after.any() else math.nan
        assert m.q_rms_after_switch == pytest.approx(expected, rel=1e-9, nan_ok=True)
    assert metrics['via'].trajectory == JOINT_VIA_POINTS and metrics['via'].switch_event == 'last via point'
    via_table = format_table([metrics['via']])
    assert 'RMS ||q~|| after the last via point (t >= 1.25 s) [rad]' in via_table
    assert 'EE error over the final hold [mm]' in via_table and 'P2' not in via_table
    plug_table = format_table([metrics['plug']])
    assert 'RMS ||q~|| t >= 0.75 s [rad]' in plug_table and 'EE error at P2 (final hold) [mm]' in plug_table
    # a window given by hand is just a time
    m = analyze_bag(tmp_path / 'via', switch_time=0.5)
    assert m.switch_time == 0.5 and m.switch_event == ''
    assert 'RMS ||q~|| t >= 0.5 s [rad]' in format_table([m])
