"""What a bag says about the run that made it: law, commit, configs (custom_data), and the
robot's description and frames (/robot_description, /tf, /tf_static) for a 3D viewer.

No ROS import.  The headless writer (cdsm_core/sim/recording.py ``write_bag``) and the
recorder (cdsm_ros/recorder.py) name the same keys:

* ``cdsm.law``: the high-level law;
* ``cdsm.commit``: ``git rev-parse HEAD`` of the checkout this code runs from, with
  ``-dirty`` when ``git status --porcelain`` lists changes; ``unknown`` outside a checkout
  (an installed package);
* ``cdsm.config_sha256``: SHA-256 over the run's config files, each as its file name, a
  NUL, its bytes, a NUL, in the order given; ``cdsm.configs``: those files, comma-separated.
"""
from __future__ import annotations

import hashlib
import subprocess
from functools import lru_cache
from pathlib import Path

import numpy as np

__all__ = ['commit', 'config_digest', 'run_custom_data', 'write_robot_frames', 'cable_state']

_HERE = Path(__file__).resolve().parent


@lru_cache(maxsize=1)
def commit() -> str:
    """The checkout's commit ('-dirty' when it has changes), or 'unknown'."""
    try:
        head = subprocess.run(['git', 'rev-parse', 'HEAD'], cwd=_HERE, capture_output=True, text=True,
                              timeout=10)
        if head.returncode != 0:
            return 'unknown'
        dirty = subprocess.run(['git', 'status', '--porcelain', '--untracked-files=no'], cwd=_HERE,
                               capture_output=True, text=True, timeout=10)
        return head.stdout.strip() + ('-dirty' if dirty.stdout.strip() else '')
    except (OSError, subprocess.SubprocessError):
        return 'unknown'


def config_digest(paths) -> str:
    """SHA-256 (hex) over the files: name, NUL, bytes, NUL for each, in order."""
    h = hashlib.sha256()
    for path in paths:
        path = Path(path)
        h.update(path.name.encode() + b'\0')
        h.update(path.read_bytes() + b'\0')
    return h.hexdigest()


def run_custom_data(law: str, config_files=()) -> dict[str, str]:
    """custom_data naming the law, the commit and the configs of a run."""
    out = {'cdsm.law': str(law), 'cdsm.commit': commit()}
    files = [Path(p) for p in config_files if p]
    if files:
        out['cdsm.config_sha256'] = config_digest(files)
        out['cdsm.configs'] = ','.join(str(p) for p in files)
    return out


def cable_state(robot, Q, dQ) -> tuple[np.ndarray, np.ndarray]:
    """Cable lengths l(q) [m] and rates l' = (dl/dq) q' [m/s], (N, m) each, through the
    nominal kinematics (what cable_tensions carries in position and velocity)."""
    Q = np.atleast_2d(np.asarray(Q, float))
    dQ = np.atleast_2d(np.asarray(dQ, float))
    length = np.empty((Q.shape[0], robot.m))
    rate = np.empty_like(length)
    for i, (q, dq) in enumerate(zip(Q, dQ)):
        lengths, dl_dq, _ = robot.cable_terms(q)
        length[i] = lengths
        rate[i] = dl_dq @ dq
    return length, rate


def write_robot_frames(bag, robot, t, Q, dQ):
    """/robot_description and /tf_static at the first stamp, /tf at every stamp of ``t``
    (from the joints ``Q``); returns :func:`cable_state` of the same samples."""
    from cdsm_core.model import urdf as U

    t = np.asarray(t, float)
    if robot is None or t.size == 0:
        return None, None
    bag.robot_description(float(t[0]), U.urdf(robot))
    bag.static_transforms(float(t[0]), U.static_transforms(robot))
    bag.transforms(t, U.tf_frames(robot), U.transforms(robot, Q))
    return cable_state(robot, Q, dQ)
