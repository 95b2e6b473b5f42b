"""player: republish a recorded run on its original topics with its original timing.

    ros2 run cdsm_ros player --ros-args -p bag:=bags/theorem1 -p rate:=0.5

Messages go out as the serialized bytes stored in the bag (no deserialization), in receive
time order, message i at start + (t_i - t_0) / rate where t is the bag's receive time, so a
subscriber sees the run as if it were live (header stamps are the recorded ones; the sample
topics at the recorded 250 Hz with the default rate 1).  Each topic's publisher uses the QoS
its original publisher offered (first offered profile), or reliable keep-last 10 when the
bag has none.  ``wait_for_subscribers`` waits until every replayed topic has a subscriber,
then ``start_delay`` leaves time for the reliable handshake before the first message;
``loop`` replays until stopped.  ``realtime_priority`` / ``cpu_affinity`` schedule it as
every node (default the normal scheduler): on a loaded machine a normal-priority player falls
behind its schedule, and its last line says by how much (``late`` counts the messages sent
more than 10 ms after their time).

By default every topic of the bag whose message type imports here is replayed; the others
are skipped and named once, in one log line with the reason (every bag the project writes
has ``/tf`` and ``/tf_static``, of ``tf2_msgs/msg/TFMessage``, which has no wheel here).  A
topic named in ``topics`` that is not in the bag or cannot be published is an error, and so
is a bag none of whose topics can be published (exit 2).
"""
from __future__ import annotations

import sys
import time

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

from cdsm_core.io.bag_format import BagError
from cdsm_core.io.bag_reader import open_reader
from cdsm_ros.parameters import ParameterError, declare
from cdsm_ros.realtime import declare_realtime, prepare_loop
from cdsm_ros.spin import run_with_stop_flag
from cdsm_ros.recorder import message_class

LATE = 0.010     # [s] a message sent later than this after its time counts as late


def _duration(qos_time) -> Duration:
    return Duration(seconds=qos_time.sec, nanoseconds=qos_time.nsec)


def publisher_qos(offered) -> QoSProfile:
    """The rclpy QoSProfile of a rosbags Qos (as stored with a connection)."""
    # Graph discovery carries no history/depth (a recorded offer has history UNKNOWN, depth 0):
    # then keep-last 10, rclpy's default.
    history = HistoryPolicy(offered.history.value)
    if history not in (HistoryPolicy.KEEP_LAST, HistoryPolicy.KEEP_ALL) or offered.depth <= 0:
        history, depth = HistoryPolicy.KEEP_LAST, 10
    else:
        depth = int(offered.depth)
    profile = QoSProfile(history=history, depth=depth,
                         reliability=ReliabilityPolicy(offered.reliability.value),
                         durability=DurabilityPolicy(offered.durability.value),
                         liveliness=LivelinessPolicy(offered.liveliness.value))
    # rosbag2 stores "infinite" as 9223372036 s 854775807 ns; rclpy wants 0 (= default, infinite)
    for name in ('deadline', 'lifespan', 'liveliness_lease_duration'):
        value = getattr(offered, name)
        if 0 < value.sec < 9223372036:
            setattr(profile, name, _duration(value))
    return profile


class Player(Node):
    """Publishers for the bag's topics and the timed replay loop."""

    def __init__(self):
        super().__init__('player')
        bag = declare(self, 'bag', '', 'bag directory to replay (required)')
        self.rate = declare(self, 'rate', 1.0, 'playback speed factor (2.0 = twice as fast)', 1e-3, 1e3)
        topics = declare(self, 'topics', [''], 'topics to replay (each must be in the bag and '
                         'its type import here); empty: every topic of the bag whose type imports here, '
                         'the others skipped with one log line')
        self.start_delay = declare(self, 'start_delay', 1.0, 'seconds to wait after creating the publishers, '
                                   'so subscribers are discovered before the first message', 0.0, 60.0)
        self.wait_for_subscribers = declare(
            self, 'wait_for_subscribers', 0.0, 'seconds to wait (at most) until every replayed topic has a '
            'subscriber before start_delay begins; 0: do not wait', 0.0, 3600.0)
        self.loop = declare(self, 'loop', False, 'replay again from the start when the bag ends')
        declare_realtime(self)   # realtime_priority, cpu_affinity: checked before the bag is opened
        where = f'{self.get_fully_qualified_name()}: parameter \'bag\''
        where_topics = f'{self.get_fully_qualified_name()}: parameter \'topics\''
        if not bag:
            raise ParameterError(f'{where}: give the bag directory (-p bag:=bags/<run>)')
        try:
            self.path = bag
            self.reader = open_reader(bag)
        except BagError as err:
            raise ParameterError(f'{where}: {err}') from None
        wanted = {t if t.startswith('/') else '/' + t for t in topics if t}
        recorded = {c.topic for c in self.reader.connections}
        absent = sorted(wanted - recorded)
        if absent:
            raise ParameterError(f'{where_topics}: {self.path} has no topic {", ".join(absent)}; '
                                 f'it has {", ".join(sorted(recorded))}')
        self.connections = []
        self.publishers_by_id = {}
        unpublishable: dict[str, list[str]] = {}    # reason -> topics
        for conn in self.reader.connections:
            if wanted and conn.topic not in wanted:
                continue
            try:
                cls = message_class(conn.msgtype)
            except (ImportError, AttributeError, ValueError) as err:
                if wanted:      # named by the user: replaying without it would not be what was asked
                    raise ParameterError(f'{where_topics}: cannot publish {conn.topic}: type '
                                         f'{conn.msgtype} does not import here ({err})') from None
                unpublishable.setdefault(f'type {conn.msgtype} does not import here ({err})', []).append(
                    conn.topic)
                continue
            offered = list(getattr(conn.ext, 'offered_qos_profiles', []))
            qos = publisher_qos(offered[0]) if offered else QoSProfile(depth=10)
            self.publishers_by_id[conn.id] = self.create_publisher(cls, conn.topic, qos)
            self.connections.append(conn)
        reasons = '; '.join(f'{", ".join(sorted(names))}: {why}' for why, names in unpublishable.items())
        if not self.connections:
            raise ParameterError(f'{where}: no topic of {self.path} can be published here: {reasons}')
        if reasons:
            self.get_logger().warning(f'not replaying {sum(map(len, unpublishable.values()))} of '
                                      f'{len(recorded)} topics: {reasons}')
        self.get_logger().info(f'replaying {self.path} ({len(self.connections)} topics, '
                               f'{sum(c.msgcount for c in self.connections)} messages) at rate {self.rate:g}')

    def play(self, stop: list) -> int:
        """One pass over the bag with the original spacing / rate; returns messages published."""
        if self.wait_for_subscribers > 0:
            deadline = time.monotonic() + self.wait_for_subscribers
            while not stop and time.monotonic() < deadline and any(
                    p.get_subscription_count() == 0 for p in self.publishers_by_id.values()):
                time.sleep(0.02)
            missing = [p.topic_name for p in self.publishers_by_id.values() if p.get_subscription_count() == 0]
            if missing:
                self.get_logger().warning(f'starting without subscribers on {", ".join(missing)}')
        start = time.monotonic() + self.start_delay
        first = None
        count = late = 0
        worst = 0.0
        while not stop and time.monotonic() < start:
            time.sleep(min(0.05, max(start - time.monotonic(), 0.0)))
        for conn, log_time, raw in self.reader.messages(connections=self.connections):
            if stop:
                break
            if first is None:
                first = log_time
                start = time.monotonic()
            due = start + (log_time - first) * 1e-9 / self.rate
            wait = due - time.monotonic()
            while wait > 0 and not stop:
                time.sleep(min(wait, 0.1))
                wait = due - time.monotonic()
            worst = max(worst, -wait)
            late += wait < -LATE
            self.publishers_by_id[conn.id].publish(bytes(raw))
            count += 1
        self.get_logger().info(f'published {count} messages; late {late} (more than {LATE * 1e3:.0f} ms behind '
                               f'schedule), the latest {worst * 1e3:.1f} ms behind')
        return count

    def close(self) -> None:
        self.reader.close()


def play(node: Player, stop: list) -> None:
    """Replay the bag once, or again and again with loop:=true until SIGINT/SIGTERM (``stop``)."""
    prepare_loop(node)       # realtime_priority, cpu_affinity (default: the normal scheduler)
    while True:
        node.play(stop)
        if stop or not node.loop:
            break
        node.start_delay = node.wait_for_subscribers = 0.0
    time.sleep(0.2)          # let reliable writers hand the last messages over before teardown


def main(args=None) -> int:
    """Replay the bag once (or until SIGINT/SIGTERM with loop:=true); exit 0, or 2 on a bad parameter."""
    return run_with_stop_flag(Player, play, args)


if __name__ == '__main__':
    sys.exit(main())
