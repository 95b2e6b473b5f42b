"""The synthetic bags the analysis tests share (synthetic_bags.py), one per test module."""
import numpy as np
import pytest
from synthetic_bags import (CABLES, DT, INFEASIBLE, JOINTS, LATE, MISSING, MOTORS, ROBOT, STALE_SPANS, T0, T_END,
                            TRIP_TICK, truth, write_hardware_run)

from cdsm_core import load_robot
from cdsm_core.io.bag_format import qos_profile
from cdsm_core.io.bag_writer import BagWriter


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


@pytest.fixture(scope='module')
def unhealthy(tmp_path_factory):
    path = tmp_path_factory.mktemp('health') / 'theorem1'
    x = write_hardware_run(path, law='theorem1', missing=MISSING, late=LATE, trip_tick=TRIP_TICK,
                           stale=STALE_SPANS, infeasible=INFEASIBLE,
                           counters={'no_reference': 4, 'setpoint_stale': 6})
    return path, x


@pytest.fixture(scope='module')
def clean(tmp_path_factory):
    path = tmp_path_factory.mktemp('health') / 'pid'
    return path, write_hardware_run(path, law='pid')
