"""Trajectory acceptance: may the high level take this trajectory?  (ROS-free)

A trajectory the high level holds (cdsm_core.runtime.held_trajectory) drives the arm for as
long as it lasts, so before it replaces (or extends) the held one it is checked against what
the arm can do -- the joint limits of robot.yaml (``links[].joint.limits``, the Robot's
``joint_limits``) and what the cables can hold -- and refused with a
:class:`~cdsm_core.runtime.input_checks.Rejected` naming the first offending point otherwise.

What is checked, in this order (the verdict names the first offending sample of the first
check that fails):

1. **Start time** (``reason 'stamp'``), with t_end = the last point's time_from_start:

   * refused if its start (header.stamp) is more than ``max_start_ahead`` after its arrival
     (a stamp that far ahead is a clock mistake -- another clock, a wrong epoch -- not a
     plan: holding it would leave the arm waiting on a trajectory nobody watches);
   * refused if its whole duration already lies in the past at arrival
     (start + t_end <= arrival: nothing of it is left to run);
   * otherwise accepted as far as time goes: a start already past, or one that passes
     while the check runs, is the node's to join where the arm is.

2. **Limits** (``'limit'``): first the message's points as sent (the first offending one is
   named by its index), then the samples.  The samples are the trajectory evaluated as the
   high level will evaluate it, by :meth:`HeldTrajectory.at` itself (cubic Hermite on q_d,
   q_d', linear on q_d'', the hold at the end): at its first point, then every control
   period (4 ms) half a period after it up to its last point, and at the end (the hold: the
   last point's q_d at rest).  The half period: the hardware's sample stamps fall anywhere
   between the points, and a trajectory tabulated every period (the trajectory publisher's)
   would otherwise be sampled only at its points, where the interpolation adds nothing -- a
   position jump between two points, or positions sent with zero velocities, would pass
   unseen.  Every
   point and every sample must lie inside the position range and the velocity and
   acceleration bounds (numpy passes over blocks of points, and over the samples each slice
   evaluated; the details only for the first offending row).

3. **Tensions** (``'infeasible'``): at every sample some input tensions within
   [tau_min + margin, tau_max - margin] must produce the nominal inverse-dynamics torque
   mu = M q_d'' + C q_d' + F q_d' + g at q_d through the controllers' J(q_d) (capstan
   friction with the tension distribution's ``capstan_mu``), tau_min / tau_max being the
   bounds the high level's tension distribution plans within (controllers.yaml
   ``tension_distribution``).  The margin is the room an accepted plan leaves the feedback
   (``trajectory_acceptance.tension_margin``).  Decided per sample: the tensions nearest the
   middle c of the narrowed bounds that produce mu, c + J^T (J J^T)^-1 (mu - J c), inside
   them prove it feasible (vectorised over a batch of samples); a sample where they are not
   goes to the tension distribution's QP (DAQP, cdsm_core/control/tension_distribution.py)
   on the narrowed bounds, whose status decides.

Not checked: between two samples (4 ms apart) the Hermite interpolation may bend a little
past a sampled value; the actual arm's state (the node joins a trajectory from where the
arm is, and the controllers' feedback is theirs).

Incremental: :meth:`TrajectoryAcceptance.start` costs O(1) and returns an
:class:`AcceptanceJob`; :meth:`AcceptanceJob.advance` does about ``budget_s`` of work in
units -- a block of points, one sample's evaluation, one QP, a tension batch sized from its
measured cost -- stopping before one that would end past the budget (but always doing one),
and returns None until the verdict: then the parsed trajectory (accepted), or it raises the
Rejected (and again on every later call).
A 4 ms loop drives it with the time its sample's work leaves::

    acceptance = TrajectoryAcceptance.from_config(robot, controllers_data, path, law=law)
    job = acceptance.start(parsed, arrival_ns, held=trajectory)    # on arrival
    ...                                                            # each cycle, after the sample
    try:
        accepted = job.advance(budget_s)
    except Rejected as error:                                      # guard.reject(error)
        job = None
    else:
        if accepted is not None:
            trajectory.load(accepted)
            job = None

``held`` is read when the check starts: a job is for the held trajectory of that moment
(another trajectory taken meanwhile makes its verdict stale: start it again).
bench/trajectory_acceptance.py measures the cost on the paper's trajectory.

The job uses the Robot it is given (its Pinocchio data is scratch space): give it one the
control law does not use from another thread.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from cdsm_core.config import CONTROL_PERIOD, Fields, parse, setting
from cdsm_core.control.tension_distribution import (TensionDistribution, TensionDistributionSettings,
                                                    TensionStatus, sizes)
from cdsm_core.runtime.held_trajectory import HeldTrajectory
from cdsm_core.runtime.input_checks import Rejected

SECTION = 'trajectory_acceptance'


@dataclass(frozen=True, kw_only=True)
class TrajectoryAcceptanceSettings:
    """controllers.yaml ``trajectory_acceptance``: what the high level accepts as a trajectory.

    Its own section, not the tension distribution's: the per-cycle QP must not plan within
    the narrowed bounds (that would turn the feedback's headroom into infeasible cycles); the
    margin only judges a plan before it is taken, beside the start-time rule."""

    tension_margin: float = setting(
        'every sample must be producible with input tensions this far inside the tension '
        "distribution's bounds", 'N', nonnegative=True, default=100.0,
        reason="along the experiment path `cdsm report`'s torque box (10, 5, 2) N m for feedback "
               'and model error takes at most 99 N of tension either way (LP per sample): an '
               'accepted plan near that path leaves the feedback that box; the path keeps 266 N')
    max_start_ahead: float = setting(
        'refuse a trajectory whose start (header.stamp) is more than this after its arrival', 's',
        positive=True, default=10.0,
        reason="the trajectory publisher's largest start_delay (10 s): every delay it can be set "
               'to passes, a stamp further ahead is a clock mistake')


class TrajectoryAcceptance:
    """The check for one robot and tension distribution; :meth:`start` a job per trajectory."""

    def __init__(self, robot, tension: TensionDistributionSettings | None = None,
                 settings: TrajectoryAcceptanceSettings | None = None, period: float = CONTROL_PERIOD,
                 fields: Fields | None = None):
        tension = tension or TensionDistributionSettings()
        settings = settings or TrajectoryAcceptanceSettings()
        fields = fields if fields is not None else Fields({}, None, SECTION)
        self.robot = robot
        self.settings = settings
        self.period_ns = int(round(period * 1e9))
        if self.period_ns <= 0:
            raise ValueError(f'period must be positive, got {period}')
        self.limits = limits = robot.joint_limits
        # the limit tests as |x - middle| <= half range, |x'| <= bound: a relative 1e-9 for the
        # rounding of a value given exactly at its limit
        tolerance = 1e-9
        self.position_middle = limits.middle
        self.position_half = 0.5 * (limits.upper - limits.lower) + tolerance * np.maximum(
            1.0, np.maximum(np.abs(limits.lower), np.abs(limits.upper)))
        self.velocity_bound = limits.velocity * (1.0 + tolerance)
        self.acceleration_bound = limits.acceleration * (1.0 + tolerance)
        self.capstan_mu = tension.capstan_mu
        t_min = robot.cables.tension_min if tension.tension_min is None else tension.tension_min
        t_max = robot.cables.tension_max if tension.tension_max is None else tension.tension_max
        margin = settings.tension_margin
        self.planned = (float(t_min), float(t_max))
        self.lower, self.upper = t_min + margin, t_max - margin
        if self.upper <= self.lower:
            raise fields.error('tension_margin', f'{margin} N leaves nothing of the tension distribution\'s '
                                                 f'[{t_min:g}, {t_max:g}] N')
        # Whether some tensions in the box produce mu does not depend on the reference the QP
        # stays near; the middle of the box makes its no-active-bound answer (the batched
        # proof) land inside for most samples (near tau_min, as the controllers' tau_ref is,
        # it would not).
        self.reference = np.full(robot.m, 0.5 * (self.lower + self.upper))
        self.qp = TensionDistribution(robot.n, robot.m, self.lower, self.upper, self.reference)
        self.max_start_ahead_ns = int(round(settings.max_start_ahead * 1e9))
        # compile / load the kernels now, not in the first slice of the first trajectory
        q = self.limits.middle[None]
        J = robot.structure_matrices(q, self.capstan_mu)[0]
        self.qp.solve(J, robot.inverse_dynamics(q[0], np.zeros(robot.n), np.zeros(robot.n)))
        self._calibrate()

    @classmethod
    def from_config(cls, robot, data: dict, path=None, law: str | None = None,
                    period: float = CONTROL_PERIOD) -> 'TrajectoryAcceptance':
        """From controllers.yaml as read (``data``): its ``trajectory_acceptance`` section (absent:
        the defaults) and the tension distribution the high-level ``law`` uses (its section's own,
        else the file's top-level one; no law: the top-level one).  ConfigError names file and field."""
        if law is None:
            td_fields = Fields(data.get('tension_distribution') or {}, path, 'tension_distribution')
        else:
            from cdsm_core.control import registry
            section = registry.load_section(path, law, data)
            prefix = (f'{registry.get(law).section}.tension_distribution'
                      if 'tension_distribution' in (data.get(registry.get(law).section) or {})
                      else 'tension_distribution')
            td_fields = Fields(section.get('tension_distribution') or {}, path, prefix)
        tension = parse(TensionDistributionSettings, td_fields, sizes(robot))
        fields = Fields(data.get(SECTION) or {}, path, SECTION)
        return cls(robot, tension, parse(TrajectoryAcceptanceSettings, fields), period, fields)

    def prove(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """For samples (rows of q, dq, ddq): True where the tensions nearest the middle of the
        narrowed bounds that produce the nominal torque lie inside them (feasible for sure);
        False leaves the sample to the QP.  ``out``: scratch for J, (rows, n, m)."""
        robot = self.robot
        count = len(q)
        try:
            J = robot.structure_matrices(q, self.capstan_mu, out)
        except ValueError:                                          # the QP, sample by sample, names it
            return np.zeros(count, bool)
        mu = np.empty((count, robot.n))
        for k in range(count):
            mu[k] = robot.inverse_dynamics(q[k], dq[k], ddq[k])
        gap = mu - J @ self.reference                               # (count, n)
        Jt = J.transpose(0, 2, 1)
        try:
            y = np.linalg.solve(J @ Jt, gap[:, :, None])
        except np.linalg.LinAlgError:
            return np.zeros(count, bool)
        tau = self.reference + (Jt @ y)[:, :, 0]
        return np.all((tau >= self.lower) & (tau <= self.upper), axis=1)     # NaN: False

    def _calibrate(self) -> None:
        """The cost of :meth:`prove` as fixed + per sample [s] (best of seven: a run another
        process preempted does not count; a middle pose), so a job sizes its batches to a
        slice's budget from the first one."""
        n, m = self.robot.n, self.robot.m
        q = np.tile(self.limits.middle, (_CHUNK, 1))
        zero = np.zeros((_CHUNK, n))
        out = np.empty((_CHUNK, n, m))
        cost = {}
        for count in (1, 32):
            best = math.inf
            for _ in range(7):
                began = time.perf_counter()
                self.prove(q[:count], zero[:count], zero[:count], out[:count])
                best = min(best, time.perf_counter() - began)
            cost[count] = best
        self.sample_cost = max((cost[32] - cost[1]) / 31, 1e-7)
        self.fixed_cost = max(cost[1] - self.sample_cost, 0.0)

    def start(self, parsed: dict, arrival_ns: int, held: HeldTrajectory | None = None) -> 'AcceptanceJob':
        """A job checking ``parsed`` (what parse_trajectory_cdr returns) that arrived at
        ``arrival_ns`` (the node's clock, the one the stamps use).  ``held``: what the high level
        holds now; a chunk that :meth:`HeldTrajectory.load` would append to it is checked joined
        to it (from the held end on).  O(1): the work is in :meth:`AcceptanceJob.advance`."""
        return AcceptanceJob(self, parsed, int(arrival_ns), held)

    def check(self, parsed: dict, arrival_ns: int, held: HeldTrajectory | None = None) -> dict:
        """The whole check in one call: the parsed trajectory, or raises Rejected."""
        return self.start(parsed, arrival_ns, held).advance(math.inf)


# the kinds of limit, in the order a sample's are reported
_KINDS = (('position', 'rad'), ('velocity', 'rad/s'), ('acceleration', 'rad/s^2'))
_CHUNK = 128          # most samples per vectorised tension batch
_BLOCK = 256          # points per limit test of the message's points


class AcceptanceJob:
    """One trajectory's check, done in slices (:meth:`advance`).

    Afterwards: ``done``, ``accepted`` (the parsed trajectory) or ``rejected`` (the Rejected),
    ``samples`` (how many), ``evaluated`` and ``checked`` (progress), ``slices``, ``work_s``
    (time spent in advance), ``worst_slice_s`` and ``worst_overrun_s`` (the longest slice,
    and by how much a slice outran its budget)."""

    def __init__(self, acceptance: TrajectoryAcceptance, parsed: dict, arrival_ns: int,
                 held: HeldTrajectory | None):
        self.acceptance = acceptance
        self.parsed = parsed
        self.arrival_ns = arrival_ns
        # what is held now (load() replaces these arrays, never writes into them)
        self._held = (None if held is None or held.start_ns is None or not len(held.t) else
                      {'stamp': held.start_ns, 'time_from_start': held.t, 'positions': held.q,
                       'velocities': held.dq, 'accelerations': held.ddq})
        self.done = False
        self.accepted: dict | None = None
        self.rejected: Rejected | None = None
        self.samples = 0               # samples of the trajectory (known after the first slice)
        self.evaluated = 0             # of them evaluated (HeldTrajectory.at)
        self.checked = 0               # of them through the tension check
        self.slices = 0
        self.work_s = 0.0
        self.worst_slice_s = 0.0
        self.worst_overrun_s = 0.0
        self._stage = self._setup
        self._slice_began = 0.0
        self._next = 0                 # next sample of the current stage
        self._pending: list[int] = []  # samples of the current batch left for the QP
        # a tension batch's cost, fixed + per sample [s], refined as it goes
        self._fixed_cost, self._sample_cost = acceptance.fixed_cost, acceptance.sample_cost
        self._qp_cost = 0.0                                  # of one sample through the QP [s]

    # ---------------------------------------------------------------- driving
    def advance(self, budget_s: float) -> dict | None:
        """Work for about ``budget_s`` [s]; None while unfinished, else the accepted parsed
        trajectory.  Raises the Rejected once refused (on this and every later call)."""
        if not self.done:
            began = self._slice_began = time.perf_counter()
            deadline = began + budget_s
            try:
                while not self.done and self._stage(deadline):
                    pass
            except Rejected as error:
                self.rejected, self.done = error, True
            finally:
                spent = time.perf_counter() - began
                self.slices += 1
                self.work_s += spent
                self.worst_slice_s = max(self.worst_slice_s, spent)
                if math.isfinite(budget_s):
                    self.worst_overrun_s = max(self.worst_overrun_s, spent - budget_s)
        if self.rejected is not None:
            raise self.rejected
        return self.accepted

    # Each stage does work until the deadline and returns True to go straight on (it set the
    # next stage, or finished), False when the deadline came first.

    def _setup(self, deadline: float) -> bool:
        a, parsed = self.acceptance, self.parsed
        times = np.asarray(parsed['time_from_start'], float)
        start_ns = int(parsed['stamp'])
        last_ns = int(round(float(times[-1]) * 1e9))
        end_ns = start_ns + last_ns
        ahead = start_ns - self.arrival_ns
        if ahead > a.max_start_ahead_ns:
            raise Rejected('stamp', f'the trajectory starts {ahead * 1e-9:.3f} s after it arrived, more than '
                                    f'max_start_ahead = {a.max_start_ahead_ns * 1e-9:g} s (a clock mismatch?)')
        if end_ns <= self.arrival_ns:
            raise Rejected('stamp', f'the whole trajectory lies in the past: it ended '
                                    f'{(self.arrival_ns - end_ns) * 1e-9:.3f} s before it arrived '
                                    f'(start {-ahead * 1e-9:.3f} s before, {last_ns * 1e-9:.3f} s long)')
        self._start_ns, self._end_ns = start_ns, end_ns
        self._points = (np.asarray(parsed['positions']), np.asarray(parsed['velocities']),
                        np.asarray(parsed['accelerations']))
        self._stage = self._check_points
        return True

    def _check_points(self, deadline: float) -> bool:
        """The message's points as sent, a block at a time."""
        q, dq, ddq = self._points
        i, P = self._next, len(q)
        clock = time.perf_counter
        while i < P:
            rows = slice(i, min(i + _BLOCK, P))
            violation = self._first_violation(q[rows], dq[rows], ddq[rows])
            if violation is not None:
                raise Rejected('limit', self._limit_message(self._where_point(i + violation[0]), *violation[1:]))
            i = rows.stop
            if clock() >= deadline:
                break
        self._next = i
        if i < P:
            return False
        self._stage, self._next = self._prepare, 0
        # _prepare is one O(points) unit: in a slice of its own unless this one is still young
        return clock() - self._slice_began < 0.5 * (deadline - self._slice_began)

    def _prepare(self, deadline: float) -> bool:
        """The trajectory as the high level will hold it, and the sample stamps."""
        a, parsed = self.acceptance, self.parsed
        start_ns, end_ns = self._start_ns, self._end_ns
        trajectory = HeldTrajectory()
        held = self._held
        self._offset = 0                       # points of the evaluated trajectory before the message's
        first_ns = start_ns + int(round(float(parsed['time_from_start'][0]) * 1e9))
        if held is not None and held['stamp'] == start_ns:            # (load appends only to the same start)
            trajectory.load(held)
            if trajectory.load(parsed) == 'appended':
                held_times = held['time_from_start']
                self._offset = len(held_times)
                first_ns = start_ns + int(round(held_times[-1] * 1e9))   # from the held end: the joint
            else:
                trajectory = HeldTrajectory()
                trajectory.load(parsed)
        else:
            trajectory.load(parsed)
        self.trajectory = trajectory
        period = a.period_ns
        # the first point, every period half a period after it up to the end, and the end
        span = end_ns - first_ns - period // 2
        count = -(-span // period) if span > 0 else 0
        ns = np.empty(count + 2, np.int64)
        ns[0] = first_ns
        ns[1:-1] = first_ns + period // 2 + period * np.arange(count, dtype=np.int64)
        ns[-1] = end_ns
        if end_ns == first_ns:                                      # one point: its hold
            ns = ns[-1:]
        self._ns = ns
        self._stamps = ns.tolist()
        self._all_point_ns = np.round(trajectory.t * 1e9).astype(np.int64)
        n = a.robot.n
        N = len(ns)
        self.samples = N
        self.q, self.dq, self.ddq = np.empty((N, n)), np.empty((N, n)), np.empty((N, n))
        self._J = np.empty((min(_CHUNK, N), n, a.robot.m))
        self._stage = self._evaluate
        return True

    def _evaluate(self, deadline: float) -> bool:
        """Samples by HeldTrajectory.at, then the limits of those this slice evaluated."""
        at, stamps = self.trajectory.at, self._stamps
        q, dq, ddq = self.q, self.dq, self.ddq
        first = i = self._next
        N = len(stamps)
        clock = time.perf_counter
        began = clock()
        while i < N:
            _, _, q[i], dq[i], ddq[i] = at(stamps[i])
            i += 1
            now = clock()
            if now + (now - began) / (i - first) >= deadline:       # the next would end past it
                break
        violation = self._first_violation(q[first:i], dq[first:i], ddq[first:i])
        if violation is not None:
            raise Rejected('limit', self._limit_message(self._where_sample(first + violation[0]), *violation[1:]))
        self._next = self.evaluated = i
        if i < N:
            return False
        self._stage, self._next = self._check_tensions, 0
        return True

    def _check_tensions(self, deadline: float) -> bool:
        a = self.acceptance
        robot = a.robot
        N = len(self._ns)
        clock = time.perf_counter
        progressed = False                  # every slice moves on by one sample at least
        while True:
            while self._pending:                                    # the batch's QP samples, in order
                began = clock()
                i = self._pending.pop(0)
                try:
                    J = robot.structure_matrices(self.q[i:i + 1], a.capstan_mu, self._J[:1])[0]
                except ValueError as error:                          # two attachment points meet
                    raise Rejected('infeasible', f'{self._where_sample(i)}: no cable geometry at q_d = '
                                                 f'{np.array2string(self.q[i], precision=3, separator=", ")} '
                                                 f'rad ({error})') from None
                mu = robot.inverse_dynamics(self.q[i], self.dq[i], self.ddq[i])
                result = a.qp.solve(J, mu)
                if result.status != TensionStatus.OK:
                    raise Rejected('infeasible', self._infeasible_message(i, mu, result))
                progressed = True
                self.checked = self._pending[0] if self._pending else self._next
                now = clock()
                self._qp_cost = 0.8 * self._qp_cost + 0.2 * (now - began)
                if now + self._qp_cost >= deadline:                  # the next would end past it
                    return False
            i = self._next
            if i >= N:
                break
            left = deadline - clock() - self._fixed_cost
            if left < self._sample_cost and progressed:
                return False
            progressed = True
            count = int(min(_CHUNK, N - i, max(1.0, 0.9 * left / self._sample_cost)))
            began = clock()
            rows = slice(i, i + count)
            proven = a.prove(self.q[rows], self.dq[rows], self.ddq[rows], self._J[:count])
            spent = clock() - began
            if spent <= 2.0 * (self._fixed_cost + self._sample_cost * count):   # not preempted
                if count >= 16:
                    per_sample = (spent - self._fixed_cost) / count
                    self._sample_cost = max(0.7 * self._sample_cost + 0.3 * per_sample, 1e-7)
                self._fixed_cost = max(min(self._fixed_cost, spent - self._sample_cost * count), 0.0)
            self._pending = [i + k for k in np.flatnonzero(~proven).tolist()]
            self._next = i + count
            self.checked = self._pending[0] if self._pending else self._next
        self.checked = N
        self.accepted, self.done = self.parsed, True
        return True

    # ---------------------------------------------------------------- pieces
    def _first_violation(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray):
        """(row, kind, joint, value) of the first row outside the limits, or None: whole-array
        tests for the rows, the details for the first bad row only."""
        a = self.acceptance
        bad = ((np.abs(q - a.position_middle) > a.position_half).any(axis=1)
               | (np.abs(dq) > a.velocity_bound).any(axis=1) | (np.abs(ddq) > a.acceleration_bound).any(axis=1))
        if not bad.any():
            return None
        row = int(np.argmax(bad))
        for which, (values, over) in enumerate((
                (q[row], np.abs(q[row] - a.position_middle) > a.position_half),
                (dq[row], np.abs(dq[row]) > a.velocity_bound),
                (ddq[row], np.abs(ddq[row]) > a.acceleration_bound))):
            if over.any():
                joint = int(np.argmax(over))
                return row, which, joint, float(values[joint])
        raise AssertionError('unreachable')

    def _limit_message(self, where: str, which: int, joint: int, value: float) -> str:
        a = self.acceptance
        limits = a.limits
        name, unit = _KINDS[which]
        if which == 0:
            above = value > limits.upper[joint]
            bound = limits.upper[joint] if above else limits.lower[joint]
            relation = 'above its upper' if above else 'below its lower'
        else:
            bound, relation = (limits.velocity, limits.acceleration)[which - 1][joint], 'beyond its'
        return f'{where}: {a.robot.joint_names[joint]} {name} {value:.6g} {unit} {relation} limit {bound:.6g} {unit}'

    def _where_point(self, index: int) -> str:
        t = float(self.parsed['time_from_start'][index])
        return f'points[{index}] (time_from_start {t:.3f} s)'

    def _where_sample(self, i: int) -> str:
        offset = int(self._ns[i] - self._start_ns)
        t = offset * 1e-9
        points = self._all_point_ns
        k = int(np.searchsorted(points, offset, side='right')) - 1
        label = self._point_label
        if i == len(self._ns) - 1:
            return f'the hold at the end, {label(len(points) - 1)} (time_from_start {t:.3f} s)'
        if points[k] == offset:
            return f'{label(k)} (time_from_start {t:.3f} s)'
        return (f'time_from_start {t:.3f} s (between {label(k)} and {label(k + 1)}; sample {i} '
                f'at the {self.acceptance.period_ns * 1e-6:g} ms control period)')

    def _point_label(self, k: int) -> str:
        k -= self._offset
        return f'points[{k}]' if k >= 0 else 'the held trajectory\'s last point'

    def _infeasible_message(self, i: int, mu: np.ndarray, result) -> str:
        a = self.acceptance
        names = a.robot.cable_names
        tau0 = result.tau0
        at_upper = [names[c] for c in np.flatnonzero(tau0 >= a.upper - 1e-6)]
        at_lower = [names[c] for c in np.flatnonzero(tau0 <= a.lower + 1e-6)]
        pinned = '; '.join(part for part in (
            f'{", ".join(at_upper)} at the upper bound {a.upper:g} N' if at_upper else '',
            f'{", ".join(at_lower)} at the lower bound {a.lower:g} N' if at_lower else '') if part)
        margin = a.settings.tension_margin
        return (f'{self._where_sample(i)}: no input tensions within [{a.lower:g}, {a.upper:g}] N (the tension '
                f'distribution\'s [{a.planned[0]:g}, {a.planned[1]:g}] N less the {margin:g} N margin) produce '
                f'the nominal torque mu = {np.array2string(mu, precision=2, separator=", ")} N m at '
                f'q_d = {np.array2string(self.q[i], precision=3, separator=", ")} rad: the nearest bounded '
                f'tensions miss it by {result.residual:.3g} N m ({pinned or "no cable at a bound"})')
