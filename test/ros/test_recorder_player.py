"""recorder and player nodes with real processes (each test its own ROS_DOMAIN_ID, the ros_domain fixture).

Every process a test starts is stopped by its PID in a finally block."""
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability, QosReliability

from cdsm_core.io.bag_format import BagError, qos_profile
from cdsm_core.io.bag_reader import read_bag
from cdsm_core.io.bag_recovery import recover_bag
from cdsm_core.io.bag_writer import BagWriter
from cdsm_ros.bringup_parameters import PRIORITIES
from bag_progress import flushed_messages

ROOT = Path(__file__).resolve().parents[2]
PY = sys.executable

PUBLISHER = r'''
import sys, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
count, period, wait_both = int(sys.argv[1]), float(sys.argv[2]), sys.argv[3] == 'both'
rclpy.init()
node = rclpy.create_node('test_publisher')
reliable = node.create_publisher(JointState, '/joint_states', QoSProfile(depth=10))
best_effort = node.create_publisher(JointState, '/cable_tensions',
                                    QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT))
deadline = time.monotonic() + 60
while reliable.get_subscription_count() == 0 or (wait_both and best_effort.get_subscription_count() == 0):
    if time.monotonic() > deadline:
        sys.exit(3)
    time.sleep(0.02)
time.sleep(0.5)     # both sides of the reliable match settle
print('start', flush=True)
a, b = JointState(), JointState()
a.name, b.name = ['j1', 'j2'], ['c1']
t0 = time.monotonic()
for k in range(count):
    a.header.stamp.sec, a.header.stamp.nanosec = divmod(time.time_ns(), 10**9)
    b.header.stamp = a.header.stamp
    a.position = [float(k), -0.5 * k]
    b.effort = [100.0 + k]
    reliable.publish(a)
    best_effort.publish(b)
    if k % 20 == 19:
        print('sent', k + 1, flush=True)
    time.sleep(max(0.0, t0 + (k + 1) * period - time.monotonic()))
print('done', flush=True)
time.sleep(60)
'''

SUBSCRIBER = r'''
import sys, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from geometry_msgs.msg import PoseStamped
expected = int(sys.argv[1])
rclpy.init()
node = rclpy.create_node('test_subscriber')
got = []
def on_js(msg):
    got.append(1)
    print('js', time.monotonic(), msg.position[0], msg.header.stamp.sec, msg.header.stamp.nanosec, flush=True)
def on_pose(msg):
    got.append(1)
    print('pose', time.monotonic(), msg.pose.position.x, flush=True)
node.create_subscription(JointState, '/joint_states', on_js, QoSProfile(depth=100))
# the bag stores /end_effector as best effort: a reliable subscriber would not match the player
node.create_subscription(PoseStamped, '/end_effector', on_pose,
                         QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT))
print('ready', flush=True)
deadline = time.monotonic() + 120
while len(got) < expected and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.05)
print('end', len(got), flush=True)
'''


def ros_env(domain: int) -> dict:
    return {**os.environ, 'PYTHONPATH': str(ROOT), 'ROS_DOMAIN_ID': str(domain),
            'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'PYTHONUNBUFFERED': '1'}


class Procs:
    """Processes of one test; ``stop_all`` kills (by PID) whatever is still running."""

    def __init__(self, domain: int, tmp: Path):
        self.env, self.tmp, self.procs = ros_env(domain), tmp, []

    def start(self, name: str, argv: list[str], pipe: bool = False) -> subprocess.Popen:
        log = None if pipe else open(self.tmp / f'{name}.log', 'w')
        proc = subprocess.Popen([PY, *argv], env=self.env, cwd=self.tmp, text=True,
                                stdout=subprocess.PIPE if pipe else log, stderr=subprocess.STDOUT)
        proc.log_path = self.tmp / f'{name}.log'
        self.procs.append(proc)
        return proc

    def stop_all(self) -> None:
        for proc in self.procs:
            if proc.poll() is None:
                os.kill(proc.pid, signal.SIGKILL)
                proc.wait(timeout=10)


def wait_for_line(proc, prefix: str, timeout: float = 120.0) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            raise AssertionError(f'process exited (rc {proc.poll()}) before printing {prefix!r}')
        if line.startswith(prefix):
            return line
    raise AssertionError(f'no {prefix!r} within {timeout} s')


def wait_for_log(path: Path, text: str, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists() and text in path.read_text():
            return
        time.sleep(0.05)
    raise AssertionError(f'{text!r} not in {path}: {path.read_text() if path.exists() else ""}')


def recorder_argv(out: Path, *params: str) -> list[str]:
    args = ['-m', 'cdsm_ros.recorder', '--ros-args', '-p', f'output:={out}']
    for p in params:
        args += ['-p', p]
    return args


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM])
def test_recorder_round_trip(tmp_path, signum, ros_domain):
    procs = Procs(ros_domain, tmp_path)
    out = tmp_path / 'run'
    count = 150
    try:
        # scheduled as `cdsm run` schedules it: on the normal scheduler, on a machine loaded by
        # other work, it took these messages 3-6 s after they were sent
        rec = procs.start('recorder', recorder_argv(out, 'discovery_period:=0.1', 'flush_period:=0.2',
                                                    f"realtime_priority:={PRIORITIES['recorder']}"))
        wall_before = time.time_ns()
        pub = procs.start('publisher', ['-c', PUBLISHER, str(count), '0.005', 'both'], pipe=True)
        wait_for_line(pub, 'done')
        # until the bag holds every reliable message (its flushed chunks), however late the
        # recorder, on the normal scheduler, takes them
        deadline = time.monotonic() + 60
        while len(flushed_messages(out, {'/joint_states'}).get('/joint_states', [])) < count:
            assert time.monotonic() < deadline, rec.log_path.read_text()
            time.sleep(0.1)
        rec.send_signal(signum)
        assert rec.wait(timeout=60) == 0, rec.log_path.read_text()
        wall_after = time.time_ns()
    finally:
        procs.stop_all()
    log = rec.log_path.read_text()
    assert 'closed' in log
    with AnyReader([out]) as reader:             # an independent reader of the bag
        conns = {c.topic: c for c in reader.connections}
        assert {'/joint_states', '/cable_tensions'} <= set(conns)
        js = [(t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages([conns['/joint_states']])]
        ct = [(t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages([conns['/cable_tensions']])]
        qos_js = conns['/joint_states'].ext.offered_qos_profiles[0]
        qos_ct = conns['/cable_tensions'].ext.offered_qos_profiles[0]
    # reliable: every message, in order, values exact
    assert [m.position.tolist() for _, m in js] == [[float(k), -0.5 * k] for k in range(count)]
    assert all(list(m.name) == ['j1', 'j2'] for _, m in js)
    # best effort over localhost: nearly all, each value exact
    values = [m.effort[0] for _, m in ct]
    assert len(values) >= 0.9 * count and set(values) <= {100.0 + k for k in range(count)}
    # the publishers' offered QoS is in the bag (discovery carries no history/depth, as for rosbag2)
    assert qos_js.reliability == QosReliability.RELIABLE and qos_ct.reliability == QosReliability.BEST_EFFORT
    assert qos_js.durability == qos_ct.durability == QosDurability.VOLATILE
    # receive time = recorder clock at reception: after the header stamp, within the test window
    log_times = np.array([t for t, _ in js])
    stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, m in js])
    assert wall_before < log_times.min() and log_times.max() < wall_after
    assert np.all(np.diff(log_times) >= 0)
    delay = (log_times - stamps) * 1e-9
    assert delay.min() >= 0 and np.median(delay) < 0.02
    # and our reader agrees
    data = read_bag(out)
    assert np.array_equal(data['/joint_states'].position[:, 0], np.arange(count))


def test_recorder_sigkill_leaves_a_recoverable_bag(tmp_path, ros_domain):
    procs = Procs(ros_domain, tmp_path)
    out = tmp_path / 'killed'
    try:
        rec = procs.start('recorder', recorder_argv(out, 'discovery_period:=0.1', 'flush_period:=0.25',
                                                    'topics:=[/joint_states]'))
        pub = procs.start('publisher', ['-c', PUBLISHER, '100000', '0.005', 'js'], pipe=True)
        wait_for_line(pub, 'start')
        # until the chunks on disk hold 400 messages (2 s at 200 Hz), read as the recorder writes
        deadline = time.monotonic() + 60
        while (on_disk := len(flushed_messages(out, {'/joint_states'}).get('/joint_states', []))) < 400:
            assert time.monotonic() < deadline, (on_disk, rec.log_path.read_text())
            time.sleep(0.1)
        os.kill(rec.pid, signal.SIGKILL)
        rec.wait(timeout=10)
    finally:
        procs.stop_all()
    assert rec.returncode == -signal.SIGKILL
    assert not (out / 'metadata.yaml').exists()
    with pytest.raises(BagError, match='was not closed'):
        read_bag(out)
    recovered = recover_bag(out)
    data = read_bag(out)
    assert set(data) == {'/joint_states'}        # the topics parameter filters
    values = data['/joint_states'].position[:, 0]
    # contiguous from the first message; every message on disk before the kill recovered (the
    # chunk being written when it died is what a SIGKILL loses: at most flush_period)
    assert np.array_equal(values, np.arange(len(values)))
    assert recovered == len(values)
    assert len(values) >= on_disk, (len(values), on_disk)
    assert data['/joint_states'].qos[0].reliability == QosReliability.RELIABLE


def _player_bag(path: Path) -> tuple[np.ndarray, int]:
    """30 joint states with irregular spacing (20 / 60 ms) and 10 poses in between."""
    gaps = np.where(np.arange(30) % 2 == 0, 0.02, 0.06)
    t = 50.0 + np.concatenate([[0.0], np.cumsum(gaps[:-1])])
    with BagWriter(path, qos={'/end_effector': qos_profile('best_effort', 1)}) as bag:
        bag.joint_states('/joint_states', t, ['j1'], position=np.arange(30.0)[:, None])
        bag.poses('/end_effector', t[::3] + 0.001, np.column_stack([np.arange(10.0), np.zeros(10), np.zeros(10)]))
    return t, 40


def test_player_republishes_with_original_spacing(tmp_path, ros_domain):
    bag = tmp_path / 'replay'
    t, expected = _player_bag(bag)
    rate = 2.0
    procs = Procs(ros_domain, tmp_path)
    try:
        sub = procs.start('subscriber', ['-c', SUBSCRIBER, str(expected)], pipe=True)
        wait_for_line(sub, 'ready')
        player = procs.start('player', ['-m', 'cdsm_ros.player', '--ros-args', '-p', f'bag:={bag}',
                                        '-p', f'rate:={rate}', '-p', 'wait_for_subscribers:=20.0',
                                        '-p', 'start_delay:=0.5'])
        lines = []
        while True:
            line = sub.stdout.readline()
            if not line or line.startswith('end'):
                break
            lines.append(line.split())
        assert player.wait(timeout=120) == 0, player.log_path.read_text()
    finally:
        procs.stop_all()
    js = [(float(w[1]), float(w[2]), int(w[3]) * 10**9 + int(w[4])) for w in lines if w[0] == 'js']
    poses = [float(w[2]) for w in lines if w[0] == 'pose']
    assert [v for _, v, _ in js] == list(np.arange(30.0))            # every message, in order
    assert [s for _, _, s in js] == list(np.rint(t * 1e9).astype(np.int64))   # original stamps
    assert len(poses) >= 8 and poses == sorted(poses)
    recv = np.array([r for r, _, _ in js])
    spacing_error = np.diff(recv) - np.diff(t) / rate
    print(f'\nplayer spacing error: median {np.median(np.abs(spacing_error)) * 1e3:.2f} ms, '
          f'max {np.abs(spacing_error).max() * 1e3:.2f} ms over {spacing_error.size} gaps')
    assert np.median(np.abs(spacing_error)) < 0.003, spacing_error
    # measured at this test's subscriber, on the normal scheduler: under load its own wake-ups
    # spread the gaps, so the bar is on the median above, the bulk here and the total below
    assert np.mean(np.abs(spacing_error) < 0.010) >= 0.75, spacing_error
    total = recv[-1] - recv[0]
    assert total == pytest.approx((t[-1] - t[0]) / rate, abs=0.03)


LISTENER = r"""
import json, signal, struct, sys, time
from functools import partial
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions
from cdsm_core.io.bag_reader import open_reader
from cdsm_ros.realtime import apply_realtime
from cdsm_ros.player import publisher_qos
from cdsm_ros.recorder import message_class
bag, samples, out, priority = sys.argv[1], sys.argv[2].split(','), sys.argv[3], int(sys.argv[4])
reader = open_reader(bag)
conns = list(reader.connections)
reader.close()
stop = []
signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
node = rclpy.create_node('replay_listener')
executor = SingleThreadedExecutor()     # (the EventsExecutor passes no message info)
executor.add_node(node)
heard = {}
times = {t: [] for t in samples}      # topic -> [(sent ns, received ns, header stamp ns)]
def on(topic, data, info):
    # sent: the player's publish time (the writer's source timestamp); received: this
    # process's middleware at reception -- neither waits for this callback to be scheduled
    heard[topic] = heard.get(topic, 0) + 1
    if topic in times:
        assert data[1] == 1, 'not little-endian CDR'      # the header stamp follows the encapsulation
        sec, nsec = struct.unpack_from('<iI', data, 4)
        times[topic].append((info['source_timestamp'], info['received_timestamp'], sec * 10**9 + nsec))
for c in conns:
    try:
        cls = message_class(c.msgtype)
    except ImportError:
        continue                              # the player cannot publish it either
    offered = list(c.ext.offered_qos_profiles)
    qos = publisher_qos(offered[0]) if offered else QoSProfile(depth=10)   # the player's offer matches
    if c.topic in times:
        qos.depth = 5000                      # rides out a stall of this process
    node.create_subscription(cls, c.topic, partial(on, c.topic), qos, raw=True)
print('scheduling:', apply_realtime(priority, set(), node.get_logger()), flush=True)   # every thread, DDS's too
print('ready', flush=True)
advertised, looked = set(), 0.0
while not stop:
    executor.spin_once(timeout_sec=0.05)
    if heard and time.monotonic() - looked > 0.5:        # what the player advertises while it plays
        looked = time.monotonic()
        try:
            advertised |= {name for name, _ in node.get_publisher_names_and_types_by_node('player', '/')}
        except Exception:                     # the player's node not discovered yet
            pass
while True:                                   # drain what arrived before the stop
    before = sum(heard.values())
    executor.spin_once(timeout_sec=0.2)
    if sum(heard.values()) == before:
        break
with open(out, 'w') as f:
    json.dump({'heard': heard, 'times': times, 'advertised': sorted(advertised)}, f)
print('done', flush=True)
"""

SAMPLE_TOPICS = ('/joint_states', '/cable_tensions')
REFERENCE_BAGS = sorted(p for p in (ROOT / 'bags' / 'reference').iterdir() if (p / 'metadata.yaml').is_file())


PLAYER_PRIORITY = 50      # SCHED_FIFO, below the graph's nodes (cdsm_ros.bringup_parameters.PRIORITIES)
LISTENER_PRIORITY = 45


def replay_and_listen(bag: Path, procs: Procs, tmp: Path) -> tuple[dict, str]:
    """The player on ``bag`` with its defaults (rate 1, every topic it can publish), heard by
    a listener process subscribed to every topic of the bag whose type imports here (so the
    player's wait_for_subscribers waits for all of them); returns what the listener heard
    and the player's log.  Both are scheduled as `cdsm run` schedules the graph's nodes
    (SCHED_FIFO where allowed): on the normal scheduler, on a machine loaded by other work,
    the player fell 22 s behind a 13 s bag (its own count) and the listener's middleware
    dropped 89 % of a sample topic -- the machine, not the replay."""
    out = tmp / f'heard_{bag.name}.json'
    listener = procs.start(f'listener_{bag.name}', ['-c', LISTENER, str(bag), ','.join(SAMPLE_TOPICS), str(out),
                                                    str(LISTENER_PRIORITY)], pipe=True)
    wait_for_line(listener, 'ready', timeout=60)
    player = procs.start(f'player_{bag.name}', ['-m', 'cdsm_ros.player', '--ros-args', '-p', f'bag:={bag}',
                                                '-p', 'wait_for_subscribers:=60.0',
                                                '-p', f'realtime_priority:={PLAYER_PRIORITY}'])
    with AnyReader([bag]) as reader:
        span = (reader.end_time - reader.start_time) * 1e-9
    assert player.wait(timeout=span + 120) == 0, player.log_path.read_text()
    listener.send_signal(signal.SIGTERM)
    wait_for_line(listener, 'done', timeout=120)
    return json.loads(out.read_text()), player.log_path.read_text()


def check_replay(bag: Path, heard: dict, log: str) -> None:
    """Against the bag read independently (rosbags' AnyReader): every topic whose type imports
    here replayed and advertised, the others (tf2_msgs: no wheel) skipped and named in one log
    line; the player's own count of messages published is the bag's; the sample topics arrive
    with their recorded stamps, in order, sent at the recorded 250 Hz (by the writer's source
    timestamps: when the player sent each, whenever the listener's callback got to it) and
    received at that pace."""
    from cdsm_ros.recorder import message_class
    recorded = {}
    skipped, publishable = set(), set()
    with AnyReader([bag]) as reader:
        for conn in reader.connections:
            try:
                message_class(conn.msgtype)
                publishable.add(conn.topic)
            except ImportError:
                skipped.add(conn.topic)
        count = sum(c.msgcount for c in reader.connections if c.topic in publishable)
        for conn, log_time, raw in reader.messages([c for c in reader.connections if c.topic in SAMPLE_TOPICS]):
            stamp = reader.deserialize(raw, conn.msgtype).header.stamp
            recorded.setdefault(conn.topic, []).append((log_time, stamp.sec * 10**9 + stamp.nanosec))
    assert skipped == {'/tf', '/tf_static'}, skipped          # what every bag here holds that cannot import
    lines = [line for line in log.splitlines() if 'not replaying' in line]
    assert len(lines) == 1, log
    assert all(t in lines[0] for t in skipped) and 'tf2_msgs/msg/TFMessage' in lines[0], lines[0]
    assert not any(re.search(re.escape(t) + r'\b', lines[0]) for t in publishable), lines[0]
    assert 'starting without subscribers' not in log, log
    assert f'published {count} messages' in log, (count, log)           # the player's own count
    assert publishable <= set(heard['advertised']) and not skipped & set(heard['advertised']), heard['advertised']
    assert all(heard['heard'].get(t, 0) > 0 for t in publishable), (publishable, heard['heard'])
    for topic in SAMPLE_TOPICS:
        log_ns = np.array([t for t, _ in recorded[topic]])
        stamps = np.array([s for _, s in recorded[topic]])
        got = np.array(heard['times'][topic], dtype=np.int64).reshape(-1, 3)
        sent, received = got[:, 0], got[:, 1]
        index = {s: i for i, s in enumerate(stamps.tolist())}
        # every stamp heard is a recorded one, in the recorded order; the player sent them all
        # (its count above), best effort: most arrive (81 % when other work's real-time
        # threads took the machine, nearly all otherwise)
        assert all(s in index for s in got[:, 2].tolist()), topic
        at = np.array([index[s] for s in got[:, 2].tolist()])
        assert np.all(np.diff(at) > 0), topic
        assert len(at) >= 0.5 * len(stamps), (topic, len(at), len(stamps))
        # the recorded samples are 4 ms apart by their stamps, and sent ~4 ms apart
        assert np.median(np.diff(stamps)) == 4_000_000, topic
        spacing = np.median(np.diff(sent)) * 1e-9
        # the replay's pace over 1 s spans (medians: robust to a late stretch): the send
        # times against the recorded receive times and against the stamps
        k = int(round(1.0 / 0.004))
        pace_log = np.median((sent[k:] - sent[:-k]) / (log_ns[at[k:]] - log_ns[at[:-k]]))
        pace_stamp = np.median((sent[k:] - sent[:-k]) / (stamps[at[k:]] - stamps[at[:-k]]))
        # and received at that pace (the listener's middleware clock; medians over 1 s spans)
        pace_received = np.median((received[k:] - received[:-k]) / (stamps[at[k:]] - stamps[at[:-k]]))
        summary = (f'{bag.name} {topic}: heard {len(at)} of {len(stamps)}, sent {spacing * 1e3:.2f} ms apart '
                   f'(median), pace {pace_log:.4f} of the recorded receive times, {pace_stamp:.4f} of the '
                   f'stamps, received {pace_received:.4f}; player: {log.splitlines()[-1]}')
        print('\n' + summary)
        assert 0.003 < spacing < 0.005, summary
        assert pace_log == pytest.approx(1.0, abs=0.03) and pace_stamp == pytest.approx(1.0, abs=0.03), summary
        assert pace_received == pytest.approx(1.0, abs=0.05), summary


@pytest.mark.parametrize('bag', REFERENCE_BAGS, ids=[p.name for p in REFERENCE_BAGS])
def test_player_replays_a_reference_bag_skipping_what_cannot_be_published(bag, tmp_path, ros_domain):
    """bags/reference/<law> (recorded through the graph) with the player's defaults: /tf and
    /tf_static (tf2_msgs, no wheel) skipped and said so; everything else at the recorded pace."""
    procs = Procs(ros_domain, tmp_path)
    try:
        heard, log = replay_and_listen(bag, procs, tmp_path)
    finally:
        procs.stop_all()
    check_replay(bag, heard, log)


def test_player_replays_a_fresh_headless_bag(tmp_path, ros_domain):
    """A bag cdsm sim's writer has just written (cdsm_core/io/bag_writer.py, with /tf and
    /tf_static as every run has them), replayed with the player's defaults."""
    from cdsm_core.sim import experiment, recording
    config = ROOT / 'config'
    files = experiment.ExperimentFiles(config / 'robot.yaml', config / 'experiment.yaml',
                                       config / 'controllers.yaml', config / 'plant.yaml')
    bag = recording.write_bag(experiment.run_law('theorem1', files, duration=2.0), tmp_path / 'headless')
    procs = Procs(ros_domain, tmp_path)
    try:
        heard, log = replay_and_listen(bag, procs, tmp_path)
    finally:
        procs.stop_all()
    check_replay(bag, heard, log)


def test_player_refuses_a_named_topic_it_cannot_publish(tmp_path, ros_domain):
    """Named in topics: /tf (tf2_msgs has no wheel) is an error, not a silent skip; so is a
    topic the bag does not have."""
    bag = REFERENCE_BAGS[0]
    procs = Procs(ros_domain, tmp_path)
    try:
        tf = procs.start('player_tf', ['-m', 'cdsm_ros.player', '--ros-args', '-p', f'bag:={bag}',
                                       '-p', 'topics:=[/joint_states, /tf]'])
        absent = procs.start('player_absent', ['-m', 'cdsm_ros.player', '--ros-args', '-p', f'bag:={bag}',
                                               '-p', 'topics:=[/joint_states, /no_such_topic]'])
        assert tf.wait(timeout=120) == 2 and absent.wait(timeout=120) == 2
    finally:
        procs.stop_all()
    log = tf.log_path.read_text()
    assert "parameter 'topics'" in log and 'cannot publish /tf' in log and 'tf2_msgs/msg/TFMessage' in log, log
    log = absent.log_path.read_text()
    assert "parameter 'topics'" in log and 'no topic /no_such_topic' in log and '/joint_states' in log, log


def test_player_with_nothing_it_can_publish_says_so(tmp_path, ros_domain):
    bag = tmp_path / 'only_tf'
    with BagWriter(bag) as writer:
        writer.static_transforms(0.0, [('base', 'anchor', [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])])
    procs = Procs(ros_domain, tmp_path)
    try:
        player = procs.start('player', ['-m', 'cdsm_ros.player', '--ros-args', '-p', f'bag:={bag}'])
        assert player.wait(timeout=120) == 2
    finally:
        procs.stop_all()
    log = player.log_path.read_text()
    assert 'no topic of' in log and 'can be published here' in log and '/tf_static' in log, log


def test_player_rejects_a_path_that_is_not_a_bag(tmp_path, ros_domain):
    procs = Procs(ros_domain, tmp_path)
    (tmp_path / 'notabag').mkdir()
    try:
        player = procs.start('player', ['-m', 'cdsm_ros.player', '--ros-args', '-p',
                                        f'bag:={tmp_path / "notabag"}'])
        assert player.wait(timeout=120) == 2
    finally:
        procs.stop_all()
    log = player.log_path.read_text()
    assert "parameter 'bag'" in log and 'is not a rosbag2 bag' in log


def test_recorder_refuses_an_existing_output(tmp_path, ros_domain):
    procs = Procs(ros_domain, tmp_path)
    (tmp_path / 'exists').mkdir()
    try:
        rec = procs.start('recorder', recorder_argv(tmp_path / 'exists'))
        assert rec.wait(timeout=120) == 2
    finally:
        procs.stop_all()
    assert 'exists already' in rec.log_path.read_text()
