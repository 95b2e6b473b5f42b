"""The guard on the command path: only the expected node's publisher commands the drives.

DDS security is not in these wheels (the Fast DDS library has no PKI-DH plugin), so any node
in the domain could publish ``motor_command``.  The hardware node therefore learns, once
active, the one publisher it expects on it -- the node named by its ``command_source``
parameter (default the low level), by node name, namespace and the publisher's GID, from
the graph (``get_publishers_info_by_topic``) -- and per command:

* another publisher on the topic (``count_publishers``, ~10 us, checked on every command,
  then the graph's endpoint list when the count changed): every command is refused
  (``rejected.motor_command.second_publisher``), the publishers are named on /diagnostics,
  and the drives hold their tensions while it lasts (the supervisor's guard hold: the
  watchdog waits, nothing latches), then resume on the next fresh command;
* a command whose DDS publication sequence number does not advance (``foreign_sequence``):
  one writer's samples are numbered 1, 2, 3...; a number that goes back is another writer's,
  even before discovery has put that writer in the graph.  Refused, and the drives hold for
  ``FOREIGN_HOLD`` after the last one.

What it does not stop (README, "Command-path guard"): a node that takes the expected name
after the real one has gone is adopted (names are not authenticated); a writer whose
numbers stay ahead of the real one's would pass the sequence check until the graph shows
it (at once, as a second publisher); anything below DDS.  DDS security (signed
participants, access control per topic) would stop all of these.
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

    def check(self, info) -> str | None:
        """Why the command with message info ``info`` is refused, or None (accepted)."""
        count = self.node.count_publishers(self.topic)
        if count != self.count:
            self._refresh(count)
        if self.intruders:
            return 'second_publisher'
        seq = info.get('publication_sequence_number') if isinstance(info, dict) else None
        if seq is not None and self.last_seq is not None and seq <= self.last_seq:
            self.foreign_ns = time.monotonic_ns()
            return 'foreign_sequence'
        if self.expected_gid is None:
            return 'unknown_publisher'
        if seq is not None:
            self.last_seq = seq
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
        gids = {bytes(i.endpoint_gid) for i in infos}
        if self.expected_gid not in gids:          # not learned yet, or its node has gone
            if len(ours) == 1:
                self.expected_gid = bytes(ours[0].endpoint_gid)
                self.expected_name = f'{self.namespace.rstrip("/")}/{self.source}'
                self.last_seq = None                  # a new writer numbers from 1 again
                self.node.get_logger().info(f'command guard: {self.topic} from {self.expected_name} '
                                            f'(GID {self.expected_gid.hex()[:16]}...) only')
            else:
                self.expected_gid = None
        self.intruders = [f'{i.node_namespace.rstrip("/")}/{i.node_name} (GID {bytes(i.endpoint_gid).hex()[:16]}...)'
                          for i in infos if bytes(i.endpoint_gid) != self.expected_gid]
        if self.expected_gid is None and not infos:
            self.intruders = []
        self.count = count
