"""The hardware interface over CANopen: CiA 402 drives in cyclic synchronous torque mode and a
load-cell / joint-encoder module (cdsm_core.runtime.hardware_interface).

``hardware_backend: 'cdsm_core.fieldbus.canopen_backend:CanopenBackend'`` with
``hardware_config`` the bus configuration (config/canopen/bus.yaml; docs/CANOPEN.md).

Life cycle on the bus (canopen_master.py does the CANopen):

* configure -- read and check the bus configuration, connect, bring every node up (NMT,
  heartbeat, PDO mapping, CST mode, torque limit 0x6072, hold gains) and each drive to
  *switched on*: voltage on, no torque (the seam's "nothing moves").
* activate -- the first SYNC and its sample (checked against q0), then each drive by SDO to
  operation enabled with target torque = torque offset = the static torque D tau0 of its
  measured tension (the drive equations (8)-(9) of Lou et al. 2021 at rest), and at once to
  quick stop active: the drives hold (:meth:`hold`).
* write -- target torques [per mille of rated, 0x6071] with controlword enable operation
  (which also ends a quick stop: 402 transition 16), one RPDO per drive; the drives apply it
  from the next SYNC (CiA 402 CST).
* hold -- controlword quick stop with the torque offset 0x60B2 = D tau0 of the latest sample
  (clipped to [-torque_limit, D tension_limit], the supervisor's clip): the drive holds its angle
  with that static torque (quick stop option 5-8: stay in quick stop active).
* read -- one SYNC, the TPDOs answering it, scaled to SI (bus configuration ``scaling``);
  stamps are k periods after activation for the k-th SYNC.
* deactivate -- controlword disable voltage to every drive, then the bus is released
  (activate again connects and brings up again).

Faults, counted in :meth:`CanopenBackend.bus_stats` (canopen_master.py): a lost or late TPDO
keeps that PDO's last values for ``missed_sync_limit`` SYNCs, then read raises HardwareError;
heartbeat loss, an EMCY and a drive fault raise HardwareError at once (the drive's error code in
the message): the hardware node then trips its supervisor to safe and holds.  The wired e-stop
chain (a drive's 0x60FD interlock bit, or a quick stop the backend did not command) is
:meth:`estop_input`'s reason: the node trips to estop.

Torque resolution is the bus's: 1 per mille of rated torque (1.27 mN m on the prototype), so
the torque a sample reports is the command rounded to it (conformance: torque_tolerance).
"""
from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from cdsm_core.fieldbus import cia402
from cdsm_core.fieldbus.bus_config import check_path, check_timing, load_bus_config
from cdsm_core.fieldbus.canopen_master import CanopenMaster
from cdsm_core.runtime.hardware_interface import (HardwareError, HardwareInterface, LimitsRefused, Measurement,
                                                  check_command, check_limits, motor_names)


class CanopenBackend(HardwareInterface):
    """CiA 402 drives and a load-cell / joint-encoder module on a CANopen bus (module docstring).

    Settings (configure): ``hardware_config`` (the bus configuration file), ``torque_limit``
    [N m] and ``tension_limit`` [N] (write's check, the drives' 0x6072 and the hold's clip),
    ``hold_stiffness`` [N m/rad] and ``hold_damping`` [N m s/rad] (the drives' quick stop hold,
    where the bus configuration names objects for them), ``pose_tolerance`` [rad] (activate:
    largest distance of the measured joints from q0; default 0.05)."""

    def __init__(self):
        self.master: CanopenMaster | None = None
        self.active = False
        self._holding = True
        self._last: Measurement | None = None
        self._k = 0

    # ------------------------------------------------------------------ life cycle
    def configure(self, robot, period: float, settings: Mapping[str, object]) -> None:
        path = check_path(settings.get('hardware_config'))
        self.robot, self.period, self.m = robot, float(period), robot.m
        self.motor_names = motor_names(robot)
        config = self.config = self._load_config(path, robot)
        check_timing(config, self.period)
        self.scaling = config.scaling
        self.lead = np.asarray(robot.drive.lead, float)
        self._take_limits(settings.get('torque_limit', robot.drive.torque_limit),
                          settings.get('tension_limit', 1.25 * robot.cables.tension_max))
        self.hold_gains = (float(settings.get('hold_stiffness', 0.05)), float(settings.get('hold_damping', 5.0e-3)))
        self.pose_tolerance = float(settings.get('pose_tolerance', 0.05))
        # where each channel sits in the fieldbus order (names travel with the values)
        self.joint_names, self.cable_names = config.joints, config.load_cells
        self._cable_of_motor = np.array([config.load_cells.index(node.cable) for node in config.drives])
        if self.master is not None:
            self.master.disconnect()
        self.master = CanopenMaster(config)
        self._up()
        self.active = False

    def _load_config(self, path, robot):
        return load_bus_config(path, robot, self.motor_names)

    def _up(self) -> None:
        self.master.connect()
        try:
            self.master.bring_up(self._permille(self.torque_limit), self.hold_gains)
        except Exception:
            self.master.disconnect()
            raise

    def activate(self, q0=None) -> Measurement:
        if self.master is None:
            raise HardwareError('CanopenBackend.activate before configure')
        if not self.master.connected:
            self._up()
        self._k = 0
        first = self._cycle()
        if q0 is not None:
            q0 = np.asarray(q0, float)
            q = first.aligned(self.robot.joint_names, self.motor_names, self.robot.cable_names).joint_position
            far = np.abs(q - q0)
            if np.any(far > self.pose_tolerance):
                k = int(np.argmax(far))
                raise HardwareError(f'CanopenBackend.activate: {self.robot.joint_names[k]} reads {q[k]:.4f} rad, '
                                    f'{far[k]:.4f} rad from q0 (tolerance {self.pose_tolerance:g} rad)')
        offset = self._hold_offset(first)
        for k, node in enumerate(self.config.drives):
            self.master.sdo_write(node, 0x60B2, int(offset[k]))
            self.master.sdo_write(node, 0x6071, int(offset[k]))
            self.master.command_state(node, cia402.CW_ENABLE_OPERATION, cia402.OPERATION_ENABLED)
            self.master.command_state(node, cia402.CW_QUICK_STOP, cia402.QUICK_STOP_ACTIVE)
        self._hold_permille = offset
        self._holding = True
        self.active = True
        return first

    def read(self) -> Measurement:
        self._require_active('read')
        return self._cycle()

    def write(self, motor_torques) -> None:
        self._require_active('write')
        tau = check_command(motor_torques, self.m, self.torque_limit)
        self._send(cia402.CW_ENABLE_OPERATION, self._permille(tau), np.zeros(self.m, int))
        self._holding = False

    def hold(self) -> None:
        self._require_active('hold')
        if not self._holding:       # begins here: the static torque of the latest sample
            self._hold_permille = self._hold_offset(self._last)
            self._holding = True
        self._send(cia402.CW_QUICK_STOP, self._hold_permille, self._hold_permille)

    def deactivate(self) -> None:
        self.active = False
        if self.master is not None and self.master.connected:
            try:
                self._send(cia402.CW_DISABLE_VOLTAGE, np.zeros(self.m, int), np.zeros(self.m, int))
            finally:
                self.master.disconnect()

    def set_limits(self, torque_limit, tension_limit: float) -> None:
        """New limits: write's check and the hold's clip at once, the drives' 0x6072 by SDO."""
        old = (self.torque_limit, self.tension_limit, self.upper)
        self._take_limits(torque_limit, tension_limit)
        try:
            if self.master is not None and self.master.connected:
                for k, node in enumerate(self.config.drives):
                    self.master.sdo_write(node, 0x6072, int(self._permille(self.torque_limit)[k]))
        except HardwareError as exc:
            self.torque_limit, self.tension_limit, self.upper = old
            raise LimitsRefused(f'CanopenBackend: the drives refused the new torque limit: {exc}') from None

    def estop_input(self) -> str | None:
        """The e-stop chain as the drives reported it at the latest SYNC: the configured input bit
        (0x60FD bit 3), or a quick stop active the backend did not command."""
        if not self.active or self.master is None:
            return None
        reasons = []
        for node in self.config.drives:
            values = self.master.values[node.node_id]
            if self.config.estop_input is not None:
                index, bit = self.config.estop_input
                if values.get((index, 0), 0) >> bit & 1:
                    reasons.append(f'e-stop chain open at {node.name} (node {node.node_id}, 0x{index:04X} bit {bit})')
                    continue
            word = values.get((0x6041, 0))
            if not self._holding and word is not None and cia402.state_of(word) == cia402.QUICK_STOP_ACTIVE:
                reasons.append(f'{node.name} (node {node.node_id}) in quick stop active, not commanded')
        return '; '.join(reasons) or None

    def bus_stats(self) -> dict:
        """Counters of the bus's faults (canopen_master.CanopenMaster.stats)."""
        return dict(self.master.stats) if self.master is not None else {}

    # ------------------------------------------------------------------ helpers
    def _require_active(self, what: str) -> None:
        if not self.active:
            raise HardwareError(f'CanopenBackend.{what}: not active (configure and activate first)')

    def _take_limits(self, torque_limit, tension_limit) -> None:
        torque, tension = check_limits(torque_limit, tension_limit, self.m, 'CanopenBackend')
        if np.any(self._permille(torque) > 0xFFFF):
            raise LimitsRefused(f'CanopenBackend: torque limit {torque.tolist()} N m beyond 0x6072\'s range')
        self.torque_limit, self.tension_limit = torque, tension
        self.upper = np.minimum(self.torque_limit, self.lead * tension)

    def _permille(self, torque) -> np.ndarray:
        return np.rint(np.asarray(torque, float) / self.scaling.rated_torque * 1000.0).astype(int)

    def _hold_offset(self, sample: Measurement) -> np.ndarray:
        """Per mille of D tau0 per drive, clipped as the supervisor clips a hold torque."""
        tension = np.asarray(sample.cable_tension, float)[self._cable_of_motor]
        return self._permille(np.clip(self.lead * tension, -self.torque_limit, self.upper))

    def _send(self, controlword: int, target, offset) -> None:
        """One RPDO per drive: controlword, target torque, torque offset (the configured layout)."""
        for k, node in enumerate(self.config.drives):
            values = {(0x6040, 0): controlword, (0x6071, 0): int(target[k]), (0x60B2, 0): int(offset[k])}
            for pdo in node.rpdo:
                self.master.send(pdo.cob_id, pdo.layout.pack(*(values.get(e, 0) for e in pdo.entries)))

    def _cycle(self) -> Measurement:
        self.master.cycle()
        s, values = self.scaling, self.master.values
        drives = [values[node.node_id] for node in self.config.drives]
        module = values[self.config.sensor_module.node_id]
        n, m = len(self.joint_names), len(self.cable_names)
        sample = Measurement(
            self._k * int(round(self.period * 1e9)), self.joint_names,
            np.array([module[(0x2100, k + 1)] for k in range(n)], float) * s.joint_rad,
            np.array([module[(0x2101, k + 1)] for k in range(n)], float) * s.joint_rad,
            self.motor_names,
            np.array([d[(0x6064, 0)] for d in drives], float) * s.motor_rad,
            np.array([d[(0x606C, 0)] for d in drives], float) * s.motor_rad,
            np.array([d[(0x6077, 0)] for d in drives], float) * (s.rated_torque / 1000.0),
            self.cable_names,
            np.array([module[(0x6401, k + 1)] for k in range(m)], float) * s.load_cell_unit)
        self._k += 1
        self._last = sample
        return sample
