"""Holding and resuming the high level with the drives (ROS-free: the node and the headless loop).

One signal, *the drives apply commands* (:func:`~cdsm_core.runtime.drive_supervisor.drives_apply`:
running and no command-guard hold, from the hardware's own state), decides what the high
level does with the trajectory it holds.  :class:`HoldResume` sits between that trajectory
and the law:

* **the reference clock runs only while the drives apply.**  The trajectory is evaluated at
  the *trajectory time* ``stamp - paused``; while the drives do not apply (waiting, a latched
  quick stop -- safe, e-stop --, inactive, the guard's hold) or the node itself is inactive,
  the trajectory time stands still, so nothing moves on while the arm stands still;
* **while held, nothing integrates and nothing pulls the arm:** the reference is the
  measured pose at rest (q_d = q, q_d' = q_d'' = 0) and ``integrate`` is False, so the
  law's adaptation pi_hat (19)/(21), its bound estimate zeta_hat (22) and the PID's integral
  stand still (cdsm_core.control.high_level: ``HighLevelController.integrating``).  Without
  this, pi_hat wound up to its projection box within about a second of an e-stop, and on
  reset the arm was pushed with that model at a reference that had left it: 682-757 N in
  the 3 s after a 5 s e-stop on the arc, against 347 N for the whole run without a hold;
* **a resume starts from where the arm is**, as ros2_controllers' joint_trajectory_controller
  does on activation: once the drives apply again, the high level holds the measured pose
  and re-enters the trajectory along a quintic *re-entry segment*, from that pose at rest
  to the trajectory's state (q_d, q_d', q_d'') at the trajectory time it reaches when the
  segment ends, so position, velocity and acceleration are continuous where it joins.  Its
  duration is the shortest of 0.25 s x 1.25^k whose peak speed and acceleration stay within
  ``reentry_velocity`` / ``reentry_acceleration`` per joint (or the trajectory's own at the
  joint, where that is faster) and whose positions stay inside the joint limits.  With
  ``resume: hold`` the arm instead holds the pose it resumed at until a new trajectory
  arrives, and then re-enters that one;
* **a new trajectory** that replaces the held one after the arm has moved is joined the
  same way: the pose where the arm is is held until it starts, then a re-entry segment.

A trajectory taken after its start while the arm has not moved yet (the check before it
is taken, cdsm_core.control.trajectory_acceptance, ran past its start) is *re-timed*: it
begins at the first sample it is evaluated at, from its first point, instead of mid-way
(``retimed_s`` says by how much; logged).

The first start of a trajectory is not a resume: the paper's experiment starts the arm 0.15
rad off the path on purpose (section 6.2), and the law's convergence from that offset is
what is measured.  Before the drives have first applied a command nothing of this applies:
the trajectory runs on its own clock from its start, the law integrates (the drives take the
first command within a sample or two), exactly as the headless comparison and the paper's
tables were measured.

``holds`` / ``resumes`` count the holds that interrupted a running trajectory and the
re-entries begun; ``events`` keeps what happened for the node to log and report.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cdsm_core.config import setting
from cdsm_core.runtime.drive_supervisor import drives_apply

REENTER, HOLD = 'reenter', 'hold'

#: phases reported with each reference (the held trajectory's BEFORE 0, RUNNING 1, HOLDING 2, then:)
HELD, REENTRY, PARKED, PENDING = 3, 4, 5, 6
PHASE_NAMES = {0: 'before the start', 1: 'following', 2: 'holding the end', HELD: 'held (drives not applying)',
               REENTRY: 're-entering', PARKED: 'holding where it resumed', PENDING: 'holding for the new start'}

FIRST_DURATION = 0.25      # [s] the shortest re-entry tried
GROWTH = 1.25              # each next candidate duration
LONGEST = 60.0             # [s] beyond this the segment is taken as it is (and said so)


@dataclass(frozen=True, kw_only=True)
class ResumeSettings:
    """What the high level does after a hold (a ROS parameter each on the node)."""

    resume: str = setting('after a hold, once the drives apply again: reenter = hold the measured pose and '
                          're-enter the trajectory along a re-entry segment; hold = hold that pose until a '
                          'new trajectory arrives', kind='string', choices=(REENTER, HOLD), default=REENTER,
                          reason='the run goes on from where the arm is, never toward a target that moved on')
    reentry_velocity: float = setting(
        'peak joint speed of a re-entry segment (or the trajectory\'s own at the joint where faster)',
        'rad/s', positive=True, hi=10.0, default=0.25,
        reason="the paper's path peaks at 0.23 rad/s (joint 1): a re-entry is no faster than the motion itself")
    reentry_acceleration: float = setting(
        'peak joint acceleration of a re-entry segment (or the trajectory\'s own where larger)',
        'rad/s^2', positive=True, hi=100.0, default=0.5,
        reason="twice the path's 0.23 rad/s^2 peak: a 0.15 rad re-entry takes ~1.3 s")


@dataclass(slots=True)
class Reference:
    """What the law is asked to track at one sample."""
    phase: int
    t: float                 # trajectory time [s] (what the held trajectory is evaluated at)
    q_d: np.ndarray
    dq_d: np.ndarray
    ddq_d: np.ndarray
    integrate: bool          # False: the law's integrals stand still (the drives do not apply)


def quintic(q0, q1, dq1, ddq1, duration: float):
    """Coefficients of q(s) = sum c_k s^k, s in [0, T], from (q0, 0, 0) to (q1, dq1, ddq1)."""
    T = float(duration)
    d = np.asarray(q1, float) - np.asarray(q0, float)
    v, a = np.asarray(dq1, float), np.asarray(ddq1, float)
    # the three end conditions on c3, c4, c5 (c0 = q0, c1 = c2 = 0)
    c3 = (20 * d - 8 * v * T + a * T ** 2) / (2 * T ** 3)
    c4 = (-30 * d + 14 * v * T - 2 * a * T ** 2) / (2 * T ** 4)
    c5 = (12 * d - 6 * v * T + a * T ** 2) / (2 * T ** 5)
    return np.asarray(q0, float), c3, c4, c5


def quintic_at(coefficients, s: float):
    q0, c3, c4, c5 = coefficients
    return (q0 + s ** 3 * (c3 + s * (c4 + s * c5)),
            s ** 2 * (3 * c3 + s * (4 * c4 + 5 * s * c5)),
            s * (6 * c3 + s * (12 * c4 + 20 * s * c5)))


class HoldResume:
    """The reference clock, the hold and the re-entry (module docstring).

    ``evaluate(trajectory_ns)`` -> (phase, t, q_d, dq_d, ddq_d) or None (before the start):
    the held trajectory at a trajectory time, in ns on the stamps' base (the node:
    ``HeldTrajectory.at``; the headless loop: its table)."""

    def __init__(self, settings: ResumeSettings | None = None, limits=None):
        self.settings = settings or ResumeSettings()
        self.lower = self.upper = None
        if limits is not None:
            self.lower, self.upper = (np.asarray(limits[0], float), np.asarray(limits[1], float))
        self.applying = False        # no drive state heard yet: the drives may not apply
        self.interrupted = False     # the node itself stopped computing (deactivate)
        self.engaged = False         # the drives have applied a command of this trajectory
        self.begun = False           # the first trajectory has been evaluated once
        self.retimed_s = 0.0         # how late the first trajectory was taken (re-timed by it)
        self.mode = None             # None (following) | HELD | REENTRY | PARKED | PENDING
        self.paused_ns = 0           # trajectory time = stamp - paused_ns while the clock runs
        self.frozen_ns = None        # the trajectory time the clock stands at (None: running)
        self.segment = None          # (start stamp, duration s, coefficients)
        self.pose = None             # the pose held in PARKED / PENDING
        self.holds = 0
        self.resumes = 0
        self.last_duration = math.nan
        self.t = 0.0                 # the trajectory time of the last reference [s from its start]
        self.events: list[tuple[str, int, str]] = []   # (kind, stamp ns, what), for the node to log

    # ------------------------------------------------------------------ inputs
    def drive_state(self, code: float, guard_hold: float = 0.0) -> None:
        """The drives' state as the hardware reports it (STATE_CODES and its guard_hold flag)."""
        self.applying = drives_apply(code, guard_hold)

    def interrupt(self) -> None:
        """The node stops computing (deactivate): like a hold, resumed once it computes again
        with the drives applying."""
        self.interrupted = True

    def restart(self) -> None:
        """The node computes again (activate)."""
        self.interrupted = False

    def replaced(self) -> None:
        """A new trajectory replaced the held one: its own clock from its start; once the arm
        has moved, it is joined from where the arm is."""
        self.paused_ns = 0
        self.frozen_ns = None
        self.segment = None
        if not self.engaged:
            self.begun = False                 # the new one is re-timed if taken late
        if self.engaged:
            self.mode = PENDING if self.mode != HELD else HELD
            self.pose = None

    # ------------------------------------------------------------------ the reference
    def _trajectory_ns(self, stamp: int) -> int:
        return self.frozen_ns if self.frozen_ns is not None else stamp - self.paused_ns

    def _freeze(self, stamp: int) -> None:
        if self.frozen_ns is None:
            self.frozen_ns = stamp - self.paused_ns

    def _run_clock(self, stamp: int) -> None:
        if self.frozen_ns is not None:
            self.paused_ns = stamp - self.frozen_ns
            self.frozen_ns = None

    def reference(self, stamp: int, q, evaluate) -> Reference | None:
        """The reference for the sample stamped ``stamp`` with measured joints ``q``; None
        before the trajectory's first start (no set-point: the drives hold the initial pose)."""
        ref = self._reference(stamp, q, evaluate)
        if ref is not None:
            self.t = ref.t
        return ref

    def _reference(self, stamp: int, q, evaluate) -> Reference | None:
        applying = self.applying and not self.interrupted
        zero = np.zeros(len(q))
        if not self.engaged:
            value = evaluate(self._trajectory_ns(stamp))
            if value is None:
                return None
            if not self.begun:                     # taken after its start: re-timed to begin now
                self.begun = True
                if value[1] > 0.0:
                    self.paused_ns = stamp - (self._trajectory_ns(stamp) - int(round(value[1] * 1e9)))
                    self.retimed_s = value[1]
                    self.events.append(('retimed', stamp, f'trajectory taken {value[1]:.3f} s after its start, '
                                        'before the arm moved: re-timed to begin now'))
                    value = evaluate(self._trajectory_ns(stamp))
            # before the drives first apply a command the trajectory runs on its own clock, as
            # the paper's start does (they take the first command within a sample or two)
            self.engaged = applying
            return Reference(*value, True)
        if not applying:
            self._freeze(stamp)
            frozen = evaluate(self._trajectory_ns(stamp))
            if frozen is not None:
                self.t = frozen[1]
            if self.mode != HELD:
                self.holds += 1
                self.events.append(('hold', stamp, 'drives not applying: reference clock stopped at '
                                    f't = {self.t:.3f} s, adaptation frozen, holding the measured pose'))
                self.mode = HELD
                self.segment = None
            return Reference(HELD, self.t, np.array(q, float), zero, zero.copy(), False)
        if self.mode == HELD:                      # the drives apply again: resume
            if self.settings.resume == HOLD:
                self.mode, self.pose = PARKED, np.array(q, float)
                self.events.append(('resume', stamp, 'drives apply again: holding the pose it resumed at '
                                    'until a new trajectory arrives (resume: hold)'))
            else:
                self.mode, self.pose = PENDING, np.array(q, float)
        if self.mode == PARKED:
            return Reference(PARKED, self.t, self.pose.copy(), zero, zero.copy(), True)
        if self.mode == PENDING:
            if self.pose is None:
                self.pose = np.array(q, float)
            self._run_clock(stamp)
            if evaluate(self._trajectory_ns(stamp)) is None:     # a new trajectory not started yet
                return Reference(PENDING, self.t, self.pose.copy(), zero, zero.copy(), True)
            self._plan(stamp, np.array(q, float), evaluate)
        if self.mode == REENTRY:
            start, duration, coefficients = self.segment
            s = (stamp - start) * 1e-9
            value = evaluate(self._trajectory_ns(stamp))
            if s < duration:
                q_d, dq_d, ddq_d = quintic_at(coefficients, s)
                return Reference(REENTRY, value[1], q_d, dq_d, ddq_d, True)
            self.mode, self.segment = None, None
            self.events.append(('rejoined', stamp, f'on the trajectory again at t = {value[1]:.3f} s'))
            return Reference(*value, True)
        value = evaluate(self._trajectory_ns(stamp))
        return Reference(*value, True)

    def _plan(self, stamp: int, q0: np.ndarray, evaluate) -> None:
        """The re-entry segment from ``q0`` at rest: the shortest candidate duration within
        the speed, acceleration and position limits (module docstring)."""
        cfg = self.settings
        duration = FIRST_DURATION
        samples = np.linspace(0.0, 1.0, 41)
        while True:
            _, _, q1, dq1, ddq1 = evaluate(self._trajectory_ns(stamp) + int(round(duration * 1e9)))
            coefficients = quintic(q0, q1, dq1, ddq1, duration)
            q, dq, ddq = (np.array(v) for v in zip(*(quintic_at(coefficients, s * duration) for s in samples)))
            speed_ok = np.all(np.abs(dq).max(0) <= np.maximum(cfg.reentry_velocity, np.abs(dq1)) + 1e-12)
            accel_ok = np.all(np.abs(ddq).max(0) <= np.maximum(cfg.reentry_acceleration, np.abs(ddq1)) + 1e-12)
            inside = self.lower is None or (np.all(q >= self.lower - 1e-12) and np.all(q <= self.upper + 1e-12))
            if (speed_ok and accel_ok and inside) or duration * GROWTH > LONGEST:
                break
            duration *= GROWTH
        self.segment = (stamp, duration, coefficients)
        self.mode = REENTRY
        self.resumes += 1
        self.last_duration = duration
        now = evaluate(self._trajectory_ns(stamp))
        distance = float(np.max(np.abs(now[2] - q0)))
        self.events.append(('resume', stamp, f're-entering the trajectory at t = {now[1]:.3f} s from the '
                            f'measured pose, {distance:.3f} rad from it at most, over {duration:.2f} s'))
