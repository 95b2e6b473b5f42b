"""The guard on the command path: only the expected node's publisher commands the drives.

DDS security is not in these wheels (the Fast DDS library has no PKI-DH plugin), so any node
in the domain could publish ``motor_command``.  The hardware node therefore accepts commands
only from the node named by its ``command_source`` parameter (default the low level), learned
from the graph (``get_publishers_info_by_topic``: node name, namespace and the publisher's
GID, logged and on /diagnostics), and per command:

* a publisher of any other node on the topic (``count_publishers``, ~10 us, checked on every
  command; the graph's endpoint list when the count changed): every command is refused
  (``rejected.motor_command.second_publisher``), the publishers are named on /diagnostics,
  and the drives hold their tensions while it lasts (the supervisor's guard hold: the
  watchdog waits, nothing latches); the next fresh command after it left resumes the run;
* a command whose DDS publication sequence number goes back while another node's publisher
  is listed, or before the graph has listed it (``foreign_sequence``): one writer numbers its
  samples 1, 2, 3...; a number that goes back is another writer's.  Refused, and the drives
  hold for ``FOREIGN_HOLD`` after the last one.  A number that goes back while only the
  source node's publishers are listed is the source restarted (a new writer): learned again.

Publishers with the source's own name count as the source: a restarted low level comes back
while the killed one may stay listed until its DDS lease runs out.  What this does not stop
(README, "Command-path guard"): a node that takes the source's name (names are not
authenticated), a writer whose numbers stay ahead of the real one's until the graph lists it
(at once, as another node's publisher), anything below DDS.  DDS security (authenticated
participants, access control per topic) would stop these.
"""
from __future__ import annotations

import time

FOREIGN_HOLD = 1.0     # [s] the drives hold this long after a command with a foreign sequence


class CommandGuard:
    def __init__(self, node, topic: str, source: str, namespace: str = '/'):
        self.node = node
        self.topic = topic
        self.source, self.namespace = source, namespace
        self.expected_gid: bytes | None = None
        self.expected_name = ''
        self.count: int | None = None
        self.intruders: list[str] = []
        self.last_seq: int | None = None
        self.foreign_ns = -10**18
        self.accepted_ns = -10**18
        self.refreshed_ns = -10**18

    def check(self, info) -> str | None:
        """Why the command with message info ``info`` is refused, or None (accepted)."""
        count = self.node.count_publishers(self.topic)
        # read the graph again when the count changed, and every 100 ms while refusing: a
        # publisher is first listed before its node's name is known (_NODE_NAME_UNKNOWN_), and
        # waiting for a count change kept it an intruder (every command refused) for good
        now = time.monotonic_ns()
        if count != self.count or ((self.intruders or self.expected_gid is None)
                                   and now - self.refreshed_ns > 100_000_000):
            self.refreshed_ns = now
            self._refresh(count)
        if self.intruders:
            return 'second_publisher'
        if self.expected_gid is None:
            return 'unknown_publisher'
        seq = info.get('publication_sequence_number') if isinstance(info, dict) else None
        if seq is not None and self.last_seq is not None and seq <= self.last_seq:
            self._refresh(count)                   # the graph may list the other writer now
            if self.intruders or self.count == 1 and time.monotonic_ns() - self.accepted_ns < FOREIGN_HOLD * 1e9:
                self.foreign_ns = time.monotonic_ns()
                return 'foreign_sequence'
            self.node.get_logger().warning('command guard: the command source restarted (its sequence '
                                           'numbers began again): following its new writer')
        if seq is not None:
            self.last_seq = seq
        self.accepted_ns = time.monotonic_ns()
        return None

    @property
    def holding(self) -> bool:
        return bool(self.intruders) or time.monotonic_ns() - self.foreign_ns < FOREIGN_HOLD * 1e9

    def describe(self) -> str:
        if self.intruders:
            return f'{len(self.intruders)} other publisher(s) on {self.topic}: {", ".join(self.intruders)}'
        return ''

    def _refresh(self, count: int) -> None:
        infos = self.node.get_publishers_info_by_topic(self.topic)
        ours = [i for i in infos if i.node_name == self.source and i.node_namespace == self.namespace]
        gids = {bytes(i.endpoint_gid) for i in ours}
        if ours and self.expected_gid not in gids:      # learned now, or the source restarted
            self.expected_gid = bytes(ours[-1].endpoint_gid)
            self.expected_name = f'{self.namespace.rstrip("/")}/{self.source}'
            self.node.get_logger().info(f'command guard: {self.topic} from {self.expected_name} '
                                        f'(GID {self.expected_gid.hex()[:16]}...) only')
        elif not ours:
            self.expected_gid = None
        self.intruders = [f'{i.node_namespace.rstrip("/")}/{i.node_name} (GID {bytes(i.endpoint_gid).hex()[:16]}...)'
                          for i in infos if i not in ours]
        self.count = count
