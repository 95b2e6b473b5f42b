"""The paper's experiment (section 6.2) run headless, in one process.

The loop is the same cascade the ROS graph runs, with the same objects: every
4 ms the plant is sampled; the high-level law turns (q, q') and the reference
into mu and the tension set-point (17); Theorem 3 turns the set-point and the
measured tensions into motor torques; the command travels to the drives through
the modelled loop (cdsm_core/sim/loop_model.py: delay, jitter, loss, controller stalls,
``plant.loop`` in plant.yaml) and the hardware's drive supervisor (watchdog,
stale-command hold, limits) before the plant integrates it.  Every quantity is
recorded (cdsm_core/sim/recording.py) and written to a rosbag2 (MCAP) bag with the graph's
topics (docs/INTERFACES.md), stamped at the simulated sample times.
"""
from __future__ import annotations

import copy
import gc
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cdsm_core.config import CONTROL_PERIOD, load_yaml
from cdsm_core.control import registry
from cdsm_core.control.low_level import DriveHoldBridge
from cdsm_core.control.resume import HoldResume
from cdsm_core.sim.loop_model import LoopModel, ModelledDrives
from cdsm_core.runtime.named_values import flatten_state, state_values
from cdsm_core.model.robot_file import load_robot, robot_from_dict
from cdsm_core.control.trajectory import JointViaPointTrajectory, load_path
from cdsm_core.io.analysis.run import JOINT_VIA_POINTS, PLUG_PATH, PathInfo
from cdsm_core.sim.recording import Recording, write_bag

LAWS = registry.names(registry.HIGH, comparison_only=True)   # what `cdsm sim --law all` runs
SAMPLE_TIME = CONTROL_PERIOD  # the paper's 4 ms control cycle (section 6.1)


@dataclass
class ExperimentFiles:
    robot: Path
    experiment: Path
    controllers: Path
    plant: Path


@dataclass
class ExperimentSetup:
    """Everything a headless run reads, loaded once: each file read once, the controllers'
    nominal robot built once, the reference planned once (as a robot would, before any run),
    and handed down to every law's run."""

    files: ExperimentFiles
    robot_data: dict          # robot.yaml as read (the plant perturbs its own copy)
    robot: object             # the controllers' (nominal) model, cdsm_core.model.robot.Robot
    trajectory: object        # the experiment's path (cdsm_core.control.trajectory)
    plant_data: dict          # plant.yaml as read
    controllers_data: dict    # controllers.yaml as read
    reference: dict           # q_d, q_d', q_d'' on the CONTROL_PERIOD grid

    @classmethod
    def load(cls, files: ExperimentFiles) -> 'ExperimentSetup':
        robot_data = load_yaml(files.robot)
        robot = robot_from_dict(robot_data, files.robot)
        trajectory = load_path(files.experiment, robot)
        return cls(files, robot_data, robot, trajectory, load_yaml(files.plant),
                   load_yaml(files.controllers), trajectory.table(SAMPLE_TIME))


def path_info(trajectory) -> PathInfo:
    """What the analysis needs of the path (:class:`cdsm_core.io.analysis.run.PathInfo`):
    the paper's path and its arc-to-line switch, or the via points' times."""
    if isinstance(trajectory, JointViaPointTrajectory):
        return PathInfo(JOINT_VIA_POINTS, via_times=tuple(float(t) for t in trajectory.spec.times))
    return PathInfo(PLUG_PATH, switch_time=float(trajectory.spec.arc_duration))


def reference_table(files: ExperimentFiles) -> dict:
    """q_d, q_d', q_d'' on the 4 ms grid, planned once before any run (as a robot would)."""
    robot = load_robot(files.robot)
    return load_path(files.experiment, robot).table(SAMPLE_TIME)


def run_law(law: str, files: ExperimentFiles | ExperimentSetup, seed: int | None = None,
            duration: float | None = None, reference: dict | None = None,
            loop: LoopModel | None = None, plant=None, initial_offset=None,
            high_section: dict | None = None, truth: bool = False, poses: bool = True,
            backend=None) -> Recording:
    """Run one high-level law (any in cdsm_core/control/registry.py) through the whole
    experiment with Theorem 3 below it, and return its recording.

    ``files``: the config files, or an :class:`ExperimentSetup` already loaded from them
    (what `cdsm sim` hands every law).  ``reference`` is the planned trajectory from
    :func:`reference_table` (default: the setup's); the loop itself does no inverse
    kinematics.  ``loop`` overrides the plant config's ``plant.loop`` (delay, jitter, loss,
    stalls; LoopModel() is the ideal loop: each command acts from its own sample on).

    For the campaign (cdsm_core/study/campaign.py): ``plant`` a Plant already built (a
    realisation; ``seed`` is then ignored), ``initial_offset`` overrides the experiment's,
    ``high_section`` the law's controllers.yaml section (tuned gains), ``truth`` records the
    plant's exact q, q' and tensions (q_true, dq_true, tau0_true) for the analysis; ``poses``
    False leaves out the end-effector poses (the bag's; the campaign's metrics do not read them).

    ``backend``: the drives behind another hardware backend, configured and not yet active
    (:func:`configured_backend`; a simulation of its own, e.g. the CANopen drives and their
    simulated slaves) instead of this process's plant; ``plant`` and ``seed`` are then its."""
    from cdsm_core.control.interface import CableSample, JointReference, JointSample, TensionSetpoint
    from cdsm_core.sim.plant import Plant

    registry.get(law, registry.HIGH)                        # an unknown law fails before any work
    setup = files if isinstance(files, ExperimentSetup) else ExperimentSetup.load(files)
    files, robot, trajectory = setup.files, setup.robot, setup.trajectory
    plant_cfg = copy.deepcopy(setup.plant_data)
    if seed is not None:
        plant_cfg.setdefault('plant', {})['seed'] = seed
    if loop is None:
        loop = LoopModel.from_config(plant_cfg, files.plant)
    if plant is None and backend is None:
        plant = Plant.from_config(setup.robot_data, plant_cfg, seed=plant_cfg.get('plant', {}).get('seed'),
                                  plant_path=files.plant, nominal=robot)
    high = registry.make(law, robot, files.controllers, registry.HIGH, data=setup.controllers_data,
                         section=high_section)
    low = registry.make(registry.DEFAULTS[registry.LOW], robot, files.controllers, registry.LOW,
                        data=setup.controllers_data)
    if reference is None:
        reference = setup.reference

    dt = SAMPLE_TIME
    period_ns = int(round(dt * 1e9))
    duration = trajectory.duration if duration is None else float(duration)
    steps = min(int(round(duration / dt)) + 1, len(reference['t']))
    offset = trajectory.spec.initial_offset if initial_offset is None else initial_offset
    q0 = trajectory.q0 + np.asarray(offset, float)
    if backend is None:
        plant.reset(q0)
        drives = ModelledDrives(plant, robot, loop, dt, run_seed=plant.seed)
    else:
        drives = ModelledDrives(None, robot, loop, dt, run_seed=seed or 0, backend=backend, q0=q0)
    measurement = drives.measurement
    high.reset(0.0, JointSample(measurement.joint_position, measurement.joint_velocity))
    # the low level starts through its drive-hold bridge: reset on the first sample it computes

    rec = Recording(law, list(robot.joint_names), list(robot.cable_names),
                    trajectory=path_info(trajectory), robot=robot,
                    config_files=(files.robot, files.experiment, files.controllers, files.plant))
    rec.drive_state_names = flatten_state(drives.state)[0]
    out = tau_m = high_state = low_state = None
    last_ns = -period_ns        # as if the sample before the first one had been controlled
    bridge = DriveHoldBridge()
    # as the high-level node: the reference clock runs while the drives apply, a resume
    # re-enters from where the arm is (cdsm_core.control.resume)
    gate = HoldResume(limits=(robot.joint_limits.lower, robot.joint_limits.upper))
    last_row = len(reference['t']) - 1

    def evaluate(trajectory_ns: int):
        row = trajectory_ns // period_ns
        if row < 0:
            return None
        if row >= last_row:
            zero = np.zeros_like(reference['q'][last_row])
            return 2, row * dt, reference['q'][last_row], zero, zero
        return 1, row * dt, reference['q'][row], reference['dq'][row], reference['ddq'][row]
    start = time.perf_counter()
    # No cyclic garbage is made in the loop; the collector would only pause it (as the
    # nodes do with gc.freeze()).
    collecting = gc.isenabled()
    gc.disable()
    try:
        for k in range(steps):
            t = k * dt
            stamp_ns = k * period_ns
            measurement = drives.measurement
            drive_state = drives.state
            gate.drive_state(drive_state['state'])
            ref = gate.reference(stamp_ns, measurement.joint_position, evaluate)
            q_d, dq_d, ddq_d = ref.q_d, ref.dq_d, ref.ddq_d
            controlled = not loop.stalled(stamp_ns)
            if not controlled and k == 0:
                raise ValueError('loop: a controller stall cannot cover the first sample (t = 0)')
            if controlled:
                # dt: the measured time since the controllers' previous sample (a stall
                # makes it the whole gap, as in the graph)
                dt_k = (stamp_ns - last_ns) / 1e9
                last_ns = stamp_ns
                tic = time.perf_counter()
                high.integrating = ref.integrate
                out = high.update(t, dt_k, JointSample(measurement.joint_position, measurement.joint_velocity),
                                  JointReference(q_d, dq_d, ddq_d))
                cable_rate = robot.cable_rate(measurement.joint_position, measurement.joint_velocity)   # J(q; 0)^T q' = -l'
                cables = CableSample(measurement.cable_tension, measurement.motor_velocity, cable_rate)
                # as the low-level node: its law restarts from the measured tensions on every
                # sample the drives do not apply commands (no second publisher here: no guard hold)
                bridge.drive_state(drive_state['state'])
                tau_m = bridge.update(low, t, dt_k, cables, TensionSetpoint(out.tau0_d, out.dtau0_d)).tau_m
                rec.compute_time.append(time.perf_counter() - tic)
                high_state, low_state = high.state(), low.state()
                drives.send(tau_m, stamp_ns)
            else:
                rec.compute_time.append(0.0)

            rec.t.append(t)
            rec.controlled.append(controlled)
            rec.q.append(measurement.joint_position)
            rec.dq.append(measurement.joint_velocity)
            rec.tau0.append(measurement.cable_tension)
            rec.motor_position.append(measurement.motor_position)
            rec.motor_velocity.append(measurement.motor_velocity)
            rec.motor_effort.append(measurement.motor_torque)
            rec.q_d.append(q_d)
            rec.phase.append(ref.phase)
            if truth:
                exact = drives.backend.truth()
                rec.q_true.append(exact.joint_position)
                rec.dq_true.append(exact.joint_velocity)
                rec.tau0_true.append(exact.cable_tension)
            rec.dq_d.append(dq_d)
            rec.ddq_d.append(ddq_d)
            # a skipped sample repeats the controllers' last outputs (not written to the bag)
            rec.tau0_d.append(out.tau0_d)
            rec.dtau0_d.append(out.dtau0_d)
            rec.tau_m.append(np.asarray(tau_m, float).copy())
            if k == 0:
                rec.high_state_names = flatten_state(high_state)[0]
                rec.low_state_names = flatten_state(low_state)[0]
            rec.high_state.append(state_values(high_state))
            rec.low_state.append(state_values(low_state))
            rec.drive_state.append(state_values(drive_state))
            supervisor = drives.supervisor
            if not rec.drive_events or rec.drive_events[-1][1] != supervisor.state:
                rec.drive_events.append((t, supervisor.state, supervisor.reason))
            for stamp, arrival in drives.receipts:
                rec.receipt_row.append(k)
                rec.receipt_latency.append((arrival - stamp) / 1e9)
                rec.receipt_age.append((stamp_ns - stamp) / 1e9)
            if k < steps - 1:
                drives.advance()
    finally:
        if collecting:
            gc.enable()
    rec.commands_sent, rec.commands_lost = drives.sent, drives.lost
    rec.drive_holds_bridged = bridge.holds
    rec.holds, rec.resumes = gate.holds, gate.resumes
    rec.events = tuple(gate.events)
    # The poses are for the record only: computed after the loop, still inside the timing.
    if poses:
        rec.ee_pose = list(robot.end_effector_poses(np.array(rec.q)))
        rec.ee_reference = list(robot.end_effector_poses(np.array(rec.q_d)))
    rec.wall_time = time.perf_counter() - start
    return rec


def rms_joint_error(rec: Recording) -> float:
    """RMS over the run of ||q~|| = ||q_d - q|| [rad], at every sample."""
    a = rec.arrays()
    return float(np.sqrt(np.mean(np.sum((a['q_d'] - a['q']) ** 2, axis=1))))


def run_summary(rec: Recording) -> str:
    """RMS ||q~|| and the drives' trips of one run, in one line."""
    a = rec.arrays()
    trips = int(rec.drive('trips')[-1])
    state = rec.drive('state')
    text = (f'RMS ||q~|| {rms_joint_error(rec):.4f} rad, tension '
            f'{a["tau0"].min():.1f}-{a["tau0"].max():.1f} N, ')
    if trips:
        first = int(np.argmax(rec.drive('trips') > 0))
        return text + f'TRIP at t = {a["t"][first]:.3f} s (drives state code {int(state[-1])})'
    return text + 'no trip'


def configured_backend(spec: str, setup: ExperimentSetup, hardware_config: str = '', seed: int | None = None):
    """The hardware backend ``spec`` (``package.module:ClassName``) configured as the hardware
    node configures it (cdsm_ros/hardware_node.py) with the setup's files and the default
    safety settings: ready for :func:`run_law`'s ``backend``."""
    from cdsm_core.runtime.drive_cycle import backend_settings
    from cdsm_core.runtime.drive_supervisor import SupervisorSettings
    from cdsm_core.runtime.hardware_interface import load_backend
    backend = load_backend(spec)()
    backend.configure(setup.robot, SAMPLE_TIME, backend_settings(SupervisorSettings(), setup.robot, setup.files.robot,
                                                                 setup.files.plant, hardware_config, seed))
    return backend


def sim_main(args) -> int:
    """`cdsm sim`: run the chosen law(s), write one bag per law, print the metrics table."""
    from cdsm_core.io.analysis.cli import analyze_bags

    files = ExperimentFiles(Path(args.robot), Path(args.experiment), Path(args.controllers), Path(args.plant))
    laws = LAWS if args.law == 'all' else (args.law,)
    out = Path(args.out)
    bags = []
    setup = ExperimentSetup.load(files)
    for law in laws:
        spec = getattr(args, 'hardware_backend', None)
        if spec:
            backend = configured_backend(spec, setup, args.hardware_config or '', args.seed)
            try:
                rec = run_law(law, setup, seed=args.seed, duration=args.duration, backend=backend)
            finally:
                backend.deactivate()
                getattr(backend, 'close', lambda: None)()
        else:
            rec = run_law(law, setup, seed=args.seed, duration=args.duration)
        simulated = rec.t[-1]
        a = rec.arrays()
        ran = a['controlled'].astype(bool)
        print(f'{law}: {len(rec.t)} samples, {simulated:.2f} s simulated in {rec.wall_time:.2f} s wall '
              f'({simulated / rec.wall_time:.1f}x real time); controllers median '
              f'{np.median(a["compute_time"][ran]) * 1e6:.0f} us/cycle', flush=True)
        print(f'{law}: {run_summary(rec)}', flush=True)
        bag_path = out / law
        if bag_path.exists():
            import shutil
            shutil.rmtree(bag_path)
        bags.append(write_bag(rec, bag_path))
    analyze_bags(bags, robot=setup.robot, figures_dir=(out / 'figures') if args.figures else None)
    print(f'bags: {", ".join(str(b) for b in bags)}')
    return 0
