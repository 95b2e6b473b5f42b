"""A test process standing in for the rest of the graph around one node: its own rclpy
Context on the test's domain, a node ``test_probe`` that publishes the node's inputs on a
schedule of its own, and the node's /diagnostics kept by status name.

Subclasses set up their publishers and subscriptions in ``__init__`` (after calling this
one) and define ``publish_sample()``, called every ``SAMPLE_NS`` by :meth:`run`."""
import math
import time

SAMPLE_NS = 8_000_000       # every 8 ms: the node takes the measured dt (not a real-time test)


class NodeHarness:
    node_name = 'test_probe'

    def __init__(self, domain: int, watched: str):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.experimental import EventsExecutor
        self.watched = watched              # the node under test: its /diagnostics status prefix
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node(self.node_name, context=self.context)
        self.diagnostics = {}
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._diag, 50)
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.next_ns = time.monotonic_ns()

    def _diag(self, msg):
        for status in msg.status:
            self.diagnostics[status.name] = {kv.key: kv.value for kv in status.values}

    def report(self) -> dict:
        """The watched node's last /diagnostics values ({} before the first)."""
        return next((v for k, v in self.diagnostics.items() if k.startswith(f'/{self.watched}')), {})

    def counter(self, key) -> float:
        value = self.report().get(key)
        return math.nan if value is None else float(value)

    def publish_sample(self) -> None:
        raise NotImplementedError

    def run(self, timeout: float, until) -> bool:
        """Samples every SAMPLE_NS (and the node's messages taken) until ``until()`` or ``timeout``."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            now = time.monotonic_ns()
            if now >= self.next_ns:
                self.publish_sample()
                self.next_ns = max(self.next_ns + SAMPLE_NS, now)
            self.executor.spin_once(timeout_sec=max(0.0, (self.next_ns - time.monotonic_ns()) * 1e-9))
            if until():
                return True
        return False

    def rogue(self, kind, topic: str):
        """A second node of this process, ``rogue``, with a best-effort publisher on ``topic``:
        (node, publisher); :meth:`drop_rogue` removes both."""
        import rclpy
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        node = rclpy.create_node('rogue', context=self.context)
        self.executor.add_node(node)
        return node, node.create_publisher(kind, topic, QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))

    def drop_rogue(self, node, publisher) -> None:
        node.destroy_publisher(publisher)
        self.executor.remove_node(node)
        node.destroy_node()

    def close(self):
        self.node.destroy_node()
        self.context.try_shutdown()


def serve(harness: NodeHarness, proc, log, publishers, what: str):
    """A module fixture's body: wait (up to 300 s) until the node reports on /diagnostics and
    has subscribed to every one of ``publishers``, yield the harness, then close it and stop
    the node's process (``proc``, started by the fixture; ``log`` its log file)."""
    import pytest
    from test_graph import log_tail, stop
    try:
        if not harness.run(300, lambda: harness.report()
                           and all(p.get_subscription_count() > 0 for p in publishers)):
            pytest.fail(f'the {what} did not start: {log_tail(log)}')
        harness.log = log
        yield harness
    finally:
        harness.close()
        stop([proc])
