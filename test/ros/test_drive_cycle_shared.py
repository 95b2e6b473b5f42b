"""The hardware node and the headless loop tick through one drive cycle: the same script of
commands, a stall, a watchdog trip and a reset gives the same samples, receipts and
supervisor states from both, bit for bit (cdsm_core/runtime/drive_cycle.py).

The node runs in this process and is ticked by the test (its own loop would tick on the
wall clock); its commands go through its ``motor_command`` callback with the message the
low level would send.  Only the command guard is left out: it needs a second DDS
participant to name the publisher (test/ros/test_nodes.py covers it)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
PERIOD_NS = 4_000_000
BASE_NS = 1_000 * 1_000_000_000     # the node's stamps: wall-clock-like, well in the past
TICKS = 200
STALE = range(40, 46)               # 24 ms without a command: the stale-command hold
SILENT = range(60, 115)             # 220 ms: past the watchdog, the drives trip to safe
RESET = 110                         # the operator's reset (the commands resume at 115)
SEED = 5


def commanded(k: int) -> bool:
    return k not in STALE and k not in SILENT


def policy(m, hold) -> np.ndarray:
    """A command from the sample: the holding torque with a small, sample-dependent wobble."""
    return hold * (1.0 + 0.02 * np.sin(10.0 * m.joint_position.sum() + 0.05 * np.arange(hold.size)))


class ScriptClock:
    """The hardware node's clock (cdsm_ros Clock's two methods) at the script's time."""

    def __init__(self, t: int):
        self.t = t

    def wall(self, mono_ns: int) -> int:
        return self.t

    def now(self) -> int:
        return self.t


def comparable(m, state: dict) -> tuple:
    values = {k: v for k, v in state.items() if k != 'tick_late'}
    values['applied_torque'] = np.asarray(values['applied_torque']).tolist()
    return (m.joint_position.tolist(), m.joint_velocity.tolist(), m.motor_position.tolist(),
            m.motor_velocity.tolist(), m.motor_torque.tolist(), m.cable_tension.tolist(), values)


def headless_run():
    from cdsm_core.config import CONTROL_PERIOD, load_yaml
    from cdsm_core.control.trajectory import load_path
    from cdsm_core.model.robot_file import robot_from_dict
    from cdsm_core.sim.loop_model import LoopModel, ModelledDrives
    from cdsm_core.sim.plant import Plant
    robot_data = load_yaml(ROOT / 'config' / 'robot.yaml')
    robot = robot_from_dict(robot_data, ROOT / 'config' / 'robot.yaml')
    trajectory = load_path(ROOT / 'config' / 'experiment.yaml', robot)
    q0 = trajectory.q0 + np.asarray(trajectory.spec.initial_offset, float)
    # the plant as the node's plant backend builds it
    plant = Plant.from_config(robot_data, load_yaml(ROOT / 'config' / 'plant.yaml'), seed=SEED)
    plant.reset(q0)
    drives = ModelledDrives(plant, robot, LoopModel(), CONTROL_PERIOD)
    hold = drives.measurement.motor_torque.copy()
    rows, receipts = [], []
    for k in range(TICKS + 1):
        m = drives.measurement
        rows.append(comparable(m, drives.state))
        receipts.append([stamp // PERIOD_NS for stamp, _ in drives.receipts])
        if k == TICKS:
            break
        if commanded(k):
            drives.send(policy(m, hold), k * PERIOD_NS)
        if k == RESET:
            drives.cycle.reset()
        drives.advance()
    return rows, receipts


def node_run(domain: int):
    import rclpy
    from sensor_msgs.msg import JointState
    from cdsm_ros.hardware_node import HardwareNode
    rclpy.init(args=['--ros-args', '-p', f'seed:={SEED}'], domain_id=domain)
    node = HardwareNode()
    try:
        node.on_configure(None)
        node.command_guard.check = lambda info: None
        # the drives' clock on the script's time: a command arrives at its sample's stamp
        # (the headless link's zero delay), so latencies compare too
        clock = node.clock = ScriptClock(BASE_NS)
        node.on_activate(None)
        cycle = node.cycle
        hold = cycle.measurement.motor_torque.copy()
        rows = []
        receipts = [[]]             # the activation sample reports none
        tick = [0]

        def receipt(msg):           # ~/command_receipts: velocity = this tick's stamp - the sample's
            receipts.append([int(round(tick[0] - v * 1e9 / PERIOD_NS)) for v in msg.velocity])
        node.receipt_pub.publish = receipt
        for k in range(TICKS + 1):
            m = cycle.measurement
            rows.append(comparable(m, cycle.state_values()))
            if k == TICKS:
                break
            if commanded(k):
                msg = JointState(name=list(node.motors), effort=policy(m, hold).tolist())
                stamp = clock.t = BASE_NS + k * PERIOD_NS
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
                node.on_command(msg)
            if k == RESET:
                result, _, text = node.operator.command('reset', 'test')
                assert result == 'ok', text
            tick[0] = k + 1
            clock.t = BASE_NS + (k + 1) * PERIOD_NS
            node.tick(clock.t)
        return rows, receipts, dict(node.guard.rejected)
    finally:
        node.on_deactivate(None)
        node.on_cleanup(None)
        node.destroy_node()
        rclpy.shutdown()


def test_the_node_and_the_headless_loop_give_the_same_drives(ros_domain):
    headless_rows, headless_receipts = headless_run()
    node_rows, node_receipts, rejected = node_run(ros_domain)
    assert not rejected, rejected
    states = [row[-1]['state'] for row in headless_rows]
    # the script did what it says: running, the stale hold, a trip to safe, the reset, running again
    stale = [row[-1]['stale'] for row in headless_rows]
    assert max(stale[STALE.start:STALE.stop + 2]) == 1 and stale[30] == 0
    assert headless_rows[-1][-1]["trips"] == 1 and 2 in states[SILENT.start:RESET + 1]   # 2: safe
    assert states[RESET + 2] == 0 and states[-1] == 1                                   # waiting, running
    assert len(node_rows) == len(headless_rows) == TICKS + 1
    for k, (a, b) in enumerate(zip(node_rows, headless_rows)):
        assert a == b, f'sample {k}: the node and the headless loop differ'
    assert node_receipts == headless_receipts
