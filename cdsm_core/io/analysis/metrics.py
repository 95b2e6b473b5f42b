"""The comparison metrics of one run (:class:`RunMetrics`, :func:`compute_metrics`) and what
they say about it: :func:`health_events`, printed under the table, and :func:`run_problems`,
which of them make a run bad (what ``cdsm run`` exits non-zero on).

- RMS ||q~|| = sqrt(mean ||q~||^2), max ||q~||: over the whole run, for t >= 1 s and for
  t >= the switch time: by default where the run's path (``Run.trajectory``) enters its last
  phase -- the arc-to-line switch of the paper's path (5 s), the last via point of a
  ``joint_via_points`` path.
- End-effector path error: RMS, max, and the error over the final hold = its mean there
  (on the paper's path: at the plugging position P2).
- Tension tracking: RMS over samples and cables; min/max measured tension; mean total
  tension (sum over cables, the paper's energy argument).
- Infeasible cycles, commands at the drive, latency, trips and stale holds: from
  :mod:`cdsm_core.io.analysis.health`.
- Health: one line per event (trip, stale holds, infeasible cycles, uncommanded or late
  samples, diagnostics counters).
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from cdsm_core.io.analysis.health import RESUME_WINDOW, hardware_health, latency, resumes, sample_stamps, topic_rates
from cdsm_core.io.analysis.run import DEFAULT_SWITCH_TIME, NAN, PLUG_PATH, Run, _t, _window, load_run
from cdsm_core.io.analysis.tracking import _true_parameters, joint_error, path_error, tension_error
from cdsm_core.io.topics import COMMAND_RECEIPTS, HARDWARE_STATE, HIGH_STATE

__all__ = ['MIN_COMMANDED', 'MIN_IN_TIME', 'RunMetrics', 'analyze_bag', 'compute_metrics', 'health_events',
           'run_problems']

#: below this fraction of commanded samples a run is unhealthy
MIN_COMMANDED = 0.995
#: below this fraction commanded before the hardware's next tick the table says so (the
#: cascade tolerates a late command: the drives keep the last one for up to 20 ms)
MIN_IN_TIME = 0.98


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
    q_rms_after_switch: float = NAN       # t >= switch_time (the path's last phase)
    q_max_after_switch: float = NAN
    switch_time: float = DEFAULT_SWITCH_TIME
    trajectory: str = PLUG_PATH           # the path's type; only 'plug_path' has P0, P1, P2
    switch_event: str = 'arc-to-line switch'   # what the path does at switch_time ('' if none)
    ee_rms: float = NAN                   # end-effector position error [m]
    ee_max: float = NAN
    ee_final: float = NAN                 # mean error over the final hold (at P2 on the plug path) [m]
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
    # holds that interrupted the trajectory (the high level's phase; cdsm_core.control.resume)
    holds: int = 0
    peak_after_resume: float = NAN        # largest tension in the RESUME_WINDOW after any resume [N]
    resumes: list = field(default_factory=list)   # per hold: t_hold, t_resume, peak_tension
    health: list = field(default_factory=list)   # one-line events, see health_events
    rates: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return asdict(self)


def compute_metrics(run: Run, switch_time: float | None = None, robot=None) -> RunMetrics:
    """All :class:`RunMetrics` of one run; ``robot`` (cdsm_core Robot) gives pi for ||pi~||.
    ``switch_time`` [s] starts the "after" window; None: the run's path's (``PathInfo.phase_start``)."""
    path = run.trajectory
    event = path.phase_event if switch_time is None or switch_time == path.phase_start else ''
    switch_time = path.phase_start if switch_time is None else switch_time
    m = RunMetrics(label=run.label, path=run.path, switch_time=switch_time, trajectory=path.kind,
                   switch_event=event)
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
    m.resumes = resumes(run)
    m.holds = len(m.resumes)
    peaks = [r['peak_tension'] for r in m.resumes if not math.isnan(r['peak_tension'])]
    m.peak_after_resume = max(peaks) if peaks else NAN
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
    for r in m.resumes:
        resumed = ('never resumed' if math.isnan(r['t_resume']) else
                   f'resumed at t = {r["t_resume"]:.2f} s, peak tension {r["peak_tension"]:.1f} N in the '
                   f'{RESUME_WINDOW:g} s after')
        events.append(f'held from t = {r["t_hold"]:.2f} s (drives not applying): {resumed}')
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


def analyze_bag(path: str | Path, switch_time: float | None = None, robot=None,
                label: str | None = None) -> RunMetrics:
    """Read a bag and compute its metrics."""
    return compute_metrics(load_run(path, label), switch_time, robot)
