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
"""
from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from cdsm_core.config import load_yaml
from cdsm_core.runtime.hardware_interface import (HardwareError, HardwareInterface, Measurement,
                                                  check_command, motor_names)
from cdsm_core.sim.plant import Plant


class PlantBackend(HardwareInterface):
    """The simulated POWERLINK drives, encoders and load cells of the true CDSM.

    Settings (configure): ``robot_config`` (path: the nominal model the plant perturbs into
    its truth), ``plant_config`` (path: plant.yaml), ``seed`` (sensor noise; None: the
    config's), ``torque_limit`` [N m] and ``tension_limit`` [N] (the hold's clip, as the
    supervisor's), ``hold_stiffness`` [N m/rad], ``hold_damping`` [N m s/rad]."""

    def __init__(self):
        self.plant: Plant | None = None
        self.active = False
        self._holding = True
        self._hold = None          # (motor angle [rad], tension [N]) where the hold began
        self._command = None
        self._last: Measurement | None = None

    # ------------------------------------------------------------------ life cycle
    def configure(self, robot, period: float, settings: Mapping[str, object]) -> None:
        self.robot = robot
        self.period = float(period)
        self.m = robot.m
        self.joint_names = tuple(robot.joint_names)
        self.motor_names = motor_names(robot)
        self.cable_names = tuple(robot.cable_names)
        robot_config = settings['robot_config']
        seed = settings.get('seed')
        self.plant = Plant.from_config(load_yaml(robot_config) if not isinstance(robot_config, dict)
                                       else robot_config, load_yaml(settings['plant_config']),
                                       seed=None if seed is None else int(seed))
        self.lead = np.asarray(robot.drive.lead, float)
        self.torque_limit = np.broadcast_to(np.asarray(settings.get('torque_limit', robot.drive.torque_limit),
                                                       float), (self.m,)).copy()
        tension_limit = float(settings.get('tension_limit', 1.25 * robot.cables.tension_max))
        # the supervisor's clip of a hold torque: +-torque_limit and, upwards, D tension_limit
        self.upper = np.minimum(self.torque_limit, self.lead * tension_limit)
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
        self.active = True
        return self._last

    def read(self) -> Measurement:
        self._require_active('read')
        last = self._last
        if self._holding:
            angle, tension = self._hold
            # Supervisor.hold_torque and its clip, term for term (drive_supervisor.py)
            raw = (self.lead * tension + self.hold_stiffness * (angle - np.asarray(last.motor_position))
                   - self.hold_damping * np.asarray(last.motor_velocity))
            tau = np.clip(raw, -self.torque_limit, self.upper)
        else:
            tau = self._command
        self.plant.step(tau, self.period)
        self._last = self._sample()
        return self._last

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

    # ------------------------------------------------------------------ helpers
    def _require_active(self, what: str) -> None:
        if not self.active:
            raise HardwareError(f'PlantBackend.{what}: not active (configure and activate first)')

    def _sample(self) -> Measurement:
        s = self.plant.measure()
        return Measurement(int(round(s.t * 1e9)), self.joint_names, s.q, s.dq, self.motor_names,
                           s.motor_position, s.motor_velocity, s.motor_effort, self.cable_names, s.tau0)
