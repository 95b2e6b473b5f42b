"""The CANopen bus configuration (config/canopen/bus.yaml): read, checked against the robot
config and the EDS files, errors naming the file and the field.

One file describes the bus for both sides: the master (canopen_backend.py) and the simulated
slaves (sim_slaves.py) read the same interface, node ids, EDS files and PDO mapping, so a user
replaces the simulation by real drives by editing this file only (docs/CANOPEN.md).
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from pathlib import Path

import canopen

from cdsm_core.config import ConfigError, Fields, load_yaml, parse, setting

# struct codes of the CiA 301 numeric types a PDO may map (little-endian on the bus)
STRUCT_CODES = {canopen.objectdictionary.INTEGER8: 'b', canopen.objectdictionary.UNSIGNED8: 'B',
                canopen.objectdictionary.INTEGER16: 'h', canopen.objectdictionary.UNSIGNED16: 'H',
                canopen.objectdictionary.INTEGER32: 'i', canopen.objectdictionary.UNSIGNED32: 'I',
                canopen.objectdictionary.REAL32: 'f'}
ROLES = ('drive', 'sensor_module')


@dataclass(frozen=True, kw_only=True)
class BusSettings:
    """The ``bus`` section: where the bus is and how the master times it."""

    interface: str = setting("python-can interface ('virtual' in-process, 'socketcan' for an adapter)",
                             kind='string')
    channel: str = setting("python-can channel ('can0' on SocketCAN; any name on 'virtual')", kind='string')
    bitrate: int = setting('bit rate', 'bit/s', kind='integer', lo=10_000, hi=1_000_000)
    sync_window: float = setting('time after a SYNC the master waits for its TPDOs', 's', positive=True)
    missed_sync_limit: int = setting('consecutive SYNCs a TPDO may miss before read raises',
                                     kind='integer', lo=0, hi=10)
    heartbeat_producer: float = setting('heartbeat period each slave produces (0x1017)', 's',
                                        lo=0.001, hi=65.535)
    heartbeat_consumer: float = setting('silence after which a node is lost', 's', positive=True)
    response_timeout: float = setting('wait for an SDO answer, a boot-up, a 402 state change', 's',
                                      positive=True)

    def check(self, fields: Fields) -> None:
        if self.heartbeat_consumer <= self.heartbeat_producer:
            raise fields.error('heartbeat_consumer', f'{self.heartbeat_consumer} s must exceed the producer '
                                                     f'time {self.heartbeat_producer} s')


@dataclass(frozen=True, kw_only=True)
class Scaling:
    """The ``scaling`` section: bus units to SI."""

    motor_counts_per_rev: int = setting('motor encoder counts per revolution (0x6064)', kind='integer', lo=1)
    rated_torque: float = setting('torque 1000 per mille stands for (0x6076)', 'N m', positive=True)
    load_cell_unit: float = setting('tension one unit of a load cell reading stands for', 'N', positive=True)
    joint_counts_per_rev: int = setting('joint encoder counts per revolution', kind='integer', lo=1)

    @property
    def motor_rad(self) -> float:
        return 2.0 * math.pi / self.motor_counts_per_rev

    @property
    def joint_rad(self) -> float:
        return 2.0 * math.pi / self.joint_counts_per_rev


@dataclass(frozen=True)
class Pdo:
    """One PDO of one node: number (1-based), COB-ID and its mapped objects, packed as ``layout``."""

    number: int
    cob_id: int
    entries: tuple[tuple[int, int], ...]     # (index, sub-index)
    layout: struct.Struct

    @property
    def size(self) -> int:
        return self.layout.size


@dataclass(frozen=True)
class Node:
    """One slave: its role, node id, object dictionary (from its EDS) and PDOs."""

    role: str                   # 'drive' or 'sensor_module'
    node_id: int
    name: str                   # a drive's motor name, or 'sensor_module'
    eds: Path
    od: object                  # canopen.ObjectDictionary
    rpdo: tuple[Pdo, ...]
    tpdo: tuple[Pdo, ...]
    cable: str = ''             # a drive: the cable it winds


@dataclass(frozen=True)
class BusConfig:
    path: Path
    bus: BusSettings
    scaling: Scaling
    drives: tuple[Node, ...]             # in motor_names order
    sensor_module: Node
    load_cells: tuple[str, ...]          # cable names, 0x6401 sub 1..m
    joints: tuple[str, ...]              # joint names, 0x2100 / 0x2101 sub 1..n
    estop_input: tuple[int, int] | None  # (object index, bit) of a drive's TPDO
    hold_gains: tuple[int, int] | None   # (stiffness, damping) object indices

    @property
    def nodes(self) -> tuple[Node, ...]:
        return self.drives + (self.sensor_module,)


def frame_bits(data_bytes: int) -> int:
    """Bits a classical CAN frame with an 11-bit identifier occupies on the bus, worst-case bit
    stuffing and the 3-bit interframe space included (ISO 11898-1: 47 + 8 n bits, a stuff bit
    per 4 of the 34 + 8 n stuffed ones)."""
    return 47 + 8 * data_bytes + (34 + 8 * data_bytes - 1) // 4


def bus_time(config: BusConfig) -> float:
    """Seconds of frames one cycle puts on the bus: SYNC (no counter), every RPDO, every TPDO."""
    bits = frame_bits(0) + sum(frame_bits(p.size) for node in config.nodes for p in node.rpdo + node.tpdo)
    return bits / config.bus.bitrate


def _pdos(fields: Fields, key: str, od, base: int) -> tuple[Pdo, ...]:
    section = fields.section(key, {})
    out = []
    for number, entries in section.data.items():
        where = f'{key}.{number}'
        if not isinstance(number, int) or not 1 <= number <= 512:
            raise fields.error(where, 'a PDO number must be an integer 1..512')
        comm = base + number - 1
        if comm not in od:
            raise fields.error(where, f'the EDS has no communication parameter 0x{comm:04X} for this PDO')
        if not isinstance(entries, list) or not entries:
            raise fields.error(where, 'must be a non-empty list of [index, sub-index]')
        codes, mapped = '<', []
        for k, entry in enumerate(entries):
            if (not isinstance(entry, list) or len(entry) != 2
                    or not all(isinstance(v, int) and not isinstance(v, bool) for v in entry)):
                raise fields.error(f'{where}[{k}]', f'must be [index, sub-index], got {entry!r}')
            index, sub = entry
            try:
                var = od[index] if sub == 0 and isinstance(od[index], canopen.objectdictionary.ODVariable) \
                    else od[index][sub]
            except KeyError:
                raise fields.error(f'{where}[{k}]', f'0x{index:04X} sub {sub} is not in the EDS') from None
            if var.data_type not in STRUCT_CODES:
                raise fields.error(f'{where}[{k}]', f'0x{index:04X} sub {sub} ({var.name}) is not a '
                                                    'numeric type a PDO can carry')
            codes += STRUCT_CODES[var.data_type]
            mapped.append((index, sub))
        layout = struct.Struct(codes)
        if layout.size > 8:
            raise fields.error(where, f'maps {layout.size} bytes; a CAN frame carries 8')
        cob_id = int(od[comm][1].default) & 0x7FF
        out.append(Pdo(number, cob_id, tuple(mapped), layout))
    return tuple(out)


def _node(devices: dict, role: str, node_id: int, name: str, folder: Path, cable: str = '') -> Node:
    device = devices[role]
    eds = Path(device.string('eds'))
    eds = eds if eds.is_absolute() else folder / eds
    if not eds.is_file():
        raise device.error('eds', f'no such file {eds}')
    od = canopen.import_od(str(eds), node_id)
    return Node(role, node_id, name, eds, od, _pdos(device, 'rpdo', od, 0x1400),
                _pdos(device, 'tpdo', od, 0x1800), cable)


def load_bus_config(path, robot, motor_names) -> BusConfig:
    """The bus configuration at ``path`` for ``robot`` (names checked against the robot config's)."""
    path = Path(path)
    fields = Fields(load_yaml(path), path)
    allowed = ('bus', 'devices', 'drives', 'sensor_module', 'scaling', 'estop_input', 'hold_gains')
    for key in fields.data:
        if key not in allowed:
            raise fields.error(str(key), f'unknown field (expected one of: {", ".join(allowed)})')
    bus = parse(BusSettings, fields.section('bus'))
    scaling = parse(Scaling, fields.section('scaling'))
    devices_fields = fields.section('devices')
    devices = {role: devices_fields.section(role) for role in ROLES}
    folder = path.resolve().parent
    drive_rows = fields.sections('drives', 1)
    by_motor, ids = {}, {}
    for row in drive_rows:
        motor, cable = row.string('motor', choices=tuple(motor_names)), row.string('cable', choices=tuple(robot.cable_names))
        node_id = row.integer('node_id', minimum=1)
        if node_id > 127:
            raise row.error('node_id', f'must be 1..127, got {node_id}')
        if motor in by_motor:
            raise row.error('motor', f'{motor} is wound by two drives')
        if node_id in ids:
            raise row.error('node_id', f'{node_id} is also {ids[node_id]}')
        if cable != robot.cable_names[list(motor_names).index(motor)]:
            raise row.error('cable', f'{motor} winds {robot.cable_names[list(motor_names).index(motor)]} '
                                     f'(the hardware interface: motor_i drives cable_i), not {cable}')
        ids[node_id] = motor
        by_motor[motor] = _node(devices, 'drive', node_id, motor, folder, cable)
    missing = [m for m in motor_names if m not in by_motor]
    if missing:
        raise fields.error('drives', f'no drive for {missing}')
    module = fields.section('sensor_module')
    module_id = module.integer('node_id', minimum=1)
    if module_id in ids or module_id > 127:
        raise module.error('node_id', f'{module_id} is taken by {ids.get(module_id)} or beyond 127')
    load_cells = tuple(module.raw('load_cells'))
    joints = tuple(module.raw('joints'))
    if sorted(load_cells) != sorted(robot.cable_names) or len(set(load_cells)) != len(load_cells):
        raise module.error('load_cells', f'{list(load_cells)} must name each of {list(robot.cable_names)} once')
    if sorted(joints) != sorted(robot.joint_names) or len(set(joints)) != len(joints):
        raise module.error('joints', f'{list(joints)} must name each of {list(robot.joint_names)} once')
    sensor = _node(devices, 'sensor_module', module_id, 'sensor_module', folder)
    estop = fields.raw('estop_input', None)
    if estop is not None:
        section = fields.section('estop_input')
        estop = (section.integer('index'), section.integer('bit', minimum=0))
    gains = fields.raw('hold_gains', None)
    if gains is not None:
        section = fields.section('hold_gains')
        gains = (section.integer('stiffness'), section.integer('damping'))
    config = BusConfig(path, bus, scaling, tuple(by_motor[m] for m in motor_names), sensor, load_cells,
                       joints, estop, gains)
    _check_mapping(config, fields)
    return config


REQUIRED = {'drive': {'rpdo': (0x6040, 0x6071, 0x60B2), 'tpdo': (0x6041, 0x6064, 0x606C, 0x6077)},
            'sensor_module': {'rpdo': (), 'tpdo': (0x6401, 0x2100, 0x2101)}}


def _check_mapping(config: BusConfig, fields: Fields) -> None:
    """Every object the backend reads or writes each cycle is mapped; the cycle fits the bus."""
    for node in (config.drives[0], config.sensor_module):
        for kind, needed in REQUIRED[node.role].items():
            mapped = {index for pdo in getattr(node, kind) for index, _ in pdo.entries}
            absent = [f'0x{i:04X}' for i in needed if i not in mapped]
            if absent:
                raise fields.error(f'devices.{node.role}.{kind}', f'does not map {", ".join(absent)}')
    module = {(i, s) for pdo in config.sensor_module.tpdo for i, s in pdo.entries}
    for index, count in ((0x6401, len(config.load_cells)), (0x2100, len(config.joints)), (0x2101, len(config.joints))):
        absent = [s for s in range(1, count + 1) if (index, s) not in module]
        if absent:
            raise fields.error('devices.sensor_module.tpdo', f'does not map 0x{index:04X} sub {absent}')
    if config.estop_input is not None:
        mapped = {index for pdo in config.drives[0].tpdo for index, _ in pdo.entries}
        if config.estop_input[0] not in mapped:
            raise fields.error('estop_input', f'0x{config.estop_input[0]:04X} is not in the drive\'s TPDOs')


def check_timing(config: BusConfig, period: float) -> None:
    """ConfigError unless one cycle's frames and (on a real bus) the sync window fit in ``period``."""
    need = bus_time(config)
    if need > period:
        raise ConfigError('bus.bitrate', f'one cycle needs {need * 1e3:.2f} ms of frames at '
                                         f'{config.bus.bitrate} bit/s, more than the {period * 1e3:g} ms period',
                          config.path)
    # the in-process virtual bus carries simulated slaves, step-driven by the SYNC: no real time
    if config.bus.sync_window >= period and config.bus.interface != 'virtual':
        raise ConfigError('bus.sync_window', f'{config.bus.sync_window} s must be shorter than the period '
                                             f'{period} s', config.path)


def check_path(path) -> Path:
    """The hardware_config path, or ConfigError saying the backend needs one."""
    if not path:
        raise ConfigError('hardware_config', 'the CANopen backend needs its bus configuration file '
                                             '(e.g. config/canopen/bus.yaml)')
    path = Path(path)
    if not path.is_file():
        raise ConfigError('hardware_config', f'no such file {path}')
    return path
