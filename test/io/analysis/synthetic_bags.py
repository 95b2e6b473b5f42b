"""Synthetic bags with known errors for the analysis tests: a tracking run (the ``synthetic``
fixture, conftest.py) and ROS-graph-like runs with hardware state, receipts and diagnostics
(:func:`write_hardware_run`)."""
from pathlib import Path

import numpy as np

from cdsm_core.io.bag_writer import BagWriter
from cdsm_core.io.topics import COMMAND_RECEIPTS, HARDWARE_STATE

ROOT = Path(__file__).resolve().parents[3]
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


def write_hardware_run(path, *, law, missing=(), late=None, trip_tick=None, stale=(), infeasible=(),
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
