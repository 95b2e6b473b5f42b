"""Simulated CANopen slaves: one CiA 402 drive per cable and one load-cell / joint-encoder module,
with the simulated plant (cdsm_core/sim/plant.py) behind them, on the bus the configuration
names (config/canopen/bus.yaml).

Each slave is a ``canopen.LocalNode`` whose object dictionary comes from the same EDS file the
master reads; SDO, NMT and heartbeat are the library's, the PDO mapping is the one the master
wrote over SDO (read back from the object dictionary when the node goes operational).  The
slaves run in their network's notifier thread: on every SYNC they

1. integrate the plant over the period that ended at this SYNC (none on the first SYNC after
   :meth:`SimulatedSlaves.reset`: no period has elapsed) with the torque each drive applies:
   the target torque plus the torque offset in operation enabled (CST, clipped to 0x6072), the
   quick stop hold in quick stop active (below), zero in every other state;
2. sample the plant's sensors (Plant.measure) and answer with every TPDO.

So the world is step-driven by the SYNC, as cdsm_core.sim.plant_backend.PlantBackend's is by its
read: the sample the master gets for SYNC k is the plant at k periods.  The quick stop hold is
PlantBackend's hold in the drive: ``0x60B2 + K (theta_h - theta) - C theta'`` with theta_h the
motor angle latched on entering quick stop active, K and C the manufacturer objects
0x2010 / 0x2011 the master writes, theta and theta' the drive's encoder at the last SYNC.

Faults for tests (each detected by the master: canopen_backend.py): :meth:`drop` a TPDO for
some SYNCs, :meth:`delay` one, :meth:`silence` a node (no PDO, SDO or heartbeat),
:meth:`stop_heartbeat`, :meth:`raise_fault` (EMCY with the error code, then the 402 fault
state), :meth:`press_estop` (the chain at every drive's interlock input, 0x60FD bit 3).

On python-can's ``virtual`` interface the slaves must live in the backend's process (that bus
is in-process); with SocketCAN they may run as their own process (:func:`main`).
"""
from __future__ import annotations

import argparse
import struct
import threading
import time

import canopen
import numpy as np

from cdsm_core.config import CONTROL_PERIOD, load_yaml
from cdsm_core.fieldbus import cia402
from cdsm_core.fieldbus.bus_config import STRUCT_CODES, BusConfig, Node, load_bus_config
from cdsm_core.sim.plant import Plant

OPERATIONAL = 5
_RANGES = {code: (-(1 << (8 * struct.calcsize(code) - 1)), (1 << (8 * struct.calcsize(code) - 1)) - 1)
           for code in 'bhi'}
_RANGES.update({code: (0, (1 << (8 * struct.calcsize(code))) - 1) for code in 'BHI'})


def _layouts(local: canopen.LocalNode, comm_base: int, map_base: int) -> list[tuple[int, list, struct.Struct]]:
    """The enabled PDOs in a local node's object dictionary: (COB-ID, entries, layout)."""
    out = []
    for k in range(512):
        if comm_base + k not in local.object_dictionary:
            continue
        cob = local.sdo[comm_base + k][1].raw
        if cob & 0x80000000:
            continue
        entries, codes = [], '<'
        for sub in range(1, local.sdo[map_base + k][0].raw + 1):
            value = local.sdo[map_base + k][sub].raw
            index, subindex = value >> 16, (value >> 8) & 0xFF
            obj = local.object_dictionary[index]
            var = obj if isinstance(obj, canopen.objectdictionary.ODVariable) else obj[subindex]
            entries.append((index, subindex))
            codes += STRUCT_CODES[var.data_type]
        if entries:
            out.append((cob & 0x7FF, entries, struct.Struct(codes)))
    return out


def _pack(layout: struct.Struct, entries, values: dict) -> bytes:
    """One PDO's bytes, each value saturated to its type's range (a sensor at full scale)."""
    ints = []
    for code, entry in zip(layout.format[1:], entries):
        lo, hi = _RANGES.get(code, (-np.inf, np.inf))
        ints.append(min(max(values[entry], lo), hi))
    return layout.pack(*ints)


class SimDrive:
    """One simulated CiA 402 drive: its state machine, targets and what it reports."""

    def __init__(self, node: Node, local: canopen.LocalNode, rated_torque: float):
        self.node, self.local = node, local
        self.machine = cia402.Drive402()
        self.rated = rated_torque                  # N m per 1000 per mille
        self.mode = 0
        self.target = self.offset = 0              # per mille
        self.max_torque = 1000                     # 0x6072, per mille
        self.stiffness = self.damping = 0.0        # 0x2010, 0x2011
        self.hold_angle = None
        self.error_code = self.error_register = 0
        self.values = {(0x6041, 0): self.machine.statusword, (0x6064, 0): 0, (0x6077, 0): 0,
                       (0x606C, 0): 0, (0x60FD, 0): 0}

    def write(self, index: int, value) -> None:
        if index == 0x6040:
            self.machine.controlword(int(value))
            if self.machine.state not in (cia402.FAULT, cia402.FAULT_REACTION_ACTIVE):
                self.error_code = self.error_register = 0       # a fault reset clears them
        elif index == 0x6060:
            self.mode = int(value)
        elif index == 0x6071:
            self.target = int(value)
        elif index == 0x60B2:
            self.offset = int(value)
        elif index == 0x6072:
            self.max_torque = int(value)
        elif index == 0x2010:
            self.stiffness = float(value)
        elif index == 0x2011:
            self.damping = float(value)

    def read(self, index: int, sub: int):
        if index == 0x6041:
            return self.machine.statusword
        if index == 0x6061:
            return self.mode
        if index == 0x603F:
            return self.error_code
        if index == 0x1001:
            return self.error_register
        return self.values.get((index, sub))

    def torque(self, theta: float, dtheta: float) -> float:
        """The torque [N m] the drive applies over the coming period."""
        state, limit = self.machine.state, self.max_torque * self.rated / 1000.0
        if state != cia402.QUICK_STOP_ACTIVE:
            self.hold_angle = None
        if state == cia402.OPERATION_ENABLED and self.mode == cia402.MODE_CST:
            return float(np.clip((self.target + self.offset) * self.rated / 1000.0, -limit, limit))
        if state == cia402.QUICK_STOP_ACTIVE:
            if self.hold_angle is None:
                self.hold_angle = theta            # latched where the quick stop began
            raw = (self.offset * self.rated / 1000.0 + self.stiffness * (self.hold_angle - theta)
                   - self.damping * dtheta)
            return float(np.clip(raw, -limit, limit))
        return 0.0


class SimulatedSlaves:
    """The slaves of one bus configuration with one plant behind them (see the module docstring)."""

    def __init__(self, config: BusConfig, plant: Plant, period: float = CONTROL_PERIOD):
        self.config, self.plant, self.period = config, plant, float(period)
        robot = plant.true_robot
        self._cable_index = [list(robot.cable_names).index(c) for c in config.load_cells]
        self._joint_index = [list(robot.joint_names).index(j) for j in config.joints]
        self.lock = threading.Lock()
        self.network = canopen.Network()
        self.locals: dict[int, canopen.LocalNode] = {}
        self.drives: dict[int, SimDrive] = {}
        self.tpdos: dict[int, list] = {}
        self.rpdos: dict[int, list] = {}
        self.last = None                 # the plant's latest Measurement (the truth tests compare with)
        self.syncs = 0                   # SYNCs answered since reset
        self._started = False
        self._dropped: dict[tuple[int, int], int] = {}
        self._delayed: dict[tuple[int, int], float] = {}
        self._silent: set[int] = set()
        self._estop = False

    # ------------------------------------------------------------------ life cycle
    def start(self) -> 'SimulatedSlaves':
        bus = self.config.bus
        self.network.connect(interface=bus.interface, channel=bus.channel, bitrate=bus.bitrate)
        for node in self.config.nodes:
            local = canopen.LocalNode(node.node_id, canopen.import_od(str(node.eds), node.node_id))
            self.network.add_node(local)
            self.locals[node.node_id] = local
            if node.role == 'drive':
                drive = self.drives[node.node_id] = SimDrive(node, local, self.config.scaling.rated_torque)
                local.add_write_callback(lambda index, subindex, od, data, d=drive: d.write(index, od.decode_raw(data)))
                local.add_read_callback(lambda index, subindex, od, d=drive: d.read(index, subindex))
            local.nmt.send_command(0x80)          # boot: initialising -> pre-operational
            self.network.subscribe(0, lambda can_id, data, ts, n=node.node_id: self._on_nmt(n))
        self.network.subscribe(0x80, self._on_sync)
        return self

    def stop(self) -> None:
        for local in self.locals.values():
            local.nmt.stop_heartbeat()
        self.network.disconnect()

    def reset(self, q0) -> None:
        """The arm at rest at q0, cables pretensioned (Plant.reset); the next SYNC is the first."""
        with self.lock:
            # a throw-away step compiles (or loads) the plant's numba kernels now, not inside the
            # first SYNC's window (seconds after a fresh install), as PlantBackend.activate does
            self.plant.reset(np.asarray(q0, float))
            self.plant.step(self.plant.holding_torque, self.period)
            self.plant.reset(np.asarray(q0, float))
            self.last = self.plant.measure()
            self.syncs, self._started = 0, False

    # ------------------------------------------------------------------ faults (tests)
    def drop(self, node_id: int, pdo: int = 1, syncs: int = 1) -> None:
        """Do not send TPDO ``pdo`` of the node for the next ``syncs`` SYNCs (lost frames)."""
        self._dropped[(node_id, pdo)] = syncs

    def delay(self, node_id: int, pdo: int = 1, seconds: float = 0.01) -> None:
        """Send TPDO ``pdo`` of the node ``seconds`` after the next SYNC (a late PDO)."""
        self._delayed[(node_id, pdo)] = seconds

    def silence(self, node_id: int) -> None:
        """The node stops answering: no PDO, no SDO, no heartbeat."""
        self._silent.add(node_id)
        self.locals[node_id].nmt.stop_heartbeat()
        self.network.unsubscribe(0x600 + node_id)

    def stop_heartbeat(self, node_id: int) -> None:
        self.locals[node_id].nmt.stop_heartbeat()

    def restore(self) -> None:
        """Undo every injected fault: frames and heartbeats flow, SDO answers, the chain is closed
        (a faulted drive stays in fault until the master's fault reset)."""
        self._dropped.clear()
        self._delayed.clear()
        for node_id in self._silent:
            self.network.subscribe(0x600 + node_id, self.locals[node_id].sdo.on_request)
        self._silent.clear()
        for local in self.locals.values():
            local.nmt.start_heartbeat(local.nmt._heartbeat_time_ms)
        self._set_interlock(False)

    def raise_fault(self, node_id: int, code: int = 0x2310) -> None:
        """The drive detects a fault (default 0x2310, continuous over-current): EMCY, then fault."""
        drive = self.drives[node_id]
        with self.lock:
            drive.error_code, drive.error_register = code, 0x01 | (0x02 if code >> 12 == 2 else 0)
            drive.machine.fault()
        self.locals[node_id].emcy.send(code, drive.error_register)

    def press_estop(self) -> None:
        """Open the e-stop chain at every drive's interlock input (the drives quick-stop)."""
        self._set_interlock(True)

    def release_estop(self) -> None:
        self._set_interlock(False)

    def _set_interlock(self, open_: bool) -> None:
        with self.lock:
            self._estop = open_
            for drive in self.drives.values():
                drive.machine.set_interlock(open_)

    # ------------------------------------------------------------------ the bus
    def _on_nmt(self, node_id: int) -> None:
        local = self.locals[node_id]
        if local.nmt.state == 'OPERATIONAL':     # the master's mapping, from the object dictionary
            self.tpdos[node_id] = _layouts(local, 0x1800, 0x1A00)
            self.rpdos[node_id] = _layouts(local, 0x1400, 0x1600)
            for cob, entries, layout in self.rpdos[node_id]:
                self.network.subscribers.pop(cob, None)      # a mapping written again replaces the old
                self.network.subscribe(cob, lambda can_id, data, ts, n=node_id, e=entries, lay=layout:
                                       self._on_rpdo(n, e, lay, data))

    def _on_rpdo(self, node_id: int, entries, layout, data) -> None:
        drive = self.drives.get(node_id)
        if drive is None or node_id in self._silent or len(data) != layout.size:
            return
        with self.lock:
            for (index, _), value in zip(entries, layout.unpack(bytes(data))):
                drive.write(index, value)

    def _on_sync(self, can_id, data, timestamp) -> None:
        with self.lock:
            if self.last is None:
                return
            last = self.last
            if self._started:
                tau = np.zeros(self.plant.m)
                for i, node in enumerate(self.config.drives):      # motor_names order = the plant's
                    tau[i] = self.drives[node.node_id].torque(last.motor_position[i], last.motor_velocity[i])
                self.plant.step(tau, self.period)
                last = self.last = self.plant.measure()
            self._started = True
            self.syncs += 1
            frames = self._frames(last)
        for key, cob, payload in frames:
            delay = self._delayed.pop(key, None)
            if delay is not None:
                threading.Timer(delay, self.network.send_message, (cob, payload)).start()
            else:
                self.network.send_message(cob, payload)

    def _frames(self, m) -> list:
        scaling = self.config.scaling
        values = {}
        for i, node in enumerate(self.config.drives):
            drive = self.drives[node.node_id]
            drive.values[(0x6041, 0)] = drive.machine.statusword
            drive.values[(0x6064, 0)] = int(round(m.motor_position[i] / scaling.motor_rad))
            drive.values[(0x606C, 0)] = int(round(m.motor_velocity[i] / scaling.motor_rad))
            drive.values[(0x6077, 0)] = int(round(m.motor_torque[i] / scaling.rated_torque * 1000.0))
            drive.values[(0x60FD, 0)] = (1 << 3) if self._estop else 0
            values[node.node_id] = drive.values
        module = {}
        for k, c in enumerate(self._cable_index):
            module[(0x6401, k + 1)] = int(round(m.cable_tension[c] / scaling.load_cell_unit))
        for k, j in enumerate(self._joint_index):
            module[(0x2100, k + 1)] = int(round(m.joint_position[j] / scaling.joint_rad))
            module[(0x2101, k + 1)] = int(round(m.joint_velocity[j] / scaling.joint_rad))
        values[self.config.sensor_module.node_id] = module
        frames = []
        for node_id, layouts in self.tpdos.items():
            if node_id in self._silent or self.locals[node_id].nmt.state != 'OPERATIONAL':
                continue
            for number, (cob, entries, layout) in enumerate(layouts, start=1):
                key = (node_id, number)
                if self._dropped.get(key, 0) > 0:
                    self._dropped[key] -= 1
                    continue
                frames.append((key, cob, _pack(layout, entries, values[node_id])))
        return frames


def start_slaves(bus_config, robot_config, plant_config, seed=None, period: float = CONTROL_PERIOD,
                 robot=None) -> SimulatedSlaves:
    """Simulated slaves for a bus configuration file, with the plant of robot.yaml + plant.yaml
    behind them, started on the configured bus (not yet reset: call reset(q0))."""
    from cdsm_core.model.robot_file import robot_from_dict
    from cdsm_core.runtime.hardware_interface import motor_names
    robot_data = load_yaml(robot_config)
    robot = robot or robot_from_dict(robot_data, robot_config)
    config = load_bus_config(bus_config, robot, motor_names(robot))
    plant = Plant.from_config(robot_data, load_yaml(plant_config), seed=seed)
    return SimulatedSlaves(config, plant, period).start()


def main(argv=None) -> int:
    """The slaves as their own process (a SocketCAN bus: vcan or a real adapter), until Ctrl-C."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--bus', required=True, help='bus configuration (config/canopen/bus.yaml)')
    parser.add_argument('--robot', default='config/robot.yaml')
    parser.add_argument('--plant', default='config/plant.yaml')
    parser.add_argument('--q0', type=float, nargs='+', required=True, help='initial pose [rad]')
    args = parser.parse_args(argv)
    slaves = start_slaves(args.bus, args.robot, args.plant)
    slaves.reset(args.q0)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass
    finally:
        slaves.stop()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
