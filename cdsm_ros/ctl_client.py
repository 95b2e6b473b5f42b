"""The client node of `cdsm status | param | lifecycle` (cdsm_ros/ctl.py), and of `cdsm
estop | reset` when it takes the ROS service (:class:`Ctl`): one short-lived rclpy node
calling the graph's standard services and listening to its /diagnostics and joint_states."""
from __future__ import annotations

import os
import sys
import time

MANAGED = ('hardware_node', 'low_level_controller', 'high_level_controller')
NODES = ('trajectory_publisher', *MANAGED, 'robot_state_node', 'recorder')
SILENT = {'recorder'}            # publishes no /diagnostics


class Ctl:
    """One short-lived client node (its name unique per process)."""

    def __init__(self):
        import rclpy
        from .spin import init_rclpy
        os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        init_rclpy()
        self.rclpy = rclpy
        self.node = rclpy.create_node(f'cdsm_ctl_{os.getpid()}')

    def close(self) -> None:
        self.node.destroy_node()
        if self.rclpy.ok():
            self.rclpy.shutdown()

    def call(self, srv_type, name: str, request, timeout: float, quiet: bool = False):
        """The service's response, or None (with a message on stderr unless ``quiet``) when
        it is not there or does not answer in ``timeout`` seconds."""
        client = self.node.create_client(srv_type, name)
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                if not quiet:
                    print(f'cdsm: service {name} not available (is the node running, in this '
                          f'ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")}?)', file=sys.stderr)
                return None
            future = client.call_async(request)
            self.rclpy.spin_until_future_complete(self.node, future, timeout_sec=timeout)
            if not future.done():
                print(f'cdsm: {name}: no answer within {timeout:.0f} s', file=sys.stderr)
                return None
            return future.result()
        finally:
            self.node.destroy_client(client)

    # ------------------------------------------------------------------ lifecycle
    def lifecycle_state(self, node: str, timeout: float = 10.0, quiet: bool = False) -> str | None:
        from lifecycle_msgs.srv import GetState
        response = self.call(GetState, f'/{node}/get_state', GetState.Request(), timeout, quiet)
        return None if response is None else response.current_state.label

    def change_state(self, node: str, transition: str, timeout: float = 30.0) -> bool:
        from lifecycle_msgs.srv import ChangeState
        request = ChangeState.Request()
        request.transition.label = transition
        response = self.call(ChangeState, f'/{node}/change_state', request, timeout)
        return bool(response is not None and response.success)

    # ------------------------------------------------------------------ parameters
    def get_parameter(self, node: str, name: str, timeout: float = 5.0):
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python
        response = self.call(GetParameters, f'/{node}/get_parameters', GetParameters.Request(names=[name]),
                             timeout)
        if response is None or not response.values or response.values[0].type == 0:
            return None, response is not None
        return parameter_value_to_python(response.values[0]), True

    def set_parameter(self, node: str, name: str, value, timeout: float = 5.0) -> tuple[bool, str]:
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter
        current, reachable = self.get_parameter(node, name, timeout)
        if not reachable:
            return False, f'node /{node} not reachable'
        if current is None:
            return False, f'/{node} has no parameter {name!r}'
        value = _like(value, current)
        request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        response = self.call(SetParameters, f'/{node}/set_parameters', request, timeout)
        if response is None:
            return False, f'/{node}: no answer'
        result = response.results[0]
        return bool(result.successful), result.reason

    # ------------------------------------------------------------------ status
    def status(self, seconds: float, timeout: float) -> tuple[list[dict], list[str]]:
        """Rows per node (lifecycle state, its /diagnostics) and one for joint_states, and
        the running nodes that did not report within ``timeout``.

        Listens until every running cdsm node has reported and joint_states has been heard
        for ``seconds``, at most ``timeout`` from the start.  Beside a SCHED_FIFO graph on 2
        cores this process (normal scheduler) is starved: discovering the graph alone has
        taken 2-8 s here, so the wait is for what has been heard, not a fixed window.  The
        rate is the publisher's, from the samples' stamps (one tick apart; the median step,
        so samples this starved reader dropped do not count against the graph); the rate
        heard here is reported beside it."""
        from diagnostic_msgs.msg import DiagnosticArray
        from sensor_msgs.msg import JointState
        from .qos import qos_profiles
        qos = qos_profiles()
        statuses: dict[str, object] = {}
        samples: list[tuple[int, int]] = []     # (stamp ns, receive ns)
        self.node.create_subscription(DiagnosticArray, '/diagnostics',
                                      lambda msg: statuses.update({s.name: s for s in msg.status}),
                                      qos['status_sub'])
        self.node.create_subscription(
            JointState, '/joint_states',
            lambda msg: samples.append((msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec,
                                        time.monotonic_ns())), qos['control_sub'])

        def status_of(node):
            return next((s for name, s in statuses.items() if name.rstrip('/').split('/')[-1] == node
                         or name.split(':')[0].strip('/') == node), None)

        def reporting(names: set) -> set:
            return names & set(NODES) - SILENT        # the running nodes that publish /diagnostics

        give_up = time.monotonic() + timeout
        while time.monotonic() < give_up:
            self.rclpy.spin_once(self.node, timeout_sec=0.05)
            heard_long_enough = bool(samples) and time.monotonic_ns() - samples[0][1] >= seconds * 1e9
            nodes = reporting(set(self.node.get_node_names()))
            if heard_long_enough and nodes and all(status_of(node) is not None for node in nodes):
                break
        present = set(self.node.get_node_names())
        silent = sorted(node for node in reporting(present) if status_of(node) is None)
        rows = []
        for node in NODES:
            status = status_of(node)
            if node in MANAGED:
                state = self.lifecycle_state(node, 3.0, quiet=True)
            else:
                state = '-' if node in present else None
            row = {'node': node, 'lifecycle': state or 'not running'}
            if status is not None:
                values = {kv.key: kv.value for kv in status.values}
                row.update(level=int.from_bytes(status.level, 'little') if isinstance(status.level, bytes)
                           else int(status.level), message=status.message, values=values)
            rows.append(row)
        rows.append({'node': 'joint_states', **sample_rates(samples)})
        return rows, silent


def sample_rates(samples: list[tuple[int, int]]) -> dict:
    """joint_states' rate from (stamp ns, receive ns) pairs: ``rate_hz`` the publisher's (1 /
    the median step between the stamps of consecutive samples heard), ``heard_hz`` what
    arrived here per second, over ``heard_s`` seconds."""
    if len(samples) < 3:
        return {'rate_hz': 0.0, 'heard_hz': 0.0, 'heard_s': 0.0, 'samples': len(samples)}
    stamps = sorted(stamp for stamp, _ in samples)
    steps = sorted(b - a for a, b in zip(stamps, stamps[1:]) if b > a)
    received = [rx for _, rx in samples]
    span = (received[-1] - received[0]) * 1e-9
    return {'rate_hz': 1e9 / steps[len(steps) // 2] if steps else 0.0,
            'heard_hz': (len(samples) - 1) / span if span > 0 else 0.0, 'heard_s': span,
            'samples': len(samples)}


def _like(value, current):
    """``value`` as the current parameter's type where YAML read it as another: 1 -> 1.0 for
    a double, [20, 4, 0.3] -> floats for a double array."""
    if isinstance(current, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if isinstance(current, (list, tuple)) and current and isinstance(current[0], float) and isinstance(value, list):
        return [float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in value]
    return value
