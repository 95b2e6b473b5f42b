"""recorder: every topic of a run -> a rosbag2 bag directory (MCAP storage), via rosbags.

    ros2 run cdsm_ros recorder --ros-args -p output:=bags/run1
    ros2 run cdsm_ros recorder --ros-args -p output:=bags/run1 -p topics:="['/joint_states']"

Subscriptions are raw (``raw=True``: the callback gets the CDR bytes, nothing is
deserialized), so a message costs one write.  Topics are discovered from the graph every
``discovery_period`` seconds (or only those listed in ``topics``); each connection in the
bag carries the QoS its publishers offer (rclpy's and rosbags' enum values coincide).
The subscription is reliable unless a publisher is best effort, transient-local only if
every publisher is (the rule rosbag2 uses), keep-last ``queue_depth``.  The recorder takes what
has queued every ``take_period`` (20 ms; 0: each message as it arrives), so the bag's receive
time of a message is this node's clock when it was taken: within ``take_period`` of its
arrival.  Latencies are judged from the hardware's own receipts, not from these times.

Shutdown: SIGINT or SIGTERM closes the bag cleanly (MCAP summary + metadata.yaml).  Against
SIGKILL or a crash the pending chunk is written and flushed every ``flush_period`` seconds;
``cdsm recover PATH`` (cdsm_core.io.bag_recovery.recover_bag) rebuilds a complete bag from the
chunks on disk, so at most ``flush_period`` of the run is lost.  A topic of the run's contract
(cdsm_core/io/topics.py) advertised with another type is recorded with a warning.

As rosbag2 Jazzy does, each MCAP channel carries ``topic_type_hash`` (the hash rclpy reports
for the topic's publishers) and ``/rosout`` is recorded.  ``custom_data``: ``cdsm.source`` =
graph, ``cdsm.commit``; once the high level and the hardware node are up, their parameters
give ``cdsm.law`` and the config files (robot, experiment, controllers, plant; '' resolved as
the nodes resolve it, cdsm_ros.parameters.config_path) for ``cdsm.config_sha256``
(cdsm_core/io/provenance.py, the same keys as a headless bag).

Frames for a 3D viewer with no graph running: when no node publishes ``/tf`` (tf2_msgs has no
wheel, so the robot-state node publishes none here), the recorder writes it itself once the
high level's ``robot_config`` is known: one TFMessage per recorded ``/joint_states`` sample
(its stamp, its receive time; base -> link_1 .. link_n -> plug, cdsm_core/model/urdf.py),
serialized with rosbags' definition of the type.  At close it adds ``/robot_description``
and ``/tf_static`` (the attachment frames) if no publisher's were recorded.
"""
from __future__ import annotations

import importlib
import sys
import time
from datetime import datetime
from functools import partial
from pathlib import Path

import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

from cdsm_core.io import topics as T
from cdsm_core.io.bag_format import typestore
from cdsm_core.config import ConfigError
from cdsm_core.io.bag_writer import LATCHED_QOS, TF_QOS, flush_writer, write_type_hashes
from cdsm_core.io.cdr import tf_template
from cdsm_core.io.cdr_read import JointStateReader
from cdsm_core.runtime.input_checks import Rejected
from cdsm_core.model import urdf as U
from cdsm_core.model.robot_file import load_robot
from cdsm_core.io.provenance import commit, run_custom_data
from cdsm_ros.parameters import ParameterError, config_path, declare
from cdsm_ros.realtime import prepare_loop
from cdsm_ros.spin import run_with_stop_flag, take_queued, wait_and_take

DEFAULT_EXCLUDE = ['/parameter_events']     # /rosout is recorded, as rosbag2 does


def message_class(msgtype: str):
    """'sensor_msgs/msg/JointState' -> the rclpy message class (ImportError if not installed)."""
    package, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


def _qos_time(duration) -> QosTime:
    sec, nsec = divmod(int(duration.nanoseconds), 1_000_000_000)
    return QosTime(sec, nsec)


def offered_qos(profile: QoSProfile) -> Qos:
    """An rclpy QoSProfile (a publisher's offer) as the rosbags Qos stored with a connection."""
    return Qos(QosHistory(int(profile.history)), int(profile.depth), QosReliability(int(profile.reliability)),
               QosDurability(int(profile.durability)), _qos_time(profile.deadline), _qos_time(profile.lifespan),
               QosLiveliness(int(profile.liveliness)), _qos_time(profile.liveliness_lease_duration),
               bool(profile.avoid_ros_namespace_conventions))


def subscription_qos(offers: list[QoSProfile], depth: int) -> QoSProfile:
    """Compatible with every offer: best effort if any publisher is, transient-local only if all are."""
    reliable = all(o.reliability == ReliabilityPolicy.RELIABLE for o in offers)
    latched = bool(offers) and all(o.durability == DurabilityPolicy.TRANSIENT_LOCAL for o in offers)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


class Recorder(Node):
    """Raw subscriptions to the run's topics, written into one rosbag2/MCAP bag."""

    def __init__(self):
        super().__init__('recorder')
        default_out = f'bags/run_{datetime.now().strftime("%Y%m%d_%H%M%S")}'
        self.output = Path(declare(self, 'output', default_out,
                                   'bag directory to create (must not exist); default bags/run_<date_time>'))
        topics = declare(self, 'topics', [''], 'topics to record (absolute names); empty: every topic '
                         'discovered on the graph except `exclude`')
        self.topics = {t if t.startswith('/') else '/' + t for t in topics if t}
        self.exclude = set(declare(self, 'exclude', DEFAULT_EXCLUDE,
                                   'topics never recorded when discovering all topics'))
        period = declare(self, 'discovery_period', 0.5, 'seconds between looks at the graph for new topics',
                         0.05, 60.0)
        flush = declare(self, 'flush_period', 1.0, 'seconds between chunk flushes: the most a SIGKILL can '
                        'lose (recover with cdsm recover)', 0.05, 600.0)
        # On these 2-core VMs code that runs right after a wake-up is several times slower
        # than the same code run warm (docs/ARCHITECTURE.md, "Wake-ups"): one wake-up per
        # message, 14 topics at 250 Hz, made the recorder one of the largest loads of the
        # graph.  It takes what has queued every take_period instead.
        self.take_period = declare(self, 'take_period', 0.02, 'seconds between takes of the messages queued '
                                   'meanwhile (0: wake for each message); the bag\'s receive times are the '
                                   'takes\' (within this)', 0.0, 0.5, read_only=True)
        self.depth = declare(self, 'queue_depth', 1000, 'keep-last depth of each subscription '
                             '(rides out machine stalls)', 1, 100000)
        compress = declare(self, 'compress', False, 'zstd-compress the MCAP chunks (~3x smaller; '
                           'every MCAP reader handles it)', read_only=True)
        if self.output.exists():
            raise ParameterError(f'{self.get_fully_qualified_name()}: parameter \'output\': {self.output} '
                                 'exists already; a bag is never overwritten')
        self.output.parent.mkdir(parents=True, exist_ok=True)
        self.writer = Writer(self.output, version=9, storage_plugin=StoragePlugin.MCAP)
        if compress:
            self.writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self.writer.open()
        write_type_hashes(self.writer)     # topic_type_hash per MCAP channel, as rosbag2 Jazzy
        self.writer.set_custom_data('cdsm.source', 'graph')
        self.writer.set_custom_data('cdsm.commit', commit())
        self._run_params: dict[str, object] = {}    # node -> future of its parameters
        self._param_clients: dict[str, tuple] = {}  # node -> (client, when its request went out)
        self.robot = None           # the nominal robot, once the high level names it: /tf from /joint_states
        self._tf_conn = None
        self._first_log = None
        self.clock = self.get_clock()
        # the receive time: the system clock unless the node runs on a replayed /clock
        self.now_ns = ((lambda: self.clock.now().nanoseconds) if self.get_parameter('use_sim_time').value
                       else time.time_ns)
        self.handled = 0            # callbacks run (a take ends when one handles nothing)
        self.read_joint_states = JointStateReader()
        self.counts: dict[str, int] = {}
        self._subs: dict[str, object] = {}
        self._skipped: set[str] = set()
        self._warned: set[str] = set()      # contract topics of another type (warned once)
        self.discover()
        self.create_timer(period, self.discover)
        self.create_timer(flush, self.flush)
        self.get_logger().info(f'recording into {self.output} '
                               f'({"topics " + ", ".join(sorted(self.topics)) if self.topics else "all topics"})')

    def _skip(self, topic: str, why: str) -> None:
        if topic not in self._skipped:
            self._skipped.add(topic)
            self.get_logger().warning(f'not recording {topic}: {why}')

    # the nodes' parameters that name the run: node -> ((parameter, config file name or ''), ...)
    RUN_PARAMETERS = {'high_level_controller': (('law', ''), ('robot_config', 'robot.yaml'),
                                                ('controller_config', 'controllers.yaml')),
                      'hardware_node': (('experiment_config', 'experiment.yaml'), ('plant_config', 'plant.yaml'))}

    #: a request unanswered this long is sent again (a request sent before the service's
    #: reader matched this client is lost, and the run was never named: seen on a loaded machine)
    ASK_AGAIN_NS = 2_000_000_000

    def ask_run_parameters(self) -> None:
        """Ask the high level and the hardware node, once their parameter services are
        discovered, for the parameters that name the run (again if unanswered after
        ``ASK_AGAIN_NS``); :meth:`name_run` writes them as custom data."""
        from rclpy.parameter_client import AsyncParameterClient

        now = time.monotonic_ns()
        for name, namespace in self.get_node_names_and_namespaces():
            if name not in self.RUN_PARAMETERS:
                continue
            future = self._run_params.get(name)
            if future is not None and future.done() and future.result() is not None:
                continue
            if name not in self._param_clients:
                self._param_clients[name] = (AsyncParameterClient(self, namespace.rstrip('/') + '/' + name), None)
            client, sent = self._param_clients[name]
            if not client.services_are_ready() or (sent is not None and now - sent < self.ASK_AGAIN_NS):
                continue
            self._param_clients[name] = (client, now)
            self._run_params[name] = client.get_parameters(
                [p for p, _ in self.RUN_PARAMETERS[name]], callback=lambda _future: self.name_run())

    def name_run(self) -> None:
        futures = self._run_params
        if getattr(self, '_named', False):
            return
        if set(futures) != set(self.RUN_PARAMETERS) or not all(f.done() for f in futures.values()):
            return
        values = {}
        for name, future in futures.items():
            result = future.result()
            if result is None:
                return
            for (param, filename), value in zip(self.RUN_PARAMETERS[name], result.values):
                values[param] = value.string_value or (config_path(filename) if filename else '')
        files = [values['robot_config'], values['experiment_config'], values['controller_config'],
                 values['plant_config']]
        try:
            data = run_custom_data(values['law'], files)
        except OSError as err:
            self.get_logger().warning(f'run not named in the bag: {err}')
            return
        for key, value in data.items():
            self.writer.set_custom_data(key, value)
        self._named = True
        try:
            self.frames_from(load_robot(values['robot_config']))
        except ConfigError as err:
            self.get_logger().warning(f'no /tf in the bag: {err}')
        self.get_logger().info(f'custom data: law {values["law"]}, configs {data.get("cdsm.config_sha256", "")[:12]}')

    def frames_from(self, robot) -> None:
        """Write /tf from /joint_states from now on (unless a node publishes /tf)."""
        self.robot = robot
        self.chain = U.FrameChain(robot)
        self.tf_template = tf_template(self.chain.pairs)
        self.joint_names = list(robot.joint_names)

    def write_tf(self, data: bytes, log_ns: int) -> None:
        """One /tf message from a raw /joint_states sample (skipped if its names are not the robot's)."""
        if T.TF in self._subs:
            return
        try:
            stamp, names, fields = self.read_joint_states(data)
        except Rejected:
            return
        q = fields['position'].tolist()
        if len(q) != len(self.joint_names):
            return
        if names and names != self.joint_names:
            if sorted(names) != sorted(self.joint_names):
                return
            q = [q[names.index(j)] for j in self.joint_names]
        if self._tf_conn is None:
            self._tf_conn = self.writer.add_connection(T.TF, T.TF_MESSAGE, typestore=typestore(),
                                                       offered_qos_profiles=[TF_QOS])
            self.counts[T.TF] = 0
        self.writer.write(self._tf_conn, log_ns, self.tf_template.one(stamp, self.chain.one(q)))
        self.counts[T.TF] += 1
        if self._first_log is None:
            self._first_log = log_ns

    def write_description(self) -> None:
        """/robot_description and /tf_static at close, if no publisher's were recorded."""
        if self.robot is None:
            return
        ts = typestore()
        log = self._first_log if self._first_log is not None else self.clock.now().nanoseconds
        if T.ROBOT_DESCRIPTION not in self._subs:
            conn = self.writer.add_connection(T.ROBOT_DESCRIPTION, T.STRING, typestore=ts,
                                              offered_qos_profiles=[LATCHED_QOS])
            self.writer.write(conn, log, ts.serialize_cdr(ts.types[T.STRING](data=U.urdf(self.robot)), T.STRING))
        static = U.static_transforms(self.robot)
        if T.TF_STATIC not in self._subs and static:
            conn = self.writer.add_connection(T.TF_STATIC, T.TF_MESSAGE, typestore=ts,
                                              offered_qos_profiles=[LATCHED_QOS])
            tpl = tf_template([(p, c) for p, c, _ in static])
            self.writer.write(conn, log, tpl.one(log, [row.tolist() for _, _, row in static]))

    def discover(self) -> None:
        """Subscribe to every wanted topic that has a publisher and is not recorded yet."""
        self.handled += 1
        if not getattr(self, '_named', False):
            self.ask_run_parameters()
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subs or topic in self._skipped:
                continue
            if self.topics and topic not in self.topics:
                continue
            if not self.topics and topic in self.exclude:
                continue
            if len(types) != 1:
                self._skip(topic, f'several types {types}')
                continue
            msgtype = types[0]
            contract = T.TOPICS.get(topic)
            if contract is not None and contract.msgtype != msgtype and topic not in self._warned:
                self._warned.add(topic)
                self.get_logger().warning(f'{topic} is {msgtype}, the topic contract (cdsm_core/io/topics.py) '
                                          f'says {contract.msgtype}: recorded, but not analysed as such')
            infos = self.get_publishers_info_by_topic(topic)
            offers = [info.qos_profile for info in infos]
            if not offers:
                continue                      # only subscribers so far: wait for a publisher
            if msgtype not in typestore().fielddefs:
                self._skip(topic, f'type {msgtype} is not in the rosbags Jazzy typestore')
                continue
            try:
                cls = message_class(msgtype)
            except (ImportError, AttributeError, ValueError) as err:
                self._skip(topic, f'cannot import {msgtype}: {err}')
                continue
            # the type hash rclpy reports for the publisher (what rosbag2 stores); rosbags'
            # own (the same for the Jazzy types, test/ros/test_type_hashes.py) if none
            hashes = {str(info.topic_type_hash) for info in infos
                      if str(getattr(info, 'topic_type_hash', '')).startswith('RIHS01_')}
            rihs01 = hashes.pop() if len(hashes) == 1 else typestore().hash_rihs01(msgtype)
            msgdef = typestore().generate_msgdef(msgtype, ros_version=2)[0]
            conn = self.writer.add_connection(topic, msgtype, msgdef=msgdef, rihs01=rihs01,
                                              offered_qos_profiles=[offered_qos(o) for o in offers])
            self.counts[topic] = 0
            self._subs[topic] = self.create_subscription(
                cls, topic, partial(self._on_message, conn, topic), subscription_qos(offers, self.depth), raw=True)
            self.get_logger().info(f'recording {topic} [{msgtype}]')

    def _on_message(self, conn, topic: str, data: bytes) -> None:
        self.handled += 1
        now = self.now_ns()
        self.writer.write(conn, now, data)
        self.counts[topic] += 1
        if topic == T.JOINT_STATES and self.robot is not None:
            self.write_tf(data, now)

    def flush(self) -> None:
        """Write the pending chunk to disk (what survives a SIGKILL)."""
        self.handled += 1
        flush_writer(self.writer)

    def close(self) -> None:
        """Close the bag: MCAP summary and metadata.yaml."""
        if self.writer.storage is not None:
            self.write_description()
            self.writer.close()
            total = sum(self.counts.values())
            self.get_logger().info(f'closed {self.output}: {total} messages on {len(self.counts)} topics')


def record(node: Recorder, stop: list) -> None:
    """Take what arrives until SIGINT or SIGTERM (``stop``)."""
    from rclpy.experimental import EventsExecutor   # 3-4x less CPU than SingleThreadedExecutor
    executor = EventsExecutor()
    executor.add_node(node)
    prepare_loop(node)
    while not stop and rclpy.ok():
        wait_and_take(executor, node.take_period, lambda: node.handled, 0.1)
    if node.take_period and rclpy.ok():
        take_queued(executor, lambda: node.handled)          # what arrived since the last take goes in too


def main(args=None) -> int:
    """Run the recorder until SIGINT or SIGTERM, then close the bag (exit 0; 2 on a bad parameter)."""
    return run_with_stop_flag(Recorder, record, args)


if __name__ == '__main__':
    sys.exit(main())
