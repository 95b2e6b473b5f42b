"""All four nodes in one process (the ROS 2 composition style): `python -m cdsm_ros.composed`.

Each node is still its own rclpy Node with its own name, parameters (from the same
``--params-file``) and topics, and each still runs its own loop with its own executor --
in its own thread, with its own real-time priority (``realtime_priority`` of each node's
section; ``cpu_affinity`` likewise), so the cascade's urgency order is kept inside the
process.  Messages between them still go through the middleware (no intra-process
shortcut in rclpy).  Every node remains startable alone with `ros2 run`.

``cdsm run --deployment composed`` uses this; bench/soak.py compares it with separate
processes (bench/RESULTS.md says which is better here, and why the default is what it is).
"""
from __future__ import annotations

import signal
import sys
import threading

from .parameters import ParameterError
from .realtime import prepare_loop
from .spin import _STOP, init_rclpy

NODES = ('hardware_node', 'low_level_controller', 'high_level_controller', 'trajectory_publisher')


def _classes():
    from .hardware_node import HardwareNode
    from .high_level_controller import HighLevelController
    from .low_level_controller import LowLevelController
    from .trajectory_publisher import TrajectoryPublisher
    return {'hardware_node': HardwareNode, 'low_level_controller': LowLevelController,
            'high_level_controller': HighLevelController, 'trajectory_publisher': TrajectoryPublisher}


def main(args=None) -> int:
    import rclpy
    from rclpy.experimental import EventsExecutor
    from cdsm_core.config import ConfigError

    init_rclpy(args)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: _STOP.append(signum))
    # A thread holding the GIL keeps it up to the switch interval (5 ms by default) while
    # another wants it: longer than the cycle.  0.2 ms bounds what one node can make another wait.
    sys.setswitchinterval(2e-4)
    nodes, threads, errors = {}, [], []
    code = 0
    try:
        for name, cls in _classes().items():
            nodes[name] = cls()
            if getattr(getattr(nodes[name], 'p', None), 'autostart', False):
                nodes[name].start()          # a managed node: configure + activate

        def loop(node):
            try:
                executor = EventsExecutor()
                executor.add_node(node)
                prepare_loop(node, this_thread_only=True)
                node.run(executor)
            except SystemExit as exc:          # the trajectory publisher's "graph not ready"
                errors.append(f'{node.get_name()}: exit {exc.code}')
            except Exception as exc:           # noqa: BLE001 -- reported, then everything stops
                errors.append(f'{node.get_name()}: {exc!r}')
                _STOP.append(0)
        for node in nodes.values():
            thread = threading.Thread(target=loop, args=(node,), name=node.get_name(), daemon=True)
            thread.start()
            threads.append(thread)
        for thread in threads:
            while thread.is_alive():
                thread.join(0.1)
    except (ParameterError, ConfigError) as exc:
        print(f'[FATAL] {exc}', file=sys.stderr, flush=True)
        code = 2
    finally:
        _STOP.append(0)
        for thread in threads:
            thread.join(2.0)
        for node in nodes.values():
            try:
                node.destroy_node()
            except Exception:  # noqa: BLE001
                pass
        if rclpy.ok():
            rclpy.shutdown()
    for error in errors:
        print(f'[ERROR] {error}', file=sys.stderr, flush=True)
    return code or (1 if errors else 0)


if __name__ == '__main__':
    raise SystemExit(main())
