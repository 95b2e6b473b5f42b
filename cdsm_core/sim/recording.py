"""One headless run's recording and its bag (what cdsm_core/sim/experiment.py run_law fills).

:class:`Recording` holds every quantity of a run, one row per 4 ms sample; :func:`write_bag`
writes it as a rosbag2 (MCAP) bag with the graph's topics, so the analysis reads a headless
run and a graph run alike.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cdsm_core.io.analysis.run import PathInfo
from cdsm_core.runtime.drive_supervisor import ESTOP, SAFE

FRAME = 'base'  # frame of the end-effector poses, as the hardware node publishes them (frame_id)


@dataclass
class Recording:
    """Arrays of one run, one row per 4 ms sample."""

    law: str
    joint_names: list[str]
    cable_names: list[str]
    t: list = field(default_factory=list)
    q: list = field(default_factory=list)
    dq: list = field(default_factory=list)
    tau0: list = field(default_factory=list)
    motor_position: list = field(default_factory=list)
    motor_velocity: list = field(default_factory=list)
    motor_effort: list = field(default_factory=list)
    q_d: list = field(default_factory=list)
    dq_d: list = field(default_factory=list)
    ddq_d: list = field(default_factory=list)
    tau0_d: list = field(default_factory=list)
    dtau0_d: list = field(default_factory=list)
    tau_m: list = field(default_factory=list)
    ee_pose: list = field(default_factory=list)      # (x, y, z, qx, qy, qz, qw) from measured q
    ee_reference: list = field(default_factory=list)  # the same for q_d
    high_state_names: list[str] = field(default_factory=list)
    high_state: list = field(default_factory=list)
    low_state_names: list[str] = field(default_factory=list)
    low_state: list = field(default_factory=list)
    controlled: list = field(default_factory=list)    # the controllers ran at this sample
    # The drives (the hardware node's ~/state at this sample, same names)
    drive_state_names: list[str] = field(default_factory=list)
    drive_state: list = field(default_factory=list)
    # Every change of the drives' state with the supervisor's reason: (t [s], state, reason),
    # the bag's /diagnostics as the hardware node reports it (a trip's reason above all)
    drive_events: list = field(default_factory=list)
    # Commands that reached the drives, one row per command: the sample row that reports
    # it (arrived since the previous sample), latency = arrival - its sample's stamp [s],
    # age = the reporting sample's stamp - its sample's stamp [s].
    receipt_row: list = field(default_factory=list)
    receipt_latency: list = field(default_factory=list)
    receipt_age: list = field(default_factory=list)
    commands_sent: int = 0
    drive_holds_bridged: int = 0   # holds the low level restarted its law through
    holds: int = 0                 # holds that interrupted the trajectory (cdsm_core.control.resume)
    resumes: int = 0               # re-entries begun after them
    events: tuple = ()             # (kind, stamp ns, what) of the holds and resumes
    phase: list = field(default_factory=list)   # the reference's phase per sample (resume.PHASE_NAMES)
    commands_lost: int = 0
    wall_time: float = 0.0
    compute_time: list = field(default_factory=list)  # controller wall time per cycle [s] (0: skipped)
    trajectory: PathInfo = field(default_factory=PathInfo)  # the path followed (the bag's custom_data)
    robot: object = None        # the nominal model: the bag's /robot_description, /tf, cable lengths
    config_files: tuple = ()    # the run's config files (the bag's cdsm.config_sha256)
    # The plant's exact state (truth=True only): for analysis, never seen by a controller
    q_true: list = field(default_factory=list)
    dq_true: list = field(default_factory=list)
    tau0_true: list = field(default_factory=list)

    def drive(self, name: str) -> np.ndarray:
        """One named drive value per sample ('state', 'trips', 'applied_torque.1', ...)."""
        return np.asarray(self.drive_state)[:, self.drive_state_names.index(name)]

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v) for k, v in self.__dict__.items() if isinstance(v, list)}



def write_bag(rec: Recording, path: Path, compress: bool = False) -> Path:
    """Write a recording as a rosbag2 (MCAP) bag with the graph's topics (cdsm_core/io/topics.py).

    Header stamps and receive times are the simulated sample times; a command carries
    the stamp of the sample it was computed from, as in the ROS graph.  The per-cycle
    trajectories (/joint_reference, /tension_setpoint) carry the sample's time in
    header.stamp and time_from_start = 0 on their single point.  The controllers'
    topics have no message at a sample they skipped (a stall), as in the graph.  The
    drives publish /hardware_node/state (the node's named values) and
    /hardware_node/command_receipts: per sample, one entry ``command_<i>`` per command
    that reached the drives since the previous sample, position = its latency (arrival
    - its sample's stamp) [s], velocity = this sample's stamp - its sample's stamp [s].
    ``custom_data``: ``cdsm.law``, ``cdsm.source`` = headless and the path the run followed
    (:meth:`cdsm_core.io.analysis.run.PathInfo.custom_data`)."""
    from cdsm_core.io import topics as T
    from cdsm_core.io.bag_writer import BagWriter

    a = rec.arrays()
    joints, cables = rec.joint_names, rec.cable_names
    motors = [f'motor_{i + 1}' for i in range(len(cables))]
    t = a['t']
    ran = a['controlled'].astype(bool)
    tc = t[ran]
    path = Path(path)
    from cdsm_core.io.provenance import run_custom_data, write_robot_frames

    custom = {'cdsm.source': 'headless', **run_custom_data(rec.law, rec.config_files), **rec.trajectory.custom_data()}
    with BagWriter(path, custom_data=custom, compress=compress) as bag:
        bag.joint_states(T.JOINT_STATES, t, joints, a['q'], a['dq'])
        length, rate = write_robot_frames(bag, rec.robot, t, a['q'], a['dq'])   # /tf, /tf_static, URDF
        bag.joint_states(T.CABLE_TENSIONS, t, cables, length, rate, a['tau0'])
        bag.joint_states(T.MOTOR_STATES, t, motors, a['motor_position'], a['motor_velocity'],
                         a['motor_effort'])
        if len(rec.q_true):       # run_law(..., truth=True): the plant's exact state, as the graph's ~/truth
            bag.joint_states(T.TRUTH, t, joints, a['q_true'], a['dq_true'])
            bag.joint_states(T.TRUTH_TENSIONS, t, cables, effort=a['tau0_true'])
        bag.joint_trajectories(T.JOINT_REFERENCE, t, joints, a['q_d'], a['dq_d'], a['ddq_d'],
                               time_from_start=0.0)
        bag.joint_trajectories(T.TENSION_SETPOINT, tc, cables, a['tau0_d'][ran], a['dtau0_d'][ran],
                               time_from_start=0.0)
        bag.joint_states(T.MOTOR_COMMAND, tc, motors, effort=a['tau_m'][ran])
        bag.poses(T.END_EFFECTOR, t, a['ee_pose'][:, :3], a['ee_pose'][:, 3:], frame_id=FRAME)
        bag.poses(T.END_EFFECTOR_REFERENCE, t, a['ee_reference'][:, :3], a['ee_reference'][:, 3:],
                  frame_id=FRAME)
        # the high level's state as the node publishes it: the law's, then the reference's phase
        bag.joint_states(T.HIGH_STATE, tc, rec.high_state_names + ['phase'],
                         np.column_stack([a['high_state'], a['phase']])[ran])
        bag.joint_states(T.LOW_STATE, tc, rec.low_state_names, a['low_state'][ran])
        bag.joint_states(T.HARDWARE_STATE, t, rec.drive_state_names, a['drive_state'])
        # variable length per message: one by one
        rows = a['receipt_row'].astype(int)
        first = np.searchsorted(rows, np.arange(t.size + 1))
        for k, stamp in enumerate(t.tolist()):
            lo, hi = first[k], first[k + 1]
            bag.joint_state(T.COMMAND_RECEIPTS, stamp,
                            [f'command_{i + 1}' for i in range(hi - lo)],
                            a['receipt_latency'][lo:hi], a['receipt_age'][lo:hi])
        # /diagnostics at 1 Hz, as the nodes publish it: the controllers' compute time.
        compute = a['compute_time']
        status = a['high_state'][:, rec.high_state_names.index('status')]
        for second in range(int(t[-1]) + 1):
            window = (t > second - 1.0) & (t <= second) & ran
            if not window.any():
                continue
            bag.diagnostics(float(t[window][-1]), [{
                'name': f'headless/{rec.law}', 'message': 'headless simulation',
                'values': {'samples': int(window.sum()),
                           'compute_time_p50_us': float(np.median(compute[window]) * 1e6),
                           'compute_time_max_us': float(compute[window].max() * 1e6),
                           'infeasible_cycles': int((status[window] != 0).sum())}}])
        # the drives' state changes as the hardware node reports them (its name, state and
        # reason): the analysis reads a trip's reason from here, in a headless bag as in a graph's
        for t_event, state, reason in rec.drive_events:
            bag.diagnostics(float(t_event), [{
                'name': 'hardware_node: drives (headless)', 'level': 2 if state in (SAFE, ESTOP) else 0,
                'message': f'{state}: {reason}', 'values': {'state': state, 'reason': reason}}])
    return path
