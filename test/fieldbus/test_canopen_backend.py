"""The CANopen backend against its simulated slaves on python-can's in-process virtual bus:
the conformance suite, the CiA 402 state machine, and each bus fault detected, counted and
reacted to as cdsm_core/fieldbus/canopen_master.py documents."""
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from cdsm_core.config import ConfigError
from cdsm_core.fieldbus import cia402
from cdsm_core.fieldbus.bus_config import frame_bits, load_bus_config
from cdsm_core.fieldbus.canopen_backend import CanopenBackend
from cdsm_core.fieldbus.sim_slaves import start_slaves
from cdsm_core.fieldbus.simulated_bus import SimulatedBusBackend
from cdsm_core.runtime.conformance import check_backend
from cdsm_core.runtime.hardware_interface import HardwareError, motor_names

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / 'config'
BUS = CONFIG / 'canopen' / 'bus.yaml'
PERIOD = 0.004


@pytest.fixture(scope='module')
def slaves(robot):
    sim = start_slaves(BUS, CONFIG / 'robot.yaml', CONFIG / 'plant.yaml', robot=robot)
    yield sim
    sim.stop()


def settings(robot, path=BUS):
    return {'robot_config': str(CONFIG / 'robot.yaml'), 'hardware_config': str(path),
            'torque_limit': robot.drive.torque_limit, 'tension_limit': 1.25 * robot.cables.tension_max,
            'hold_stiffness': 0.05, 'hold_damping': 5.0e-3}


@pytest.fixture
def make(robot, q0, slaves):
    made = []

    def factory():
        slaves.restore()
        slaves.reset(q0)
        backend = CanopenBackend()
        backend.configure(robot, PERIOD, settings(robot))
        made.append(backend)
        return backend
    yield factory
    for backend in made:
        backend.deactivate()
    slaves.restore()


def wait_for(condition, timeout=2.0):
    """Wait (up to ``timeout`` s) for a frame the slaves' threads send to be counted."""
    deadline = time.monotonic() + timeout
    while not condition() and time.monotonic() < deadline:
        time.sleep(0.01)
    assert condition()


def running(make, q0, reads=3):
    backend = make()
    backend.activate(q0)
    for _ in range(reads):
        backend.hold()
        backend.read()
    return backend


# ---------------------------------------------------------------------- conformance
def test_the_canopen_backend_conforms_over_the_bus(make, robot, q0, slaves):
    """check_backend over the bus.  The torque a drive reports is its command rounded to the
    bus's 1 per mille of rated torque, so the suite's torque tolerance is half of that."""
    def press(backend, down):
        slaves.press_estop() if down else slaves.release_estop()
    half_step = 0.5e-3 * robot.drive.torque_limit[0] * (1 + 1e-9)
    failures = check_backend(make, robot, q0, torque_tolerance=half_step, press_estop=press)
    assert failures == [], '\n'.join(map(str, failures))


class LimpHold(CanopenBackend):
    """Quick stop without the static torque: the drives hold on their stiffness alone."""
    def _hold_offset(self, sample):
        return np.zeros(self.m, int)


class SwappedDrives(CanopenBackend):
    """Reports the drives' values under each other's names (a wrong node id table)."""
    def _cycle(self):
        sample = super()._cycle()
        return type(sample)(**{**sample.__dict__, 'motor_names': sample.motor_names[::-1]})


@pytest.mark.parametrize('cls, rule', [(LimpHold, 'hold_keeps_still'), (SwappedDrives, 'names_map_channels')])
def test_a_broken_canopen_backend_fails_the_suite(cls, rule, robot, q0, slaves):
    def make():
        slaves.restore()
        slaves.reset(q0)
        backend = cls()
        backend.configure(robot, PERIOD, settings(robot))
        return backend
    failures = check_backend(make, robot, q0, torque_tolerance=0.5e-3 * robot.drive.torque_limit[0],
                             rules=(rule,))
    assert [f.rule for f in failures] == [rule], failures


def test_the_simulated_bus_backend_brings_its_own_slaves(robot, q0):
    """The backend a graph selects by name: its slaves on a channel of its own (the module's
    slaves on the configured channel never answer it), its own e-stop button, the plant's truth."""
    made = []

    def make():
        backend = SimulatedBusBackend()
        backend.configure(robot, PERIOD, {**settings(robot), 'plant_config': str(CONFIG / 'plant.yaml'), 'seed': 3})
        made.append(backend)
        return backend
    try:
        assert check_backend(make, robot, q0, rules=('estop_input',)) == []
        backend = made[0]          # configured again, with the node's default '': the packaged bus
        backend.configure(robot, PERIOD, {**settings(robot, ''), 'plant_config': str(CONFIG / 'plant.yaml'),
                                          'seed': 3})
        backend.activate(q0)
        for _ in range(25):
            backend.hold()
            sample = backend.read()
        truth = backend.truth()
        assert truth.stamp_ns == sample.stamp_ns == 25 * int(PERIOD * 1e9)
        # the encoders read the truth to within their resolution and noise (17 bits, 0.5 count)
        assert np.max(np.abs(sample.joint_position - truth.joint_position)) < 5 * backend.scaling.joint_rad
        assert backend.config.bus.channel != load_bus_config(BUS, robot, motor_names(robot)).bus.channel
    finally:
        for backend in made:
            backend.close()


# ---------------------------------------------------------------------- the 402 state machine
def test_the_drive_statusword_decodes_to_its_own_state():
    """The simulated drive encodes each state from the CiA 402 bits; the canopen library's
    masks (the master's decoding) read the same state back."""
    for state in (cia402.SWITCH_ON_DISABLED, cia402.READY, cia402.SWITCHED_ON, cia402.OPERATION_ENABLED,
                  cia402.QUICK_STOP_ACTIVE, cia402.FAULT_REACTION_ACTIVE, cia402.FAULT, cia402.NOT_READY):
        drive = cia402.Drive402()
        drive.state = state
        assert cia402.state_of(drive.statusword) == state


def test_the_state_machine_refuses_to_skip_states():
    drive = cia402.Drive402()
    drive.controlword(cia402.CW_ENABLE_OPERATION)          # from switch on disabled: nothing
    assert drive.state == cia402.SWITCH_ON_DISABLED
    for word, state in ((cia402.CW_SHUTDOWN, cia402.READY), (cia402.CW_SWITCH_ON, cia402.SWITCHED_ON),
                        (cia402.CW_ENABLE_OPERATION, cia402.OPERATION_ENABLED),
                        (cia402.CW_QUICK_STOP, cia402.QUICK_STOP_ACTIVE),
                        (cia402.CW_ENABLE_OPERATION, cia402.OPERATION_ENABLED),
                        (cia402.CW_DISABLE_VOLTAGE, cia402.SWITCH_ON_DISABLED)):
        drive.controlword(word)
        assert drive.state == state, (hex(word), drive.state)
    drive.fault()
    drive.controlword(cia402.CW_SHUTDOWN)                  # a fault needs its reset first
    assert drive.state == cia402.FAULT
    drive.controlword(cia402.CW_FAULT_RESET)
    assert drive.state == cia402.SWITCH_ON_DISABLED


def test_a_drive_refuses_torque_before_operation_enabled(make, robot, slaves):
    """Configured (drives switched on), a target torque in the RPDO moves nothing: the drive
    applies it only after enable operation."""
    backend = make()
    master, node = backend.master, backend.config.drives[2]
    (rpdo,) = node.rpdo

    def send(controlword, permille):
        values = {(0x6040, 0): controlword, (0x6071, 0): permille, (0x60B2, 0): 0}
        master.send(rpdo.cob_id, rpdo.layout.pack(*(values[e] for e in rpdo.entries)))
        master.cycle()
        master.cycle()
        return master.values[node.node_id]

    values = send(cia402.CW_SWITCH_ON, 300)
    assert cia402.state_of(values[(0x6041, 0)]) == cia402.SWITCHED_ON
    assert values[(0x6077, 0)] == 0 and slaves.last.motor_torque[2] == 0.0
    values = send(cia402.CW_ENABLE_OPERATION, 300)
    assert cia402.state_of(values[(0x6041, 0)]) == cia402.OPERATION_ENABLED
    assert values[(0x6077, 0)] == 300
    assert slaves.last.motor_torque[2] == pytest.approx(0.3 * robot.drive.torque_limit[2])


# ---------------------------------------------------------------------- bus faults
def test_a_lost_frame_is_counted_and_its_values_kept_once(make, q0, slaves):
    backend = running(make, q0)
    before = backend.read()
    slaves.drop(3, pdo=1, syncs=1)
    backend.hold()
    sample = backend.read()
    assert backend.bus_stats()['missed'] == 1
    # motor_3's TPDO1 (position, torque) is the last SYNC's; the others are this SYNC's
    assert sample.motor_position[2] == before.motor_position[2]
    assert sample.stamp_ns == before.stamp_ns + int(PERIOD * 1e9)
    backend.hold()
    backend.read()
    slaves.drop(3, pdo=1, syncs=2)
    backend.hold()
    backend.read()
    with pytest.raises(HardwareError, match=r'motor_3 \(node 3\) TPDO1 \(0x183\) missing for 2 consecutive'):
        backend.read()
    assert backend.bus_stats()['missed'] == 3


def test_a_late_pdo_is_counted_and_never_taken_for_a_later_sync(make, q0, slaves):
    backend = running(make, q0)
    window = backend.config.bus.sync_window
    slaves.delay(2, pdo=2, seconds=window + 0.05)
    backend.hold()
    backend.read()
    assert backend.bus_stats()['missed'] == 1
    wait_for(lambda: backend.bus_stats()['late'] == 1)   # the late frame arrives between SYNCs
    backend.hold()
    sample = backend.read()
    rad = backend.scaling.motor_rad
    assert sample.motor_velocity[1] == pytest.approx(round(slaves.last.motor_velocity[1] / rad) * rad)
    assert backend.bus_stats()['missed'] == 1 and backend.bus_stats()['late'] == 1


def test_a_silent_slave_is_lost_after_two_syncs(make, q0, slaves):
    backend = running(make, q0)
    slaves.silence(7)
    backend.hold()
    backend.read()                                     # one SYNC without the module: kept values
    assert backend.bus_stats()['missed'] == 6
    with pytest.raises(HardwareError, match=r'sensor_module \(node 7\) TPDO1 .* missing for 2 consecutive'):
        backend.read()


def test_heartbeat_loss_is_a_hardware_error(make, q0, slaves):
    """A node that keeps its PDOs but stops its heartbeat: read raises once the consumer time
    has passed, not before."""
    backend = running(make, q0)
    consumer = backend.config.bus.heartbeat_consumer
    slaves.stop_heartbeat(5)
    start = time.monotonic()
    while time.monotonic() - start < 0.4 * consumer:
        backend.hold()
        backend.read()
    time.sleep(consumer)
    with pytest.raises(HardwareError, match=r'motor_5 \(node 5\): heartbeat lost'):
        backend.read()
    assert backend.bus_stats()['heartbeat_lost'] == 1


def test_a_drive_fault_raises_with_its_error_code(make, q0, slaves):
    backend = running(make, q0)
    slaves.raise_fault(4, 0x2310)
    wait_for(lambda: backend.bus_stats()['emcy'] == 1)   # the EMCY crosses the bus
    with pytest.raises(HardwareError, match=r'motor_4 \(node 4\): EMCY error code 0x2310'):
        backend.read()
    # from then on every read reports the fault state with the code
    with pytest.raises(HardwareError, match=r'motor_4 \(node 4\): drive in FAULT .* error code 0x2310'):
        backend.read()
    assert backend.bus_stats()['emcy'] == 1 and backend.bus_stats()['fault'] >= 1


def test_the_wired_estop_chain_names_the_drive(make, robot, q0, slaves):
    backend = running(make, q0)
    sample = backend.read()
    backend.write(robot.drive.lead * sample.cable_tension)   # motor_i winds cable_i: the static torques
    backend.read()
    assert backend.estop_input() is None
    slaves.press_estop()
    backend.read()
    assert 'e-stop chain open at motor_1 (node 1, 0x60FD bit 3)' in backend.estop_input()
    slaves.release_estop()
    backend.read()
    # released, the drives stay in the quick stop they made themselves until commanded
    assert 'motor_1 (node 1) in quick stop active, not commanded' in backend.estop_input()
    backend.hold()
    backend.read()
    assert backend.estop_input() is None


# ---------------------------------------------------------------------- the configuration
def test_frame_bits_are_the_worst_case_of_iso_11898():
    """55 bits for an empty frame, 135 for 8 data bytes with worst-case stuffing (Davis et al.,
    Real-Time Systems 35, 2007: (55 + 10 s) bits for s bytes)."""
    assert [frame_bits(s) for s in range(9)] == [55 + 10 * s for s in range(9)]


def edited(tmp_path, change):
    data = yaml.safe_load(BUS.read_text())
    change(data)
    path = tmp_path / 'bus.yaml'
    for eds in (BUS.parent).glob('*.eds'):
        (tmp_path / eds.name).write_bytes(eds.read_bytes())
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize('change, field, words', [
    (lambda d: d['devices']['drive']['tpdo'][1].append([0x606C, 0]), 'devices.drive.tpdo.1', '12 bytes'),
    (lambda d: d['devices']['drive']['tpdo'][2].append([0x6099, 0]), 'devices.drive.tpdo.2[2]', 'not in the EDS'),
    (lambda d: d['drives'][1].update(node_id=1), 'drives[1].node_id', 'also motor_1'),
    (lambda d: d['drives'][1].update(cable='cable_3'), 'drives[1].cable', 'winds cable_2'),
    (lambda d: d['devices']['drive']['tpdo'].pop(2), 'devices.drive.tpdo', '0x606C'),
    (lambda d: d['sensor_module'].update(joints=['joint_1', 'joint_1', 'joint_3']), 'sensor_module.joints', 'once'),
    (lambda d: d['bus'].update(bitrate=500000), 'bus.bitrate', 'more than the 4 ms period'),
    (lambda d: d['bus'].update(interface='socketcan'), 'bus.sync_window', 'shorter than the period'),
])
def test_a_bad_bus_configuration_names_the_field(tmp_path, robot, change, field, words):
    path = edited(tmp_path, change)
    with pytest.raises(ConfigError) as info:
        CanopenBackend().configure(robot, PERIOD, settings(robot, path))
    assert info.value.field == field and words in str(info.value), info.value
    assert load_bus_config(BUS, robot, motor_names(robot)).bus.interface == 'virtual'


def test_the_backend_needs_its_bus_configuration(robot):
    with pytest.raises(ConfigError, match='hardware_config'):
        CanopenBackend().configure(robot, PERIOD, settings(robot, ''))
