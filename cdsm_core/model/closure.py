"""Force closure: can strictly positive, bounded cable tensions produce a joint torque?

The margin of a torque mu at J is the largest t such that some tau0 with
J tau0 = mu lies in [tau_min + t, tau_max - t]: t > 0 means strictly inside the
bounds.  Checking the corners of a torque box around mu checks the whole box
(the feasible torque set is convex).  A linear programme (HiGHS) answers exactly;
this is an offline design check, not the per-cycle tension distribution.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog

from cdsm_core.config import setting


@dataclass(frozen=True, kw_only=True)
class ClosureSettings:
    """experiment.yaml ``closure``: what `cdsm report` checks along the path."""

    torque_box: np.ndarray = setting('half widths of the joint-torque box around the nominal torque that '
                                     'must stay force-closed', 'N m', kind='vector', length='n',
                                     nonnegative=True)


def tension_margin(J: np.ndarray, mu: np.ndarray, tension_min: float, tension_max: float) -> float:
    n, m = J.shape
    cost = np.zeros(m + 1)
    cost[-1] = -1.0
    A_ub = np.vstack([np.hstack([-np.eye(m), np.ones((m, 1))]), np.hstack([np.eye(m), np.ones((m, 1))])])
    b_ub = np.concatenate([-tension_min * np.ones(m), tension_max * np.ones(m)])
    result = linprog(cost, A_ub=A_ub, b_ub=b_ub, A_eq=np.hstack([J, np.zeros((n, 1))]), b_eq=mu,
                     bounds=[(None, None)] * (m + 1), method='highs')
    return float(result.x[-1]) if result.status == 0 else -np.inf


def box_margin(J, mu, tension_min, tension_max, box) -> float:
    """The smallest margin over the corners of mu +- box (per-joint half widths)."""
    box = np.asarray(box, float)
    corners = itertools.product(*[(-b, b) if b > 0 else (0.0,) for b in box])
    return min(tension_margin(J, mu + np.asarray(c), tension_min, tension_max) for c in corners)


def path_closure(robot, table: dict, box, step: int = 1) -> dict:
    """Margins along a sampled trajectory (from JointTrajectory.table) for the nominal torque."""
    margins, times = [], []
    bounds = (robot.cables.tension_min, robot.cables.tension_max)
    for i in range(0, len(table['t']), step):
        q, dq, ddq = table['q'][i], table['dq'][i], table['ddq'][i]
        mu = robot.inverse_dynamics(q, dq, ddq)
        margins.append(box_margin(robot.structure_matrix(q), mu, *bounds, box))
        times.append(table['t'][i])
    margins = np.array(margins)
    return {'t': np.array(times), 'margin': margins, 'min_margin': float(margins.min()),
            'worst_time': float(times[int(np.argmin(margins))])}
