"""The simulated Plant behind the hardware interface (cdsm_core.runtime.hardware_interface).

``hardware_backend: 'cdsm_core.sim.plant_backend:PlantBackend'`` (the hardware node's
default).  Step-driven: every :meth:`PlantBackend.read` integrates the plant
(cdsm_core/sim/plant.py) over one period with the torque in force -- the last command
written (zero-order hold), or the quick-stop hold's servo evaluated on the latest sample --
and samples its sensors.  The arithmetic is the one the hardware node ran before the seam:
the hold is cdsm_core.runtime.drive_supervisor.Supervisor.hold_torque's, clipped as the
supervisor clips it, latched at the same moments (activation: the static balance of q(0);
a hold after commands: the sample at the hold), so a graph on this backend behaves
bit for bit as before.

A *realisation* instead of plant.yaml's own truth: the ``hardware_config`` file (the node's
parameter, settings['hardware_config']) holds this backend's own settings
(:class:`PlantBackendSettings`), e.g.::

    uncertainty_config: /abs/path/config/uncertainty.yaml   # relative: to this file's folder
    realisation: 100000                                     # a seed of that uncertainty set
    held_out: true                                          # refuse a seed outside seeds.held_out

The plant is then the campaign's for that seed (cdsm_core/study/campaign.py run_task):
``draw(uncertainty, seed, robot data, plant data, plane axes)`` (cdsm_core/sim/uncertainty.py)
and ``Plant.from_config(real.robot_data, real.plant_data, nominal=robot)`` -- true robot,
plant truth and sensor noise (the draw's ``plant.seed``; the node's ``seed`` must stay -1).
What a realisation draws but a graph cannot take from it: the loop (delay, jitter, loss: the
graph's loop is its own) and the initial offset (the hardware node's q(0) comes from
experiment_config; :attr:`PlantBackend.realisation` holds the draw for whoever wants it).
Unknown or malformed keys raise ConfigError naming the file and the field at configure,
before anything moves.

Truth, for analysis only: :meth:`PlantBackend.truth` returns the exact (noise-free) joint
state and input tensions of the latest sample (cdsm_core.runtime.hardware_interface.Truth);
the hardware node publishes it on ``~/truth`` and ``~/truth_tensions`` (docs/INTERFACES.md).

The simulated e-stop button: :meth:`PlantBackend.press_estop` opens the drives' wired e-stop
chain (:meth:`PlantBackend.estop_input` then gives its reason every tick, as a real driver's
would), :meth:`PlantBackend.release_estop` closes it again; the plant itself does not react
(a real drive's safe torque off is the drive's), the hardware node's supervisor does.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cdsm_core.config import ConfigError, Fields, load_yaml, parse, setting
from cdsm_core.runtime.hardware_interface import (HardwareError, HardwareInterface, Measurement, Truth,
                                                  check_command, check_limits, motor_names)
from cdsm_core.sim.plant import Plant


@dataclass(frozen=True, kw_only=True)
class PlantBackendSettings:
    """The plant backend's own settings: the top level of the ``hardware_config`` file."""

    uncertainty_config: str = setting(
        "the uncertainty set (config/uncertainty.yaml's form) the realisation is drawn from; "
        "'' = no realisation (plant.yaml's truth); a relative path is taken from this file's folder",
        kind='string', default='')
    realisation: int | None = setting(
        'seed of the realisation (uncertainty.yaml seeds: training or held_out); null = none',
        kind='integer', lo=0, default=None)
    held_out: bool = setting('evaluation: refuse a realisation outside uncertainty.seeds.held_out',
                             kind='bool', default=False)

    def check(self, fields: Fields) -> None:
        if self.uncertainty_config and self.realisation is None:
            raise fields.error('realisation', 'missing: uncertainty_config is given, so is the seed to draw')
        if self.realisation is not None and not self.uncertainty_config:
            raise fields.error('uncertainty_config', 'missing: a realisation is drawn from an uncertainty set')
        if self.held_out and self.realisation is None:
            raise fields.error('held_out', 'true without a realisation')


def load_settings(path) -> PlantBackendSettings:
    """The ``hardware_config`` file ('' or None: the defaults, plant.yaml's own truth)."""
    if not path:
        return PlantBackendSettings()
    return parse(PlantBackendSettings, Fields(load_yaml(path), path), ignored=())


def realisation_of(settings: PlantBackendSettings, config_path, robot, robot_data: dict,
                   plant_data: dict):
    """The realisation the settings name (cdsm_core.sim.uncertainty.Realisation), or None.

    ``config_path``: the hardware_config file (errors name it; relative paths start there)."""
    if settings.realisation is None:
        return None
    from cdsm_core.sim.uncertainty import draw, load_uncertainty
    path = Path(settings.uncertainty_config)
    if not path.is_absolute():
        path = Path(config_path).resolve().parent / path
    if not path.is_file():
        raise ConfigError('uncertainty_config', f'no such file {path}', config_path)
    uncertainty = load_uncertainty(path)
    held_out = uncertainty.seeds.held_out.seeds
    if settings.held_out and settings.realisation not in held_out:
        raise ConfigError('realisation', f'{settings.realisation} is not a held-out seed of {path} '
                                         f'({held_out.start}..{held_out.stop - 1})', config_path)
    return draw(uncertainty, settings.realisation, robot_data, plant_data, robot.plane_axes)


class PlantBackend(HardwareInterface):
    """The simulated POWERLINK drives, encoders and load cells of the true CDSM.

    Settings (configure): ``robot_config`` (path: the nominal model the plant perturbs into
    its truth), ``plant_config`` (path: plant.yaml), ``seed`` (sensor noise; None: the
    config's), ``torque_limit`` [N m] and ``tension_limit`` [N] (the hold's clip, as the
    supervisor's), ``hold_stiffness`` [N m/rad], ``hold_damping`` [N m s/rad],
    ``hardware_config`` (path or '': :class:`PlantBackendSettings`, a realisation)."""

    def __init__(self):
        self.plant: Plant | None = None
        self.active = False
        self._holding = True
        self._hold = None          # (motor angle [rad], tension [N]) where the hold began
        self._command = None
        self._last: Measurement | None = None
        self.realisation = None    # cdsm_core.sim.uncertainty.Realisation, when hardware_config names one
        self._estop: str | None = None     # the simulated e-stop chain: None closed, else why open
        self._staged: list = []    # (time into the coming period [s], command or None: hold)

    @classmethod
    def around(cls, plant: Plant, robot, period: float, torque_limit, tension_limit: float,
               hold_stiffness: float, hold_damping: float) -> 'PlantBackend':
        """A configured backend around a plant already built (the headless run's, a
        campaign realisation's): the limits and the hold's gains as the supervisor's."""
        backend = cls()
        backend._take_robot(robot, period)
        backend.plant = plant
        backend._take_limits(torque_limit, tension_limit)
        backend.hold_stiffness, backend.hold_damping = float(hold_stiffness), float(hold_damping)
        return backend

    def _take_robot(self, robot, period: float) -> None:
        self.robot = robot
        self.period = float(period)
        self.m = robot.m
        self.joint_names = tuple(robot.joint_names)
        self.motor_names = motor_names(robot)
        self.cable_names = tuple(robot.cable_names)
        self.lead = np.asarray(robot.drive.lead, float)

    # ------------------------------------------------------------------ life cycle
    def configure(self, robot, period: float, settings: Mapping[str, object]) -> None:
        self._take_robot(robot, period)
        robot_config = settings['robot_config']
        seed = settings.get('seed')
        config_path = settings.get('hardware_config') or ''
        own = load_settings(config_path)        # bad keys: ConfigError here, before anything moves
        robot_data = load_yaml(robot_config) if not isinstance(robot_config, dict) else robot_config
        plant_path = settings['plant_config']
        plant_data = load_yaml(plant_path)
        self.realisation = realisation_of(own, config_path, robot, robot_data, plant_data)
        if self.realisation is None:
            self.plant = Plant.from_config(robot_data, plant_data, seed=None if seed is None else int(seed))
        else:
            if seed is not None:
                raise ConfigError('realisation', f'the realisation draws its own sensor-noise seed; the '
                                                 f'node\'s seed ({seed}) must stay -1', config_path)
            real = self.realisation
            # as the campaign builds a run's plant (cdsm_core/study/campaign.py run_task)
            self.plant = Plant.from_config(real.robot_data, real.plant_data, plant_path=plant_path,
                                           nominal=robot)
        self._take_limits(settings.get('torque_limit', robot.drive.torque_limit),
                          settings.get('tension_limit', 1.25 * robot.cables.tension_max))
        self.hold_stiffness = float(settings.get('hold_stiffness', 0.05))
        self.hold_damping = float(settings.get('hold_damping', 5.0e-3))
        self.active = False

    def activate(self, q0=None) -> Measurement:
        if self.plant is None:
            raise HardwareError('PlantBackend.activate before configure')
        if q0 is None:
            raise HardwareError('PlantBackend.activate: the simulation needs q0, the initial pose')
        plant = self.plant
        # One throw-away step compiles (or loads) the plant's numba kernels now, not in the
        # first tick: after a fresh install that takes seconds.  reset() restarts the noise.
        plant.reset(q0)
        plant.step(plant.holding_torque, self.period)
        plant.reset(q0)
        self._last = self._sample()
        # the drives come up holding the initial pose with its static balance tension
        self._hold = (np.array(self._last.motor_position, float), np.array(plant.holding_torque / self.lead))
        self._holding = True
        self._command = None
        self._staged = []
        self.active = True
        return self._last

    def read(self) -> Measurement:
        self._require_active('read')
        tau = self._torque()
        then = []
        staged, self._staged = self._staged, []
        for at, command in staged:
            if command is None:
                self.hold()
            else:               # checked by stage() as write checks it
                self._command, self._holding = command, False
            then.append((at, self._torque()))
        self.plant.step(tau, self.period, then)
        self._last = self._sample()
        return self._last

    def stage(self, at: float, motor_torques=None) -> None:
        """Simulation only: from ``at`` [s] into the period the next :meth:`read` integrates,
        the drives take this command (None: they hold) -- a command reaching them inside the
        cycle (cdsm_core/runtime/drive_cycle.py, a modelled link's).  Checked as write's."""
        self._require_active('stage')
        if motor_torques is not None:
            motor_torques = check_command(motor_torques, self.m, self.torque_limit)
        self._staged.append((float(at), motor_torques))

    def _torque(self) -> np.ndarray:
        """The torque in force: the command, or the hold's servo on the latest sample."""
        if not self._holding:
            return self._command
        last = self._last
        angle, tension = self._hold
        # Supervisor.hold_torque and its clip, term for term (drive_supervisor.py)
        raw = (self.lead * tension + self.hold_stiffness * (angle - np.asarray(last.motor_position))
               - self.hold_damping * np.asarray(last.motor_velocity))
        return np.clip(raw, -self.torque_limit, self.upper)

    def write(self, motor_torques) -> None:
        self._require_active('write')
        self._command = check_command(motor_torques, self.m, self.torque_limit)
        self._holding = False

    def hold(self) -> None:
        self._require_active('hold')
        if not self._holding:       # begins here: the sample the hold starts from
            last = self._last
            self._hold = (np.array(last.motor_position, float), np.array(last.cable_tension, float))
            self._holding = True

    def deactivate(self) -> None:
        self.active = False

    def set_limits(self, torque_limit, tension_limit: float) -> None:
        """New limits for write's check and the hold's clip from the next write or read
        (refused, keeping the old ones, unless every torque limit and the tension limit are
        positive and finite)."""
        self._take_limits(torque_limit, tension_limit)

    def _take_limits(self, torque_limit, tension_limit) -> None:
        torque, tension = check_limits(torque_limit, tension_limit, self.m, 'PlantBackend')
        self.torque_limit, self.tension_limit = torque, tension
        # the supervisor's clip of a hold torque: +-torque_limit and, upwards, D tension_limit
        self.upper = np.minimum(self.torque_limit, self.lead * tension)

    def estop_input(self) -> str | None:
        return self._estop

    def press_estop(self, reason: str = 'simulated e-stop button pressed') -> None:
        """Open the simulated wired e-stop chain (a test's or a bench's button)."""
        self._estop = str(reason) or 'simulated e-stop button pressed'

    def release_estop(self) -> None:
        """Close the chain again (the drives stay latched until the node's reset)."""
        self._estop = None

    def truth(self) -> Truth:
        """The plant's exact state at the latest sample (analysis only: never a controller's)."""
        self._require_active('truth')
        s = self.plant.state
        return Truth(int(round(s.t * 1e9)), self.joint_names, s.q, s.dq, self.cable_names, s.tau0)

    # ------------------------------------------------------------------ helpers
    def _require_active(self, what: str) -> None:
        if not self.active:
            raise HardwareError(f'PlantBackend.{what}: not active (configure and activate first)')

    def _sample(self) -> Measurement:
        return self.plant.measure()      # the seam's Measurement, named as the robot config
