"""The ROS graph with real processes (each its own ROS_DOMAIN_ID, localhost discovery).

One graph (hardware, both controllers, trajectory publisher, robot-state node) is started for
the module; the tests run in file order against it: a short run (every sample answered with
its own stamp or counted lost, no trip, health reported; a whole trajectory taken mid-run;
end_effector from the robot-state node), a stall of the low level, a stall of the whole graph, the watchdog (the low level
killed), then the e-stop and its reset.  A
second, tiny graph (the hardware alone) takes bad motor commands.

Function, not timing: coverage and trip times come from the hardware's own counters and
reasons (hardware_node/state, /diagnostics), never from this test's probe, a
normal-priority process that SCHED_FIFO nodes may starve on 2 cores and that may miss
messages.  Timing figures belong to bench/soak.py."""
import os
import re
import signal
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
from capacity_gate import require_realtime_host

ROOT = Path(__file__).resolve().parents[2]
PERIOD = 0.004
NODES = ('hardware_node', 'low_level_controller', 'high_level_controller', 'trajectory_publisher',
         'robot_state_node')


def ros_env(domain: int) -> dict:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get('PYTHONPATH', ''))
    return env


def start(name: str, domain: int, *params: str, log: Path | None = None) -> subprocess.Popen:
    cmd = [sys.executable, '-m', f'cdsm_ros.{name}', '--ros-args', '--params-file',
           str(ROOT / 'config' / 'nodes.yaml'), *params]
    out = open(log, 'w') if log is not None else subprocess.PIPE
    return subprocess.Popen(cmd, env=ros_env(domain), stdout=out, stderr=subprocess.STDOUT,
                            cwd=ROOT, start_new_session=True)


def stop(procs) -> None:
    for proc in procs:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    for proc in procs:
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


class Probe:
    """A node in the test process, in its own rclpy Context on the test's domain."""

    def __init__(self, domain: int):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseStamped
        from rclpy.experimental import EventsExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from trajectory_msgs.msg import JointTrajectory
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        self.domain = domain
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node('test_probe', context=self.context)
        self.rx = defaultdict(list)     # topic -> [(stamp ns, receive ns, msg)]
        self.diagnostics = {}
        # best effort, as the streams are published: a reliable reader would not match
        qos = QoSProfile(depth=200, reliability=ReliabilityPolicy.BEST_EFFORT)
        topics = [('joint_states', JointState), ('cable_tensions', JointState), ('motor_states', JointState),
                  ('motor_command', JointState), ('tension_setpoint', JointTrajectory),
                  ('joint_reference', JointTrajectory), ('hardware_node/state', JointState),
                  ('hardware_node/command_receipts', JointState),
                  ('high_level_controller/state', JointState), ('low_level_controller/state', JointState),
                  ('end_effector', PoseStamped)]
        for topic, kind in topics:
            self.node.create_subscription(kind, topic, self._callback(topic), qos)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._diag, 50)
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _callback(self, topic):
        def callback(msg):
            stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            self.rx[topic].append((stamp, time.time_ns(), msg))
        return callback

    def _diag(self, msg):
        for status in msg.status:
            self.diagnostics[status.name] = {kv.key: kv.value for kv in status.values}

    def spin(self, seconds: float, until=None) -> bool:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)
            if until is not None and until():
                return True
        return until is None

    def wait(self, timeout: float, until, every: float = 0.1) -> bool:
        """Spin until ``until()`` holds, checked every ``every`` s (it may be costly: it runs in
        this starved process), or ``timeout`` s pass; whether it held."""
        end = time.monotonic() + timeout
        while not until():
            if time.monotonic() >= end:
                return False
            self.spin(min(every, max(end - time.monotonic(), 0.0)))
        return True

    def hardware_state(self):
        """[(stamp, state code)] from hardware_node/state."""
        out = []
        for stamp, _, msg in self.rx['hardware_node/state']:
            out.append((stamp, msg.position[list(msg.name).index('state')]))
        return out

    def call(self, service: str, timeout: float = 60.0):
        from std_srvs.srv import Trigger
        client = self.node.create_client(Trigger, service)
        assert client.wait_for_service(timeout_sec=timeout), service
        future = client.call_async(Trigger.Request())
        end = time.monotonic() + timeout
        while not future.done() and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)
        assert future.done(), f'{service}: no answer in {timeout} s'
        return future.result()

    def close(self):
        self.node.destroy_node()
        self.context.try_shutdown()


def log_tail(path: Path, chars: int = 2000) -> str:
    return path.read_text(errors='replace')[-chars:] if path.exists() else ''


@pytest.fixture(scope='module')
def graph(module_ros_domain, tmp_path_factory):
    require_realtime_host()
    domain = module_ros_domain
    # As `cdsm run` starts them: the control processes on SCHED_FIFO (a node that may not
    # falls back to the normal scheduler with a warning).  Each logs to a file: a pipe nobody
    # reads fills up (64 KiB of warnings on a loaded machine) and blocks the node mid-tick.
    from cdsm_ros.bringup_parameters import PRIORITIES
    logs = tmp_path_factory.mktemp('graph_logs')
    # the probe sends a trajectory too (the mid-run test): an accepted source of the high level's
    extra = {'high_level_controller': ('-p', 'trajectory_source:=[trajectory_publisher, test_probe]')}
    procs = {name: start(name, domain, '-p', f'realtime_priority:={PRIORITIES.get(name, 0)}', *extra.get(name, ()),
                         log=logs / f'{name}.log') for name in NODES}
    probe = Probe(domain)
    try:
        # generous: a node's first start after a code change compiles its kernels (minutes when loaded)
        started = probe.spin(300, until=lambda: len(probe.rx['motor_command']) > 10)
        if not started:
            stop(procs.values())
            pytest.fail(f'graph did not start: {({n: log_tail(logs / f"{n}.log") for n in procs})}')
        # Let the nodes finish warming up (first cycles load compiled kernels at real-time
        # priority and can starve this normal-priority probe) before anything is measured.
        probe.spin(2.0)
        yield probe, procs
    finally:
        stop(procs.values())
        probe.close()


def test_the_nodes_keep_shared_memory_out_of_the_loop(graph):
    """Fast DDS's shared-memory transport can block a publish for 333 ms when a new reader
    appears (cdsm_ros.spin.init_rclpy): no node maps a Fast DDS shared-memory segment,
    while this probe, on the middleware's defaults (shared memory and UDP), still hears them."""
    probe, procs = graph
    for name, proc in procs.items():
        maps = Path(f'/proc/{proc.pid}/maps').read_text()
        assert '/dev/shm/fastrtps' not in maps, f'{name} uses the shared-memory transport'
    probe.rx.clear()
    assert probe.spin(30.0, until=lambda: len(probe.rx['joint_states']) > 10)


def named(msg) -> dict:
    return dict(zip(msg.name, msg.position))


def stamp_span(rows) -> float:
    """Seconds between the first and the last stamp of [(stamp, ...)] rows as heard (0 for
    fewer than two): the hardware's own clock, not this probe's listening window."""
    return (rows[-1][0] - rows[0][0]) * 1e-9 if len(rows) > 1 else 0.0


def heard_after(probe, topic: str, stamp_ns: int) -> bool:
    """Whether the probe has heard a message on ``topic`` stamped after ``stamp_ns``."""
    rows = probe.rx[topic]
    return bool(rows) and rows[-1][0] > stamp_ns


def coverage(probe) -> dict:
    """The hardware's counters over what the probe heard of hardware_node/state, and the low
    level's account of the samples it never received or got no command for (cumulative in
    its ~/state; the probe may miss messages, not values)."""
    states = [(s, named(m)) for s, _, m in probe.rx['hardware_node/state']]
    low = [named(m) for _, _, m in probe.rx['low_level_controller/state']]
    assert len(states) >= 2 and len(low) >= 2, 'no hardware or low-level state reached the probe'
    first, last = states[0][1], states[-1][1]
    out = {key: last[key] - first[key] for key in ('samples', 'commanded', 'in_time')}
    out['unanswered'] = out['samples'] - out['commanded']
    out['lost_at_low_level'] = sum(low[-1][key] - low[0][key] for key in ('samples_missed', 'samples_dropped'))
    # the hardware's own clock, not this probe's window (the probe may be descheduled)
    out['span'] = (states[-1][0] - states[0][0]) * 1e-9
    out['states'] = states
    return out


def assert_every_received_sample_answered(cov: dict, probe) -> None:
    """Every sample got a command carrying its stamp, except the ones the low level counts as
    never received or left without one (a stall's burst, dropped best effort by design; see
    cdsm_ros/low_level_controller.py); 3 for the ends of the window and the one in flight."""
    assert cov['span'] > 1.0 and cov['samples'] >= 0.98 * cov['span'] / PERIOD, cov['samples']
    assert -1 <= cov['unanswered'] <= cov['lost_at_low_level'] + 3, (
        {k: v for k, v in cov.items() if k != 'states'}, probe.diagnostics.get('/low_level_controller: loop'))


def test_full_graph_answers_every_sample_with_its_own_stamp(graph):
    probe, procs = graph
    probe.rx.clear()

    def enough() -> bool:
        """3 s of the hardware's samples by their stamps, and enough of each stream heard to
        check its stamps (the probe, starved beside the SCHED_FIFO nodes, hears some late)."""
        rx = probe.rx
        return (stamp_span(rx['hardware_node/state']) >= 3.0 and len(rx['low_level_controller/state']) >= 2
                and len(rx['hardware_node/command_receipts']) > 100
                and all(len({s for s, _, _ in rx[t]}) > 100 for t in ('tension_setpoint', 'joint_reference',
                                                                    'motor_command')))
    assert probe.wait(90.0, enough), {t: len(v) for t, v in probe.rx.items()}
    # the hardware's own counters: every sample since the first command got a command
    # carrying its stamp (the newest one may still be in flight) or is counted lost
    cov = coverage(probe)
    states, samples, in_time = cov['states'], cov['samples'], cov['in_time']
    last = states[-1][1]
    assert_every_received_sample_answered(cov, probe)
    # losses come from stalls (a 60 ms one loses ~10 samples): few in 3 s, however loaded
    assert cov['lost_at_low_level'] <= 0.1 * samples, cov['lost_at_low_level']
    assert in_time >= 0.9 * samples, (in_time, samples)
    assert all(r['state'] == 1.0 for _, r in states), 'the drives left the running state'
    assert last['trips'] == 0
    # the hardware stamps on its 4 ms grid; every command it received carries the stamp
    # of one of its samples (receipt age a whole number of periods)
    stamps = np.array([s for s, _ in states])
    ticks = (stamps - stamps[0]) * 1e-9 / PERIOD
    assert np.allclose(ticks, np.round(ticks), atol=1e-3)
    ages = np.concatenate([np.array(m.velocity) for _, _, m in probe.rx['hardware_node/command_receipts']])
    assert len(ages) > 100
    assert np.allclose(ages / PERIOD, np.round(ages / PERIOD), atol=1e-3) and ages.min() >= PERIOD - 1e-9
    # set-points and references are stamped with the samples they are for: on the hardware's
    # 4 ms grid to the nanosecond, inside the window (a stamp of the node's own clock would
    # not be; the probe may miss samples, so membership in what it heard proves nothing)
    grid_ns, lo, hi = round(PERIOD * 1e9), int(stamps[0]), int(stamps[-1])
    for topic in ('tension_setpoint', 'joint_reference', 'motor_command'):
        got = sorted({s for s, _, _ in probe.rx[topic]})
        assert len(got) > 100, (topic, len(got))
        assert all((s - lo) % grid_ns == 0 for s in got), topic
        inside = [s for s in got if lo - 10 * grid_ns <= s <= hi + 10 * grid_ns]
        assert len(inside) >= len(got) - 3, (topic, len(got) - len(inside))
    for topic in ('tension_setpoint', 'joint_reference'):     # one point, for the header's time
        assert all(len(m.points) == 1 and m.points[0].time_from_start.sec == 0
                   and m.points[0].time_from_start.nanosec == 0 for _, _, m in probe.rx[topic])
    assert 'status' in probe.rx['high_level_controller/state'][-1][2].name
    hw = probe.diagnostics.get('/hardware_node: loop')
    assert hw is not None and hw['state'] == 'running' and int(hw['rejected_total']) == 0
    for node in ('/high_level_controller: loop', '/low_level_controller: loop', '/trajectory_publisher: loop'):
        assert node in probe.diagnostics, probe.diagnostics.keys()
    assert probe.diagnostics['/high_level_controller: loop']['trajectory_publisher'] == 'present'
    for name, values in probe.diagnostics.items():     # every numba kernel compiled before the loop
        assert 'compiled_in_loop' not in values, (name, values['compiled_in_loop'])


def test_a_whole_trajectory_taken_mid_run_loses_no_sample(graph):
    """The trajectory publisher's whole trajectory (2501 points) sent again while the arm runs,
    re-stamped to start 0.5 s later, as a user replacing the reference would: the high level
    parses it between two samples (in its bytes: cdsm_core.runtime.held_trajectory.
    parse_trajectory_cdr; through rclpy's message objects it took 38-82 ms: 5-16 samples
    missed), checks it in slices between samples (cdsm_core.control.trajectory_acceptance)
    and takes it, missing none for it; the arm joins it from where it is, no hold, no trip.
    (The same message again, its start long past, would be refused: it lies in the past.)"""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from trajectory_msgs.msg import JointTrajectory
    probe, procs = graph
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    held = []
    sub = probe.node.create_subscription(JointTrajectory, 'joint_trajectory', held.append, qos)
    pub = probe.node.create_publisher(JointTrajectory, 'joint_trajectory', qos)
    assert probe.spin(30.0, until=lambda: held and pub.get_subscription_count() >= 2), 'no trajectory held'
    assert len(held[0].points) > 1000
    loaded = lambda: int(probe.diagnostics.get('/high_level_controller: loop', {}).get('trajectories_loaded', -1))
    assert probe.spin(30.0, until=lambda: loaded() >= 1)
    before = loaded()
    probe.rx.clear()
    assert probe.spin(30.0, until=lambda: probe.rx['high_level_controller/state'] and probe.rx['hardware_node/state'])
    again = held[0]
    again.header.stamp.sec, again.header.stamp.nanosec = divmod(time.time_ns() + 500_000_000, 10**9)
    pub.publish(again)
    assert probe.spin(60.0, until=lambda: loaded() > before), 'the high level never took the trajectory'
    # until the high level's and the hardware's states stamped 0.3 s after it took it
    took_ns = time.time_ns()
    assert probe.spin(30.0, until=lambda: heard_after(probe, 'high_level_controller/state', took_ns + 300_000_000)
                      and heard_after(probe, 'hardware_node/state', took_ns + 300_000_000))
    high = [named(m) for _, _, m in probe.rx['high_level_controller/state']]
    states = [named(m) for _, _, m in probe.rx['hardware_node/state']]
    assert high[-1]['samples_missed'] - high[0]['samples_missed'] <= 2, (high[0]['samples_missed'],
                                                                       high[-1]['samples_missed'])
    assert all(r['state'] == 1.0 for r in states) and states[-1]['stale_events'] == states[0]['stale_events']
    probe.node.destroy_publisher(pub)
    probe.node.destroy_subscription(sub)


def test_end_effector_arrives_with_the_sample_stamp(graph):
    """The robot-state node turns every joint_states sample into end_effector: stamped with
    that sample's stamp and equal to the nominal kinematics of its joints (the pose the
    hardware used to publish); the hardware itself no longer publishes it."""
    from cdsm_core.model.robot_file import load_robot
    probe, procs = graph
    robot = load_robot(ROOT / 'config' / 'robot.yaml')
    probe.rx.clear()

    def pairs() -> int:
        """end_effector poses heard whose joint_states sample was heard too (the probe may miss either)."""
        joints = {s for s, _, _ in probe.rx['joint_states']}
        return sum(s in joints for s, _, _ in probe.rx['end_effector'])
    assert probe.wait(60.0, lambda: pairs() > 50), ('poses with their sample heard', pairs(),
                                                    len(probe.rx['end_effector']), len(probe.rx['joint_states']))
    joints = {s: np.array(m.position) for s, _, m in probe.rx['joint_states']}
    poses = [(s, m) for s, _, m in probe.rx['end_effector']]
    matched = [(s, m) for s, m in poses if s in joints]
    assert all(m.header.frame_id == 'base' for _, m in poses)
    grid = (np.array([s for s, _ in poses]) - next(iter(joints))) * 1e-9 / PERIOD   # on the hardware's ticks
    assert np.allclose(grid, np.round(grid), atol=1e-3)
    for stamp, msg in matched:
        tip = robot.end_effector_placement(joints[stamp]).translation
        assert (msg.pose.position.x, msg.pose.position.y, msg.pose.position.z) == pytest.approx(
            tuple(tip), abs=1e-12)
    publishers = {info.node_name for info in probe.node.get_publishers_info_by_topic('/end_effector')}
    assert publishers == {'robot_state_node'}, publishers


def test_a_60_ms_stall_of_the_low_level_holds_the_drives_and_resumes(graph):
    """SIGSTOP the low level for ~60 ms (a machine stall shorter than the watchdog): the
    drives hold (stale_timeout 10 ms) instead of applying the last torque open-loop, nothing
    trips, and commands carrying fresh stamps take over again right after SIGCONT.  The hold
    and the resumption are the hardware's own counts (stale_events, stale_ticks, samples,
    commanded), waited for: the probe may hear none of the ~15 held samples."""
    probe, procs = graph
    report = lambda: probe.diagnostics.get('/hardware_node: loop', {})
    probe.rx.clear()
    assert probe.spin(30.0, until=lambda: probe.rx['hardware_node/state'] and 'stale_ticks' in report())
    events_before = named(probe.rx['hardware_node/state'][-1][2])['stale_events']
    ticks_before = int(report()['stale_ticks'])
    low = procs['low_level_controller']
    low.send_signal(signal.SIGSTOP)
    time.sleep(0.06)
    low.send_signal(signal.SIGCONT)

    def resumed() -> bool:
        """The hold is over (the hardware's report on leaving it, sent at once) and 50 of the
        hardware's samples have passed since (its counter, in states heard after the hold)."""
        rows = [named(m) for _, _, m in probe.rx['hardware_node/state']]
        after = [r for r in rows if r['stale_events'] > events_before and r['stale'] == 0.0]
        return (int(report().get('stale_ticks', ticks_before)) > ticks_before and len(after) >= 2
                and after[-1]['samples'] - after[0]['samples'] >= 50 and bool(probe.rx['cable_tensions']))
    assert probe.wait(60.0, resumed), ('the drives never held, or did not resume', report())
    rows = [named(m) for _, _, m in probe.rx['hardware_node/state']]
    assert all(r['state'] == 1.0 for r in rows), 'a 60 ms stall must not trip the drives'
    assert rows[-1]['stale_events'] > events_before, 'the drives never held during the stall'
    held = int(report()['stale_ticks']) - ticks_before
    assert 0 < held * PERIOD < 0.3, held        # the stall and the catching up, not a long hold
    # running again at 250 Hz, by the hardware's own counters after the hold (the probe, on
    # the normal scheduler, may hear only part of motor_command)
    after = [r for r in rows if r['stale_events'] > events_before and r['stale'] == 0.0]
    samples = after[-1]['samples'] - after[0]['samples']
    commanded = after[-1]['commanded'] - after[0]['commanded']
    assert samples >= 50 and commanded >= 0.9 * samples, (commanded, samples)
    assert rows[-1]['stale'] == 0.0
    tension = np.array([m.effort for _, _, m in probe.rx['cable_tensions']])
    assert tension.min() > 0.0 and tension.max() < 1000.0


def test_a_60_ms_stall_of_the_whole_graph_is_bridged_and_its_losses_counted(graph):
    """SIGSTOP every node for ~60 ms (the VM itself stalls like this now and then): the
    hardware catches up with a burst of samples, the controllers take the newest of them
    (best effort, short queues), nothing trips, and every sample left without a command is
    one the low level counts as missed or dropped."""
    probe, procs = graph
    probe.rx.clear()
    # 1 s of the hardware's samples before the stall and 1.5 s after, by their stamps
    assert probe.wait(60.0, lambda: stamp_span(probe.rx['hardware_node/state']) >= 1.0)
    for proc in procs.values():
        proc.send_signal(signal.SIGSTOP)
    stalled_ns = time.time_ns()
    time.sleep(0.06)
    for proc in procs.values():
        proc.send_signal(signal.SIGCONT)
    assert probe.spin(60.0, until=lambda: heard_after(probe, 'hardware_node/state', stalled_ns + 1_500_000_000)
                      and heard_after(probe, 'low_level_controller/state', stalled_ns + 1_500_000_000))
    cov = coverage(probe)
    assert all(r['state'] == 1.0 for _, r in cov['states']), 'a 60 ms stall must not trip the drives'
    assert cov['states'][-1][1]['stale'] == 0.0
    assert_every_received_sample_answered(cov, probe)
    assert cov['unanswered'] < 30, cov['unanswered']       # one burst's worth, then answered again


def test_watchdog_trips_within_one_cycle_after_timeout(graph):
    probe, procs = graph
    probe.rx.clear()
    assert probe.spin(30.0, until=lambda: probe.rx['hardware_node/state'])
    procs['low_level_controller'].send_signal(signal.SIGKILL)
    procs['low_level_controller'].wait(5)

    def tripped_and_held() -> bool:
        """The hardware reports its safe state, and half a second of its samples after the
        trip has reached the probe (by their stamps)."""
        trip = next((s for s, _, m in probe.rx['hardware_node/state'] if named(m)['state'] == 2.0), None)
        after = [(s,) for s, _, _ in probe.rx['joint_states'] if trip is not None and s >= trip]
        return (probe.diagnostics.get('/hardware_node: loop', {}).get('state') == 'safe'
                and stamp_span(after) > 0.5 and heard_after(probe, 'cable_tensions', trip))
    assert probe.wait(60.0, tripped_and_held), ('the hardware never entered its safe state',
                                                probe.diagnostics.get('/hardware_node: loop'))
    states = probe.hardware_state()
    tripped = [stamp for stamp, code in states if code == 2.0]
    assert tripped, 'the hardware never entered its safe state'
    # the hardware's own account: a command for sample s arrives in tick s; the trip comes
    # at the first tick more than watchdog_timeout (0.1 s) after the last one
    hw = probe.diagnostics['/hardware_node: loop']
    assert hw['state'] == 'safe' and 'watchdog' in hw['reason']
    silent_ms = float(re.search(r'no motor command for (\d+) ms', hw['reason']).group(1))
    assert 100 < silent_ms <= 100 + 2 * PERIOD * 1e3, hw['reason']
    after = [(s, m) for s, _, m in probe.rx['joint_states'] if s >= tripped[0]]
    q = np.array([m.position for _, m in after])
    # the hold keeps the arm still, over at least half a second of the hardware's samples
    # (counted by their stamps: the probe, on the normal scheduler, may hear only some)
    assert len(after) > 20 and (after[-1][0] - after[0][0]) * 1e-9 > 0.5
    assert np.ptp(q, axis=0).max() < 0.05
    tension = np.array([m.effort for s, _, m in probe.rx['cable_tensions'] if s >= tripped[0]])
    assert tension.min() > 0.0 and tension.max() < 1000.0


def settle(probe, code: float, timeout: float = 30.0) -> None:
    """Spin until the hardware reports state ``code``, then forget everything received: a
    message published before the change may still be in flight when a service call returns."""
    assert probe.spin(timeout, until=lambda: any(named(m)['state'] == code
                                                 for _, _, m in probe.rx['hardware_node/state'][-20:])), code
    probe.spin(0.05)
    probe.rx.clear()


def test_estop_latches_holds_and_reset_resumes_on_a_fresh_command(graph, tmp_path):
    """After the watchdog test: hardware safe, low level dead.  E-stop latches over safe;
    reset -> waiting (holding); a restarted low level's first command -> running."""
    probe, procs = graph
    response = probe.call('/hardware_node/estop')
    assert response.success
    settle(probe, 3.0)
    # half a second of the hardware's samples in the e-stop, by their stamps
    assert probe.wait(30.0, lambda: stamp_span(probe.rx['joint_states']) >= 0.5 and probe.rx['cable_tensions']
                      and probe.rx['hardware_node/state'])
    states = [code for _, code in probe.hardware_state()]
    assert states and all(code == 3.0 for code in states), states
    q = np.array([m.position for _, _, m in probe.rx['joint_states']])
    assert np.ptp(q, axis=0).max() < 0.05                              # holding, not falling
    tension = np.array([m.effort for _, _, m in probe.rx['cable_tensions']])
    assert tension.min() > 0.0
    response = probe.call('/hardware_node/reset')
    assert response.success and 'reset' in response.message
    settle(probe, 0.0)
    assert probe.wait(30.0, lambda: stamp_span(probe.rx['hardware_node/state']) >= 0.3)
    assert all(code == 0.0 for _, code in probe.hardware_state())      # waiting: no command yet
    log = tmp_path / 'low_level_controller.log'
    from cdsm_ros.bringup_parameters import PRIORITIES
    # restarted as the fixture started it (on SCHED_FIFO): on the normal scheduler beside the
    # real-time nodes a loaded machine starved it into stale holds and a watchdog trip
    procs['low_level_controller'] = start('low_level_controller', probe.domain, '-p',
                                          f"realtime_priority:={PRIORITIES['low_level_controller']}", log=log)
    assert probe.spin(30.0, until=lambda: any(code == 1.0 for _, code in probe.hardware_state())), (
        log.read_text()[-3000:], probe.diagnostics.get('/hardware_node: loop'),
        probe.diagnostics.get('/low_level_controller: loop'))
    probe.rx.clear()
    assert probe.wait(30.0, lambda: stamp_span(probe.rx['hardware_node/state']) >= 0.5 and probe.rx['cable_tensions'])
    states = [code for _, code in probe.hardware_state()]
    assert all(code == 1.0 for code in states), (states, {k: v for k, v in probe.diagnostics.get('/hardware_node: loop', {}).items() if k in ('reason', 'command_guard', 'command_source', 'guard_hold_ticks')})
    tension = np.array([m.effort for _, _, m in probe.rx['cable_tensions']])
    assert tension.min() > 0.0 and tension.max() < 1000.0              # bumpless restart


def test_bad_motor_commands_are_rejected_counted_and_never_applied(ros_domain, tmp_path):
    from sensor_msgs.msg import JointState
    domain = ros_domain
    # the probe commands the drives here: it is the command-path guard's expected source
    log = tmp_path / 'hardware_node.log'
    hardware = start('hardware_node', domain, '-p', 'diagnostics_period:=0.2', '-p', 'command_source:=test_probe',
                     log=log)
    probe = Probe(domain)
    try:
        pub = probe.node.create_publisher(JointState, 'motor_command', 10)
        # the hardware's subscription, by its node's name: discovery has exchanged the nodes'
        # names (the command guard reads this probe's name from the graph at its first command)
        hardware_reads = lambda: any(i.node_name == 'hardware_node'
                                     for i in probe.node.get_subscriptions_info_by_topic('/motor_command'))
        assert probe.spin(120, until=lambda: len(probe.rx['joint_states']) > 5 and hardware_reads())
        names = [f'motor_{i}' for i in range(1, 7)]
        report = lambda: probe.diagnostics.get('/hardware_node: loop', {})
        # the hardware reads this publisher: a command stamped 10 s ahead, sent until the
        # hardware counts it (refused as 'future', it moves no order reference)
        ahead = JointState(name=names, effort=[0.1] * 6)
        deadline = time.monotonic() + 60
        while report().get('rejected.motor_command.future', '0') == '0':
            assert time.monotonic() < deadline, ('the hardware never counted a command of this probe',
                                                 report().get('command_guard'), report().get('command_source'))
            ahead.header.stamp.sec, ahead.header.stamp.nanosec = divmod(time.time_ns() + 10**10, 10**9)
            pub.publish(ahead)
            probe.spin(0.2)
        now = time.time_ns()
        bad = [(names, [0.1] * 5, now), (names, [0.1, float('nan'), 0.1, 0.1, 0.1, 0.1], now + 1),
               (names, [0.1] * 5 + [float('inf')], now + 2), (names[::-1], [0.1] * 6, now + 3),
               (names, [0.1] * 6, 0)]
        for msg_names, effort, stamp in bad:
            msg = JointState(name=msg_names, effort=effort)
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 10**9)
            pub.publish(msg)
            probe.spin(0.05)
        good = JointState(name=names, effort=[0.05] * 6)
        good.header.stamp.sec, good.header.stamp.nanosec = divmod(now + 10, 10**9)
        backwards = JointState(name=names, effort=[0.05] * 6)
        backwards.header.stamp.sec, backwards.header.stamp.nanosec = divmod(now + 5, 10**9)
        probe.rx.clear()
        sent_ns = time.time_ns()
        assert probe.spin(30.0, until=lambda: heard_after(probe, 'hardware_node/state', sent_ns))
        assert all(code == 0.0 for _, code in probe.hardware_state())     # still waiting: nothing applied
        pub.publish(good)
        probe.spin(0.1)
        pub.publish(backwards)
        # until the hardware's report counts the last one (sent in order after all the others)
        assert probe.spin(30.0, until=lambda: report().get('accepted.motor_command') == '1'
                          and int(report().get('rejected.motor_command.stamp', 0)) >= 2), report()
        diag = report()
        assert diag['rejected.motor_command.length'] == '1'
        assert diag['rejected.motor_command.nonfinite'] == '2'
        assert diag['rejected.motor_command.names'] == '1'
        assert diag['rejected.motor_command.stamp'] == '2'             # unstamped + backwards
        assert diag['accepted.motor_command'] == '1'
    finally:
        stop([hardware])
        probe.close()
    assert 'rejected a message on motor_command' in log.read_text(errors='replace')
