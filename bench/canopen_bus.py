"""What the CANopen bus adds to one cycle, beside the in-process plant backend.

    PYTHONPATH=. .venv/bin/python bench/canopen_bus.py [--cycles 2000] [--switch-interval S]

Both backends run the same hold-then-command schedule (hold for the first tenth, then the
static torques D tau0 of the latest sample, as a tension loop would send them) at back-to-back
reads (step-driven: no sleeping), and the script prints p50 / p99 / max of

* ``read``  -- write + read of one tick: for CANopen the RPDOs, the SYNC, the slaves' plant step
  and 18 TPDOs over python-can's in-process virtual bus, through two notifier threads;
* ``write -> drive`` -- CANopen only: from ``write`` until the simulated drive has taken the
  RPDO (the command at the drive: what the bus adds before the SYNC applies it).

``--switch-interval`` sets sys.setswitchinterval for the run (CPython's default is 5 ms; the
hand-offs between the master's, the slaves' and the caller's threads wait on it).  Run it on an
otherwise idle machine; the numbers in docs/CANOPEN.md say where they came from.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cdsm_core.config import load_yaml  # noqa: E402
from cdsm_core.control.trajectory import load_path  # noqa: E402
from cdsm_core.fieldbus.canopen_backend import CanopenBackend  # noqa: E402
from cdsm_core.fieldbus.sim_slaves import start_slaves  # noqa: E402
from cdsm_core.model.robot_file import robot_from_dict  # noqa: E402
from cdsm_core.sim.plant_backend import PlantBackend  # noqa: E402

CONFIG = ROOT / 'config'


def run(backend, q0, cycles, robot, on_write=None):
    sample = backend.activate(q0)
    reads = []
    for k in range(cycles):
        start = time.perf_counter()
        if k < cycles // 10:
            backend.hold()
        else:
            backend.write(np.clip(robot.drive.lead * sample.cable_tension, -1.0, 1.0))
            if on_write is not None:
                on_write(start)
        sample = backend.read()
        reads.append(time.perf_counter() - start)
    backend.deactivate()
    return np.array(reads), None


def row(name, seconds):
    if not len(seconds):
        return f'{name:<28} (none)'
    p50, p99, top = np.percentile(seconds, [50, 99, 100]) * 1e3
    return f'{name:<28} p50 {p50:7.3f} ms   p99 {p99:7.3f} ms   max {top:7.3f} ms   ({len(seconds)})'


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--cycles', type=int, default=2000)
    parser.add_argument('--switch-interval', type=float, default=None)
    args = parser.parse_args(argv)
    if args.switch_interval:
        sys.setswitchinterval(args.switch_interval)
    robot = robot_from_dict(load_yaml(CONFIG / 'robot.yaml'), CONFIG / 'robot.yaml')
    path = load_path(CONFIG / 'experiment.yaml', robot)
    q0 = path.q0 + np.asarray(path.spec.initial_offset, float)
    base = {'robot_config': str(CONFIG / 'robot.yaml'), 'plant_config': str(CONFIG / 'plant.yaml'),
            'seed': None, 'torque_limit': robot.drive.torque_limit,
            'tension_limit': 1.25 * robot.cables.tension_max, 'hold_stiffness': 0.05, 'hold_damping': 5e-3}
    plant = PlantBackend()
    plant.configure(robot, 0.004, {**base, 'hardware_config': ''})
    plant_reads, _ = run(plant, q0, args.cycles, robot)

    bus = CONFIG / 'canopen' / 'bus.yaml'
    slaves = start_slaves(bus, CONFIG / 'robot.yaml', CONFIG / 'plant.yaml', robot=robot)
    try:
        slaves.reset(q0)
        backend = CanopenBackend()
        backend.configure(robot, 0.004, {**base, 'hardware_config': str(bus)})
        drive = slaves.drives[backend.config.drives[-1].node_id]   # the last RPDO sent each tick
        taken, sent = [], []
        original = drive.write

        def stamped(index, value):
            if index == 0x6040 and value == 0x000F:       # a write's RPDO (enable operation)
                taken.append(time.perf_counter())
            original(index, value)
        drive.write = stamped
        bus_reads, _ = run(backend, q0, args.cycles, robot, on_write=sent.append)
        bus_writes = np.array(taken[-len(sent):]) - np.array(sent)
        stats = backend.bus_stats()
    finally:
        slaves.stop()
    print(f'{args.cycles} cycles, switch interval {sys.getswitchinterval() * 1e3:g} ms')
    print(row('plant backend: read', plant_reads))
    print(row('canopen backend: read', bus_reads))
    print(row('canopen: write -> drive', bus_writes))
    print('bus faults:', stats)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
