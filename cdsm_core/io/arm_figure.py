"""A picture of the arm: links, joints and every cable segment in the plane of motion.

Drawn from the robot config alone (no ROS, no run): the links at configurations along the
experiment's path, the cables at one of them, and the path the plug follows.  The same
geometry the nodes' ``robot_markers`` show (joint origins from Pinocchio, cable segments
from :meth:`Robot.cable_geometry`), projected onto :attr:`Robot.plane_axes`.

::

    python -m cdsm_core.io.arm_figure --out docs/figures/arm.png

matplotlib is imported only here, lazily (Agg backend).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

from cdsm_core.config import PACKAGE_ROOT

__all__ = ['arm_chain', 'cable_segments', 'draw_arm']


def arm_chain(robot, q) -> np.ndarray:
    """(n + 2, 3): the base, every joint origin and the plug, in the base frame [m]."""
    q = np.asarray(q, float)
    pin.framesForwardKinematics(robot.model, robot.data, q)
    chain = [robot.data.oMi[k].translation.copy() for k in range(robot.n + 1)]
    chain.append(robot.end_effector_placement(q).translation.copy())
    return np.array(chain)


def cable_segments(robot, q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(starts, ends, cable index) of every straight cable segment at q, base frame [m]."""
    geometry = robot.cable_geometry(np.asarray(q, float))
    starts = geometry.points[np.asarray(robot.cables.segment_a)]
    return starts, starts + geometry.segment_vectors, np.asarray(robot.cables.segment_cable)


def draw_arm(robot, trajectory, out: str | Path, at: float | None = None, ghosts: int = 4) -> Path:
    """Write a PNG of the arm at time ``at`` of ``trajectory`` (default: its end), with
    ``ghosts`` faint poses along the way and the plug's path; returns the file."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    b, c = robot.plane_axes
    duration = float(trajectory.duration)
    at = duration if at is None else float(at)
    times = np.linspace(0.0, duration, 201)
    plug = np.array([arm_chain(robot, trajectory.sample(t)[0])[-1] for t in times])

    fig, ax = plt.subplots(figsize=(5.0, 5.0))
    for t in np.linspace(0.0, duration, ghosts + 2)[:-1]:
        chain = arm_chain(robot, trajectory.sample(t)[0])
        ax.plot(chain[:, b], chain[:, c], '-', color='0.8', lw=3, zorder=1)
    q = trajectory.sample(at)[0]
    starts, ends, cable = cable_segments(robot, q)
    colours = plt.rcParams['axes.prop_cycle'].by_key()['color']
    for k, name in enumerate(robot.cable_names):
        mine = cable == k
        for s, e in zip(starts[mine], ends[mine]):
            ax.plot([s[b], e[b]], [s[c], e[c]], '-', color=colours[k % len(colours)], lw=1.0, zorder=2)
        ax.plot([], [], '-', color=colours[k % len(colours)], lw=1.0, label=name)
    chain = arm_chain(robot, q)
    ax.plot(chain[:, b], chain[:, c], '-', color='0.25', lw=4, zorder=3, solid_capstyle='round')
    ax.plot(chain[1:-1, b], chain[1:-1, c], 'o', color='k', ms=6, zorder=4)
    ax.plot(plug[:, b], plug[:, c], '--', color='tab:red', lw=1.2, zorder=5, label='plug path')
    axis = 'xyz'
    ax.set_xlabel(f'{axis[b]} [m]')
    ax.set_ylabel(f'{axis[c]} [m]')
    ax.set_aspect('equal')
    ax.set_title(f'{robot.n} links, {robot.m} cables (at t = {at:g} s of the path)', fontsize=10)
    ax.legend(fontsize=7, loc='best', ncol=2)
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out


def main(argv=None) -> int:
    from cdsm_core import load_robot
    from cdsm_core.control.trajectory import load_path
    config = PACKAGE_ROOT / 'config'
    parser = argparse.ArgumentParser(prog='python -m cdsm_core.io.arm_figure', description=__doc__.split('\n')[0])
    parser.add_argument('--robot', default=str(config / 'robot.yaml'))
    parser.add_argument('--experiment', default=str(config / 'experiment.yaml'))
    parser.add_argument('--at', type=float, default=None, help='time on the path [s]; default its end')
    parser.add_argument('--out', required=True, help='PNG file to write')
    args = parser.parse_args(argv)
    robot = load_robot(args.robot)
    print(f'wrote {draw_arm(robot, load_path(args.experiment, robot), args.out, args.at)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
