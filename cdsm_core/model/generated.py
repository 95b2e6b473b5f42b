"""A generated family: planar hyper-redundant CDSMs of n links and 2n cables.

The paper's future work (section 7) and our scaling test bed.  Link k carries an
antagonistic cable pair that crosses joints 1..k, one cable on each side, through
a guide pair at every joint (radius r, 0.6 r along the link).  Near the straight
configuration J is block upper-triangular with opposite signs on the diagonal, so
the arm is force-closed there.

Joint limits (every joint alike; test/model/test_joint_limits.py checks them for small n):

* range +-atan(d / r) about the straight configuration, d = the guides' offset along the
  link: half the angle 2 atan(d / r) at which a joint's two guides meet (there a cable's
  arm flips sign);
* velocity 0.1 m/s / (n sqrt(r^2 + d^2)): the cables of link n cross all n joints at arms
  up to sqrt(r^2 + d^2), so no cable runs faster than 0.1 m/s, half the slider speed of the
  prototype's drives (which the family uses) at their motor's rated speed;
* acceleration 5 rad/s^2: below what the cables (within the tension bounds) give one joint
  alone, at rest anywhere in that range, for n = 2, 3 and 6 (8.3 rad/s^2 at the least, the
  first joint of n = 2).
"""
from __future__ import annotations

import math

from cdsm_core.model.robot import Robot
from cdsm_core.model.robot_file import robot_from_dict

#: the family's joint acceleration limit [rad/s^2] (module docstring)
ACCELERATION_LIMIT = 5.0


def generated_config(n: int, total_length: float = 1.2, total_mass: float = 6.0,
                     guide_radius: float = 0.05) -> dict:
    if not 1 <= n <= 64:
        raise ValueError(f'n must be between 1 and 64, got {n}')
    length = total_length / n
    mass = total_mass / n
    # Slender rod about its centre: I = m l^2 / 12 across, a thin-walled tube along.
    i_across = mass * length ** 2 / 12.0
    d = min(0.6 * guide_radius, 0.2 * length)
    half_range = math.atan(d / guide_radius)
    limits = {'lower': -half_range, 'upper': half_range,
              'velocity': 0.1 / (n * math.hypot(guide_radius, d)), 'acceleration': ACCELERATION_LIMIT}
    links = [{'name': f'link_{k + 1}',
              'joint': {'axis': 'y', 'origin': {'xyz': [0.0, 0.0, 0.0 if k == 0 else -length]},
                        'limits': dict(limits)},
              'mass': mass, 'com': [0.0, 0.0, -0.5 * length],
              'inertia': {'ixx': i_across, 'iyy': i_across, 'izz': 0.1 * i_across}}
             for k in range(n)]
    routing = []
    for k in range(n):
        for side, label in ((1.0, 'a'), (-1.0, 'b')):
            points = []
            for j in range(k + 1):
                parent = 'base' if j == 0 else f'link_{j}'
                parent_z = (0.0 if j == 0 else -length) + d
                y = 0.002 * (2 * k + (label == 'b'))  # each cable in its own plane
                points.append({'body': parent, 'xyz': [side * guide_radius, y, parent_z]})
                points.append({'body': f'link_{j + 1}', 'xyz': [side * guide_radius, y, -d]})
            routing.append({'name': f'cable_{k + 1}{label}', 'points': points})
    return {
        'robot': {'name': f'generated_{n}', 'gravity': [0.0, 0.0, -9.81], 'links': links,
                  'viscous_friction': {'coefficients': [0.2] * n, 'parameters': 'shared'},
                  'end_effector': {'link': f'link_{n}', 'xyz': [0.0, 0.0, -length]}},
        'cables': {'friction_coefficient': 0.2, 'tension_bounds': {'min': 10.0, 'max': 500.0},
                   'stiffness': 5.0e4, 'breaking_load': 2000.0, 'routing': routing},   # the prototype's rope
        'drive': {'lead': [0.6366e-3] * (2 * n), 'motor_inertia': 9.6e-6, 'screw_inertia': 6.8e-6,
                  'slider_mass': 0.386, 'slider_damping': 30.0, 'torque_limit': 1.27},
    }


def generated_robot(n: int, **kwargs) -> Robot:
    """The n-link, 2n-cable planar CDSM (n up to 24 is benchmarked)."""
    return robot_from_dict(generated_config(n, **kwargs), source=f'<generated n={n}>')
