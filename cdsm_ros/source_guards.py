"""The expected-source check (cdsm_core.runtime.source_guard) on a node's subscriptions.

``guarded(node, topic, source, input_guard, callback)`` wraps a subscription callback: a
message from anyone but ``source`` (a node name in this node's namespace) is refused,
counted on ``input_guard`` as ``rejected.<topic>.<reason>`` and never reaches ``callback``;
the other publishers are named on /diagnostics (``sources``)."""
from __future__ import annotations

from cdsm_core.runtime.input_checks import Rejected
from cdsm_core.runtime.source_guard import Publisher, SourceGuard


def source_guard(node, topic: str, source, sequence: bool = True) -> SourceGuard:
    resolved = node.resolve_topic_name(topic)

    def graph():
        return [Publisher(i.node_name, i.node_namespace, bytes(i.endpoint_gid))
                for i in node.get_publishers_info_by_topic(resolved)]
    return SourceGuard(resolved, source, node.get_namespace(), graph, lambda: node.count_publishers(resolved),
                       sequence=sequence)


class GuardedInputs:
    """The source guards of one node, for its subscriptions and its /diagnostics."""

    def __init__(self, node):
        self.node = node
        self.guards: dict[str, SourceGuard] = {}
        self.reported: dict[str, str] = {}

    def wrap(self, topic: str, source, input_guard, callback, sequence: bool = True, refused=None):
        """callback(msg) behind the check of ``topic``'s source;
        ``source``: a node name, or several (``sequence`` False: SourceGuard);
        ``refused()``, if given, is called for each refused message (a fail-safe reaction)."""
        guard = self.guards[topic] = source_guard(self.node, topic, source, sequence)

        def checked(msg):
            # The nodes spin rclpy 7.1.6's EventsExecutor, which cannot hand a callback the
            # message info (a two-argument callback fails in spin_once with "SystemError: null
            # argument to internal routine"): no per-message sequence number, so while another
            # node's publisher is listed every message is refused (SourceGuard, info None).
            info = None

            reason = guard.check(info)
            if reason is not None:
                input_guard.reject(Rejected(reason, f'{topic} refused ({reason}): not from {guard.source_name}'
                                            + (f'; other publishers: {guard.describe()}' if guard.intruders else '')))
                self._report(topic, guard)
                if refused is not None:
                    refused()
                return
            if guard.intruders or self.reported.get(topic):
                self._report(topic, guard)
            callback(msg)
        return checked

    def _report(self, topic: str, guard: SourceGuard) -> None:
        now = guard.describe()
        if now != self.reported.get(topic, ''):
            self.reported[topic] = now
            if now:
                self.node.get_logger().error(f'{topic}: publishers other than {guard.source_name}: {now}: '
                                             'their messages are refused')
            else:
                self.node.get_logger().warning(f'{topic}: only {guard.source_name} publishes again')

    def diagnostics(self) -> dict:
        return {f'source.{topic}': guard.describe() or f'only {guard.source_name}'
                for topic, guard in self.guards.items()}
