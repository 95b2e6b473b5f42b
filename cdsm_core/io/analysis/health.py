"""The drives' side of a run: which samples got a command and when, trips, stale-command
holds, infeasible cycles and the nodes' ``/diagnostics`` counters.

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
  'stale' = 1.  Infeasible cycles: samples of ``/high_level_controller/state`` with
  'status' != 0.  no_reference / setpoint_stale / setpoint_late: the last value in
  ``/diagnostics`` within the window.
"""
from __future__ import annotations

import numpy as np

from cdsm_core.config import CONTROL_PERIOD
from cdsm_core.io.analysis.run import NAN, Run, _in_window_ns, _t, _window
from cdsm_core.io.bag_reader import TopicData
from cdsm_core.io.topics import (CABLE_TENSIONS, COMMAND_RECEIPTS, DIAGNOSTICS, HARDWARE_STATE, HIGH_STATE,
                                 JOINT_STATES, MOTOR_COMMAND)
from cdsm_core.runtime.drive_supervisor import ESTOP, RUNNING, SAFE, STATE_CODES

__all__ = ['command_receipts', 'hardware_health', 'hardware_period_ns', 'health_spans', 'latency',
           'recorder_latency', 'resumes', 'sample_stamps', 'topic_rates']

#: hardware period [s] when a bag has too few ticks to measure it
DEFAULT_PERIOD = CONTROL_PERIOD
#: a receipt's sample stamp matches a hardware sample within this [ns] (stamps are ticks)
STAMP_TOLERANCE_NS = 500_000
#: a hardware status this much [ns] before the trip tick may still be the one reporting it
TRIP_STATUS_MARGIN_NS = 50_000_000
_STATE_NAMES = {code: name for name, code in STATE_CODES.items()}
_TRIPPED = (STATE_CODES[SAFE], STATE_CODES[ESTOP])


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


#: the window after a resume whose peak tension the table reports [s]
RESUME_WINDOW = 1.0


def resumes(run: Run) -> list[dict]:
    """The holds that interrupted the trajectory and what followed each, from the high
    level's ``phase`` (cdsm_core.control.resume: HELD while the drives do not apply): per hold
    't_hold' and 't_resume' [s from t0; NaN: never resumed], and 'peak_tension' [N], the
    largest measured tension (/cable_tensions) in the RESUME_WINDOW after the resume."""
    high = run.get(HIGH_STATE)
    if high is None or high.position is None or 'phase' not in high.names:
        return []
    from cdsm_core.control.resume import HELD
    stamps, named = _sorted(high)
    held = np.nan_to_num(named['phase'], nan=0.0) == HELD
    if not held.any():
        return []
    edges = np.diff(np.concatenate([[0], held.astype(int), [0]]))
    begins, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    tensions = run.get(CABLE_TENSIONS)
    out = []
    for begin, end in zip(begins, ends):
        resumed = end < len(stamps)
        entry = {'t_hold': float(_t(run, int(stamps[begin]))),
                 't_resume': float(_t(run, int(stamps[end]))) if resumed else NAN, 'peak_tension': NAN}
        if resumed and tensions is not None and tensions.effort is not None:
            start = int(stamps[end])
            window = (tensions.stamp_ns >= start) & (tensions.stamp_ns < start + int(RESUME_WINDOW * 1e9))
            if window.any():
                entry['peak_tension'] = float(np.nanmax(tensions.effort[window]))
        out.append(entry)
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
