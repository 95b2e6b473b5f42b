"""The bring-up's own rclpy node (:class:`Monitor`): the experiment's time and the hardware's
status for the progress line, and the lifecycle manager of the managed nodes."""
from __future__ import annotations

import time

from cdsm_core.io import topics as T

from .qos import qos_profiles
from .spin import init_rclpy, running, spin_until


class Monitor:
    """A small rclpy node in the bring-up process: experiment time (from the start stamp of
    the trajectory the high level holds, so it keeps counting if the trajectory publisher
    dies) and the hardware's status."""

    def __init__(self):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.experimental import EventsExecutor
        from trajectory_msgs.msg import JointTrajectory
        init_rclpy([])
        self.node = rclpy.create_node('cdsm_bringup')
        self.clients = {}
        self.start_ns = None
        self.hardware = {}
        self.hardware_message = ''
        self.node.create_subscription(JointTrajectory, T.relative(T.JOINT_TRAJECTORY_TOPIC), self.on_trajectory,
                                      qos_profiles()['trajectory'])
        self.node.create_subscription(DiagnosticArray, T.DIAGNOSTICS, self.on_diag,
                                      qos_profiles()['status_sub'])
        self.executor = EventsExecutor()
        self.executor.add_node(self.node)

    def reset(self) -> None:
        self.start_ns, self.hardware, self.hardware_message = None, {}, ''

    @property
    def t(self) -> float | None:
        return None if self.start_ns is None else (time.time_ns() - self.start_ns) * 1e-9

    def on_trajectory(self, msg) -> None:
        self.start_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec

    def on_diag(self, msg) -> None:
        for status in msg.status:
            if 'hardware_node' in status.name:
                self.hardware = {kv.key: kv.value for kv in status.values}
                self.hardware_message = status.message

    # ------------------------------------------------------------------ lifecycle manager
    def lifecycle_client(self, node: str):
        from lifecycle_msgs.srv import ChangeState
        if node not in self.clients:
            self.clients[node] = self.node.create_client(ChangeState, f'/{node}/change_state')
        return self.clients[node]

    def transition(self, nodes, label: str, timeout: float, alive) -> str:
        """Take every node in ``nodes`` through transition ``label`` (lifecycle_msgs
        ChangeState), in parallel; '' when all succeeded, else why not.  ``alive()`` is ''
        while the processes live, else which died."""
        from lifecycle_msgs.srv import ChangeState
        deadline = time.monotonic() + timeout
        pending = list(nodes)
        while pending:                               # the services must be there first
            self.spin(0.05)
            pending = [n for n in pending if not self.lifecycle_client(n).service_is_ready()]
            if alive() or not running() or time.monotonic() > deadline:
                return alive() or f'{label}: no lifecycle service from {", ".join(pending)}'
        futures = {}
        for node in nodes:
            request = ChangeState.Request()
            request.transition.label = label
            futures[node] = self.lifecycle_client(node).call_async(request)
        while not all(f.done() for f in futures.values()):
            self.spin(0.05)
            if alive() or not running() or time.monotonic() > deadline:
                late = [n for n, f in futures.items() if not f.done()]
                return alive() or f'{label}: no answer from {", ".join(late)} within {timeout:.0f} s'
        failed = [n for n, f in futures.items() if not f.result().success]
        return f'{label} failed on {", ".join(failed)} (see its log)' if failed else ''

    def spin(self, seconds: float) -> None:
        spin_until(self.executor, self.node, time.monotonic_ns() + int(seconds * 1e9))

    def close(self) -> None:
        import rclpy
        self.node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
