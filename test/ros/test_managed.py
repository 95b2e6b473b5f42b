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

from cdsm_ros.bringup import PRIORITIES
from test_graph import Probe, ROOT, ros_env, start, stop

MANAGED = ('hardware_node', 'low_level_controller', 'high_level_controller')


def cdsm(domain: int, *args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'cdsm_core.cli', *args], env=ros_env(domain), cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope='module')
def graph(module_ros_domain, tmp_path_factory):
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
    procs['trajectory_publisher'] = start('trajectory_publisher', domain, log=logs / 'trajectory_publisher.log')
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
        done = cdsm(domain, 'lifecycle', node, 'configure', timeout=120)
        assert done.returncode == 0 and 'now inactive' in done.stdout, node + done.stdout + done.stderr
    again = cdsm(domain, 'lifecycle', 'low_level_controller', 'configure')  # inactive -> configure: no
    assert again.returncode == 1 and 'now inactive' in again.stdout
    for node in MANAGED:
        done = cdsm(domain, 'lifecycle', node, 'activate')
        assert done.returncode == 0 and 'now active' in done.stdout, node + done.stdout + done.stderr


def test_the_arm_runs(graph):
    probe = graph['probe']
    assert probe.spin(60.0, until=lambda: len(probe.rx['motor_command']) > 250), 'no motor commands'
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
    probe.spin(0.5)
    before = omega_rho(probe)
    assert before and np.allclose([r for _, r in before[-20:]], 0.5, rtol=1e-6)
    sent_ns = time.time_ns()
    done = cdsm(domain, 'param', 'set', 'high_level_controller', 'gains.rho', '0.25')
    assert done.returncode == 0 and 'set' in done.stdout, done.stdout + done.stderr
    answered_ns = time.time_ns()
    probe.spin(1.0)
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


def test_a_rogue_publisher_is_refused_and_reported_while_the_run_goes_on(graph):
    """A node copying joint_states stamps into its own motor_command (motor_1 0.51 N m, the
    others 0) for 1.5 s: none of its commands reaches the drives, the hardware reports it,
    holds, and the run resumes without a trip when it leaves."""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    probe = graph['probe']
    ensure_running(graph)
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
    trips_before = hardware_value(probe, 'trips')
    probe.rx['motor_states'].clear()
    probe.spin(1.5)
    sending[0] = False
    probe.spin(0.1)
    probe.executor.remove_node(rogue)
    rogue.destroy_node()
    diag = probe.diagnostics.get('/hardware_node: loop', {})
    probe.spin(2.0)
    applied = np.array([list(msg.effort) for _, _, msg in probe.rx['motor_states']])
    assert applied.size and not np.any(np.all(np.isclose(applied, [0.51, 0, 0, 0, 0, 0], atol=1e-9), axis=1))
    report = probe.diagnostics.get('/hardware_node: loop', {})
    refused = sum(int(v) for k, v in report.items()
                  if k.startswith('rejected.motor_command.') and k.split('.')[-1] in ('second_publisher',
                                                                                    'foreign_sequence'))
    assert refused > 0, report
    assert 'rogue' in diag.get('command_guard', '') or int(report.get('guard_hold_ticks', 0)) > 0, diag
    assert hardware_value(probe, 'trips') == trips_before                      # no trip
    assert probe.hardware_state()[-1][1] == 1.0                                # running again


def ensure_running(graph) -> None:
    """Running before a test that needs it.  A trip left by an earlier test (a loaded machine
    can starve the graph; see the hardware log) is recovered the managed way, and said: the
    controllers deactivated, the drives reset, the controllers activated again (each law
    starts afresh, bumpless, from the held pose)."""
    probe, domain = graph['probe'], graph['domain']
    probe.spin(0.3)
    if probe.hardware_state()[-1][1] in (2.0, 3.0):
        print('drives were tripped before this test (see the hardware log): recovering')
        for node in ('high_level_controller', 'low_level_controller'):
            assert cdsm(domain, 'lifecycle', node, 'deactivate').returncode == 0
        assert cdsm(domain, 'reset').returncode == 0
        for node in ('low_level_controller', 'high_level_controller'):
            assert cdsm(domain, 'lifecycle', node, 'activate').returncode == 0
    assert probe.spin(10.0, until=lambda: probe.hardware_state()[-1][1] == 1.0), probe.hardware_state()[-3:]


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
    probe.spin(0.5)
    assert probe.hardware_state()[-1][1] == 3.0                                # estop
    assert 'drives estop' in cdsm(domain, 'status').stdout
    reset = cdsm(domain, 'reset')
    assert reset.returncode == 0, reset.stdout
    assert probe.spin(5.0, until=lambda: probe.hardware_state()[-1][1] == 1.0)   # commanded again


def test_deactivate_holds_the_arm(graph):
    domain, probe = graph['domain'], graph['probe']
    ensure_running(graph)
    trips = hardware_value(probe, 'trips')
    done = cdsm(domain, 'lifecycle', 'hardware_node', 'deactivate')
    assert done.returncode == 0 and 'now inactive' in done.stdout
    probe.spin(0.5)
    probe.rx['joint_states'].clear()
    probe.spin(1.5)
    q = np.array([list(msg.position) for _, _, msg in probe.rx['joint_states']])
    assert len(q) > 100                                       # the drives' cycle goes on
    assert np.max(np.abs(q - q[0])) < 5e-3, np.max(np.abs(q - q[0]), axis=0)   # held, not falling
    assert probe.hardware_state()[-1][1] == 4.0               # inactive: asked for ...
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
