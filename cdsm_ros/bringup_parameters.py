"""What each process of a `cdsm run` is given (cdsm_ros/bringup.py): the run's config files
(:func:`run_files`) and a second parameter file of per-node overrides (:func:`overlay`:
scheduling, the law, the config files, the hardware backend, the readiness gate)."""
from __future__ import annotations

from pathlib import Path

from cdsm_core.io import topics as T

from .parameters import config_path

# Managed (lifecycle) nodes, configured and activated in this order by the bring-up: the
# drives first (they hold q(0) and publish samples), then the low level, then the high level.
MANAGED = ('hardware_node', 'low_level_controller', 'high_level_controller')


# Real-time scheduling (--realtime, on by default): SCHED_FIFO priorities in the order the
# cycle runs through the stages -- the drive tick first, then the high level (everything
# after it waits for its set-point; below the low level, the low level's handling of the
# samples it only stores preempted it: measured stamp -> high level 1.06 -> 0.82 ms and
# sample -> drive p50 2.35 -> 2.1 ms with the swap), then the low level; the recorder
# gets a lower real-time priority (it must keep up, nothing waits for it); the trajectory
# publisher and the robot-state node are not in the cycle and stay on the normal scheduler.
PRIORITIES = {'hardware_node': 80, 'low_level_controller': 70, 'high_level_controller': 75,
              'recorder': 40, 'trajectory_publisher': 0, 'robot_state_node': 0}
CONTROL = ('hardware_node', 'low_level_controller', 'high_level_controller')


# A reference bag (--reference): the topics of the comparison metrics, zstd-compressed --
# ~1.3 MB per 10 s law (3.9 MB for the three).  Left out: motor_states and the controllers' ~/state (so the
# reference table has no final ||pi~|| / zeta_hat), diagnostics, markers.
REFERENCE_TOPICS = (T.JOINT_STATES, T.CABLE_TENSIONS, T.JOINT_REFERENCE, T.TENSION_SETPOINT, T.DIAGNOSTICS,
                    T.HARDWARE_STATE, T.COMMAND_RECEIPTS,
                    T.MOTOR_COMMAND, T.END_EFFECTOR, T.END_EFFECTOR_REFERENCE)


#: the config-file parameters of each node (cdsm_core/node_parameters.py) -> the run_files field
CONFIG_PARAMETERS = {
    'trajectory_publisher': {'robot_config': 'robot', 'experiment_config': 'experiment'},
    'high_level_controller': {'robot_config': 'robot', 'controller_config': 'controllers'},
    'low_level_controller': {'robot_config': 'robot', 'controller_config': 'controllers'},
    'hardware_node': {'robot_config': 'robot', 'plant_config': 'plant', 'experiment_config': 'experiment'},
    'robot_state_node': {'robot_config': 'robot'},
}


def run_files(args):
    """The run's config files (cdsm_core.sim.experiment.ExperimentFiles), absolute (the nodes
    run from any directory): ``--robot`` etc., or the prototype's where not given (bench
    scripts that build their own ``args``)."""
    from cdsm_core.sim.experiment import ExperimentFiles
    return ExperimentFiles(*(Path(getattr(args, key, None) or config_path(f'{key}.yaml')).resolve()
                             for key in ('robot', 'experiment', 'controllers', 'plant')))


def overlay(law: str, args, path: Path) -> Path:
    """A second parameter file, loaded after ``--params``: per node, its scheduling, the law,
    the config files of the run (:func:`run_files`), the hardware backend if given, and the
    trajectory publisher's readiness gate -- per-node sections, so one file serves separate
    processes and the composed one alike."""
    import yaml
    sections = {}
    files = run_files(args)
    for name, priority in PRIORITIES.items():
        cpus = args.control_cpus if name in CONTROL else args.other_cpus
        sections[name] = {'realtime_priority': priority if args.realtime else 0, 'cpu_affinity': str(cpus)}
        sections[name].update({param: str(getattr(files, key)) for param, key in CONFIG_PARAMETERS.get(name, {}).items()})
    if getattr(args, 'hardware_backend', None):
        sections['hardware_node']['hardware_backend'] = args.hardware_backend
    sections['high_level_controller']['law'] = law
    for name in MANAGED:                 # the bring-up drives their transitions (run_law)
        sections[name]['autostart'] = False
    recorded = REFERENCE_TOPICS if args.reference else REFERENCE_TOPICS + (
        T.MOTOR_STATES, T.HIGH_STATE, T.LOW_STATE)
    sections['trajectory_publisher'].update(
        # the managed nodes are active before it starts (their lifecycle, driven here), and
        # wait_for_inputs has them receive; the others are only in the graph
        wait_for_nodes=['recorder', 'robot_state_node'],
        min_subscribers=2, wait_for_recorded_topics=[t for t in recorded if t != T.DIAGNOSTICS])
    path.write_text(yaml.safe_dump({name: {'ros__parameters': v} for name, v in sections.items()}))
    return path
