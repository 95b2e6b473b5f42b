"""The ROS parameters of the cdsm_ros nodes, one schema per node (ROS-free).

Each node declares its parameters from its schema here (cdsm_ros/parameters.py:
declare_parameters): name, type, default, unit, range and description are written once.
``config/nodes.yaml`` (the standard ``node: ros__parameters:`` file) and the parameter table
in README.md ("Parameters") are generated from the same schemas (cdsm_core/reference_docs.py;
test/test_reference_docs.py regenerates them and finds no difference), so they cannot
drift.  ``Setting.changes`` says when a parameter may change: ``start`` (read once at
start-up, read-only), ``inactive`` (the drives' safety settings: only while the hardware node
is not active).  The active law's gains (``gains.<name>``, ``live``: from the next sample) come
from the law's own schema (cdsm_core/control/), declared by the controller nodes.
"""
from __future__ import annotations

from dataclasses import dataclass

from cdsm_core.config import CONTROL_PERIOD, settings, setting
from cdsm_core.control import registry
from cdsm_core.control.resume import ResumeSettings
from cdsm_core.runtime.drive_supervisor import SupervisorSettings

DEFAULT_BACKEND = 'cdsm_core.sim.plant_backend:PlantBackend'


# ---------------------------------------------------------------------- shared parameters
def _config(filename: str, description: str, reason: str = ''):
    return setting(description, kind='string', config_file=filename, default='', reason=reason)


def _period(description: str, reason: str = ''):
    return setting(description, 's', lo=0.0005, hi=0.1, default=CONTROL_PERIOD, reason=reason)


@dataclass(frozen=True, kw_only=True)
class Scheduling:
    """How a node's threads are scheduled (every node, the recorder too)."""

    realtime_priority: int = setting(
        'SCHED_FIFO priority of every thread of this node (1-98; 0 = normal scheduler). Needs '
        'root or CAP_SYS_NICE; falls back with a warning', kind='integer', lo=0, hi=98, default=0,
        reason='cdsm run sets them for the nodes in the 4 ms cycle')
    cpu_affinity: str = setting("CPUs this node's threads may run on, e.g. '1' or '0-1'; '' = any",
                                kind='string', default='')


@dataclass(frozen=True, kw_only=True)
class Common(Scheduling):
    """What every node of config/nodes.yaml has (listed last there)."""

    diagnostics_period: float = setting('/diagnostics period', 's', lo=0.1, hi=60.0, default=1.0)


@dataclass(frozen=True, kw_only=True)
class Managed(Common):
    """The managed (lifecycle) nodes: hardware and both controllers (cdsm_ros/managed.py)."""

    autostart: bool = setting('configure and activate at start; false: wait for the lifecycle '
                              'transitions (~/change_state)', kind='bool', default=True,
                              reason='ros2 run of the nodes one by one runs the arm; the bring-up sets '
                                     'false and drives the transitions itself')
    max_stamp_ahead: float = setting(
        'a sample (or command, or set-point) stamped further ahead of this node\'s clock is refused '
        'and never becomes the reference for the order of later ones', 's', lo=0.0, hi=1.0,
        default=0.02,
        reason='samples are stamped with their tick time before they are sent, so on one machine '
               'none is ahead; 20 ms (5 samples) bounds what one message stamped just inside it can '
               'refuse, well under the 100 ms watchdog')


COMMON = tuple(f.name for f, _ in settings(Managed))


# ---------------------------------------------------------------------- the nodes
@dataclass(frozen=True, kw_only=True)
class TrajectoryPublisherParameters(Common):
    robot_config: str = _config('robot.yaml', 'nominal robot model')
    experiment_config: str = _config('experiment.yaml', 'experiment: the path, its timing, the initial offset')
    period: float = _period('spacing of the trajectory points')
    start_delay: float = setting('experiment time 0 is this long after the graph is ready and the '
                                 'trajectory is sent', 's', lo=0.0, hi=10.0, default=1.0,
                                 reason='the high level checks a trajectory before it takes it (the paper\'s '
                                        '2501 points: ~0.26 s of work in 1 ms slices between samples, 0.7 s '
                                        'on a loaded machine); one taken late is re-timed to begin then')
    wait_for_nodes: list = setting('nodes (names) that must be in the graph before the start',
                                   kind='strings',
                                   default=['hardware_node', 'high_level_controller', 'low_level_controller'])
    min_subscribers: int = setting('subscribers joint_trajectory needs before the start', kind='integer',
                                   lo=0, hi=100, default=1,
                                   reason='the high level; the bring-up asks 2, with the recorder')
    wait_for_recorded_topics: list = setting(
        'topics a node named "recorder" must have subscribed before the start, so the bag holds the '
        "whole run; [''] = none", kind='strings', default=[''], reason='the bring-up lists them')
    wait_for_inputs: list = setting(
        "node:topic pairs: the node must have accepted samples on the topic (its /diagnostics) "
        "before the start; [''] = none", kind='strings',
        default=['high_level_controller:joint_states', 'low_level_controller:cable_tensions'],
        reason='a node in the graph is not yet a matched reader: the high level once got its first '
               'sample 0.98 s after the start')
    ready_timeout: float = setting('give up (exit code 3) if the graph is not ready in this time', 's',
                                   lo=1.0, hi=3600.0, default=120.0)
    realtime_priority: int = setting(
        'SCHED_FIFO priority of every thread of this node (1-98; 0 = normal scheduler)', kind='integer',
        lo=0, hi=98, default=0, reason='not in the 4 ms cycle: the normal scheduler is right')


def _source(description: str, default: str):
    return setting(f'the node whose publisher alone is taken on {description} (others are refused and named '
                   'on /diagnostics; cdsm_core/runtime/source_guard.py)', kind='string', default=default)


@dataclass(frozen=True, kw_only=True)
class HighLevelParameters(Managed, ResumeSettings):
    law: str = setting('high-level law: a name of cdsm_core/control/registry.py (HIGH)', kind='string',
                       choices=registry.names(registry.HIGH), default=registry.DEFAULTS[registry.HIGH])
    robot_config: str = _config('robot.yaml', 'nominal robot model')
    controller_config: str = _config('controllers.yaml', 'gains of every law and the tension distribution')
    period: float = _period('nominal sample period, for the statistics only (the law uses the measured dt)')
    frame_id: str = setting('frame of end_effector_reference', kind='string', default='base')
    observer_delay: float = setting(
        '~/state, joint_reference and end_effector_reference go out this long after the set-point',
        's', lo=0.0, hi=0.1, default=0.0015,
        reason='off the cycle the low level and the hardware are finishing')
    hardware_source: str = _source('joint_states and hardware_node/state', 'hardware_node')
    acceptance_slice: float = setting(
        'a new trajectory is checked (joint limits, tensions; cdsm_core/control/trajectory_acceptance.py) in '
        'slices of at most this much work between samples before it is taken', 's', lo=0.0001, hi=CONTROL_PERIOD,
        default=0.001, reason="a quarter of the 4 ms period, after the sample's own work")
    trajectory_source: list = setting(
        'the nodes whose publishers alone are taken on joint_trajectory (a publisher of any other node '
        'listed: every trajectory refused, the held one goes on; cdsm_core/runtime/source_guard.py)',
        kind='strings', default=['trajectory_publisher'], reason='add the node of your own planner')


@dataclass(frozen=True, kw_only=True)
class LowLevelParameters(Managed):
    law: str = setting('low-level law: a name of cdsm_core/control/registry.py (LOW)', kind='string',
                       choices=registry.names(registry.LOW), default=registry.DEFAULTS[registry.LOW])
    robot_config: str = _config('robot.yaml', 'nominal robot model')
    controller_config: str = _config('controllers.yaml', "controller gains (the law's section)")
    period: float = _period('nominal sample period, for the statistics only')
    setpoint_wait: float = setting('how long a sample waits for the set-point carrying its stamp '
                                   'before the newest one is used', 's', lo=0.0, hi=0.1, default=0.002)
    setpoint_max_age: float = setting(
        'a set-point (or joint/motor state) older than this, relative to the sample, is not '
        'extrapolated: no command, and the hardware\'s watchdog acts', 's', lo=0.0, hi=1.0, default=0.05)
    setpoint_slew_rate: float = setting(
        'after a hold, the set-point is slewed from the measured tensions toward the high level\'s at '
        'most this fast per cable (cdsm_core.control.low_level.DriveHoldBridge)', 'N/s', lo=1.0, hi=1e6,
        default=1000.0, reason='a ramp over one period (0.18 s) of the 5.6 Hz slider-cable mode for a 180 N '
                               'difference: the mode barely rings')
    hardware_source: str = _source('cable_tensions, joint_states, motor_states and hardware_node/state',
                                   'hardware_node')
    setpoint_source: str = _source('tension_setpoint', 'high_level_controller')


@dataclass(frozen=True, kw_only=True)
class HardwareParameters(Managed, SupervisorSettings):
    hardware_backend: str = setting(
        'the drives: a class implementing cdsm_core.runtime.hardware_interface.HardwareInterface, '
        'as package.module:ClassName', kind='string', default=DEFAULT_BACKEND,
        reason='the simulated plant')
    hardware_config: str = setting("the backend's own settings (YAML file; '' = none), handed to its "
                                   'configure()', kind='string', default='',
                                   reason='the plant backend: plant_config, or a realisation of the '
                                   'uncertainty set (uncertainty_config, realisation, held_out: '
                                   'cdsm_core/sim/plant_backend.py)')
    robot_config: str = _config('robot.yaml', 'nominal robot model: names, drive constants and limits')
    plant_config: str = _config('plant.yaml', 'the simulated plant (the truth), for the plant backend')
    experiment_config: str = _config('experiment.yaml', 'experiment: q(0) = q_d(0) + initial_offset')
    period: float = _period('sample period', reason="the paper's 4 ms")
    command_source: str = setting('the node whose publisher alone may command the drives on motor_command '
                                  '(the command-path guard, cdsm_ros/command_guard.py)', kind='string',
                                  default='low_level_controller')
    seed: int = setting('sensor-noise seed of the plant backend; -1 takes plant.seed of plant_config',
                        kind='integer', lo=-1, hi=2**31 - 1, default=-1)


@dataclass(frozen=True, kw_only=True)
class RobotStateParameters(Common):
    robot_config: str = _config('robot.yaml', 'nominal robot model: the kinematics of end_effector '
                                'and the markers')
    frame_id: str = setting('frame of end_effector and robot_markers', kind='string', default='base')
    marker_rate: float = setting('robot_markers rate; 0 = off', 'Hz', lo=0.0, hi=50.0, default=10.0,
                                 reason='~0.3 ms a build: 10 Hz is < 0.5 % of a core')
    period: float = _period('nominal joint_states period, for the statistics only')
    take_period: float = setting(
        'seconds between takes of the samples queued meanwhile (each still gets its end_effector); '
        '0 = wake for each sample', 's', lo=0.0, hi=0.1, default=0.02,
        reason='a wake-up per sample runs on cold caches, several times slower than the same '
               'work done warm (docs/ARCHITECTURE.md, "Wake-ups"); end_effector is not in the cycle')
    realtime_priority: int = setting(
        'SCHED_FIFO priority of every thread of this node (1-98; 0 = normal scheduler)', kind='integer',
        lo=0, hi=98, default=0, reason='not in the 4 ms cycle (nothing waits for its topics)')


#: node name -> its schema, in the order of config/nodes.yaml
NODES: dict[str, type] = {
    'trajectory_publisher': TrajectoryPublisherParameters,
    'high_level_controller': HighLevelParameters,
    'low_level_controller': LowLevelParameters,
    'hardware_node': HardwareParameters,
    'robot_state_node': RobotStateParameters,
}


def ordered(schema) -> list:
    """The schema's fields: the node's own first, then inherited ones (the hardware's
    supervisor settings), the common ones last."""
    fields = settings(schema)
    own = set(vars(schema).get('__annotations__', {})) - set(COMMON)
    return ([fs for fs in fields if fs[0].name in own]
            + [fs for fs in fields if fs[0].name not in own and fs[0].name not in COMMON]
            + [fs for fs in fields if fs[0].name in COMMON])


def explain(spec) -> str:
    """One line: description [unit]; reason."""
    text = spec.description + (f' [{spec.unit}]' if spec.unit else '')
    if spec.config_file:
        text += f"; '' = config/{spec.config_file} of the package"
    return text + (f'; {spec.reason}' if spec.reason else '')
