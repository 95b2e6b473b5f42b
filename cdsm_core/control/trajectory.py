"""The experiment's reference q_d(t), q_d'(t), q_d''(t): two kinds, chosen by ``trajectory.type``.

``plug_path`` (the default; section 6.2.1, needs the 3-DOF arm): the end-effector path.
A circular arc P0 -> P1 (radius R, central angle psi) with a cubic arc-length profile,
then the tangent straight line P1 -> P2 with a trapezoidal velocity profile, then a hold
at the plugging position P2.  The plug axis angle phi follows a cubic from phi0 to phi1
along the arc and stays at phi1 on the line (the plug moves along its own axis into the
port).  Inverse kinematics turns the planar pose (x, z, phi) into q_d, q_d', q_d''.
q_d and q_d' are continuous; q_d'' jumps where the paper's profiles do (cubic ends and
trapezoid corners), which is why the paper sees a transient at 5-6 s.

``joint_via_points`` (any n): a joint-space path through via points q_k at times t_k,
quintic (fifth-order) polynomial segments between them, then a hold at the last point:

* ``interpolation: rest_to_rest`` -- point to point: every segment starts and ends with
  q' = q'' = 0 (the minimum-jerk profile q_k + (q_k+1 - q_k)(10 s^3 - 15 s^4 + 6 s^5));
* ``interpolation: smooth`` -- through the via points without stopping: each segment is
  the quintic Hermite polynomial matching (q, q', q'') at both of its knots, so q_d, q_d'
  and q_d'' are continuous (C2); the knot rates are those of the C2 cubic spline through
  the points with q' = 0 at both ends, except that q' = q'' = 0 at the first and last
  point (the run starts and ends at rest).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cdsm_core.config import ConfigError, Fields, load_yaml, parse, setting

TRAJECTORY_TYPES = ('plug_path', 'joint_via_points')
INTERPOLATIONS = ('smooth', 'rest_to_rest')
EXPERIMENT_SECTIONS = ('trajectory', 'closure')


@dataclass(frozen=True, kw_only=True)
class PathSpec:
    """experiment.yaml ``trajectory`` of type ``plug_path``: the path of section 6.2.1."""

    radius: float = setting('R, the arc radius', 'm', positive=True)
    central_angle: float = setting('psi, the arc angle', 'rad', positive=True)
    phi0: float = setting('plug angle at P0', 'rad')
    phi1: float = setting('plug angle at P1 and along the line (the port axis)', 'rad')
    plug_position: np.ndarray = setting('P2 (x, z) in the plane of motion', 'm', kind='vector', length=2)
    line_length: float = setting('|P1 P2|, the plugging stroke', 'm', positive=True)
    arc_duration: float = setting('the arc-to-line switch time', 's', positive=True)
    line_duration: float = setting('time along the line', 's', positive=True)
    line_accel_fraction: float = setting('share of the line time spent accelerating (and braking)',
                                         positive=True, hi=0.5, default=0.25)
    hold_duration: float = setting('time at P2 after the line', 's', nonnegative=True, default=0.0)
    initial_offset: np.ndarray = setting('q(0) - q_d(0) (one value: every joint)', 'rad', kind='vector',
                                         length='n', default=0.15)
    ik_seed: np.ndarray = setting('joint guess near P0 that picks the elbow branch', 'rad', kind='vector',
                                  length='n')

    @classmethod
    def from_fields(cls, fields: Fields, n: int) -> 'PathSpec':
        return parse(cls, fields, {'n': n}, ignored=('type',))

    @property
    def duration(self) -> float:
        return self.arc_duration + self.line_duration + self.hold_duration

    @property
    def line_direction(self) -> np.ndarray:
        return np.array([math.cos(self.phi1), math.sin(self.phi1)])

    @property
    def pre_plug_position(self) -> np.ndarray:
        """P1."""
        return self.plug_position - self.line_length * self.line_direction

    @property
    def arc_centre(self) -> np.ndarray:
        """The arc turns counter-clockwise into the line, so its centre is left of the line."""
        normal = np.array([-math.sin(self.phi1), math.cos(self.phi1)])
        return self.pre_plug_position + self.radius * normal


def _cubic(t: float, duration: float, start: float, end: float) -> tuple[float, float, float]:
    """Rest-to-rest cubic: value, rate, acceleration."""
    tau = min(max(t / duration, 0.0), 1.0)
    delta = end - start
    if t < 0.0 or t > duration:
        return (start if t < 0.0 else end), 0.0, 0.0
    return (start + delta * (3 * tau ** 2 - 2 * tau ** 3),
            delta * (6 * tau - 6 * tau ** 2) / duration,
            delta * (6 - 12 * tau) / duration ** 2)


def _trapezoid(t: float, duration: float, length: float, accel_fraction: float) -> tuple[float, float, float]:
    """Trapezoidal velocity profile: distance, speed, acceleration."""
    if t <= 0.0:
        return 0.0, 0.0, 0.0
    if t >= duration:
        return length, 0.0, 0.0
    ta = accel_fraction * duration
    v_max = length / (duration - ta)
    a = v_max / ta
    if t < ta:
        return 0.5 * a * t ** 2, a * t, a
    if t <= duration - ta:
        return 0.5 * a * ta ** 2 + v_max * (t - ta), v_max, 0.0
    remaining = duration - t
    return length - 0.5 * a * remaining ** 2, a * remaining, -a


class EndEffectorPath:
    """The planar end-effector reference (x, z, phi) and its first two derivatives (named so
    as not to shadow pathlib.Path)."""

    def __init__(self, spec: PathSpec):
        self.spec = spec

    def pose(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = self.spec
        if t < s.arc_duration:
            arc, arc_rate, arc_accel = _cubic(t, s.arc_duration, 0.0, s.radius * s.central_angle)
            angle0 = s.phi1 - math.pi / 2 - s.central_angle
            theta = angle0 + arc / s.radius
            d_theta = arc_rate / s.radius
            dd_theta = arc_accel / s.radius
            c, si = math.cos(theta), math.sin(theta)
            position = s.arc_centre + s.radius * np.array([c, si])
            velocity = s.radius * d_theta * np.array([-si, c])
            acceleration = s.radius * (dd_theta * np.array([-si, c]) - d_theta ** 2 * np.array([c, si]))
            phi, d_phi, dd_phi = _cubic(t, s.arc_duration, s.phi0, s.phi1)
        else:
            dist, speed, accel = _trapezoid(t - s.arc_duration, s.line_duration, s.line_length,
                                            s.line_accel_fraction)
            u = s.line_direction
            position = s.pre_plug_position + dist * u
            velocity = speed * u
            acceleration = accel * u
            phi, d_phi, dd_phi = s.phi1, 0.0, 0.0
        return (np.array([position[0], position[1], phi]),
                np.array([velocity[0], velocity[1], d_phi]),
                np.array([acceleration[0], acceleration[1], dd_phi]))


class IKError(RuntimeError):
    pass


class JointTrajectory:
    """q_d(t), q_d'(t), q_d''(t) by inverse kinematics of the planar path.

    Newton's method on (x, z, phi), warm-started from the previous solution, keeps
    the elbow branch picked by ``ik_seed``.  Velocities solve J q' = x'; the
    accelerations solve J q'' = x'' - J' q' with J' q' by a central difference."""

    def __init__(self, robot, spec: PathSpec):
        if robot.n != 3:
            raise ConfigError('trajectory', f'the planar (x, z, phi) path needs a 3-DOF arm, '
                              f'robot has n = {robot.n}')
        self.robot = robot
        self.spec = spec
        self.path = EndEffectorPath(spec)
        self.duration = spec.duration
        self._q_guess = self.solve_position(self.path.pose(0.0)[0], np.asarray(spec.ik_seed, float))
        self.q0 = self._q_guess.copy()

    def solve_position(self, pose: np.ndarray, guess: np.ndarray, tol: float = 1e-12,
                       max_iter: int = 50) -> np.ndarray:
        q = np.array(guess, dtype=float)
        for _ in range(max_iter):
            error = pose - self.robot.end_effector_planar(q)
            error[2] = (error[2] + math.pi) % (2 * math.pi) - math.pi
            if float(error @ error) < tol ** 2:
                return q
            jac = self.robot.end_effector_planar_jacobian(q)
            step = np.linalg.solve(jac, error)
            q += np.clip(step, -0.3, 0.3)
        raise IKError(f'inverse kinematics did not converge for pose {pose} (residual {error})')

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, q_d', q_d'') at time t (clamped to [0, duration])."""
        t = min(max(float(t), 0.0), self.duration)
        pose, velocity, acceleration = self.path.pose(t)
        q = self.solve_position(pose, self._q_guess)
        self._q_guess = q
        jac = self.robot.end_effector_planar_jacobian(q)
        dq = np.linalg.solve(jac, velocity)
        h = 1e-6
        jac_dot_dq = (self.robot.end_effector_planar_jacobian(q + h * dq)
                      - self.robot.end_effector_planar_jacobian(q - h * dq)) @ dq / (2 * h)
        ddq = np.linalg.solve(jac, acceleration - jac_dot_dq)
        return q, dq, ddq

    def table(self, dt: float) -> dict[str, np.ndarray]:
        """The whole trajectory sampled every dt: t, q_d, dq_d, ddq_d, pose."""
        times = np.arange(0.0, self.duration + 0.5 * dt, dt)
        q, dq, ddq, pose = [], [], [], []
        self._q_guess = self.q0.copy()
        for t in times:
            a, b, c = self.sample(t)
            q.append(a), dq.append(b), ddq.append(c)
            pose.append(self.path.pose(t)[0])
        return {'t': times, 'q': np.array(q), 'dq': np.array(dq), 'ddq': np.array(ddq),
                'pose': np.array(pose)}


# ---------------------------------------------------------------------- joint-space via points
@dataclass(frozen=True, kw_only=True)
class JointViaPointSpec:
    """experiment.yaml ``trajectory`` of type ``joint_via_points``: any n-DOF robot."""

    times: np.ndarray = setting('t_k of the via points, t_0 = 0 < t_1 < ...', 's', kind='vector')
    points: np.ndarray = setting('joint positions q_k at t_k, one vector of n per via point', 'rad',
                                 kind='vectors', length='n')
    interpolation: str = setting('smooth: C2 through the points; rest_to_rest: stop at each', kind='string',
                                 choices=INTERPOLATIONS, default='smooth')
    hold_duration: float = setting('time at the last point after t_K-1', 's', nonnegative=True, default=0.0)
    initial_offset: np.ndarray = setting('q(0) - q_d(0) (one value: every joint)', 'rad', kind='vector',
                                         length='n', default=0.0)

    @classmethod
    def from_fields(cls, fields: Fields, n: int) -> 'JointViaPointSpec':
        return parse(cls, fields, {'n': n}, ignored=('type',))

    def check(self, fields: Fields) -> None:
        times = self.times
        if times.size < 2:
            raise fields.error('times', f'needs at least 2 via points, has {times.size}')
        if times[0] != 0.0:
            raise fields.error('times', f'must start at 0 (the run starts at the first point), '
                                        f'got {times[0]:g}')
        steps = np.diff(times)
        if np.any(steps <= 0.0):
            k = int(np.argmax(steps <= 0.0)) + 1
            raise fields.error('times', f'must be strictly increasing: times[{k}] = {times[k]:g} '
                                        f'after times[{k - 1}] = {times[k - 1]:g}')
        if len(self.points) != times.size:
            raise fields.error('points', f'has {len(self.points)} via points, times has {times.size}')

    @property
    def duration(self) -> float:
        return float(self.times[-1]) + self.hold_duration


def _quintic_coefficients(p0, v0, a0, p1, v1, a1, h):
    """c_0..c_5 of p(s) = sum c_i s^i, s = (t - t_0)/h on [0, 1], matching position, rate
    and acceleration at both ends (quintic Hermite); each c_i has the shape of p0."""
    delta = p1 - p0
    return np.stack([p0, v0 * h, 0.5 * a0 * h ** 2,
                     10.0 * delta - (6.0 * v0 + 4.0 * v1) * h - 0.5 * (3.0 * a0 - a1) * h ** 2,
                     -15.0 * delta + (8.0 * v0 + 7.0 * v1) * h + 0.5 * (3.0 * a0 - 2.0 * a1) * h ** 2,
                     6.0 * delta - 3.0 * (v0 + v1) * h - 0.5 * (a0 - a1) * h ** 2])


class JointViaPointTrajectory:
    """q_d(t), q_d'(t), q_d''(t) through joint-space via points (``type: joint_via_points``).

    Any number of joints.  Quintic segments (module docstring); before 0 and after the
    last point the reference rests at the first / last point.  The same interface as
    :class:`JointTrajectory`: ``q0``, ``duration``, ``spec.initial_offset``, ``sample``,
    ``table``."""

    def __init__(self, robot, spec: JointViaPointSpec):
        if spec.points.shape[1] != robot.n:
            raise ConfigError('trajectory.points', f'via points have {spec.points.shape[1]} joints, '
                              f'the robot has n = {robot.n}')
        self.robot = robot
        self.spec = spec
        self.duration = spec.duration
        self.q0 = spec.points[0].copy()
        times, points = spec.times, spec.points
        if spec.interpolation == 'rest_to_rest':
            rates = np.zeros_like(points)
            accelerations = np.zeros_like(points)
        else:
            from scipy.interpolate import CubicSpline
            spline = CubicSpline(times, points, axis=0, bc_type='clamped')
            rates = spline(times, 1)
            accelerations = spline(times, 2)
            rates[[0, -1]] = 0.0
            accelerations[[0, -1]] = 0.0
        self.knot_rates = rates
        self.knot_accelerations = accelerations
        h = np.diff(times)[:, None]
        # (K - 1, 6, n): one quintic per segment and joint
        self._coefficients = np.transpose(_quintic_coefficients(
            points[:-1], rates[:-1], accelerations[:-1], points[1:], rates[1:],
            accelerations[1:], h), (1, 0, 2))
        self._h = h[:, 0]

    def _evaluate(self, t: np.ndarray):
        times = self.spec.times
        t = np.clip(np.asarray(t, float), 0.0, times[-1])
        segment = np.clip(np.searchsorted(times, t, side='right') - 1, 0, len(times) - 2)
        h = self._h[segment][:, None]
        s = ((t - times[segment]) / self._h[segment])[:, None]
        c = self._coefficients[segment]                      # (N, 6, n)
        q = c[:, 0] + s * (c[:, 1] + s * (c[:, 2] + s * (c[:, 3] + s * (c[:, 4] + s * c[:, 5]))))
        dq = (c[:, 1] + s * (2 * c[:, 2] + s * (3 * c[:, 3] + s * (4 * c[:, 4] + s * 5 * c[:, 5])))) / h
        ddq = (2 * c[:, 2] + s * (6 * c[:, 3] + s * (12 * c[:, 4] + s * 20 * c[:, 5]))) / h ** 2
        end = t >= times[-1]
        q[end] = self.spec.points[-1]                        # the hold: exactly the last point
        dq[end] = 0.0
        ddq[end] = 0.0
        return q, dq, ddq

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, q_d', q_d'') at time t (clamped to [0, duration])."""
        q, dq, ddq = self._evaluate(np.array([min(max(float(t), 0.0), self.duration)]))
        return q[0], dq[0], ddq[0]

    def table(self, dt: float) -> dict[str, np.ndarray]:
        """The whole trajectory sampled every dt: t, q_d, dq_d, ddq_d, pose (x, z, phi of q_d)."""
        times = np.arange(0.0, self.duration + 0.5 * dt, dt)
        q, dq, ddq = self._evaluate(times)
        pose = np.array([self.robot.end_effector_planar(row) for row in q])
        return {'t': times, 'q': q, 'dq': dq, 'ddq': ddq, 'pose': pose}


def load_path(path, robot) -> JointTrajectory | JointViaPointTrajectory:
    """The experiment file's ``trajectory`` section as a joint-space reference for ``robot``.

    ``trajectory.type``: ``plug_path`` (default, section 6.2.1) or ``joint_via_points``."""
    fields = Fields(load_yaml(path), path)
    for key in fields.data:         # the file's sections: this one, and closure (cdsm report)
        if key not in EXPERIMENT_SECTIONS:
            raise fields.error(str(key), f'unknown section (expected one of: {", ".join(EXPERIMENT_SECTIONS)})')
    section = fields.section('trajectory')
    kind = section.string('type', 'plug_path', choices=TRAJECTORY_TYPES)
    if kind == 'joint_via_points':
        return JointViaPointTrajectory(robot, JointViaPointSpec.from_fields(section, robot.n))
    if robot.n != 3:
        raise section.error('type', f'plug_path (the planar (x, z, phi) path of section 6.2.1) needs '
                                    f'a 3-DOF arm, the robot has n = {robot.n}: use type: joint_via_points')
    return JointTrajectory(robot, PathSpec.from_fields(section, robot.n))
