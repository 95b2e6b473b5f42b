"""Managed nodes, live gains, the `cdsm` graph commands and the command-path guard, with real
processes (one graph for the module, its own ROS_DOMAIN_ID, localhost discovery).

The hardware node and both controllers start with ``autostart:=false``; the tests, in file
order, drive them through their lifecycle with ``cdsm lifecycle`` (out of order: refused),
run the arm, change gains mid-run with ``cdsm param set`` (the next samples follow the new
value, an invalid one is refused with its reason, a safety parameter is refused while
active), let a rogue node publish motor commands (refused, reported, the run goes on),
e-stop and reset with ``cdsm estop`` / ``cdsm reset``, read ``cdsm status``, and deactivate
the drives (the arm holds, no trip).  What happened is read from the nodes' own topics and
counters, and the gain change from the bag the recorder wrote."""
import subprocess
import sys
import time

import numpy as np
import pytest

from cdsm_ros.bringup_parameters import PRIORITIES
from test_graph import Probe, ROOT, named, ros_env, start, stop
from capacity_gate import require_realtime_host

MANAGED = ('hardware_node', 'low_level_controller', 'high_level_controller')


def cdsm(domain: int, *args: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'cdsm_core.cli', *args], env=ros_env(domain), cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope='module')
def graph(module_ros_domain, tmp_path_factory):
    require_realtime_host()
    domain = module_ros_domain
    logs = tmp_path_factory.mktemp('managed_logs')
    bag = tmp_path_factory.mktemp('managed_bag') / 'run'
    # scheduled as `cdsm run` schedules them (SCHED_FIFO where allowed): the `cdsm` commands
    # these tests start are new processes beside the graph on 2 cores
    procs = {name: start(name, domain, '-p', 'autostart:=false', '-p', f'realtime_priority:={PRIORITIES[name]}',
                         log=logs / f'{name}.log') for name in MANAGED}
    procs['recorder'] = start('recorder', domain, '-p', f'output:={bag}', '-p',
                              'topics:=[/high_level_controller/gains, /high_level_controller/state]',
                              log=logs / 'recorder.log')
    # the tests configure and activate the graph: on a loaded machine that took more than the
    # trajectory publisher's default 120 s wait for a ready graph (it gave up, the arm never ran)
    procs['trajectory_publisher'] = start('trajectory_publisher', domain, '-p', 'ready_timeout:=900.0',
                                          log=logs / 'trajectory_publisher.log')
    probe = Probe(domain)
    try:
        yield {'domain': domain, 'procs': procs, 'probe': probe, 'bag': bag, 'logs': logs}
    finally:
        probe.close()
        stop([procs['recorder']])
        stop([p for n, p in procs.items() if n != 'recorder'])


def state_of(graph, node: str) -> str:
    return cdsm(graph['domain'], 'lifecycle', node, 'get').stdout.strip()


def test_transitions_in_order_and_out_of_order(graph):
    domain = graph['domain']
    deadline = time.monotonic() + 60
    while state_of(graph, 'hardware_node') != 'unconfigured':
        assert time.monotonic() < deadline, 'the hardware node never answered get_state'
    refused = cdsm(domain, 'lifecycle', 'hardware_node', 'activate')       # unconfigured -> active: no
    assert refused.returncode == 1 and 'refused' in refused.stdout, refused.stdout + refused.stderr
    assert state_of(graph, 'hardware_node') == 'unconfigured'
    for node in MANAGED:
        done = cdsm(domain, 'lifecycle', node, 'configure', timeout=300)
        assert done.returncode == 0 and 'now inactive' in done.stdout, node + done.stdout + done.stderr
    again = cdsm(domain, 'lifecycle', 'low_level_controller', 'configure')  # inactive -> configure: no
    assert again.returncode == 1 and 'now inactive' in again.stdout
    for node in MANAGED:
        done = cdsm(domain, 'lifecycle', node, 'activate')
        assert done.returncode == 0 and 'now active' in done.stdout, node + done.stdout + done.stderr


def test_the_arm_runs(graph):
    """Running, by the hardware's own count of the motor commands it applied."""
    probe = graph['probe']

    def commanded() -> float:
        rows = probe.rx['hardware_node/state']
        return named(rows[-1][2])['commanded'] if rows else 0.0
    assert probe.spin(120.0, until=lambda: commanded() > 250), ('no motor commands applied', commanded(),
                                                              probe.diagnostics.get('/hardware_node: loop'))
    states = [code for _, code in probe.hardware_state()]
    assert states and states[-1] == 1.0, states[-5:]            # running


def omega_rho(probe, after_ns=None, before_ns=None):
    """rho implied by each high-level ~/state sample: omega = rho sigma_q / max(||sigma_q||, eps1)
    of (52), eps1 = 0.3 from controllers.yaml: rho = |omega| / |sigma_q| * max(||sigma_q||, eps1)."""
    out = []
    for stamp, _, msg in probe.rx['high_level_controller/state']:
        if (after_ns is not None and stamp <= after_ns) or (before_ns is not None and stamp >= before_ns):
            continue
        names = list(msg.name)
        sigma = np.array([msg.position[names.index(f'sigma_q.{i}')] for i in (1, 2, 3)])
        omega = np.array([msg.position[names.index(f'omega.{i}')] for i in (1, 2, 3)])
        norm = np.linalg.norm(sigma)
        if norm > 1e-6:
            out.append((stamp, np.linalg.norm(omega) / norm * max(norm, 0.3)))
    return out


def test_a_gain_set_mid_run_changes_the_next_samples_and_lands_in_the_bag(graph):
    domain, probe = graph['domain'], graph['probe']
    got = cdsm(domain, 'param', 'get', 'high_level_controller', 'gains.rho')
    assert got.returncode == 0 and float(got.stdout) == 0.5, got.stdout + got.stderr
    probe.rx.clear()
    heard = lambda after_ns: sum(s > after_ns for s, _, _ in probe.rx['high_level_controller/state'])
    # 20 samples before and 50 after the change, however long the probe takes to hear them
    assert probe.wait(60.0, lambda: heard(0) >= 30), 'no high-level state reached the probe'
    before = omega_rho(probe)
    assert len(before) >= 20 and np.allclose([r for _, r in before[-20:]], 0.5, rtol=1e-6)
    sent_ns = time.time_ns()
    done = cdsm(domain, 'param', 'set', 'high_level_controller', 'gains.rho', '0.25')
    assert done.returncode == 0 and 'set' in done.stdout, done.stdout + done.stderr
    answered_ns = time.time_ns()
    assert probe.wait(60.0, lambda: heard(answered_ns) > 60), heard(answered_ns)
    after = omega_rho(probe, after_ns=answered_ns)
    assert len(after) > 50 and np.allclose([r for _, r in after], 0.25, rtol=1e-6)
    # the samples between the request and its answer are either value, nothing else
    between = [r for s, r in omega_rho(probe, after_ns=sent_ns, before_ns=answered_ns)]
    assert all(np.isclose(r, 0.5) or np.isclose(r, 0.25) for r in between)
    assert cdsm(domain, 'param', 'get', 'high_level_controller', 'gains.rho').stdout.strip() == '0.25'


def test_an_invalid_gain_is_refused_with_its_reason_and_changes_nothing(graph):
    domain = graph['domain']
    bad = cdsm(domain, 'param', 'set', 'high_level_controller', 'gains.K_D', '[20.0, -4.0, 0.3]')
    assert bad.returncode == 1 and 'K_D' in bad.stdout and 'non-negative' in bad.stdout, bad.stdout
    short = cdsm(domain, 'param', 'set', 'high_level_controller', 'gains.K_D', '[20.0, 4.0]')
    assert short.returncode == 1 and 'entries' in short.stdout, short.stdout
    assert cdsm(domain, 'param', 'get', 'high_level_controller', 'gains.K_D').stdout.strip() == '[20.0, 4.0, 0.3]'


def test_a_safety_parameter_is_refused_while_active(graph):
    refused = cdsm(graph['domain'], 'param', 'set', 'hardware_node', 'watchdog_timeout', '0.2')
    assert refused.returncode == 1 and 'inactive' in refused.stdout, refused.stdout + refused.stderr
    assert cdsm(graph['domain'], 'param', 'get', 'hardware_node', 'watchdog_timeout').stdout.strip() == '0.1'


def loop_report(probe) -> dict:
    """The hardware's latest loop status on /diagnostics ({} before the first)."""
    return probe.diagnostics.get('/hardware_node: loop', {})


def refused_commands(report: dict) -> int:
    """Commands the command-path guard refused: another node's publisher listed on the topic,
    or another writer's sequence numbers (cumulative, the hardware's own count)."""
    return sum(int(v) for k, v in report.items()
               if k.startswith('rejected.motor_command.') and k.split('.')[-1] in ('second_publisher',
                                                                                 'foreign_sequence'))


def test_a_rogue_publisher_is_refused_and_reported_while_the_run_goes_on(graph):
    """A node copying joint_states stamps into its own motor_command (motor_1 0.51 N m, the
    others 0): once the hardware lists its publisher, every command is refused and counted,
    the rogue is named on /diagnostics, none of its commands reaches the drives (they hold),
    and the run resumes without a trip when it leaves.

    The rogue is a new endpoint in this normal-priority test process beside the SCHED_FIFO
    graph: the hardware may take seconds to discover it, so each step waits (generously,
    failing loudly) for what it needs -- the hardware's subscription seen by the rogue, then
    the hardware's own report naming the rogue and counting refusals, then, once it has left,
    the hardware listing one publisher and applying fresh commands again."""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    probe = graph['probe']
    ensure_running(graph)
    probe.diagnostics.pop('/hardware_node: loop', None)          # a report from now on
    assert probe.spin(30.0, until=lambda: 'guard_hold_ticks' in loop_report(probe)), 'no hardware diagnostics'
    before = dict(loop_report(probe))
    trips_before = hardware_value(probe, 'trips')
    rogue = rclpy.create_node('rogue', context=probe.context)
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    pub = rogue.create_publisher(JointState, 'motor_command', qos)

    sending = [True]

    def copy(msg):
        if not sending[0]:
            return
        out = JointState()
        out.header.stamp = msg.header.stamp
        out.name = [f'motor_{i + 1}' for i in range(6)]
        out.effort = [0.51, 0.0, 0.0, 0.0, 0.0, 0.0]
        pub.publish(out)
    rogue.create_subscription(JointState, 'joint_states', copy, qos)
    probe.executor.add_node(rogue)
    probe.rx['motor_states'].clear()
    probe.rx['hardware_node/state'].clear()
    try:
        hardware_reads = lambda: any(i.node_name == 'hardware_node'
                                     for i in rogue.get_subscriptions_info_by_topic(pub.topic_name))
        assert probe.spin(60.0, until=hardware_reads), "the hardware's motor_command subscription never showed"
        # another publisher listed (by name once the graph has it: an endpoint can be discovered
        # before its node's name, listed then as _NODE_NAME_UNKNOWN_) and commands refused
        refusing = lambda: (loop_report(probe).get('command_guard', 'one publisher') != 'one publisher'
                            and refused_commands(loop_report(probe)) > refused_commands(before))
        assert probe.spin(90.0, until=refusing), ('the hardware never listed the rogue and refused commands',
                                                  loop_report(probe))
        during = dict(loop_report(probe))
    finally:
        sending[0] = False
        probe.executor.remove_node(rogue)
        rogue.destroy_node()
    assert probe.spin(60.0, until=lambda: loop_report(probe).get('command_guard') == 'one publisher'), (
        'the hardware still lists the rogue', loop_report(probe))
    mark = len(probe.rx['hardware_node/state'])

    def running_again() -> bool:
        rows = [named(m) for _, _, m in probe.rx['hardware_node/state'][mark:]]
        return (len(rows) >= 2 and rows[-1]['state'] == 1.0 and rows[-1]['guard_hold'] == 0.0
                and rows[-1]['commanded'] > rows[0]['commanded'])
    assert probe.wait(60.0, running_again), ('not running on fresh commands again', loop_report(probe))
    after = dict(loop_report(probe))
    applied = np.array([list(msg.effort) for _, _, msg in probe.rx['motor_states']])
    assert applied.size and not np.any(np.all(np.isclose(applied, [0.51, 0, 0, 0, 0, 0], atol=1e-9), axis=1))
    assert 'other publisher(s) on /motor_command' in during['command_guard'], during   # reported
    assert refused_commands(after) > refused_commands(before), after
    assert int(after['guard_hold_ticks']) > int(before['guard_hold_ticks']), after   # the drives held
    assert hardware_value(probe, 'trips') == trips_before                      # no trip
    assert all(code != 2.0 for _, code in probe.hardware_state())              # never safe
    assert probe.hardware_state()[-1][1] == 1.0                                # running again


def ensure_running(graph) -> None:
    """Running before a test that needs it.  A trip left by an earlier test (a loaded machine
    can starve the graph; see the hardware log) is recovered the managed way, and said: the
    controllers deactivated, the drives reset, the controllers activated again (each law
    starts afresh, bumpless, from the held pose)."""
    probe, domain = graph['probe'], graph['domain']
    probe.rx.clear()            # what earlier tests heard: only the state from here on matters
    assert probe.spin(30.0, until=lambda: probe.rx['hardware_node/state']), 'no hardware state'
    if hardware_code(probe) in (2.0, 3.0):
        print('drives were tripped before this test (see the hardware log): recovering')
        for node in ('high_level_controller', 'low_level_controller'):
            done = cdsm(domain, 'lifecycle', node, 'deactivate')     # (or inactive already)
            assert 'now inactive' in done.stdout, (node, done.stdout, done.stderr)
        assert cdsm(domain, 'reset').returncode == 0
        for node in ('low_level_controller', 'high_level_controller'):
            done = cdsm(domain, 'lifecycle', node, 'activate')
            assert 'now active' in done.stdout, (node, done.stdout, done.stderr)
    assert probe.spin(30.0, until=lambda: hardware_code(probe) == 1.0), probe.hardware_state()[-3:]


def hardware_code(probe) -> float | None:
    """The state code of the latest hardware_node/state the probe heard (cheap: for spin's until)."""
    rows = probe.rx['hardware_node/state']
    return named(rows[-1][2])['state'] if rows else None


def hardware_value(probe, name: str) -> float:
    _, _, msg = probe.rx['hardware_node/state'][-1]
    return msg.position[list(msg.name).index(name)]


def test_cdsm_status_estop_and_reset(graph):
    domain, probe = graph['domain'], graph['probe']
    ensure_running(graph)
    status = cdsm(domain, 'status')
    assert status.returncode == 0, status.stderr
    lines = {line.split()[0]: line for line in status.stdout.splitlines() if line.strip()}
    assert 'active' in lines['hardware_node'] and 'drives running' in lines['hardware_node'], status.stdout
    rate = float(lines['joint_states:'].split()[1])
    assert 240.0 < rate < 260.0, status.stdout       # the 4 ms tick, by the stamps heard
    stopped = cdsm(domain, 'estop')
    assert stopped.returncode == 0, stopped.stdout + stopped.stderr
    assert probe.spin(30.0, until=lambda: hardware_code(probe) == 3.0), probe.hardware_state()[-3:]
    assert 'drives estop' in cdsm(domain, 'status').stdout
    reset = cdsm(domain, 'reset')
    assert reset.returncode == 0, reset.stdout
    assert probe.spin(30.0, until=lambda: hardware_code(probe) == 1.0)   # commanded again


def test_deactivate_holds_the_arm(graph):
    domain, probe = graph['domain'], graph['probe']
    ensure_running(graph)
    trips = hardware_value(probe, 'trips')
    done = cdsm(domain, 'lifecycle', 'hardware_node', 'deactivate')
    assert done.returncode == 0 and 'now inactive' in done.stdout
    assert probe.spin(30.0, until=lambda: hardware_code(probe) == 4.0), probe.hardware_state()[-3:]
    probe.rx['joint_states'].clear()
    probe.rx['hardware_node/state'].clear()
    # the drives' cycle goes on: 1.5 s of the hardware's samples, by their stamps (the probe,
    # on the normal scheduler, may hear only some of them, and late)
    span = lambda rows: (rows[-1][0] - rows[0][0]) * 1e-9 if len(rows) > 1 else 0.0
    assert probe.wait(60.0, lambda: span(probe.rx['joint_states']) >= 1.5), span(probe.rx['joint_states'])
    q = np.array([list(msg.position) for _, _, msg in probe.rx['joint_states']])
    assert len(q) > 20
    assert np.max(np.abs(q - q[0])) < 5e-3, np.max(np.abs(q - q[0]), axis=0)   # held, not falling
    assert probe.hardware_state() and all(code == 4.0 for _, code in probe.hardware_state())   # inactive: asked for ...
    assert hardware_value(probe, 'trips') == trips            # ... not a trip
    ok = cdsm(domain, 'param', 'set', 'hardware_node', 'watchdog_timeout', '0.2')    # inactive: allowed
    assert ok.returncode == 0 and 'set' in ok.stdout, ok.stdout


def test_the_gain_change_is_in_the_bag(graph):
    from cdsm_core.io.bag_reader import read_bag
    stop([graph['procs']['recorder']])
    topics = read_bag(graph['bag'], ['/high_level_controller/gains'])
    data = topics['/high_level_controller/gains']
    rho = data.position[:, list(data.names).index('rho')]
    assert list(rho) == [0.5, 0.25], rho          # at activation, and the one accepted change
