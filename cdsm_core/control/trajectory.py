"""The experiment's end-effector path and its joint-space trajectory (section 6.2.1).

Path: a circular arc P0 -> P1 (radius R, central angle psi) with a cubic
arc-length profile, then the tangent straight line P1 -> P2 with a trapezoidal
velocity profile, then a hold at the plugging position P2.  The plug axis angle
phi follows a cubic from phi0 to phi1 along the arc and stays at phi1 on the line
(the plug moves along its own axis into the port).  Inverse kinematics turns the
planar pose (x, z, phi) into q_d, q_d', q_d''.

q_d and q_d' are continuous; q_d'' jumps where the paper's profiles do (cubic
ends and trapezoid corners), which is why the paper sees a transient at 5-6 s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cdsm_core.config import ConfigError, Fields, load_yaml


@dataclass(frozen=True)
class PathSpec:
    radius: float           # R [m]
    central_angle: float    # psi [rad]
    phi0: float             # plug angle at P0 [rad]
    phi1: float             # plug angle at P1 and along the line [rad]
    plug_position: np.ndarray  # P2 (x, z) in the plane of motion [m]
    line_length: float      # |P1 P2| [m]
    arc_duration: float     # the arc-to-line switch time [s]
    line_duration: float    # [s]
    line_accel_fraction: float  # share of the line time spent accelerating (and decelerating)
    hold_duration: float    # time at P2 after the line [s]
    initial_offset: np.ndarray  # q(0) - q_d(0) [rad]
    ik_seed: np.ndarray     # joint guess near P0 that picks the elbow branch

    @classmethod
    def from_fields(cls, fields: Fields, n: int) -> 'PathSpec':
        spec = cls(radius=fields.number('radius', positive=True),
                   central_angle=fields.number('central_angle', positive=True),
                   phi0=fields.number('phi0'), phi1=fields.number('phi1'),
                   plug_position=fields.vector('plug_position', 2),
                   line_length=fields.number('line_length', positive=True),
                   arc_duration=fields.number('arc_duration', positive=True),
                   line_duration=fields.number('line_duration', positive=True),
                   line_accel_fraction=fields.number('line_accel_fraction', 0.25, positive=True),
                   hold_duration=fields.number('hold_duration', 0.0, nonnegative=True),
                   initial_offset=fields.vector('initial_offset', n, 0.15),
                   ik_seed=fields.vector('ik_seed', n))
        if spec.line_accel_fraction > 0.5:
            raise fields.error('line_accel_fraction', 'must be at most 0.5')
        return spec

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

    @property
    def start_position(self) -> np.ndarray:
        """P0."""
        angle = self.phi1 - math.pi / 2 - self.central_angle
        return self.arc_centre + self.radius * np.array([math.cos(angle), math.sin(angle)])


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


class Path:
    """The planar end-effector reference (x, z, phi) and its first two derivatives."""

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
        self.path = Path(spec)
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


def load_path(path, robot) -> JointTrajectory:
    fields = Fields(load_yaml(path), path)
    return JointTrajectory(robot, PathSpec.from_fields(fields.section('trajectory'), robot.n))
