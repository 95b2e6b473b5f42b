"""Metrics, comparison table and the paper's figures (7-18) from run bags.

One analyzer for the headless simulation and the ROS graph: both write the same topics
(README, "Topics") into rosbag2/MCAP bags, read here with :func:`cdsm_core.io.bag_reader.read_bag`.

Definitions (all over the run window: from the first to the last ``/joint_reference``
stamp; ``t`` is measured from the first reference stamp, the trajectory's t = 0):

- q~ = q_d - q at every ``/joint_states`` stamp, q_d linearly interpolated from
  ``/joint_reference``; RMS ||q~|| = sqrt(mean ||q~||^2), max ||q~||; over the whole run,
  for t >= 1 s and for t >= the arc-to-line switch (5 s by default).
- End-effector path error: ||p - p_ref|| with p the plug pose of the measured joints
  (``/joint_states``, nominal kinematics: :func:`plug_pose`; without a robot, the recorded
  ``/end_effector``) and the reference position interpolated at its stamps: RMS, max, and
  the error at the plugging position P2 = its mean over the final hold (the trailing
  samples where the reference stays within 1 um of its last position).
- Tension tracking: ``/cable_tensions`` effort minus ``/tension_setpoint`` positions at
  equal stamps, RMS over samples and cables; min/max measured tension; mean total tension
  (sum over cables, the paper's energy argument).
- Infeasible cycles: samples of ``/high_level_controller/state`` with 'status' != 0.
- Hardware samples: the distinct ``/joint_states`` and ``/hardware_node/state`` stamps in
  the window (the hardware publishes both once per tick, stamped with the tick's sample).
- Commands at the drive (``/hardware_node/command_receipts``, one message per tick, one
  entry per command that reached the drive since the previous tick: latency in position,
  tick stamp - sample stamp in velocity): a sample is *commanded* when a receipt names its
  stamp, *in time* when its first command arrived before the next tick (velocity = one
  period).  Latency p50 / p99 / max: of each commanded sample's first command.  Without
  receipts (older bags) the latency falls back to the recorder's receive times (the
  recorder's ``/motor_command`` minus its ``/joint_states``), labelled as such, and whether
  the drive got a command is reported as not checked.  Headless bags whose receive time
  equals the stamp have no recorder latency.
- Trip: the first ``/hardware_node/state`` tick in the window with state safe (2) or estop
  (3) after one running (1); its reason from the first hardware ``/diagnostics`` status at
  or after it that reports safe / estop (else the first one at or after it; 50 ms of
  clock offset between the two stamps allowed).  Stale-command holds: spans of ticks with
  'stale' = 1.  no_reference / setpoint_stale / setpoint_late: the last value in
  ``/diagnostics`` within the window.
- Health: one line per event (trip, stale holds, infeasible cycles, uncommanded or late
  samples, diagnostics counters), printed under the table; :func:`run_problems` says which
  make a run bad (what ``cdsm run`` exits non-zero on).

CLI: ``cdsm analyze BAG... [--out DIR] [--robot PATH]`` -> :func:`analyze_main`.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from cdsm_core.config import config_file
from cdsm_core.io.bag_format import BagError
from cdsm_core.io.bag_reader import TopicData, bag_info, read_bag
from cdsm_core.io.topics import (CABLE_TENSIONS, COMMAND_RECEIPTS, DIAGNOSTICS, END_EFFECTOR, END_EFFECTOR_REFERENCE,
                                 HARDWARE_STATE, HIGH_STATE, JOINT_REFERENCE, JOINT_STATES, LOW_STATE,
                                 MOTOR_COMMAND, TENSION_SETPOINT)
from cdsm_core.runtime.drive_supervisor import ESTOP, RUNNING, SAFE, STATE_CODES

__all__ = ['RunMetrics', 'Run', 'load_run', 'compute_metrics', 'analyze_bag', 'format_table',
           'print_table', 'plot_runs', 'analyze_main', 'analyze_bags', 'joint_error', 'path_error',
           'tension_error', 'latency', 'recorder_latency', 'command_receipts', 'hardware_health',
           'health_spans', 'health_events', 'run_problems', 'topic_rates', 'planar_pose', 'plug_pose',
           'HOLD_TOLERANCE', 'MIN_COMMANDED']

#: reference positions within this distance [m] of the final one count as the final hold
HOLD_TOLERANCE = 1e-6
DEFAULT_SWITCH_TIME = 5.0
#: hardware period [s] when a bag has too few ticks to measure it
DEFAULT_PERIOD = 0.004
#: a receipt's sample stamp matches a hardware sample within this [ns] (stamps are ticks)
STAMP_TOLERANCE_NS = 500_000
#: a hardware status this much [ns] before the trip tick may still be the one reporting it
TRIP_STATUS_MARGIN_NS = 50_000_000
#: below this fraction of commanded samples a run is unhealthy
MIN_COMMANDED = 0.995
#: below this fraction commanded before the hardware's next tick the table says so (the
#: cascade tolerates a late command: the drives keep the last one for up to 20 ms)
MIN_IN_TIME = 0.98
_STATE_NAMES = {code: name for name, code in STATE_CODES.items()}
_TRIPPED = (STATE_CODES[SAFE], STATE_CODES[ESTOP])
DEFAULT_ROBOT = config_file('robot.yaml')      # the nominal model, where no bag names one

NAN = float('nan')


# ----------------------------------------------------------------------------- data

@dataclass
class Run:
    """One bag's topics with a label (the law) and the run window [t0, t1] (stamps, s)."""
    label: str
    path: str
    topics: dict[str, TopicData]
    t0: float = NAN
    t1: float = NAN
    t0_ns: int | None = None      # exact window bounds: float s lose ns at wall-clock stamps
    t1_ns: int | None = None

    def get(self, topic: str) -> TopicData | None:
        data = self.topics.get(topic)
        return data if data is not None and len(data) else None


def _find(topics: Mapping[str, TopicData], name: str) -> TopicData | None:
    """A topic by its root name, or by suffix when the run was namespaced (/robot1/joint_states)."""
    if name in topics:
        return topics[name]
    matches = [v for k, v in topics.items() if k.endswith(name)]
    return matches[0] if len(matches) == 1 else None


def _canonical(topics: Mapping[str, TopicData]) -> dict[str, TopicData]:
    names = [JOINT_STATES, JOINT_REFERENCE, CABLE_TENSIONS, TENSION_SETPOINT, MOTOR_COMMAND,
             END_EFFECTOR, END_EFFECTOR_REFERENCE, HIGH_STATE, LOW_STATE, HARDWARE_STATE,
             COMMAND_RECEIPTS, DIAGNOSTICS]
    out = dict(topics)
    for name in names:
        found = _find(topics, name)
        if found is not None:
            out[name] = found
    return out


def load_run(path: str | Path, label: str | None = None) -> Run:
    """Read a bag; the label is ``custom_data['cdsm.law']`` if set, else the directory name."""
    path = Path(path)
    topics = _canonical(read_bag(path))
    if label is None:
        custom = bag_info(path)['custom_data']
        label = custom.get('cdsm.law') or path.resolve().name
    run = Run(label=label, path=str(path), topics=topics)
    ref = run.get(JOINT_REFERENCE)
    if ref is not None:
        run.t0, run.t1 = float(ref.stamp.min()), float(ref.stamp.max())
        run.t0_ns, run.t1_ns = int(ref.stamp_ns.min()), int(ref.stamp_ns.max())
    return run


def _window(run: Run, stamps: np.ndarray) -> np.ndarray:
    if math.isnan(run.t0):
        return np.ones(stamps.shape, dtype=bool)
    return (stamps >= run.t0 - 1e-12) & (stamps <= run.t1 + 1e-12)


def _interp(t_query: np.ndarray, t_ref: np.ndarray, values: np.ndarray) -> np.ndarray:
    order = np.argsort(t_ref, kind='stable')
    t_ref, values = t_ref[order], values[order]
    return np.column_stack([np.interp(t_query, t_ref, values[:, j]) for j in range(values.shape[1])])


def _align_columns(src: TopicData, names: Sequence[str], matrix: np.ndarray) -> np.ndarray:
    """Reorder ``matrix`` (columns named src.names) to ``names``."""
    if list(src.names) == list(names):
        return matrix
    missing = [n for n in names if n not in src.names]
    if missing:
        raise BagError(f'{src.topic} lacks {missing}')
    return matrix[:, [src.names.index(n) for n in names]]


# ----------------------------------------------------------------------------- metrics

def joint_error(run: Run) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """(t, q, q_d, q~) over the run window at the joint_states stamps; t from the trajectory start."""
    js, ref = run.get(JOINT_STATES), run.get(JOINT_REFERENCE)
    if js is None or ref is None or js.position is None or ref.position is None:
        return None
    stamps = js.stamp
    keep = _window(run, stamps)
    q = (_align_columns(js, ref.names, js.position) if js.names and ref.names else js.position)[keep]
    q_d = _interp(stamps[keep], ref.stamp, ref.position)
    return stamps[keep] - run.t0, q, q_d, q_d - q


def planar_pose(position: np.ndarray, orientation: np.ndarray, approach_axis=(0.0, 0.0, -1.0),
                plane_axes: tuple[int, int] = (0, 2)) -> np.ndarray:
    """(N, 3) of (x, z, phi): the tool point in the plane of motion and the plug angle
    phi = atan2(a_z, a_x) of the approach axis a rotated by the quaternion (x, y, z, w)."""
    x, y, z, w = (orientation[:, i] for i in range(4))
    rot = np.empty((orientation.shape[0], 3, 3))
    rot[:, 0, 0] = 1 - 2 * (y * y + z * z)
    rot[:, 0, 1] = 2 * (x * y - z * w)
    rot[:, 0, 2] = 2 * (x * z + y * w)
    rot[:, 1, 0] = 2 * (x * y + z * w)
    rot[:, 1, 1] = 1 - 2 * (x * x + z * z)
    rot[:, 1, 2] = 2 * (y * z - x * w)
    rot[:, 2, 0] = 2 * (x * z - y * w)
    rot[:, 2, 1] = 2 * (y * z + x * w)
    rot[:, 2, 2] = 1 - 2 * (x * x + y * y)
    axis = rot @ np.asarray(approach_axis, dtype=float)
    b, c = plane_axes
    return np.column_stack([position[:, b], position[:, c], np.arctan2(axis[:, c], axis[:, b])])


def plug_pose(run: Run, robot) -> TopicData | None:
    """The plug pose at every ``/joint_states`` stamp, through the nominal kinematics.

    Robot.end_effector_poses of the measured joints (matched by name), as the hardware
    computed ``/end_effector`` before the robot-state node did: the metric never depends on
    whether a viewer-side node kept up.  A TopicData like a PoseStamped topic (``position``
    (N, 3), ``orientation`` (N, 4) x, y, z, w); rows with a non-finite joint are left out.
    None when the bag has no joint positions."""
    js = run.get(JOINT_STATES)
    if js is None or js.position is None:
        return None
    q = _align_columns(js, list(robot.joint_names), js.position) if js.names else js.position
    finite = np.all(np.isfinite(q), axis=1)
    poses = robot.end_effector_poses(q[finite]) if finite.any() else np.zeros((0, 7))
    return TopicData(topic=f'{JOINT_STATES} (plug pose)', msgtype='geometry_msgs/msg/PoseStamped',
                     log_time=js.log_time[finite], stamp_ns=js.stamp_ns[finite],
                     position=poses[:, :3], orientation=poses[:, 3:])


def path_error(run: Run, robot=None) -> dict | None:
    """End-effector position error vs the reference interpolated at the actual stamps.

    The actual pose: :func:`plug_pose` of ``/joint_states`` when ``robot`` (the nominal
    model) is given, else the recorded ``/end_effector``.
    Returns t, error (N,), actual and reference positions (N, 3), and the final hold start."""
    ee = plug_pose(run, robot) if robot is not None else run.get(END_EFFECTOR)
    ref = run.get(END_EFFECTOR_REFERENCE)
    if ee is None or not len(ee) or ref is None:
        return None
    order = np.argsort(ref.stamp, kind='stable')
    t_ref, p_ref = ref.stamp[order], ref.position[order]
    stamps = ee.stamp
    keep = (stamps >= t_ref[0] - 1e-12) & (stamps <= t_ref[-1] + 1e-12) & _window(run, stamps)
    p = ee.position[keep]
    p_ref_i = _interp(stamps[keep], t_ref, p_ref)
    err = np.linalg.norm(p - p_ref_i, axis=1)
    moving = np.nonzero(np.linalg.norm(p_ref - p_ref[-1], axis=1) > HOLD_TOLERANCE)[0]
    hold_start = t_ref[moving[-1] + 1] if moving.size else t_ref[0]
    t0 = run.t0 if not math.isnan(run.t0) else t_ref[0]
    return {'t': stamps[keep] - t0, 'error': err, 'position': p, 'reference': p_ref_i,
            'hold_start': hold_start - t0, 'hold_duration': float(t_ref[-1] - hold_start),
            'orientation': ee.orientation[keep],
            'reference_orientation': _interp(stamps[keep], t_ref, ref.orientation[order])}


def tension_error(run: Run) -> dict | None:
    """Measured vs planned tensions at equal stamps (within the run window)."""
    meas, sp = run.get(CABLE_TENSIONS), run.get(TENSION_SETPOINT)
    if meas is None or meas.effort is None:
        return None
    keep = _window(run, meas.stamp)
    out = {'t': meas.stamp[keep] - (run.t0 if not math.isnan(run.t0) else 0.0),
           'measured': meas.effort[keep], 'names': list(meas.names)}
    if sp is not None and sp.position is not None:
        _, i_meas, i_sp = np.intersect1d(meas.stamp_ns[keep], sp.stamp_ns, return_indices=True)
        planned = _align_columns(sp, meas.names, sp.position)
        out['matched_t'] = out['t'][i_meas]
        out['planned'] = planned[i_sp]
        out['error'] = out['measured'][i_meas] - planned[i_sp]
        order_sp = np.argsort(sp.stamp_ns)
        out['planned_t'] = sp.stamp[order_sp] - (run.t0 if not math.isnan(run.t0) else 0.0)
        out['planned_all'] = planned[order_sp]
    return out


def recorder_latency(run: Run) -> dict | None:
    """Hardware sample -> motor command latency [s] as the *recorder* saw it (receive time of
    the ``/motor_command`` carrying a sample's stamp minus that of its ``/joint_states``);
    None for headless bags (receive time == stamp on every sample) or without motor_command.
    Only a fallback for bags without command receipts: it includes both topics' transport
    to the recorder, not what the drive got."""
    js, cmd = run.get(JOINT_STATES), run.get(MOTOR_COMMAND)
    if js is None or cmd is None:
        return None
    if np.array_equal(js.log_time, js.stamp_ns) and np.array_equal(cmd.log_time, cmd.stamp_ns):
        return None
    keep = _window(run, js.stamp)
    js_stamp, js_log = js.stamp_ns[keep], js.log_time[keep]
    # first command per stamp
    uniq, first = np.unique(cmd.stamp_ns, return_index=True)
    cmd_log = cmd.log_time[first]
    pos = np.searchsorted(uniq, js_stamp)
    pos_c = np.minimum(pos, max(len(uniq) - 1, 0))
    hit = (pos < len(uniq)) & (uniq[pos_c] == js_stamp) if len(uniq) else np.zeros(len(js_stamp), bool)
    lat = (cmd_log[pos_c[hit]] - js_log[hit]).astype(np.float64) * 1e-9
    return {'latency': lat, 'fraction': float(hit.mean()) if hit.size else NAN,
            'p50': float(np.percentile(lat, 50)) if lat.size else NAN,
            'p99': float(np.percentile(lat, 99)) if lat.size else NAN,
            'max': float(lat.max()) if lat.size else NAN, 'samples': int(hit.size),
            'source': 'recorder'}


def _in_window_ns(run: Run, ns: np.ndarray) -> np.ndarray:
    if run.t0_ns is None:
        return np.ones(ns.shape, dtype=bool)
    return (ns >= run.t0_ns) & (ns <= run.t1_ns)


def _t(run: Run, ns) -> np.ndarray | float:
    """Stamps [ns] -> t [s] from the trajectory start (differences first: exact at wall-clock stamps)."""
    base = run.t0_ns if run.t0_ns is not None else 0
    return (np.asarray(ns, dtype=np.int64) - base).astype(np.float64) * 1e-9


def _median_step_ns(stamps: np.ndarray) -> int | None:
    steps = np.diff(np.unique(stamps))
    return int(np.median(steps)) if steps.size else None


def hardware_period_ns(run: Run) -> int:
    """The hardware tick [ns]: the median stamp step of its state, receipts or joint_states."""
    for topic in (HARDWARE_STATE, COMMAND_RECEIPTS, JOINT_STATES):
        data = run.get(topic)
        step = _median_step_ns(data.stamp_ns) if data is not None else None
        if step:
            return step
    return int(round(DEFAULT_PERIOD * 1e9))


def sample_stamps(run: Run) -> np.ndarray:
    """Sorted distinct hardware sample stamps [ns] in the run window: the union of the
    /joint_states and /hardware_node/state stamps, so a message the recorder lost on one
    topic does not hide the sample."""
    parts = [d.stamp_ns for d in (run.get(JOINT_STATES), run.get(HARDWARE_STATE)) if d is not None]
    if not parts:
        return np.zeros(0, np.int64)
    stamps = np.unique(np.concatenate(parts))
    return stamps[_in_window_ns(run, stamps)]


def command_receipts(run: Run) -> dict | None:
    """What reached the drive, per hardware sample of the window, from the receipts.

    None without a ``/hardware_node/command_receipts`` topic.  Else 'stamps' (the samples
    [ns]), 'commanded' and 'in_time' (bool per sample), 'latency' [s] (first arrival, per
    commanded sample), the fractions, 'p50' / 'p99' / 'max', 'period' [s] and
    'source' = 'drive'."""
    rc = run.topics.get(COMMAND_RECEIPTS)
    if rc is None:
        return None
    stamps = sample_stamps(run)
    period = hardware_period_ns(run)
    commanded = np.zeros(stamps.size, dtype=bool)
    in_time = np.zeros(stamps.size, dtype=bool)
    first = np.full(stamps.size, np.inf)
    if len(rc) and rc.position is not None and rc.velocity is not None and stamps.size:
        # one column per entry name (command_1..k); NaN where a tick had fewer entries
        lat, age = rc.position, rc.velocity
        ok = np.isfinite(lat) & np.isfinite(age)
        ticks = np.broadcast_to(rc.stamp_ns[:, None], lat.shape)[ok]
        age_ns = np.rint(age[ok] * 1e9).astype(np.int64)
        sample = ticks - age_ns
        pos = np.searchsorted(stamps, sample)
        lo, hi = np.clip(pos - 1, 0, stamps.size - 1), np.clip(pos, 0, stamps.size - 1)
        near = np.where(np.abs(stamps[lo] - sample) <= np.abs(stamps[hi] - sample), lo, hi)
        hit = np.abs(stamps[near] - sample) <= STAMP_TOLERANCE_NS
        idx, lat_hit, age_hit = near[hit], lat[ok][hit], age_ns[hit]
        commanded[idx] = True
        np.minimum.at(first, idx, lat_hit)
        # in time: reported at the tick right after the sample, i.e. arrived before it
        on_time = age_hit <= period + STAMP_TOLERANCE_NS
        in_time[idx[on_time]] = True
    first_lat = first[commanded]
    n = stamps.size
    return {'stamps': stamps, 'commanded': commanded, 'in_time': in_time, 'latency': first_lat,
            'fraction': float(commanded.mean()) if n else NAN,
            'in_time_fraction': float(in_time.mean()) if n else NAN,
            'p50': float(np.percentile(first_lat, 50)) if first_lat.size else NAN,
            'p99': float(np.percentile(first_lat, 99)) if first_lat.size else NAN,
            'max': float(first_lat.max()) if first_lat.size else NAN,
            'samples': int(n), 'period': period * 1e-9, 'source': 'drive'}


def latency(run: Run) -> dict | None:
    """Sample -> command latency: at the drive from the receipts when the bag has them, else
    at the recorder (:func:`recorder_latency`); 'source' says which."""
    receipts = command_receipts(run)
    return receipts if receipts is not None else recorder_latency(run)


def _spans(run: Run, stamps_ns: np.ndarray, flag: np.ndarray, step_ns: int) -> list[tuple[float, float]]:
    """[t_start, t_end) spans [s from t0] of flagged ticks, each tick covering one step;
    ticks at most 1.5 steps apart join one span."""
    ns = stamps_ns[flag]
    if not ns.size:
        return []
    breaks = np.nonzero(np.diff(ns) > 1.5 * step_ns)[0]
    starts = np.concatenate([[0], breaks + 1])
    ends = np.concatenate([breaks, [ns.size - 1]])
    return [(float(_t(run, ns[a])), float(_t(run, ns[b] + step_ns))) for a, b in zip(starts, ends)]


def _sorted(data: TopicData) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    order = np.argsort(data.stamp_ns, kind='stable')
    return data.stamp_ns[order], {k: v[order] for k, v in data.named().items()}


def _diag_stamp(msg, log_time: int) -> int:
    stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
    return stamp if stamp > 0 else int(log_time)      # an unstamped array: when it was received


def _diag_statuses(run: Run):
    """(stamp ns, status, {key: value}) of every /diagnostics status, in stamp order."""
    diag = run.get(DIAGNOSTICS)
    if diag is None or not diag.messages:
        return []
    out = []
    for msg, log in zip(diag.messages, diag.log_time.tolist()):
        stamp = _diag_stamp(msg, log)
        for status in msg.status:
            out.append((stamp, status, {kv.key: kv.value for kv in status.values}))
    out.sort(key=lambda item: item[0])
    return out


def _is_hardware(status) -> bool:
    return status.name.split(':')[0].rstrip('/').endswith('hardware_node')


def _status_state(status, values: dict) -> str:
    state = values.get('state')
    return state if state else status.message.split(':', 1)[0].strip()


def _status_reason(status, values: dict) -> str:
    reason = values.get('reason')
    if reason:
        return reason
    head, sep, tail = status.message.partition(':')
    return tail.strip() if sep else status.message


def _count(value) -> int | None:
    try:
        return int(float(value))
    except (TypeError, ValueError):
        return None


def hardware_health(run: Run) -> dict:
    """Trip, stale holds and the controllers' diagnostics counters of one run.

    Keys: 'state_recorded' (bool), 'trip_ns' (None if no trip), 'trip_state', 'trip_reason',
    'tripped' / 'stale' / 'infeasible' spans (lists of [t_start, t_end) in s from t0), and
    'no_reference', 'setpoint_stale', 'setpoint_late', 'trajectory_publisher' (last value in
    the window, None when no status carried it)."""
    out: dict = {'state_recorded': False, 'trip_ns': None, 'trip_state': '', 'trip_reason': '',
                 'tripped': [], 'stale': [], 'infeasible': [], 'no_reference': None,
                 'setpoint_stale': None, 'setpoint_late': None, 'trajectory_publisher': None}
    statuses = _diag_statuses(run)
    hw = run.get(HARDWARE_STATE)
    if hw is not None and hw.position is not None and 'state' in hw.names:
        out['state_recorded'] = True
        stamps, named = _sorted(hw)
        step = hardware_period_ns(run)
        win = _in_window_ns(run, stamps)
        state = np.nan_to_num(named['state'], nan=-1.0).astype(int)
        tripped = np.isin(state, _TRIPPED)
        was_running = np.maximum.accumulate(state == STATE_CODES[RUNNING])
        # a trip counts from the start to the end of the bag, not just to the last reference:
        # a dead high level ends the reference stream before the watchdog trips
        after_start = stamps >= run.t0_ns if run.t0_ns is not None else np.ones(stamps.shape, bool)
        candidates = np.nonzero(after_start & tripped & was_running)[0]
        if candidates.size:
            i = int(candidates[0])
            out['trip_ns'] = int(stamps[i])
            out['trip_state'] = _STATE_NAMES[int(state[i])]
            # /diagnostics is stamped by the node's ROS clock, the tick by the drive's time
            # base: allow the status sent at the trip to read a little early
            after = [(st, vals) for stamp, st, vals in statuses
                     if _is_hardware(st) and stamp >= stamps[i] - TRIP_STATUS_MARGIN_NS]
            # the status that reports the trip; a periodic one just before it may still say running
            reporting = [(st, vals) for st, vals in after if _status_state(st, vals) in (SAFE, ESTOP)]
            chosen = (reporting or after or [None])[0]
            if chosen is not None:
                out['trip_reason'] = _status_reason(*chosen)
        out['tripped'] = _spans(run, stamps, after_start & tripped, step)
        if 'stale' in named:
            out['stale'] = _spans(run, stamps, win & (np.nan_to_num(named['stale']) != 0), step)
    high = run.get(HIGH_STATE)
    if high is not None and high.position is not None and 'status' in high.names:
        stamps, named = _sorted(high)
        status = named['status']
        flag = _in_window_ns(run, stamps) & np.isfinite(status) & (status != 0)
        out['infeasible'] = _spans(run, stamps, flag, _median_step_ns(stamps) or hardware_period_ns(run))
    for stamp, _status, values in statuses:
        if run.t0_ns is not None and not run.t0_ns <= stamp <= run.t1_ns:
            continue
        for key in ('no_reference', 'setpoint_stale', 'setpoint_late'):
            if key in values and _count(values[key]) is not None:
                out[key] = _count(values[key])
        if 'trajectory_publisher' in values:
            out['trajectory_publisher'] = values['trajectory_publisher']
    return out


def health_spans(run: Run) -> dict[str, list[tuple[float, float]]]:
    """The spans the figures shade: 'tripped' (hardware safe / estop), 'stale' (stale-command
    holds), 'infeasible' (infeasible tension-distribution cycles); t [s] from the start."""
    h = hardware_health(run)
    return {k: h[k] for k in ('tripped', 'stale', 'infeasible')}


def topic_rates(run: Run) -> dict[str, float]:
    """Messages per second of stamped duration, (N - 1) / (last - first stamp), per topic."""
    rates = {}
    for topic, data in run.topics.items():
        if len(data) < 2 or data.stamp_ns[0] < 0 or topic in rates:
            continue
        span = (data.stamp_ns.max() - data.stamp_ns.min()) * 1e-9
        if span > 0:
            rates[topic] = (len(data) - 1) / span
    return rates


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else NAN


def _max(x: np.ndarray) -> float:
    return float(np.max(x)) if x.size else NAN


@dataclass
class RunMetrics:
    """The comparison metrics of one run (NaN / None where the bag lacks the topics)."""
    label: str
    path: str
    duration: float = NAN                 # run window [s]
    samples: int = 0                      # hardware samples (distinct stamps) in the window
    q_rms: float = NAN                    # RMS ||q~|| [rad], whole run
    q_max: float = NAN
    q_rms_after_1s: float = NAN
    q_max_after_1s: float = NAN
    q_rms_after_switch: float = NAN       # t >= switch_time (plugging phase)
    q_max_after_switch: float = NAN
    switch_time: float = DEFAULT_SWITCH_TIME
    ee_rms: float = NAN                   # end-effector position error [m]
    ee_max: float = NAN
    ee_final: float = NAN                 # mean error over the final hold at P2 [m]
    ee_hold_duration: float = NAN
    tension_rms: float = NAN              # RMS tracking error [N]
    tension_min: float = NAN              # measured [N]
    tension_max: float = NAN
    tension_total_mean: float = NAN       # mean of the sum over cables [N]
    infeasible: int | None = None         # high-level status != 0 samples
    pi_error_final: float = NAN           # ||pi_hat - pi|| at the end
    zeta_hat_final: float = NAN
    # what reached the drive (command receipts); NaN when the bag has none
    receipts_recorded: bool = False
    commanded: float = NAN                # fraction of samples with a command at the drive
    in_time: float = NAN                  # fraction of samples commanded before the next tick
    latency_p50: float = NAN              # [s], sample stamp -> command (first per sample)
    latency_p99: float = NAN
    latency_max: float = NAN
    latency_source: str = ''              # 'drive' (receipts), 'recorder' (fallback) or ''
    command_fraction: float = NAN         # at the recorder; only for bags without receipts
    # the hardware's supervisor (/hardware_node/state) and the nodes' /diagnostics
    hardware_state_recorded: bool = False
    trip_time: float = NAN                # t [s] of the first safe/estop tick after running
    trip_state: str = ''                  # 'safe' / 'estop', '' if no trip
    trip_reason: str = ''
    stale_holds: int | None = None        # spans of stale-command hold ticks
    stale_time: float = NAN               # their total duration [s]
    no_reference: int | None = None       # last /diagnostics value in the window
    setpoint_stale: int | None = None
    setpoint_late: int | None = None
    trajectory_publisher: str | None = None
    health: list = field(default_factory=list)   # one-line events, see health_events
    rates: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return asdict(self)


def _true_parameters(robot) -> np.ndarray | None:
    return None if robot is None else np.asarray(robot.parameters(), dtype=float)


def compute_metrics(run: Run, switch_time: float = DEFAULT_SWITCH_TIME, robot=None) -> RunMetrics:
    """All :class:`RunMetrics` of one run; ``robot`` (cdsm_core Robot) gives pi for ||pi~||."""
    m = RunMetrics(label=run.label, path=run.path, switch_time=switch_time)
    if not math.isnan(run.t0):
        m.duration = run.t1 - run.t0
    je = joint_error(run)
    if je is not None:
        t, _, _, qt = je
        norm = np.linalg.norm(qt, axis=1)
        m.q_rms, m.q_max = _rms(norm), _max(norm)
        m.q_rms_after_1s, m.q_max_after_1s = _rms(norm[t >= 1.0]), _max(norm[t >= 1.0])
        after = t >= switch_time
        m.q_rms_after_switch, m.q_max_after_switch = _rms(norm[after]), _max(norm[after])
    pe = path_error(run, robot)
    if pe is not None:
        m.ee_rms, m.ee_max = _rms(pe['error']), _max(pe['error'])
        hold = pe['t'] >= pe['hold_start'] - 1e-12
        m.ee_hold_duration = pe['hold_duration']
        m.ee_final = float(pe['error'][hold].mean()) if hold.any() and pe['hold_duration'] > 0 else NAN
    te = tension_error(run)
    if te is not None:
        meas = te['measured']
        finite = meas[np.isfinite(meas)]
        if finite.size:
            m.tension_min, m.tension_max = float(finite.min()), float(finite.max())
            m.tension_total_mean = float(np.nanmean(np.sum(meas, axis=1)))
        if 'error' in te:
            m.tension_rms = _rms(te['error'])
    state = run.get(HIGH_STATE)
    if state is not None and state.position is not None:
        keep = _window(run, state.stamp)
        named = state.named()
        if 'status' in named:
            status = named['status'][keep]
            m.infeasible = int(np.count_nonzero(np.isfinite(status) & (status != 0)))
        pi = _true_parameters(robot)
        if 'pi_hat' in named and pi is not None and named['pi_hat'].shape[-1] == pi.size:
            m.pi_error_final = float(np.linalg.norm(named['pi_hat'][keep][-1] - pi))
        if 'zeta_hat' in named:
            m.zeta_hat_final = float(named['zeta_hat'][keep][-1])
    m.samples = int(sample_stamps(run).size)
    lat = latency(run)
    if lat is not None:
        m.latency_p50, m.latency_p99, m.latency_max = lat['p50'], lat['p99'], lat['max']
        m.latency_source = lat['source'] if lat['latency'].size else ''
        if lat['source'] == 'drive':
            m.receipts_recorded = True
            m.commanded, m.in_time = lat['fraction'], lat['in_time_fraction']
        else:
            m.command_fraction = lat['fraction']
    h = hardware_health(run)
    m.hardware_state_recorded = h['state_recorded']
    if h['trip_ns'] is not None:
        m.trip_time = float(_t(run, h['trip_ns']))
        m.trip_state, m.trip_reason = h['trip_state'], h['trip_reason']
    if h['state_recorded'] and 'stale' in run.get(HARDWARE_STATE).names:
        m.stale_holds = len(h['stale'])
        m.stale_time = float(sum(b - a for a, b in h['stale']))
    for key in ('no_reference', 'setpoint_stale', 'setpoint_late', 'trajectory_publisher'):
        setattr(m, key, h[key])
    m.health = health_events(m)
    m.rates = topic_rates(run)
    return m


def _times(n: int) -> str:
    return 'once' if n == 1 else f'{n} times'


def _pct(fraction: float) -> str:
    return f'{100 * fraction:.2f} %'


def health_events(m: RunMetrics, *, min_commanded: float = MIN_COMMANDED) -> list[str]:
    """One line per thing that went wrong in the run, or could not be checked (a bag
    without the hardware's topics is not reported healthy).  Empty: nothing to report."""
    events = []
    if m.trip_state:
        events.append(f'hardware {m.trip_state} from t = {m.trip_time:.2f} s: '
                      f'{m.trip_reason or "reason not in /diagnostics"}')
    if not m.hardware_state_recorded:
        events.append(f'trips and stale holds not checked (no {HARDWARE_STATE} in the bag)')
    if m.stale_holds:
        events.append(f'drives held stale commands {_times(m.stale_holds)} ({m.stale_time:.2f} s in all)')
    if m.infeasible:
        events.append(f'{m.infeasible} infeasible tension-distribution cycles')
    if not m.receipts_recorded:
        seen = (f'; the recorder saw a command for {_pct(m.command_fraction)} of samples'
                if not math.isnan(m.command_fraction) else '')
        events.append(f'commands at the drive not checked (no {COMMAND_RECEIPTS} in the bag){seen}')
    elif m.samples == 0:
        events.append('no hardware samples in the run window')
    else:
        if m.commanded < min_commanded:
            events.append(f'{_pct(m.commanded)} of samples commanded (threshold {100 * min_commanded:g} %)')
        if m.in_time < MIN_IN_TIME:
            events.append(f'{_pct(m.in_time)} of samples commanded in time, before the next tick '
                          f'(threshold {100 * MIN_IN_TIME:g} %)')
    for key, what in (('no_reference', 'high level had no reference'),
                      ('setpoint_stale', 'low level found its set-point stale'),
                      ('setpoint_late', 'low level got its set-point late')):
        count = getattr(m, key)
        if count:
            events.append(f'{what} {_times(count)} ({key})')
    if m.trajectory_publisher and 'lost' in m.trajectory_publisher.lower():
        events.append(f'high level: trajectory publisher {m.trajectory_publisher}')
    return events


def run_problems(metrics: RunMetrics | Sequence[RunMetrics], *, min_commanded: float = MIN_COMMANDED,
                 reference_rms: float | Mapping[str, float] | None = None, rms_tolerance: float = 0.10,
                 require_hardware_topics: bool = False) -> list[str]:
    """One line per reason a run is bad; empty when it is good.  Given several runs, each
    line starts with its run's label (one run: no prefix, the caller names the run).

    Bad: the hardware tripped (safe / estop) in the run window; fewer than ``min_commanded``
    of the samples got a command at the drive; no hardware sample in the window; RMS ||q~||
    (whole run) more than ``rms_tolerance`` (relative) away from ``reference_rms`` (the
    headless run's; a float, or label -> float for several runs; None: not compared).  With
    ``require_hardware_topics`` a bag lacking /hardware_node/state or the command receipts
    is bad too (a ROS run must record them); otherwise such a bag is judged on what it has."""
    single = isinstance(metrics, RunMetrics)
    problems = []
    for m in [metrics] if single else metrics:
        found: list[str] = []
        bad = found.append
        if m.trip_state:
            bad(f'hardware {m.trip_state} from t = {m.trip_time:.2f} s: '
                f'{m.trip_reason or "reason not in /diagnostics"}')
        if require_hardware_topics and not m.hardware_state_recorded:
            bad(f'no {HARDWARE_STATE} in the bag: trips not checked')
        if require_hardware_topics and not m.receipts_recorded:
            bad(f'no {COMMAND_RECEIPTS} in the bag: commands at the drive not checked')
        if m.samples == 0:
            bad('no hardware samples in the run window')
        elif m.receipts_recorded and m.commanded < min_commanded:
            bad(f'{_pct(m.commanded)} of samples commanded (threshold {100 * min_commanded:g} %)')
        ref = reference_rms.get(m.label) if isinstance(reference_rms, Mapping) else reference_rms
        if ref is not None:
            if math.isnan(m.q_rms):
                bad('no RMS ||q~|| to compare with the headless run (no joint states or reference)')
            elif abs(m.q_rms - ref) > rms_tolerance * abs(ref):
                bad(f'RMS ||q~|| {m.q_rms:.3e} rad is {100 * (m.q_rms - ref) / ref:+.1f} % off the '
                    f'headless run\'s {ref:.3e} rad (tolerance {100 * rms_tolerance:g} %)')
        problems.extend(found if single else [f'{m.label}: {line}' for line in found])
    return problems


def analyze_bag(path: str | Path, switch_time: float = DEFAULT_SWITCH_TIME, robot=None,
                label: str | None = None) -> RunMetrics:
    """Read a bag and compute its metrics."""
    return compute_metrics(load_run(path, label), switch_time, robot)


# ----------------------------------------------------------------------------- table

_ROWS = [
    ('RMS ||q~|| whole run [rad]', 'q_rms', 1.0, '{:.3e}'),
    ('max ||q~|| whole run [rad]', 'q_max', 1.0, '{:.3e}'),
    ('RMS ||q~|| t >= 1 s [rad]', 'q_rms_after_1s', 1.0, '{:.3e}'),
    ('max ||q~|| t >= 1 s [rad]', 'q_max_after_1s', 1.0, '{:.3e}'),
    ('RMS ||q~|| after switch [rad]', 'q_rms_after_switch', 1.0, '{:.3e}'),
    ('max ||q~|| after switch [rad]', 'q_max_after_switch', 1.0, '{:.3e}'),
    ('EE path error RMS [mm]', 'ee_rms', 1e3, '{:.2f}'),
    ('EE path error max [mm]', 'ee_max', 1e3, '{:.2f}'),
    ('EE error at P2 (final hold) [mm]', 'ee_final', 1e3, '{:.2f}'),
    ('tension tracking RMS [N]', 'tension_rms', 1.0, '{:.2f}'),
    ('min tension [N]', 'tension_min', 1.0, '{:.1f}'),
    ('max tension [N]', 'tension_max', 1.0, '{:.1f}'),
    ('mean total tension [N]', 'tension_total_mean', 1.0, '{:.1f}'),
    ('infeasible cycles', 'infeasible', None, '{}'),
    ('final ||pi~||', 'pi_error_final', 1.0, '{:.3f}'),
    ('final zeta_hat', 'zeta_hat_final', 1.0, '{:.3f}'),
    ('samples commanded at the drive [%]', 'commanded', 1e2, '{:.2f}'),
    ('samples commanded in time [%]', 'in_time', 1e2, '{:.2f}'),
    ('latency sample->drive p50 [ms]', 'latency_p50', 1e3, '{:.2f}'),
    ('latency sample->drive p99 [ms]', 'latency_p99', 1e3, '{:.2f}'),
    ('latency sample->drive max [ms]', 'latency_max', 1e3, '{:.2f}'),
    # older bags without receipts: measured at the recorder, which is not the drive
    ('latency at the recorder p50 [ms]', 'latency_p50', 1e3, '{:.2f}'),
    ('latency at the recorder p99 [ms]', 'latency_p99', 1e3, '{:.2f}'),
    ('latency at the recorder max [ms]', 'latency_max', 1e3, '{:.2f}'),
    ('samples commanded at the recorder [%]', 'command_fraction', 1e2, '{:.2f}'),
    ('hardware trip at t [s]', 'trip_time', 1.0, '{:.3f}'),
    ('stale-command holds', 'stale_holds', None, '{}'),
    ('stale-command hold time [s]', 'stale_time', 1.0, '{:.3f}'),
    ('hardware samples', 'samples', None, '{}'),
    ('run duration [s]', 'duration', 1.0, '{:.3f}'),
]


def _value(m: RunMetrics, title: str, attr: str):
    """The cell value; the latency rows hold only the runs measured where the title says."""
    if attr.startswith('latency_'):
        source = 'recorder' if 'recorder' in title else 'drive'
        return getattr(m, attr) if m.latency_source == source else None
    if attr == 'commanded' and not m.receipts_recorded:
        return _NOT_RECORDED          # unknown, not 100 %
    return getattr(m, attr)


class _Text(str):
    pass


_NOT_RECORDED = _Text('no receipts')


def _cell(value, scale, fmt) -> str:
    if value is None:
        return '-'
    if isinstance(value, _Text):
        return str(value)
    if isinstance(value, float) and math.isnan(value):
        return '-'
    return fmt.format(value * scale if scale is not None else value)


def format_table(metrics: Sequence[RunMetrics]) -> str:
    """A text table, one column per run (law); rows without any value are left out.  Under
    it, each run's health events (``<label> health: ...``, or ``<label> health: ok``)."""
    header = ['metric'] + [m.label for m in metrics]
    rows = []
    for title, attr, scale, fmt in _ROWS:
        cells = [_cell(_value(m, title, attr), scale, fmt) for m in metrics]
        if all(c == '-' for c in cells):
            continue
        if attr.endswith('_after_switch'):
            title = title.replace('after switch', f't >= {metrics[0].switch_time:g} s')
        rows.append([title] + cells)
    widths = [max(len(r[i]) for r in [header] + rows) for i in range(len(header))]
    lines = ['  '.join(h.ljust(w) if i == 0 else h.rjust(w) for i, (h, w) in enumerate(zip(header, widths)))]
    lines.append('  '.join('-' * w for w in widths))
    for r in rows:
        lines.append('  '.join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths))))
    # under the table, one line per event, so a tripped run cannot pass for a normal one
    lines.append('')
    for m in metrics:
        lines.extend(f'{m.label} health: {event}' for event in (m.health or ['ok']))
    return '\n'.join(lines)


def print_table(metrics: Sequence[RunMetrics], file=None) -> None:
    """Print :func:`format_table` (to stdout by default)."""
    print(format_table(metrics), file=file or sys.stdout)


# ----------------------------------------------------------------------------- figures

def _plt():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def _safe(label: str) -> str:
    return ''.join(c if c.isalnum() or c in '-_' else '_' for c in label)


def _robot_geometry(robot):
    if robot is None:
        return (0.0, 0.0, -1.0), (0, 2)
    return tuple(robot.end_effector.approach_axis), tuple(robot.plane_axes)


#: figure shading per health span kind: (color, alpha, legend text)
_SPAN_STYLE = {
    'tripped': ('tab:red', 0.18, 'hardware safe / e-stop'),
    'stale': ('tab:orange', 0.35, 'stale-command hold'),
    'infeasible': ('0.45', 0.25, 'infeasible tension distribution'),
}


def plot_runs(runs: Sequence[Run], out_dir: str | Path, robot=None,
              switch_time: float = DEFAULT_SWITCH_TIME) -> list[Path]:
    """Write the paper's figures for one run or several overlaid; returns the PNG paths.

    - ``paths.png`` (Figs. 7, 12, 17): desired and actual end-effector paths in the plane.
    - ``joint_error.png`` (Figs. 8, 13): ||q~|| vs time (linear and log scale).
    - ``parameter_error.png`` (Figs. 9, 14a): ||pi~|| = ||pi_hat - pi|| and its identifiable part.
    - ``zeta_hat.png`` (Fig. 14b): zeta-hat of Theorem 2.
    - ``trajectories.png`` (Figs. 10, 15): desired vs actual in joint and operational space.
    - ``tensions_<law>.png`` (Figs. 11, 16, 18): planned vs actual cable tensions, per law.

    Every time axis shades where the run was unhealthy (:func:`health_spans`): hardware
    safe / e-stop red, stale-command holds orange, infeasible cycles grey, each with a
    legend entry; a clean run draws none of them.
    """
    plt = _plt()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    approach, plane = _robot_geometry(robot)
    colors = plt.rcParams['axes.prop_cycle'].by_key()['color']

    def save(fig, name):
        path = out / name
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)

    def switch_line(ax):
        ax.axvline(switch_time, color='0.6', lw=0.8, ls=':')

    # what went wrong, on every time axis: a clean run adds nothing
    spans = {id(r): health_spans(r) for r in runs}

    def shade(ax, only: Run | None = None):
        for r in runs if only is None else [only]:
            for kind, (color, alpha, text) in _SPAN_STYLE.items():
                label = f'{text} ({r.label})' if len(runs) > 1 and only is None else text
                for k, (a, b) in enumerate(spans[id(r)][kind]):
                    # an edge line keeps a single 4 ms cycle visible on a 10 s axis
                    ax.axvspan(a, b, color=color, alpha=alpha, lw=0.6, zorder=0,
                               label=label if k == 0 else None)

    # Figs. 7/12/17: paths
    paths = [(r, path_error(r, robot)) for r in runs]
    if any(pe is not None for _, pe in paths):
        fig, ax = plt.subplots(figsize=(6.4, 5.2))
        drawn_ref = False
        for i, (r, pe) in enumerate(paths):
            if pe is None:
                continue
            if not drawn_ref:
                ref = pe['reference']
                ax.plot(ref[:, plane[0]], ref[:, plane[1]], 'k--', lw=1.6, label='desired')
                for k, name in ((0, 'P0'), (-1, 'P2')):
                    ax.annotate(name, (ref[k, plane[0]], ref[k, plane[1]]), textcoords='offset points',
                                xytext=(5, 5))
                sw = np.searchsorted(pe['t'], switch_time)
                if 0 < sw < len(pe['t']):
                    ax.plot(ref[sw, plane[0]], ref[sw, plane[1]], 'ko', ms=4)
                    ax.annotate('P1', (ref[sw, plane[0]], ref[sw, plane[1]]), textcoords='offset points',
                                xytext=(5, -12))
                drawn_ref = True
            p = pe['position']
            ax.plot(p[:, plane[0]], p[:, plane[1]], color=colors[i % len(colors)], lw=1.2,
                    label=f'{r.label} (actual)')
        ax.set_xlabel('x [m]')
        ax.set_ylabel('z [m]')
        ax.set_aspect('equal', adjustable='datalim')
        ax.grid(alpha=0.3)
        ax.legend()
        ax.set_title('End-effector path: desired and actual')
        fig.tight_layout()
        save(fig, 'paths.png')

    # Figs. 8/13: ||q~||
    errors = [(r, joint_error(r)) for r in runs]
    if any(je is not None for _, je in errors):
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
        for i, (r, je) in enumerate(errors):
            if je is None:
                continue
            t, _, _, qt = je
            norm = np.linalg.norm(qt, axis=1)
            ax1.plot(t, norm, color=colors[i % len(colors)], lw=1.0, label=r.label)
            ax2.semilogy(t, np.maximum(norm, 1e-12), color=colors[i % len(colors)], lw=1.0, label=r.label)
        for ax in (ax1, ax2):
            switch_line(ax)
            shade(ax)
            ax.grid(alpha=0.3)
            ax.set_ylabel('||q~|| [rad]')
        ax1.legend()
        ax2.set_xlabel('t [s]')
        ax1.set_title('Norm of the joint-tracking error (dotted: arc-to-line switch)')
        fig.tight_layout()
        save(fig, 'joint_error.png')

    # Figs. 9/14a: ||pi~||
    pi = _true_parameters(robot)
    states = []
    for r in runs:
        st = r.get(HIGH_STATE)
        named = st.named() if st is not None and st.position is not None else {}
        states.append((r, st, named))
    if pi is not None and any('pi_hat' in nd and nd['pi_hat'].shape[-1] == pi.size for _, _, nd in states):
        ident = robot.identifiability()
        null = np.asarray(ident['null_space'])
        fig, ax = plt.subplots(figsize=(7, 4))
        for i, (r, st, nd) in enumerate(states):
            if 'pi_hat' not in nd or nd['pi_hat'].shape[-1] != pi.size:
                continue
            keep = _window(r, st.stamp)
            t = st.stamp[keep] - (r.t0 if not math.isnan(r.t0) else 0.0)
            tilde = nd['pi_hat'][keep] - pi
            c = colors[i % len(colors)]
            ax.plot(t, np.linalg.norm(tilde, axis=1), color=c, lw=1.2, label=f'{r.label}: ||pi~||')
            if null.size:
                identifiable = tilde - (tilde @ null) @ null.T
                ax.plot(t, np.linalg.norm(identifiable, axis=1), color=c, lw=1.0, ls='--',
                        label=f'{r.label}: identifiable part')
        switch_line(ax)
        shade(ax)
        ax.set_xlabel('t [s]')
        ax.set_ylabel('||pi~||')
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title(f'Parameter error pi~ = pi_hat - pi: only {ident["rank"]} of '
                     f'{ident["n_parameters"]} combinations are identifiable', fontsize=10)
        fig.tight_layout()
        save(fig, 'parameter_error.png')

    # Fig. 14b: zeta_hat
    if any('zeta_hat' in nd for _, _, nd in states):
        fig, ax = plt.subplots(figsize=(7, 3.5))
        for i, (r, st, nd) in enumerate(states):
            if 'zeta_hat' not in nd:
                continue
            keep = _window(r, st.stamp)
            t = st.stamp[keep] - (r.t0 if not math.isnan(r.t0) else 0.0)
            ax.plot(t, nd['zeta_hat'][keep], color=colors[i % len(colors)], lw=1.2, label=r.label)
        switch_line(ax)
        shade(ax)
        ax.set_xlabel('t [s]')
        ax.set_ylabel('zeta_hat')
        ax.grid(alpha=0.3)
        ax.legend()
        ax.set_title('Adaptive bound zeta_hat (Theorem 2)')
        fig.tight_layout()
        save(fig, 'zeta_hat.png')

    # Figs. 10/15: joint and operational trajectories
    if any(je is not None for _, je in errors):
        n = max(je[1].shape[1] for _, je in errors if je is not None)
        fig, axes = plt.subplots(max(n, 3), 2, figsize=(10, 2.2 * max(n, 3)), sharex=True, squeeze=False)
        drawn = False
        for i, ((r, je), (_, pe)) in enumerate(zip(errors, paths)):
            c = colors[i % len(colors)]
            if je is not None:
                t, q, q_d, _ = je
                for j in range(q.shape[1]):
                    if not drawn:
                        axes[j, 0].plot(t, q_d[:, j], 'k--', lw=1.4, label='desired')
                    axes[j, 0].plot(t, q[:, j], color=c, lw=1.0, label=r.label)
                    axes[j, 0].set_ylabel(f'q{j + 1} [rad]')
            if pe is not None:
                act = planar_pose(pe['position'], pe['orientation'], approach, plane)
                des = planar_pose(pe['reference'], pe['reference_orientation'], approach, plane)
                for j, name in enumerate(('x [m]', 'z [m]', 'phi [rad]')):
                    if not drawn:
                        axes[j, 1].plot(pe['t'], des[:, j], 'k--', lw=1.4, label='desired')
                    axes[j, 1].plot(pe['t'], act[:, j], color=c, lw=1.0, label=r.label)
                    axes[j, 1].set_ylabel(name)
            drawn = drawn or je is not None
        for ax in axes.ravel():
            switch_line(ax)
            shade(ax)
            ax.grid(alpha=0.3)
        axes[0, 0].legend(fontsize=8)
        axes[0, 0].set_title('Joint space')
        axes[0, 1].set_title('Operational space')
        for j in range(n, axes.shape[0]):      # fewer joints than the 3 operational rows
            axes[j, 0].set_visible(False)
        axes[n - 1, 0].xaxis.set_tick_params(labelbottom=True)
        axes[n - 1, 0].set_xlabel('t [s]')
        axes[-1, 1].set_xlabel('t [s]')
        fig.tight_layout()
        save(fig, 'trajectories.png')

    # Figs. 11/16/18: planned vs actual tensions, one figure per law
    for r in runs:
        te = tension_error(r)
        if te is None:
            continue
        m = te['measured'].shape[1]
        cols = 3 if m > 4 else max(m, 1)
        rows = int(math.ceil(m / cols))
        fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 2.6 * rows), sharex=True, squeeze=False)
        for k in range(m):
            ax = axes[k // cols, k % cols]
            if 'planned_all' in te:
                ax.plot(te['planned_t'], te['planned_all'][:, k], 'k--', lw=1.2, label='planned')
            ax.plot(te['t'], te['measured'][:, k], color=colors[0], lw=0.9, label='actual')
            ax.set_title(te['names'][k] if k < len(te['names']) else f'cable {k + 1}', fontsize=9)
            ax.set_ylabel('tension [N]')
            shade(ax, only=r)
            ax.grid(alpha=0.3)
        for k in range(m, rows * cols):
            axes[k // cols, k % cols].axis('off')
        axes[0, 0].legend(fontsize=8)
        for ax in axes[-1]:
            ax.set_xlabel('t [s]')
        fig.suptitle(f'{r.label}: planned and actual cable tensions')
        fig.tight_layout()
        save(fig, f'tensions_{_safe(r.label)}.png')
    return written


def analyze_bags(bags: Sequence[str | Path], robot_path: str | Path | None = DEFAULT_ROBOT,
                 figures_dir: str | Path | None = None, switch_time: float = DEFAULT_SWITCH_TIME,
                 file=None) -> list[RunMetrics]:
    """Read ``bags``, print the comparison table, write the figures into ``figures_dir`` (if
    given) and return the metrics — what ``cdsm sim`` and ``cdsm run`` call after a run."""
    robot = None
    if robot_path is not None:
        from cdsm_core.model.robot import load_robot
        robot = load_robot(robot_path)
    runs = _load_runs(bags)
    metrics = [compute_metrics(r, switch_time, robot) for r in runs]
    print_table(metrics, file=file)
    if figures_dir is not None:
        written = plot_runs(runs, figures_dir, robot, switch_time)
        print(f'{len(written)} figures in {figures_dir}/', file=file or sys.stdout)
    return metrics


def _load_runs(bags: Sequence[str | Path]) -> list[Run]:
    runs: list[Run] = []
    labels: set[str] = set()
    for bag in bags:
        run = load_run(bag)
        if run.label in labels:
            run.label = f'{run.label}({Path(bag).name})'
        labels.add(run.label)
        runs.append(run)
    return runs


# ----------------------------------------------------------------------------- CLI

def _default_out(bags: Sequence[str]) -> Path:
    if len(bags) == 1:
        return Path(bags[0]) / 'figures'
    parents = {Path(b).resolve().parent for b in bags}
    return (parents.pop() if len(parents) == 1 else Path.cwd()) / 'figures'


def analyze_main(argv: Sequence[str] | None = None) -> int:
    """``cdsm analyze BAG... [--out DIR] [--robot PATH]``: print the table, write the figures.

    Returns the exit status (0, or 2 when a path is not a readable bag)."""
    parser = argparse.ArgumentParser(
        prog='cdsm analyze',
        description='Metrics table and the paper\'s figures (7-18) from one or more run bags.')
    parser.add_argument('bags', nargs='+', metavar='BAG', help='rosbag2 bag directories (one per law)')
    parser.add_argument('--out', help='directory for the PNG figures (default: BAG/figures for one bag, '
                                      'else <common parent>/figures)')
    parser.add_argument('--robot', default=str(DEFAULT_ROBOT),
                        help='robot config giving the true parameters pi (default: config/robot.yaml)')
    parser.add_argument('--switch-time', type=float, default=DEFAULT_SWITCH_TIME,
                        help='arc-to-line switch [s] for the "after switch" metrics (default 5)')
    parser.add_argument('--no-figures', action='store_true', help='print the table only')
    parser.add_argument('--json', help='also write the metrics as JSON to this file')
    args = parser.parse_args(argv)

    robot = None
    if args.robot:
        try:
            from cdsm_core.model.robot import load_robot
            robot = load_robot(args.robot)
        except Exception as err:     # figures still work without pi
            print(f'cdsm analyze: warning: cannot load robot {args.robot}: {err} '
                  '(no ||pi~|| figure)', file=sys.stderr)
    try:
        runs = _load_runs(args.bags)
    except BagError as err:
        print(f'cdsm analyze: error: {err}', file=sys.stderr)
        return 2
    metrics = [compute_metrics(r, args.switch_time, robot) for r in runs]
    print_table(metrics)
    if args.json:
        Path(args.json).write_text(json.dumps([m.as_dict() for m in metrics], indent=2, default=float))
    if not args.no_figures:
        out = Path(args.out) if args.out else _default_out(args.bags)
        written = plot_runs(runs, out, robot, args.switch_time)
        print(f'\n{len(written)} figures in {out}/: ' + ', '.join(p.name for p in written))
    return 0


if __name__ == '__main__':      # python -m cdsm_core.io.analysis BAG...
    sys.exit(analyze_main())
