"""`cdsm estop` / `cdsm reset` through the hardware node's local control socket, and the
backend's hardware e-stop, with a real hardware node (its own ROS_DOMAIN_ID, localhost).

One hardware node for the module, on a plant backend with a test button (ButtonBackend,
below: the wired e-stop chain opens while a file exists).  In file order: `cdsm estop` takes
the local path and the drives report estop; `cdsm reset` takes them to waiting (holding, no
command: a reset never resumes motion by itself), a second reset is refused; a process of
another user is refused by the socket and changes nothing; the hardware button trips the
drives with its reason, a reset is refused while it is pressed and accepted once released;
and with no hardware node `cdsm estop` says so and exits 1.

Function, not timing (bench/estop.py measures): every wait is for the hardware's own
state (hardware_node/state), never a fixed window."""
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cdsm_core.sim.plant_backend import PlantBackend
from test_graph import Probe, ROOT, ros_env, start, stop

HERE = Path(__file__).resolve().parent
NOBODY = 65534
ESTOP, WAITING = 3.0, 0.0


class ButtonBackend(PlantBackend):
    """The plant behind a test's e-stop button: the chain is open while the file named by
    CDSM_TEST_ESTOP_FILE exists (a stat per tick, in this test only)."""

    def estop_input(self):
        path = os.environ.get('CDSM_TEST_ESTOP_FILE')
        if path and os.path.exists(path):
            return f'test button ({Path(path).name})'
        return super().estop_input()


def console(domain: int, *args: str, timeout: float = 60.0, **kwargs) -> subprocess.CompletedProcess:
    """`cdsm ARGS` as the console script runs it (setup.py: cdsm_ros.ctl:console)."""
    return subprocess.run([sys.executable, '-c', 'import sys; from cdsm_ros.ctl import console; '
                           'sys.exit(console())', *args], env=ros_env(domain), cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout, **kwargs)


@pytest.fixture(scope='module')
def hardware(module_ros_domain, tmp_path_factory):
    domain = module_ros_domain
    folder = tmp_path_factory.mktemp('estop_local')
    button = folder / 'pressed'
    env = dict(ros_env(domain), CDSM_TEST_ESTOP_FILE=str(button),
               PYTHONPATH=os.pathsep.join([str(ROOT), str(HERE), os.environ.get('PYTHONPATH', '')]))
    cmd = [sys.executable, '-m', 'cdsm_ros.hardware_node', '--ros-args', '--params-file',
           str(ROOT / 'config' / 'nodes.yaml'), '-p', 'hardware_backend:=test_estop_local:ButtonBackend',
           '-p', 'diagnostics_period:=0.2']
    log = folder / 'hardware_node.log'
    proc = subprocess.Popen(cmd, env=env, stdout=open(log, 'w'), stderr=subprocess.STDOUT, cwd=ROOT,
                            start_new_session=True)
    probe = Probe(domain)
    try:
        if not probe.spin(180, until=lambda: len(probe.hardware_state()) > 5):
            pytest.fail(f'the hardware node did not start: {log.read_text()[-3000:]}')
        yield {'domain': domain, 'probe': probe, 'button': button, 'log': log, 'proc': proc}
    finally:
        probe.close()
        stop([proc])


def state_after(probe, t_ns: int, code: float, timeout: float = 30.0) -> bool:
    """Whether the hardware reports ``code`` in a sample stamped after ``t_ns`` (wall ns)."""
    return probe.spin(timeout, until=lambda: any(s > t_ns and v == code for s, v in probe.hardware_state()))


def hardware_diag(probe) -> dict:
    return probe.diagnostics.get('/hardware_node: loop', {})


def test_cdsm_estop_takes_the_local_path_and_the_drives_report_estop(hardware):
    probe = hardware['probe']
    assert probe.hardware_state()[-1][1] == WAITING            # no controller: holding, waiting
    sent = time.time_ns()
    done = console(hardware['domain'], 'estop')
    assert done.returncode == 0, done.stdout + done.stderr
    assert 'via the local control socket' in done.stdout and 'drives estop' in done.stdout, done.stdout
    assert state_after(probe, sent, ESTOP), probe.hardware_state()[-5:]
    assert probe.spin(10, until=lambda: 'local control, pid' in hardware_diag(probe).get('reason', ''))


# states heard before judging what the drives do (0.1 s of ticks): counted, not a fixed window
STATES = 25


def test_cdsm_reset_goes_to_waiting_and_a_second_is_refused(hardware):
    probe = hardware['probe']
    sent = time.time_ns()
    done = console(hardware['domain'], 'reset')
    assert done.returncode == 0, done.stdout + done.stderr
    assert 'via the local control socket' in done.stdout and 'drives waiting' in done.stdout, done.stdout
    assert state_after(probe, sent, WAITING)
    # waiting, holding: nothing resumes by itself
    probe.rx.clear()
    assert probe.spin(10, until=lambda: len(probe.hardware_state()) >= STATES)
    assert {v for _, v in probe.hardware_state()} == {WAITING}
    again = console(hardware['domain'], 'reset')
    assert again.returncode == 1 and 'nothing to reset' in again.stdout, again.stdout + again.stderr


@pytest.mark.skipif(os.geteuid() != 0, reason='needs root to run a client as another user')
def test_a_process_of_another_user_is_refused_by_the_socket(hardware):
    probe = hardware['probe']
    from cdsm_core.runtime.local_control import socket_name
    name = socket_name('/hardware_node', hardware['domain'])
    # a forked child as nobody (this venv's interpreter is not one nobody may run): only the
    # socket, then _exit
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:
        import socket
        try:
            os.setgid(NOBODY)
            os.setuid(NOBODY)
            sock = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
            sock.settimeout(10)
            sock.connect(b'\0' + name.encode())
            sock.send(b'estop')
            os.write(write_end, sock.recv(4096))
        finally:
            os._exit(0)
    os.close(write_end)
    os.waitpid(pid, 0)
    reply = os.read(read_end, 4096).decode()
    os.close(read_end)
    assert reply.startswith('refused - ') and f'uid {NOBODY}' in reply, reply
    probe.rx.clear()
    assert probe.spin(10, until=lambda: len(probe.hardware_state()) >= STATES)
    assert {v for _, v in probe.hardware_state()} == {WAITING}       # nothing acted
    assert probe.spin(10, until=lambda: int(hardware_diag(probe).get('local_refused_peers', 0)) >= 1)


def test_the_hardware_button_trips_and_holds_the_reset_until_released(hardware):
    probe, button = hardware['probe'], hardware['button']
    pressed = time.time_ns()
    button.touch()
    try:
        assert state_after(probe, pressed, ESTOP)
        assert probe.spin(10, until=lambda: 'hardware e-stop: test button' in hardware_diag(probe).get('reason', ''))
        refused = console(hardware['domain'], 'reset')
        assert refused.returncode == 1 and 'still pressed' in refused.stdout, refused.stdout + refused.stderr
        probe.rx.clear()
        assert probe.spin(10, until=lambda: len(probe.hardware_state()) >= STATES)
        assert {v for _, v in probe.hardware_state()} == {ESTOP}
    finally:
        button.unlink()
    assert probe.spin(10, until=lambda: hardware_diag(probe).get('hardware_estop') == 'closed')
    probe.rx.clear()
    assert probe.spin(10, until=lambda: len(probe.hardware_state()) >= STATES)
    assert {v for _, v in probe.hardware_state()} == {ESTOP}          # released: still latched
    sent = time.time_ns()
    done = console(hardware['domain'], 'reset')
    assert done.returncode == 0, done.stdout + done.stderr
    assert state_after(probe, sent, WAITING)


def without_bootstrap(domain: int) -> dict:
    """The environment of a wrapper that starts cdsm without the ROS wheels' re-exec."""
    env = {k: v for k, v in ros_env(domain).items() if k != 'LD_LIBRARY_PATH'}
    return dict(env, _ROS_WHEELS_BOOTSTRAP_COMPLETE='1', CDSM_SKIPPED_BOOTSTRAP='1')


def test_started_without_the_ros_bootstrap_the_local_path_works(hardware):
    done = subprocess.run([sys.executable, '-c', 'import sys; from cdsm_ros.ctl import console; '
                           'sys.exit(console())', 'reset'], env=without_bootstrap(hardware['domain']), cwd=ROOT,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 1 and 'via the local control socket' in done.stdout, done.stdout + done.stderr


def test_cdsm_estop_with_no_hardware_node_says_so_and_exits_1(ros_domain):
    done = console(ros_domain, 'estop', '--timeout', '2')
    assert done.returncode == 1, done.stdout + done.stderr
    assert 'no hardware node reached' in done.stderr and 'no process serves' in done.stderr, done.stderr
    assert f'ROS_DOMAIN_ID={ros_domain}' in done.stderr
    # started without the ROS wheels' bootstrap, it execs itself with it before rclpy
    done = subprocess.run([sys.executable, '-c', 'import sys; from cdsm_ros.ctl import console; '
                           'sys.exit(console())', 'estop', '--timeout', '2'], env=without_bootstrap(ros_domain),
                          cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert done.returncode == 1 and 'no hardware node reached' in done.stderr, done.stderr
    assert 'no process serves' in done.stderr and 'Error' not in done.stderr, done.stderr
