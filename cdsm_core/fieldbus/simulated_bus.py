"""The CANopen backend with its simulated slaves in the same process: the whole bus for a graph.

``hardware_backend: 'cdsm_core.fieldbus.simulated_bus:SimulatedBusBackend'`` with
``hardware_config`` the bus configuration (interface ``virtual``; '' = the packaged
config/canopen/bus.yaml, so ``cdsm run --hardware-backend ...`` alone runs through the bus).
configure starts the simulated slaves (cdsm_core/fieldbus/sim_slaves.py) with the plant of the
node's ``robot_config`` / ``plant_config`` / ``seed``, each in its own thread, on a channel of
python-can's in-process virtual bus of this backend's own (two such backends in one process
never hear each other), then configures the CANopen master on it exactly as for real drives;
activate puts the simulated arm at q0 first.  Everything between the master and the plant is
CANopen frames.

As a simulation it offers what PlantBackend offers: :meth:`truth` (the plant's exact state)
and the e-stop button (:meth:`press_estop` / :meth:`release_estop`: the chain at every drive's
interlock input).
"""
from __future__ import annotations

import dataclasses
import itertools

from cdsm_core.config import ConfigError, config_file, load_yaml
from cdsm_core.fieldbus.bus_config import load_bus_config
from cdsm_core.fieldbus.canopen_backend import CanopenBackend
from cdsm_core.fieldbus.sim_slaves import SimulatedSlaves
from cdsm_core.runtime.hardware_interface import HardwareError, Truth
from cdsm_core.sim.plant import Plant

_CHANNELS = itertools.count(1)


class SimulatedBusBackend(CanopenBackend):
    """CanopenBackend over python-can's virtual bus, with the simulated slaves behind it."""

    def __init__(self):
        super().__init__()
        self.slaves: SimulatedSlaves | None = None

    def configure(self, robot, period, settings) -> None:
        settings = dict(settings)
        settings['hardware_config'] = settings.get('hardware_config') or str(config_file('canopen/bus.yaml'))
        self._settings = settings
        self.close()
        super().configure(robot, period, settings)

    def _load_config(self, path, robot):
        config = load_bus_config(path, robot, self.motor_names)
        if config.bus.interface != 'virtual':
            raise ConfigError('bus.interface', f'{config.bus.interface!r}: the simulated slaves run on '
                                               "python-can's in-process 'virtual' bus only", path)
        channel = f'{config.bus.channel}_sim{next(_CHANNELS)}'
        config = dataclasses.replace(config, bus=dataclasses.replace(config.bus, channel=channel))
        seed = self._settings.get('seed')
        plant = Plant.from_config(load_yaml(self._settings['robot_config']), load_yaml(self._settings['plant_config']),
                                  seed=None if seed is None else int(seed))
        self.slaves = SimulatedSlaves(config, plant, self.period).start()
        return config

    def activate(self, q0=None):
        if q0 is None:
            raise HardwareError('SimulatedBusBackend.activate: the simulation needs q0, the initial pose')
        if self.slaves is not None:
            self.slaves.reset(q0)
        return super().activate(q0)

    def close(self) -> None:
        """Release the bus and stop the slaves (configure again to use the backend)."""
        self.deactivate()
        if self.slaves is not None:
            self.slaves.stop()
            self.slaves = None

    def press_estop(self) -> None:
        self.slaves.press_estop()

    def release_estop(self) -> None:
        self.slaves.release_estop()

    def truth(self) -> Truth:
        """The plant's exact state at the latest SYNC (analysis only: never a controller's)."""
        self._require_active('truth')
        s = self.slaves.plant.state
        robot = self.slaves.plant.true_robot
        return Truth(int(round(s.t * 1e9)), tuple(robot.joint_names), s.q, s.dq, tuple(robot.cable_names), s.tau0)
