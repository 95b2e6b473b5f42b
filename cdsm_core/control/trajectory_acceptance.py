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

Layout: this module holds the settings, the check for one robot and its batched tension
proof; the job that runs it in slices is cdsm_core/control/acceptance_job.py.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from cdsm_core.config import CONTROL_PERIOD, Fields, parse, setting
from cdsm_core.control.acceptance_job import CHUNK, AcceptanceJob
from cdsm_core.control.tension_distribution import TensionDistribution, TensionDistributionSettings, sizes
from cdsm_core.runtime.held_trajectory import HeldTrajectory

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
        q = np.tile(self.limits.middle, (CHUNK, 1))
        zero = np.zeros((CHUNK, n))
        out = np.empty((CHUNK, n, m))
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
