"""Tension distribution (17): bounded cable input tensions that produce a joint torque.

The paper writes the general solution of J tau0 = mu as tau0 = J^+ mu + N lambda (17)
and picks lambda so that tau_min <= tau0 <= tau_max.  We choose lambda by solving,
every cycle, the small dense QP

    minimise   1/2 ||tau0 - tau_ref||^2
    subject to J tau0 = mu,   tau_min <= tau0 <= tau_max.            (TD)

Without active bounds its answer is tau0 = tau_ref + J^+ (mu - J tau_ref)
= J^+ mu + N lambda with N lambda = (I - J^+ J) tau_ref: exactly (17).

Why tau_ref is a constant, low pretension (``reference`` in config; default
tau_min + 10 % of the range, i.e. 98 N for 20-800 N):

* the paper's energy argument (section 6.2.4) favours low total tension, and a
  reference near tau_min keeps the cables just as tight as the bounds need;
* unlike minimising sum(tau0) (an LP whose answer jumps between vertices of the
  feasible polytope), a strictly convex QP has a unique solution that is
  Lipschitz continuous in (J, mu), so set-points stay smooth for the tension loop
  (a jump of tau0_d excites the ~5-6 Hz slider-cable mode, cdsm_core/control/low_level.py);
* the reference sits well above tau_min so the tension loop's tracking error has
  room before a cable goes slack, and low pretension also leaks less through
  unmodelled pulley friction into joint torque.

Infeasible demand (no tau0 in the box gives J tau0 = mu, e.g. beyond force closure
or an excessive robust term): reported as :attr:`TensionStatus.INFEASIBLE`, never
hidden by reusing an old answer.  The tensions output in that case are the
bounded tensions closest to producing mu:

    minimise 1/2 ||J tau0 - mu||^2 + w/2 ||tau0 - tau_ref||^2   s.t. bounds,

with a tiny w (regularises the directions J does not see).  ``residual`` reports
||J tau0 - mu|| so callers can see how much torque is missing.

Solver: DAQP (dual active set, dense).  Both QPs have H = I or J^T J + w I and a
handful of constraints; a solve takes a few microseconds.  Prefer this over
pinv: no SVD in the hot path.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import daqp
import numpy as np

from cdsm_core.config import Fields, parse, setting

# DAQP exit flags (https://darnstrom.github.io/daqp/parameters): 1 optimal,
# 2 soft-optimal, -1 primal infeasible, -2 cycling, -3 unbounded, -4 iteration
# limit, -5 non-convex, -6 overdetermined initial active set.
_DAQP_OPTIMAL = (1, 2)
_DAQP_INFEASIBLE = -1


class TensionStatus(enum.IntEnum):
    """Outcome of one tension distribution; an IntEnum so it can go on ~/state as a number."""

    OK = 0            # J tau0 = mu with tau_min <= tau0 <= tau_max
    INFEASIBLE = 1    # no bounded tau0 produces mu; tau0 is the bounded least-squares answer
    SOLVER_ERROR = 2  # DAQP failed for another reason (cycling, iteration limit); same fallback


@dataclass
class TensionResult:
    tau0: np.ndarray      # (m,) cable input tensions [N]
    status: TensionStatus
    residual: float       # ||J tau0 - mu|| [N m]; ~0 when OK
    exitflag: int         # DAQP's exit flag of the primary QP
    iterations: int


class TensionDistribution:
    """Solves (TD) for one robot size; holds the constant QP data so a cycle only fills J and mu."""

    def __init__(self, n: int, m: int, tension_min: float, tension_max: float,
                 reference: float | np.ndarray | None = None, fallback_weight: float = 1e-6,
                 equality_tolerance: float = 1e-6):
        if m <= n:
            raise ValueError(f'a fully constrained CDSM needs m > n cables, got n={n}, m={m}')
        if not (math.isfinite(tension_min) and math.isfinite(tension_max)) or not 0.0 <= tension_min < tension_max:
            raise ValueError(f'need 0 <= tension_min < tension_max, got {tension_min}, {tension_max}')
        self.n, self.m = n, m
        self.tension_min = float(tension_min)
        self.tension_max = float(tension_max)
        if reference is None:
            reference = tension_min + 0.1 * (tension_max - tension_min)
        self.reference = np.broadcast_to(np.asarray(reference, float), (m,)).copy()
        if np.any(self.reference < tension_min) or np.any(self.reference > tension_max):
            raise ValueError('tension reference must lie within the tension bounds')
        self.fallback_weight = float(fallback_weight)
        self.equality_tolerance = float(equality_tolerance)
        # Primary QP: variables tau0; first m bounds are simple bounds, then n equality rows.
        self._H = np.eye(m)
        self._f = -self.reference
        self._upper = np.concatenate([np.full(m, self.tension_max), np.zeros(n)])
        self._lower = np.concatenate([np.full(m, self.tension_min), np.zeros(n)])
        self._sense = np.concatenate([np.zeros(m), np.full(n, 5)]).astype(np.int32)
        # Fallback QP: simple bounds only (an empty constraint matrix).
        self._A_none = np.zeros((0, m))
        self._upper_box = np.full(m, self.tension_max)
        self._lower_box = np.full(m, self.tension_min)
        self._sense_box = np.zeros(m, dtype=np.int32)

    @classmethod
    def from_config(cls, robot, cfg: dict | None = None, path=None,
                    prefix: str = 'tension_distribution') -> 'TensionDistribution':
        """Build from a ``tension_distribution`` mapping; bounds default to robot.cables."""
        fields = Fields(cfg or {}, path, prefix)
        return cls.from_settings(robot, parse(TensionDistributionSettings, fields, sizes(robot)), fields)

    @classmethod
    def from_settings(cls, robot, settings: 'TensionDistributionSettings',
                      fields: Fields | None = None) -> 'TensionDistribution':
        """Build from validated settings; the rules that need the robot raise here, naming
        the field when ``fields`` (where they came from) is given."""
        fields = fields if fields is not None else Fields({}, None, 'tension_distribution')
        t_min = robot.cables.tension_min if settings.tension_min is None else settings.tension_min
        t_max = robot.cables.tension_max if settings.tension_max is None else settings.tension_max
        if t_max <= t_min:
            raise fields.error('tension_max', f'must exceed tension_min ({t_min}), got {t_max}')
        reference = settings.reference
        if reference is not None and (np.any(reference < t_min) or np.any(reference > t_max)):
            raise fields.error('reference', f'must lie within [{t_min}, {t_max}] N')
        return cls(robot.n, robot.m, t_min, t_max, reference, fallback_weight=settings.fallback_weight)

    def solve(self, J: np.ndarray, mu: np.ndarray) -> TensionResult:
        """Distribute joint torque mu (n,) over the cables of structure matrix J (n x m)."""
        self._upper[self.m:] = mu
        self._lower[self.m:] = mu
        x, _, exitflag, info = daqp.solve(self._H, self._f, J, self._upper, self._lower, self._sense)
        if exitflag in _DAQP_OPTIMAL:
            tau0 = np.minimum(np.maximum(x, self.tension_min), self.tension_max)  # strip solver tolerance
            # sqrt(v @ v): what np.linalg.norm computes for a vector, at a third of its cost
            gap = J @ tau0 - mu
            residual = math.sqrt(float(gap @ gap))
            scale = 1.0 + math.sqrt(float(mu @ mu))
            if residual <= self.equality_tolerance * scale:
                return TensionResult(tau0, TensionStatus.OK, residual, exitflag, info['iterations'])
        status = TensionStatus.INFEASIBLE if exitflag in (_DAQP_INFEASIBLE, *_DAQP_OPTIMAL) \
            else TensionStatus.SOLVER_ERROR
        tau0 = self.closest_bounded(J, mu)
        return TensionResult(tau0, status, float(np.linalg.norm(J @ tau0 - mu)), exitflag,
                             int(info['iterations']))

    def closest_bounded(self, J: np.ndarray, mu: np.ndarray) -> np.ndarray:
        """argmin ||J tau0 - mu||^2 + w ||tau0 - tau_ref||^2 over the tension box."""
        w = self.fallback_weight * max(1.0, float(np.sum(J * J)))
        H = J.T @ J + w * np.eye(self.m)
        f = -(J.T @ mu) - w * self.reference
        x, _, exitflag, _ = daqp.solve(H, f, self._A_none, self._upper_box, self._lower_box,
                                       self._sense_box)
        if exitflag not in _DAQP_OPTIMAL:  # cannot happen for a PD box QP; never return garbage
            x = self.reference.copy()
        return np.clip(x, self.tension_min, self.tension_max)


class SetpointRate:
    """tau0_d' for the low level: finite difference of consecutive set-points, low-pass filtered.

    The set-point is a function of measured q, q' (through mu), so a raw difference
    carries encoder noise divided by 4 ms; a first-order filter with time constant
    ``time_constant`` (0 disables) keeps the feed-forward usable.  The first sample
    after :meth:`reset` has rate 0 (no previous set-point)."""

    def __init__(self, m: int, time_constant: float = 0.0):
        if not (math.isfinite(time_constant) and time_constant >= 0.0):
            raise ValueError(f'time_constant must be >= 0, got {time_constant}')
        self.time_constant = float(time_constant)
        self._previous = None
        self.rate = np.zeros(m)

    def reset(self) -> None:
        self._previous = None
        self.rate[:] = 0.0

    def update(self, tau0: np.ndarray, dt: float) -> np.ndarray:
        if self._previous is not None and dt > 0.0:
            raw = (tau0 - self._previous) / dt
            if self.time_constant > 0.0:
                # exact discretisation of  T r' = raw - r  over dt (stable for any dt)
                alpha = 1.0 - math.exp(-dt / self.time_constant)
                self.rate += alpha * (raw - self.rate)
            else:
                self.rate[:] = raw
        self._previous = np.array(tau0, float)
        return self.rate.copy()


def sizes(robot) -> dict[str, int]:
    """Vector lengths of the controllers' schemas: n joints, m cables, p inertial parameters."""
    return {'n': robot.n, 'm': robot.m, 'p': robot.n_parameters}


@dataclass(frozen=True, kw_only=True)
class TensionDistributionSettings:
    """controllers.yaml ``tension_distribution`` (shared by every high-level law; a law's
    own section may override it)."""

    reference: np.ndarray | None = setting(
        'tau_ref of (TD): the tensions the QP stays nearest to (one value: every cable); '
        'default: tension_min + 10 % of the range', 'N', kind='vector', length='m', default=None)
    tension_min: float | None = setting(
        "lowest set-point; default the robot's cables.tension_bounds.min", 'N', nonnegative=True,
        default=None)
    tension_max: float | None = setting(
        "highest set-point; default the robot's cables.tension_bounds.max", 'N', positive=True,
        default=None)
    fallback_weight: float = setting(
        'weight of ||tau0 - tau_ref||^2 in the least-squares fallback when (17) is infeasible',
        positive=True, default=1e-6)
    capstan_mu: float | None = setting(
        "capstan coefficient in the structure matrix J(q; mu); null = the robot's; 0 ignores "
        'pulley friction', nonnegative=True, default=None)
    rate_filter_time_constant: float = setting(
        'first-order filter of the set-point rate tau0_d\' (a finite difference); 0 = none', 's',
        nonnegative=True, default=0.0)
