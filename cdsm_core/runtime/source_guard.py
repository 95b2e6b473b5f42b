"""Every input that can move the arm comes from its expected publisher (ROS-free decision).

The Fast DDS library of these wheels has no security plugins, so any process in the domain
can publish on any topic.  Each input a controller acts on (the hardware's samples and
state, the trajectory, the set-points) therefore has an expected source node, named by a
parameter; its publishers are learned from the graph (node name, namespace and endpoint
GID), and per message:

* only the source's publishers listed: accepted.  The message's DDS publication sequence
  number is kept: one writer numbers its samples 1, 2, 3...;
* another node's publisher listed as well: a message is accepted only if its sequence
  number continues the source writer's -- above the last one accepted and at most
  ``max_jump`` ahead of it (a reader with a short queue misses some).  A writer created
  later numbers from 1, far below a source that has been publishing; one far ahead is not
  the source either.  Refused: ``foreign_sequence``.  Without a sequence number (an
  middleware that gives none): every message is refused while the other publisher is
  listed (``second_publisher``);
* a number that goes back while only the source is listed: the graph may not list the
  other writer yet -- refused as ``foreign_sequence`` if the source's last message was
  accepted less than ``restart_after`` ago, otherwise the source restarted (a new writer,
  numbering from 1) and it is learned again;
* no publisher of the source listed (yet): ``unknown_publisher``.

Where the subscriber gets no message info (the nodes' EventsExecutor of rclpy 7.1.6 hands a
callback none: cdsm_ros/source_guards.py), there is no sequence number to tell writers
apart: while another node's publisher is listed, every message is refused
(``second_publisher``) -- the rogue is kept out at the price of the source's messages, and a
controller that refuses its samples leaves the drives to their watchdog.

A topic whose messages are rare and each whole (the trajectory) may have several expected
sources (``sequence=False``): any of them is accepted, no sequence numbers are compared
(two writers' numbers interleave), and while a publisher of any other node is listed every
message is refused (``second_publisher``); the trajectory held goes on.

What this does not stop: a node that takes the source's name (names are not
authenticated), a writer that numbers just ahead of the source's, anything below DDS.
DDS security (authenticated participants, access control per topic) would.
"""
from __future__ import annotations

import time
from dataclasses import dataclass


REFRESH_NS = 100_000_000     # while refusing, the graph is read again this often [ns]
#: the publisher count is taken at most this often [ns]: ~35 us a call, on five inputs of every
#: sample it cost the low level ~0.2 ms a cycle; a new writer is listed only after discovery
#: (tens of ms and more) anyway, so 10 ms more do not change what gets through
COUNT_NS = 10_000_000


@dataclass(frozen=True)
class Publisher:
    node: str
    namespace: str
    gid: bytes

    @property
    def name(self) -> str:
        return f'{self.namespace.rstrip("/")}/{self.node}'


class SourceGuard:
    """The decision for one topic.  ``graph()`` returns the topic's publishers now
    (:class:`Publisher` list); ``count()`` their number, cheap, called per message."""

    def __init__(self, topic: str, source, namespace: str, graph, count, max_jump: int = 2500,
                 restart_after: float = 1.0, clock=time.monotonic_ns, sequence: bool = True,
                 count_every: float = COUNT_NS * 1e-9):
        self.sources = (source,) if isinstance(source, str) else tuple(source)
        self.topic, self.namespace = topic, namespace
        self.sequence = bool(sequence)
        self.graph, self.count_publishers = graph, count
        self.max_jump = int(max_jump)
        self.restart_after_ns = int(restart_after * 1e9)
        self.clock = clock
        self.count: int | None = None
        self.expected: list[Publisher] = []
        self.intruders: list[Publisher] = []
        self.last_seq: int | None = None
        self.accepted_ns = -10**18
        self.refused: dict[str, int] = {}
        self.restarts = 0
        self.refreshed_ns = -10**18
        self.counted_ns = -10**18
        self.count_every_ns = int(count_every * 1e9)
        self.last_count: int | None = None

    def check(self, info) -> str | None:
        """Why the message with rclpy message info ``info`` is refused, or None (accepted)."""
        now = self.clock()
        if now - self.counted_ns >= self.count_every_ns or self.count is None:
            self.counted_ns = now        # the publisher count at most every COUNT_NS (see there)
            self.last_count = self.count_publishers()
        count = self.last_count
        # the graph read again when the count changed, and every REFRESH while anything is
        # refused: a publisher is first listed before its node's name is known
        # (_NODE_NAME_UNKNOWN_), and waiting for a count change kept it an intruder for good
        if count != self.count or ((self.intruders or not self.expected)
                                   and self.clock() - self.refreshed_ns > REFRESH_NS):
            self._refresh(count)
        reason = self._decide(info.get('publication_sequence_number') if isinstance(info, dict) else None)
        if reason is not None:
            self.refused[reason] = self.refused.get(reason, 0) + 1
        return reason

    def _decide(self, seq) -> str | None:
        if not self.expected:
            return 'unknown_publisher'
        if not self.sequence:
            return 'second_publisher' if self.intruders else None
        if seq is None:
            return 'second_publisher' if self.intruders else None
        now = self.clock()
        if self.last_seq is not None and seq <= self.last_seq:
            if not self.intruders:
                self._refresh(self.count_publishers())     # the other writer may be listed now
            if self.intruders or now - self.accepted_ns < self.restart_after_ns:
                return 'foreign_sequence'
            self.restarts += 1                              # the source's new writer
        elif self.intruders and self.last_seq is not None and seq > self.last_seq + self.max_jump:
            return 'foreign_sequence'
        elif self.intruders and self.last_seq is None:
            return 'second_publisher'                       # nothing to tell the writers apart by yet
        self.last_seq = seq
        self.accepted_ns = now
        return None

    def _refresh(self, count: int) -> None:
        self.refreshed_ns = self.clock()
        publishers = self.graph()
        self.expected = [p for p in publishers if p.node in self.sources and p.namespace == self.namespace]
        self.intruders = [p for p in publishers if p not in self.expected]
        self.count = count

    @property
    def source_name(self) -> str:
        return ' or '.join(f'{self.namespace.rstrip("/")}/{source}' for source in self.sources)

    def describe(self) -> str:
        """The other publishers, for /diagnostics ('' when there are none)."""
        if not self.intruders:
            return ''
        return ', '.join(f'{p.name} (GID {p.gid.hex()[:16]}...)' for p in self.intruders)
