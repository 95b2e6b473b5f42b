"""One trajectory's acceptance check, done in slices of a control cycle (ROS-free).

What is checked, in which order and why, and how a loop drives the job:
cdsm_core/control/trajectory_acceptance.py (``TrajectoryAcceptance.start`` makes the job).
Each stage works until its slice's deadline; the verdict is the parsed trajectory or a
:class:`~cdsm_core.runtime.input_checks.Rejected` naming the first offending point.
"""
from __future__ import annotations

import math
import time

import numpy as np

from cdsm_core.control.tension_distribution import TensionStatus
from cdsm_core.runtime.held_trajectory import HeldTrajectory
from cdsm_core.runtime.input_checks import Rejected

# the kinds of limit, in the order a sample's are reported
_KINDS = (('position', 'rad'), ('velocity', 'rad/s'), ('acceleration', 'rad/s^2'))
CHUNK = 128           # most samples per vectorised tension batch
_BLOCK = 256          # points per limit test of the message's points


class AcceptanceJob:
    """One trajectory's check, done in slices (:meth:`advance`).

    Afterwards: ``done``, ``accepted`` (the parsed trajectory) or ``rejected`` (the Rejected),
    ``samples`` (how many), ``evaluated`` and ``checked`` (progress), ``slices``, ``work_s``
    (time spent in advance), ``worst_slice_s`` and ``worst_overrun_s`` (the longest slice,
    and by how much a slice outran its budget)."""

    def __init__(self, acceptance, parsed: dict, arrival_ns: int, held: HeldTrajectory | None):
        # acceptance: the TrajectoryAcceptance that started the job (its limits, QP and costs)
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
        self._J = np.empty((min(CHUNK, N), n, a.robot.m))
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
            count = int(min(CHUNK, N - i, max(1.0, 0.9 * left / self._sample_cost)))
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
