"""The CANopen master the CANopen backend runs: bring-up over SDO and NMT, one SYNC cycle, the
bus's faults.  ROS-free; canopen_backend.py puts the hardware interface on top.

Bring-up (:meth:`CanopenMaster.bring_up`), CiA 301 / 402 order: every node to pre-operational
(NMT), heartbeat producer time (0x1017) and the bus configuration's PDO mapping written by SDO
(canopen's PdoMap.save), each drive checked to have the configured rated torque (0x6076), put
in cyclic synchronous torque mode (0x6060 = 10, confirmed on 0x6061), its torque limit (0x6072)
and quick stop hold gains written; then NMT start, every node's heartbeat confirming
operational; then each drive walked through the 402 state machine to switched on (no torque).

One cycle (:meth:`CanopenMaster.cycle`): a SYNC, then the TPDOs answering it, collected until
all are in or the sync window closes.  Faults, each counted in :attr:`CanopenMaster.stats`:

* ``missed`` -- a TPDO not in when the window closed (lost, or late): its values of the last
  SYNC are kept for up to ``missed_sync_limit`` consecutive SYNCs, then :class:`HardwareError`.
* ``late`` -- a TPDO arriving outside its window (after it closed, or stamped before its SYNC),
  or twice in one window: discarded, never taken for the next SYNC's.
* ``heartbeat_lost`` -- a node silent for longer than the consumer time, or reporting an NMT
  state other than operational: HardwareError.
* ``emcy`` -- an emergency message: HardwareError naming the node and its error code.
* ``fault`` -- a drive whose statusword reports fault: HardwareError with its last EMCY code.
"""
from __future__ import annotations

import threading
import time

import canopen

from cdsm_core.fieldbus import cia402
from cdsm_core.fieldbus.bus_config import BusConfig
from cdsm_core.runtime.hardware_interface import HardwareError

NMT_NAMES = canopen.nmt.NMT_STATES


class CanopenMaster:
    """The master side of one bus configuration (see the module docstring)."""

    def __init__(self, config: BusConfig):
        self.config = config
        self.network: canopen.Network | None = None
        self.nodes: dict[int, canopen.RemoteNode] = {}
        self.stats = dict.fromkeys(('syncs', 'missed', 'late', 'heartbeat_lost', 'emcy', 'fault'), 0)
        self.values = {node.node_id: {} for node in config.nodes}   # (index, sub) -> latest value
        self._by_cob = {pdo.cob_id: (node, pdo) for node in config.nodes for pdo in node.tpdo}
        self._cv = threading.Condition()
        self._received: dict[int, bytes] = {}
        self._window_open = False
        self._sync_time = 0.0
        self._misses = dict.fromkeys(self._by_cob, 0)
        self._heartbeat = {}                  # node id -> (monotonic time, NMT state)
        self._emcy = []                       # (node, error code, error register) not yet reported
        self.last_emcy = {}                   # node id -> its last error code

    # ------------------------------------------------------------------ connection
    @property
    def connected(self) -> bool:
        return self.network is not None

    def connect(self) -> None:
        bus = self.config.bus
        network = canopen.Network()
        network.connect(interface=bus.interface, channel=bus.channel, bitrate=bus.bitrate)
        for node in self.config.nodes:
            remote = network.add_node(node.node_id, node.od)
            remote.sdo.RESPONSE_TIMEOUT = bus.response_timeout
            self.nodes[node.node_id] = remote
            network.subscribe(0x700 + node.node_id, self._on_heartbeat)
            network.subscribe(0x80 + node.node_id, self._on_emcy)
        for cob in self._by_cob:
            network.subscribe(cob, self._on_tpdo)
        self.network = network

    def disconnect(self) -> None:
        if self.network is not None:
            network, self.network = self.network, None
            network.disconnect()

    def send(self, cob_id: int, data: bytes) -> None:
        if self.network is None:
            raise HardwareError('CANopen master: not connected')
        self.network.send_message(cob_id, data)

    # ------------------------------------------------------------------ bring-up
    def _sdo(self, node, index: int, sub: int | None = None, value=None):
        """Read (value None) or write one object by SDO; HardwareError naming node and object."""
        remote = self.nodes[node.node_id]
        try:
            var = remote.sdo[index] if sub is None else remote.sdo[index][sub]
            if value is None:
                return var.raw
            var.raw = value
        except (canopen.SdoCommunicationError, canopen.SdoAbortedError) as exc:
            raise HardwareError(f'{node.name} (node {node.node_id}): SDO 0x{index:04X}'
                                f'{"" if sub is None else f" sub {sub}"}: {exc}') from None
        return value

    def bring_up(self, torque_limit_permille, hold_gains) -> None:
        """Configure every node and walk each drive to switched on (module docstring)."""
        bus, scaling = self.config.bus, self.config.scaling
        self.send(0, bytes([0x80, 0]))                    # NMT: all nodes to pre-operational
        for node in self.config.nodes:
            self._sdo(node, 0x1017, value=int(round(bus.heartbeat_producer * 1000)))
            self._write_mapping(node)
        for k, node in enumerate(self.config.drives):
            rated = self._sdo(node, 0x6076) * 1e-3        # mN m
            if abs(rated - scaling.rated_torque) > 0.5e-3:
                raise HardwareError(f'{node.name} (node {node.node_id}): rated torque 0x6076 is {rated:g} N m, '
                                    f'the bus configuration scales with {scaling.rated_torque:g} N m')
            self._sdo(node, 0x6060, value=cia402.MODE_CST)
            self._sdo(node, 0x6072, value=int(torque_limit_permille[k]))
            if hold_gains is not None and self.config.hold_gains is not None:
                for index, gain in zip(self.config.hold_gains, hold_gains):
                    self._sdo(node, index, value=float(gain))
        with self._cv:
            self._heartbeat.clear()
        self.send(0, bytes([0x01, 0]))                    # NMT: all nodes operational
        deadline = time.monotonic() + bus.response_timeout + bus.heartbeat_producer
        while True:
            with self._cv:
                waiting = [n for n in self.config.nodes
                           if self._heartbeat.get(n.node_id, (0, None))[1] != 5]
            if not waiting:
                break
            if time.monotonic() > deadline:
                raise HardwareError('no operational heartbeat from ' + ', '.join(
                    f'{n.name} (node {n.node_id})' for n in waiting))
            time.sleep(0.005)
        for node in self.config.drives:
            if cia402.state_of(self._sdo(node, 0x6041)) in (cia402.FAULT, cia402.FAULT_REACTION_ACTIVE):
                self._sdo(node, 0x6040, value=cia402.CW_FAULT_RESET)
            self._sdo(node, 0x6040, value=cia402.CW_DISABLE_VOLTAGE)
            for command, state in ((cia402.CW_SHUTDOWN, cia402.READY), (cia402.CW_SWITCH_ON, cia402.SWITCHED_ON)):
                self.command_state(node, command, state)
            mode = self._sdo(node, 0x6061)
            if mode != cia402.MODE_CST:
                raise HardwareError(f'{node.name} (node {node.node_id}): modes of operation display 0x6061 '
                                    f'is {mode}, not {cia402.MODE_CST} (cyclic synchronous torque)')
        with self._cv:
            self._emcy.clear()

    def command_state(self, node, controlword: int, state: str) -> None:
        """Write a controlword by SDO and wait for the statusword to report ``state``."""
        self._sdo(node, 0x6040, value=controlword)
        deadline = time.monotonic() + self.config.bus.response_timeout
        while True:
            now = cia402.state_of(self._sdo(node, 0x6041))
            if now == state:
                return
            if time.monotonic() > deadline:
                raise HardwareError(f'{node.name} (node {node.node_id}): controlword 0x{controlword:04X} '
                                    f'left the drive in {now}, expected {state}')
            time.sleep(0.002)

    def sdo_write(self, node, index: int, value) -> None:
        self._sdo(node, index, value=value)

    def _write_mapping(self, node) -> None:
        """The configured PDOs written by SDO (canopen's PdoMap.save); every other PDO disabled."""
        remote = self.nodes[node.node_id]
        for maps, wanted in ((remote.tpdo, node.tpdo), (remote.rpdo, node.rpdo)):
            by_number = {pdo.number: pdo for pdo in wanted}
            for number, pdo_map in maps.map.items():
                pdo_map.read(from_od=True)              # the EDS's COB-ID and layout to start from
                pdo_map.clear()
                pdo = by_number.get(number)
                pdo_map.enabled = pdo is not None
                if pdo is not None:
                    for index, sub in pdo.entries:
                        pdo_map.add_variable(index, sub)
                    pdo_map.trans_type = 1                # synchronous, every SYNC
                    pdo_map.cob_id = pdo.cob_id
                try:
                    pdo_map.save()
                except (canopen.SdoCommunicationError, canopen.SdoAbortedError) as exc:
                    raise HardwareError(f'{node.name} (node {node.node_id}): PDO {number} mapping: {exc}') from None
                # the library's own receive callback is not needed: _on_tpdo decodes each TPDO
                callbacks = self.network.subscribers.get(pdo_map.cob_id, [])
                if pdo_map.on_message in callbacks:
                    callbacks.remove(pdo_map.on_message)

    # ------------------------------------------------------------------ the cycle
    def cycle(self) -> None:
        """One SYNC and its TPDOs into :attr:`values` (faults raise: module docstring)."""
        self.check_emcy()
        bus = self.config.bus
        with self._cv:
            self._received = {}
            self._sync_time = time.time()
            self._window_open = True
        self.send(0x80, b'')
        deadline = time.monotonic() + bus.sync_window
        with self._cv:
            while len(self._received) < len(self._by_cob):
                left = deadline - time.monotonic()
                if left <= 0 or not self._cv.wait(left):
                    break
            self._window_open = False
            received = self._received
        self.stats['syncs'] += 1
        worst = None
        for cob, (node, pdo) in self._by_cob.items():
            data = received.get(cob)
            if data is None or len(data) != pdo.size:
                self.stats['missed'] += 1
                self._misses[cob] += 1
                if self._misses[cob] > bus.missed_sync_limit or pdo.entries[0] not in self.values[node.node_id]:
                    worst = worst or (f'{node.name} (node {node.node_id}) TPDO{pdo.number} (0x{cob:03X}) missing '
                                      f'for {self._misses[cob]} consecutive SYNCs (limit {bus.missed_sync_limit})')
                continue
            self._misses[cob] = 0
            self.values[node.node_id].update(zip(pdo.entries, pdo.layout.unpack(data)))
        if worst:
            raise HardwareError(worst)
        self.check_heartbeat()
        self.check_emcy()
        self.check_fault()

    def check_heartbeat(self) -> None:
        now, consumer = time.monotonic(), self.config.bus.heartbeat_consumer
        with self._cv:
            beats = dict(self._heartbeat)
        for node in self.config.nodes:
            seen, state = beats.get(node.node_id, (None, None))
            if seen is None or now - seen > consumer:
                self.stats['heartbeat_lost'] += 1
                age = 'none since bring-up' if seen is None else f'none for {now - seen:.3f} s'
                raise HardwareError(f'{node.name} (node {node.node_id}): heartbeat lost ({age}, consumer time '
                                    f'{consumer:g} s)')
            if state != 5:
                self.stats['heartbeat_lost'] += 1
                raise HardwareError(f'{node.name} (node {node.node_id}): heartbeat reports NMT state '
                                    f'{NMT_NAMES.get(state, state)}, not OPERATIONAL')

    def check_emcy(self) -> None:
        with self._cv:
            pending, self._emcy = self._emcy, []
        if pending:
            raise HardwareError('; '.join(f'{node.name} (node {node.node_id}): EMCY error code 0x{code:04X}, '
                                          f'error register 0x{register:02X}' for node, code, register in pending))

    def check_fault(self) -> None:
        for node in self.config.drives:
            word = self.values[node.node_id].get((0x6041, 0))
            if word is not None and cia402.state_of(word) in (cia402.FAULT, cia402.FAULT_REACTION_ACTIVE):
                self.stats['fault'] += 1
                code = self.last_emcy.get(node.node_id)
                raise HardwareError(f'{node.name} (node {node.node_id}): drive in {cia402.state_of(word)} '
                                    f'(statusword 0x{word:04X}), error code '
                                    + (f'0x{code:04X}' if code is not None else 'unknown: no EMCY received'))

    # ------------------------------------------------------------------ callbacks (notifier thread)
    def _on_tpdo(self, cob_id, data, timestamp) -> None:
        with self._cv:
            if not self._window_open or timestamp < self._sync_time or cob_id in self._received:
                self.stats['late'] += 1
                return
            self._received[cob_id] = bytes(data)
            if len(self._received) == len(self._by_cob):
                self._cv.notify()

    def _on_heartbeat(self, cob_id, data, timestamp) -> None:
        if data:
            with self._cv:
                self._heartbeat[cob_id - 0x700] = (time.monotonic(), data[0] & 0x7F)

    def _on_emcy(self, cob_id, data, timestamp) -> None:
        if len(data) < 3:
            return
        code, register = int.from_bytes(data[0:2], 'little'), data[2]
        node = next(n for n in self.config.nodes if n.node_id == cob_id - 0x80)
        with self._cv:
            if code:                                    # 0x0000: error reset / no error
                self.stats['emcy'] += 1
                self.last_emcy[node.node_id] = code
                self._emcy.append((node, code, register))
