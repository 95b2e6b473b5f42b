"""Tracking errors over a run, as time series: what the metrics summarise and the figures draw.

All over the run window (:mod:`cdsm_core.io.analysis.run`), t from the trajectory start:

- q~ = q_d - q at every ``/joint_states`` stamp, q_d linearly interpolated from
  ``/joint_reference`` (:func:`joint_error`).
- End-effector path error: ||p - p_ref|| with p the plug pose of the measured joints
  (``/joint_states``, nominal kinematics: :func:`plug_pose`; without a robot, the recorded
  ``/end_effector``) and the reference position interpolated at its stamps; the final hold
  is the trailing samples where the reference stays within :data:`HOLD_TOLERANCE` of its
  last position (:func:`path_error`).
- Tension tracking: ``/cable_tensions`` effort minus ``/tension_setpoint`` positions at
  equal stamps (:func:`tension_error`).
"""
from __future__ import annotations

import math

import numpy as np

from cdsm_core.io.analysis.run import Run, _align_columns, _interp, _window
from cdsm_core.io.bag_reader import TopicData
from cdsm_core.io.topics import (CABLE_TENSIONS, END_EFFECTOR, END_EFFECTOR_REFERENCE, JOINT_REFERENCE, JOINT_STATES,
                                 TENSION_SETPOINT)

__all__ = ['HOLD_TOLERANCE', 'joint_error', 'path_error', 'planar_pose', 'plug_pose', 'tension_error']

#: reference positions within this distance [m] of the final one count as the final hold
HOLD_TOLERANCE = 1e-6


def joint_error(run: Run) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """(t, q, q_d, q~) over the run window at the joint_states stamps; t from the trajectory start."""
    js, ref = run.get(JOINT_STATES), run.get(JOINT_REFERENCE)
    if js is None or ref is None or js.position is None or ref.position is None:
        return None
    stamps = js.stamp
    keep = _window(run, stamps)
    q = (_align_columns(js, ref.names, js.position) if js.names and ref.names else js.position)[keep]
    q_d = _interp(stamps[keep], ref.stamp, ref.position)
    return stamps[keep] - run.t0, q, q_d, q_d - q


def planar_pose(position: np.ndarray, orientation: np.ndarray, approach_axis=(0.0, 0.0, -1.0),
                plane_axes: tuple[int, int] = (0, 2)) -> np.ndarray:
    """(N, 3) of (x, z, phi): the tool point in the plane of motion and the plug angle
    phi = atan2(a_z, a_x) of the approach axis a rotated by the quaternion (x, y, z, w)."""
    x, y, z, w = (orientation[:, i] for i in range(4))
    rot = np.empty((orientation.shape[0], 3, 3))
    rot[:, 0, 0] = 1 - 2 * (y * y + z * z)
    rot[:, 0, 1] = 2 * (x * y - z * w)
    rot[:, 0, 2] = 2 * (x * z + y * w)
    rot[:, 1, 0] = 2 * (x * y + z * w)
    rot[:, 1, 1] = 1 - 2 * (x * x + z * z)
    rot[:, 1, 2] = 2 * (y * z - x * w)
    rot[:, 2, 0] = 2 * (x * z - y * w)
    rot[:, 2, 1] = 2 * (y * z + x * w)
    rot[:, 2, 2] = 1 - 2 * (x * x + y * y)
    axis = rot @ np.asarray(approach_axis, dtype=float)
    b, c = plane_axes
    return np.column_stack([position[:, b], position[:, c], np.arctan2(axis[:, c], axis[:, b])])


def plug_pose(run: Run, robot) -> TopicData | None:
    """The plug pose at every ``/joint_states`` stamp, through the nominal kinematics.

    Robot.end_effector_poses of the measured joints (matched by name), as the hardware
    computed ``/end_effector`` before the robot-state node did: the metric never depends on
    whether a viewer-side node kept up.  A TopicData like a PoseStamped topic (``position``
    (N, 3), ``orientation`` (N, 4) x, y, z, w); rows with a non-finite joint are left out.
    None when the bag has no joint positions."""
    js = run.get(JOINT_STATES)
    if js is None or js.position is None:
        return None
    q = _align_columns(js, list(robot.joint_names), js.position) if js.names else js.position
    finite = np.all(np.isfinite(q), axis=1)
    poses = robot.end_effector_poses(q[finite]) if finite.any() else np.zeros((0, 7))
    return TopicData(topic=f'{JOINT_STATES} (plug pose)', msgtype='geometry_msgs/msg/PoseStamped',
                     log_time=js.log_time[finite], stamp_ns=js.stamp_ns[finite],
                     position=poses[:, :3], orientation=poses[:, 3:])


def path_error(run: Run, robot=None) -> dict | None:
    """End-effector position error vs the reference interpolated at the actual stamps.

    The actual pose: :func:`plug_pose` of ``/joint_states`` when ``robot`` (the nominal
    model) is given, else the recorded ``/end_effector``.
    Returns t, error (N,), actual and reference positions (N, 3), and the final hold start."""
    ee = plug_pose(run, robot) if robot is not None else run.get(END_EFFECTOR)
    ref = run.get(END_EFFECTOR_REFERENCE)
    if ee is None or not len(ee) or ref is None:
        return None
    order = np.argsort(ref.stamp, kind='stable')
    t_ref, p_ref = ref.stamp[order], ref.position[order]
    stamps = ee.stamp
    keep = (stamps >= t_ref[0] - 1e-12) & (stamps <= t_ref[-1] + 1e-12) & _window(run, stamps)
    p = ee.position[keep]
    p_ref_i = _interp(stamps[keep], t_ref, p_ref)
    err = np.linalg.norm(p - p_ref_i, axis=1)
    moving = np.nonzero(np.linalg.norm(p_ref - p_ref[-1], axis=1) > HOLD_TOLERANCE)[0]
    hold_start = t_ref[moving[-1] + 1] if moving.size else t_ref[0]
    t0 = run.t0 if not math.isnan(run.t0) else t_ref[0]
    return {'t': stamps[keep] - t0, 'error': err, 'position': p, 'reference': p_ref_i,
            'hold_start': hold_start - t0, 'hold_duration': float(t_ref[-1] - hold_start),
            'orientation': ee.orientation[keep],
            'reference_orientation': _interp(stamps[keep], t_ref, ref.orientation[order])}


def tension_error(run: Run) -> dict | None:
    """Measured vs planned tensions at equal stamps (within the run window)."""
    meas, sp = run.get(CABLE_TENSIONS), run.get(TENSION_SETPOINT)
    if meas is None or meas.effort is None:
        return None
    keep = _window(run, meas.stamp)
    out = {'t': meas.stamp[keep] - (run.t0 if not math.isnan(run.t0) else 0.0),
           'measured': meas.effort[keep], 'names': list(meas.names)}
    if sp is not None and sp.position is not None:
        _, i_meas, i_sp = np.intersect1d(meas.stamp_ns[keep], sp.stamp_ns, return_indices=True)
        planned = _align_columns(sp, meas.names, sp.position)
        out['matched_t'] = out['t'][i_meas]
        out['planned'] = planned[i_sp]
        out['error'] = out['measured'][i_meas] - planned[i_sp]
        order_sp = np.argsort(sp.stamp_ns)
        out['planned_t'] = sp.stamp[order_sp] - (run.t0 if not math.isnan(run.t0) else 0.0)
        out['planned_all'] = planned[order_sp]
    return out


def _true_parameters(robot) -> np.ndarray | None:
    return None if robot is None else np.asarray(robot.parameters(), dtype=float)
