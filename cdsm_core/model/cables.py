"""Multi-segment cables with capstan friction at every bend (section 2.1, Appendix A).

Each cable i is an ordered list of attachment points A_ij, each fixed on a body
(0 = base, k = link k) at a position in that body's frame.  Point 1 is where the
input tension tau0_i enters (the load cell side); segment j joins A_ij and
A_i(j+1).  Per configuration this module computes

* segment vectors l_ij, unit vectors, lengths and the cable lengths l(q);
* contact angles phi_ij = acos(l^_i(j-1) . l^_ij) at interior points (A4);
* L (5): segment tensions tau = L tau0, T_ij = T_i(j-1) exp(-mu phi_ij);
* V (4): link wrenches from segment tensions, omega_T = -V^T tau;
* W (2): link wrenches -> joint torques (Gamma = W^T omega);
* J = -(V W)^T L (3), the n x m structure matrix.

Convention (ours, documented): wrenches are in base-frame axes, about each link
frame origin O_k, and W stacks Pinocchio's LOCAL_WORLD_ALIGNED joint Jacobians.
The paper expresses them in link frames; J is the same either way.

The capstan law assumes, as the paper does, that the drive pulls the cable in, so
tension falls away from the drive.  The hot path (:meth:`structure_matrix`, :meth:`cable_terms`)
computes l, dl/dq and J in one compiled pass without forming V and W (``_cable_kernel``);
:meth:`geometry` forms V, W and L with numpy, and the tests hold the two
together and against virtual work.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from cdsm_core.model._cable_kernel import cable_terms, chain_arrays, structure_matrices, support_matrix
from cdsm_core.config import Fields, parse, setting


@dataclass
class CableGeometry:
    """Everything cable-related at one configuration."""

    points: np.ndarray           # (P, 3) attachment points in the base frame
    segment_vectors: np.ndarray  # (S, 3) l_ij, from A_ij to A_i(j+1)
    segment_lengths: np.ndarray  # (S,)
    unit_vectors: np.ndarray     # (S, 3)
    contact_angles: np.ndarray   # (P,) phi_ij (A4); zero at each cable's end points
    cable_lengths: np.ndarray    # (m,)
    L: np.ndarray                # (S, m) of (5)
    V: np.ndarray                # (S, 6p) of (4)
    W: np.ndarray                # (6p, n) of (2)
    J: np.ndarray                # (n, m) of (3)


class CableModel:
    """Constant description of the cable routing; per-configuration work in methods."""

    def __init__(self, names: list[str], points: list[list[tuple[int, np.ndarray]]], mu: float,
                 tension_min: float, tension_max: float, n_bodies: int, stiffness: float | None = None,
                 breaking_load: float | None = None):
        self.names = list(names)
        self.m = len(names)
        self.mu = float(mu)
        self.tension_min = float(tension_min)
        self.tension_max = float(tension_max)
        # minimum breaking load of one cable with its terminations [N] (CableSettings); None:
        # not stated (a model built by hand), so no tension limit can be checked against it
        self.breaking_load = None if breaking_load is None else float(breaking_load)
        self.stiffness = stiffness
        self.n_links = n_bodies - 1
        self.point_body = np.array([body for cable in points for body, _ in cable], dtype=int)
        self.point_local = np.array([xyz for cable in points for _, xyz in cable], dtype=float)
        self.points_per_cable = np.array([len(cable) for cable in points], dtype=int)
        self.point_start = np.concatenate([[0], np.cumsum(self.points_per_cable)[:-1]])
        segment_start, segment_cable = [], []
        for i, (first, count) in enumerate(zip(self.point_start, self.points_per_cable)):
            segment_start.extend(range(first, first + count - 1))
            segment_cable.extend([i] * (count - 1))
        self.segment_a = np.array(segment_start, dtype=int)   # point index of A_ij
        self.segment_b = self.segment_a + 1                    # point index of A_i(j+1)
        self.segment_cable = np.array(segment_cable, dtype=int)
        self.n_points = len(self.point_body)
        self.n_segments = len(self.segment_a)
        self.segments_per_cable = self.points_per_cable - 1
        self.segment_first = np.concatenate([[0], np.cumsum(self.segments_per_cable)[:-1]])
        # A segment whose predecessor is in the same cable bends at its start point.
        self.segment_has_bend = np.ones(self.n_segments, dtype=bool)
        self.segment_has_bend[self.segment_first] = False
        self._bend_mask = self.segment_has_bend.astype(float)
        self._first_of_segment = np.repeat(self.segment_first, self.segments_per_cable)
        self._point_local_h = np.hstack([self.point_local, np.ones((self.n_points, 1))])
        bodies = n_bodies
        self._point_pick = (np.arange(self.n_points)[:, None] * 4 * bodies
                            + 4 * self.point_body[:, None] + np.arange(3)).ravel()
        self._model = None
        self._last_key = None
        self._last_terms = None

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_fields(cls, fields: Fields, body_names: list[str], n: int) -> 'CableModel':
        return cls.from_settings(parse(CableSettings, fields), fields, body_names, n)

    @classmethod
    def from_settings(cls, settings: 'CableSettings', fields: Fields, body_names: list[str],
                      n: int) -> 'CableModel':
        """From validated settings; ``fields`` (where they came from) names the field of a
        rule that needs the links (body names, enough cables)."""
        routing = fields.sections('routing')
        if len(settings.routing) < n + 1:
            raise fields.error('routing', f'a fully constrained {n}-DOF CDSM needs at least '
                               f'n + 1 = {n + 1} cables, has {len(settings.routing)}')
        names, points = [], []
        for cable, cable_fields in zip(settings.routing, routing):
            names.append(cable.name)
            parsed = []
            for point, point_fields in zip(cable.points, cable_fields.sections('points')):
                if point.body not in body_names:
                    raise point_fields.error('body', f'no body named {point.body!r} '
                                                     f'(bodies: {", ".join(body_names)})')
                parsed.append((body_names.index(point.body), point.xyz))
            points.append(parsed)
        if len(set(names)) != len(names):
            raise fields.error('routing', f'cable names must be unique, got {names}')
        bounds = settings.tension_bounds
        return cls(names, points, settings.friction_coefficient, bounds.min, bounds.max, len(body_names),
                   settings.stiffness, settings.breaking_load)

    def bind(self, model: pin.Model) -> None:
        """Precompute which joints move each body (body k is carried by joint k)."""
        self._model = model
        support = support_matrix(model)
        if support.shape[0] != self.n_links + 1:
            raise ValueError(f'the model has {support.shape[0] - 1} bodies, the routing {self.n_links}')
        self._support = support
        # The revolute chain for the compiled kernel: joint placements, axis index, parent.
        self._placements, self._axes, self._parents = chain_arrays(model)
        # +1 where only the first end's body moves with the joint, -1 where only the second's.
        self._support_diff = (support[self.point_body[self.segment_a]]
                              - support[self.point_body[self.segment_b]]).T  # (n, S)

    # ------------------------------------------------------------------ per configuration
    def _points(self, data: pin.Data) -> np.ndarray:
        """Attachment points in the base frame, (P, 3)."""
        # Transform every point by every body's placement in one matmul, then pick each
        # point's own body: cheaper than per-point indexing of 3x3 blocks.
        homogeneous = np.array([placement.homogeneous for placement in data.oMi])
        every = self._point_local_h @ homogeneous.reshape(-1, 4).T
        return every.ravel()[self._point_pick].reshape(-1, 3)

    def _segments(self, points: np.ndarray):
        vectors = (points[1:] - points[:-1])[self.segment_a]
        lengths = np.sqrt((vectors * vectors).sum(axis=1))
        if lengths.min() < 1e-12:
            raise ValueError('a cable segment has zero length: two consecutive attachment points coincide')
        return vectors, lengths, vectors / lengths[:, None]

    def _bend_angles(self, unit: np.ndarray) -> np.ndarray:
        """Contact angle (A4) at the start point of each segment (0 for a cable's first)."""
        angles = np.zeros(self.n_segments)
        cosines = (unit[:-1] * unit[1:]).sum(axis=1)
        angles[1:] = np.arccos(np.clip(cosines, -1.0, 1.0))
        return angles * self._bend_mask

    def _friction_factors(self, unit: np.ndarray, mu: float) -> np.ndarray:
        """T_ij / tau0_i = exp(-mu * sum of contact angles from the drive to segment j)."""
        if mu == 0.0:
            return np.ones(self.n_segments)
        cumulative = np.cumsum(self._bend_angles(unit))
        return np.exp(-mu * (cumulative - cumulative[self._first_of_segment]))

    def lengths(self, model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
        """l(q): cable lengths between first and last attachment points."""
        return self.cable_terms(q, 0.0)[0]

    def cable_terms(self, q: np.ndarray, mu: float | None = None):
        """(l(q), dl/dq (m x n), J(q) (n x m)) in one compiled pass (``_cable_kernel``).

        A control cycle asks for them several times at one q (J for the tension
        distribution, dl/dq for the cable rate), so the last result is kept and handed
        out again (as copies: callers may modify what they get)."""
        q = np.asarray(q, dtype=float)
        mu = float(self.mu if mu is None else mu)
        key = (q.tobytes(), mu)
        if self._last_key == key:
            return tuple(array.copy() for array in self._last_terms)
        n = len(self._parents) - 1
        lengths = np.empty(self.m)
        dl = np.empty((self.m, n))
        J = np.empty((n, self.m))
        if not cable_terms(q, self._placements, self._axes, self._parents,
                           self._support, self.point_body, self.point_local, self.segment_a,
                           self.segment_cable, self.segment_has_bend, mu, lengths, dl, J):
            raise ValueError('a cable segment has zero length: two consecutive attachment points coincide')
        self._last_key, self._last_terms = key, (lengths, dl, J)
        return lengths.copy(), dl.copy(), J.copy()

    def structure_matrix(self, model: pin.Model, data: pin.Data, q: np.ndarray,
                         mu: float | None = None) -> np.ndarray:
        """J = -(V W)^T L (3), compiled (no V, W formed; see :meth:`geometry` for those)."""
        return self.cable_terms(q, mu)[2]

    def structure_matrices(self, Q: np.ndarray, mu: float | None = None,
                           out: np.ndarray | None = None) -> np.ndarray:
        """J(q) of :meth:`structure_matrix` for every row of Q (N, n): (N, n, m), one compiled
        call for all rows (into ``out`` if given)."""
        Q = np.ascontiguousarray(np.atleast_2d(np.asarray(Q, dtype=float)))
        mu = float(self.mu if mu is None else mu)
        if out is None:
            out = np.empty((Q.shape[0], Q.shape[1], self.m))
        bad = structure_matrices(Q, self._placements, self._axes, self._parents, self._support,
                                 self.point_body, self.point_local, self.segment_a, self.segment_cable,
                                 self.segment_has_bend, mu, self.m, out)
        if bad >= 0:
            raise ValueError(f'a cable segment has zero length at row {bad}: two consecutive attachment '
                             'points coincide')
        return out

    def _structure_from_data(self, data: pin.Data, mu: float):
        points = self._points(data)
        vectors, lengths, unit = self._segments(points)
        # Unit tension in segment s pulls A_ij along +u and A_i(j+1) along -u.  Both
        # forces lie on one line, so about the base origin they are the same line
        # wrench w = [u; p_a x u] with opposite signs; data.J (spatial velocities at
        # the base origin) turns it into joint torques on the joints carrying each end.
        p = points[self.segment_a]
        moment = np.empty_like(unit)
        moment[:, 0] = p[:, 1] * unit[:, 2] - p[:, 2] * unit[:, 1]
        moment[:, 1] = p[:, 2] * unit[:, 0] - p[:, 0] * unit[:, 2]
        moment[:, 2] = p[:, 0] * unit[:, 1] - p[:, 1] * unit[:, 0]
        jacobian = data.J.reshape(6, -1)
        per_segment = (jacobian[:3].T @ unit.T + jacobian[3:].T @ moment.T) * self._support_diff
        factors = self._friction_factors(unit, mu)
        J = np.add.reduceat(per_segment * factors, self.segment_first, axis=1)
        return J, points, vectors, lengths, unit, factors

    def geometry(self, model: pin.Model, data: pin.Data, q: np.ndarray,
                 mu: float | None = None) -> CableGeometry:
        """All cable quantities, with V and W formed explicitly as in the paper."""
        mu = self.mu if mu is None else mu
        pin.computeJointJacobians(model, data, q)
        J, points, vectors, lengths, unit, factors = self._structure_from_data(data, mu)
        L = np.zeros((self.n_segments, self.m))
        L[np.arange(self.n_segments), self.segment_cable] = factors
        p = self.n_links
        W = np.vstack([pin.getJointJacobian(model, data, k, pin.LOCAL_WORLD_ALIGNED)
                       for k in range(1, p + 1)])
        origins = np.array([data.oMi[k].translation for k in range(p + 1)])
        # G = -V^T: column s is the wrench (force, moment about O_k) of unit tension in
        # segment s on every link; the base rows are dropped.
        G = np.zeros((6 * (p + 1), self.n_segments))
        columns = np.arange(self.n_segments)[:, None]
        for end, sign in ((self.segment_a, 1.0), (self.segment_b, -1.0)):
            body = self.point_body[end]
            force = sign * unit
            moment = np.cross(points[end] - origins[body], force)
            rows = 6 * body[:, None] + np.arange(6)
            G[rows, columns] += np.hstack([force, moment])
        V = -G[6:].T
        bends = self._bend_angles(unit)
        contact = np.zeros(self.n_points)
        contact[self.segment_a[self.segment_has_bend]] = bends[self.segment_has_bend]
        return CableGeometry(points=points, segment_vectors=vectors, segment_lengths=lengths,
                             unit_vectors=unit, contact_angles=contact,
                             cable_lengths=np.add.reduceat(lengths, self.segment_first),
                             L=L, V=V, W=W, J=J)


# ---------------------------------------------------------------------- robot.yaml ``cables``
@dataclass(frozen=True, kw_only=True)
class AttachmentPoint:
    body: str = setting("the body the point is fixed to: base or a link's name", kind='string')
    xyz: np.ndarray = setting("the point in that body's frame", 'm', kind='vector', length=3)


@dataclass(frozen=True, kw_only=True)
class CableRouting:
    name: str = setting('cable name (unique)', kind='string')
    points: tuple = setting('attachment points from the drive end to the last link (at least two)',
                            kind='sections', schema=AttachmentPoint)

    def check(self, fields: Fields) -> None:
        if len(self.points) < 2:
            raise fields.error('points', f'a cable needs at least two attachment points, has {len(self.points)}')


@dataclass(frozen=True, kw_only=True)
class TensionBounds:
    min: float = setting('tau_min: lowest tension the hardware allows', 'N', positive=True)
    max: float = setting('tau_max: highest tension the hardware allows', 'N', positive=True)

    def check(self, fields: Fields) -> None:
        if self.max <= self.min:
            raise fields.error('max', f'must exceed min ({self.min}), got {self.max}')


@dataclass(frozen=True, kw_only=True)
class CableSettings:
    friction_coefficient: float = setting('capstan coefficient mu of (A4)', nonnegative=True)
    tension_bounds: TensionBounds = setting('tension bounds', kind='section', schema=TensionBounds)
    stiffness: float | None = setting('cable stiffness k (the plant and the damping estimate)', 'N/m',
                                      positive=True, default=None)
    breaking_load: float = setting(
        'minimum breaking load of one cable with its terminations; the drives\' tension limit '
        '(hardware_node tension_limit) must stay below it by the safety factor '
        'BREAKING_LOAD_FACTOR of cdsm_core/runtime/drive_supervisor.py', 'N', positive=True,
        reason='the one physical ceiling on a tension: the safety settings are checked against it '
               '(cdsm_core/runtime/drive_supervisor.py SupervisorSettings.check_bounds)')
    routing: tuple = setting('one entry per cable', kind='sections', schema=CableRouting)

    def check(self, fields: Fields) -> None:
        if self.breaking_load <= self.tension_bounds.max:
            raise fields.error('breaking_load', f'must exceed tension_bounds.max ({self.tension_bounds.max} N): '
                                                f'the planner would ask for tensions that break a cable, '
                                                f'got {self.breaking_load}')
