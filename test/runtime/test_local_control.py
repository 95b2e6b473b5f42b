"""The local control socket (cdsm_core/runtime/local_control.py), in-process: its name, the
request/reply framing, a poll that never blocks, and the peer check both ways (a process of
another user is refused by the server, and a server of another user is not trusted by the
client; these need root, to run a child as another user)."""
import os
import signal
import sys
import threading
import time

import pytest

from cdsm_core.runtime import local_control as lc

NOBODY = 65534


def test_the_name_derives_from_the_domain_and_the_fully_qualified_name():
    assert lc.socket_name('/hardware_node', 0) == 'cdsm-local-control/0/hardware_node'
    assert lc.socket_name('hardware_node', 7) == 'cdsm-local-control/7/hardware_node'
    assert lc.socket_name('/arm/hardware_node', 7) == 'cdsm-local-control/7/arm/hardware_node'
    assert lc.domain_id({}) == 0 and lc.domain_id({'ROS_DOMAIN_ID': ' 42 '}) == 42
    long = lc.socket_name('/' + 'n' * 200, 3)
    assert len(long.encode()) <= 100 and long.startswith('cdsm-local-control/3/#')
    assert long != lc.socket_name('/' + 'n' * 201, 3)


def unique(tag: str) -> str:
    return f'/test_local_control_{tag}_{os.getpid()}'


def serve(server, respond, stop):
    """The owner's loop: poll every 4 ms, act, answer."""
    while not stop.is_set():
        for req in server.poll():
            req.answer(*respond(req))
        time.sleep(0.004)


@pytest.fixture
def running_server():
    servers = []

    def start(respond, node=None):
        server = lc.LocalControlServer(node or unique(str(len(servers))), domain=0)
        stop = threading.Event()
        thread = threading.Thread(target=serve, args=(server, respond, stop), daemon=True)
        thread.start()
        servers.append((server, stop, thread))
        return server
    yield start
    for server, stop, thread in servers:
        stop.set()
        thread.join(2)
        server.close()


def test_a_request_is_answered_with_the_state_after_it_acted(running_server):
    state = {'now': 'running'}

    def respond(req):
        if req.command == 'estop':
            state['now'] = 'estop'
            return 'ok', state['now'], 'drives estop (quick stop and hold)'
        if req.command == 'reset':
            if state['now'] != 'estop':
                return 'refused', state['now'], f'nothing to reset (state {state["now"]})'
            state['now'] = 'waiting'
            return 'ok', state['now'], 'reset; holding until a fresh motor command'
        return 'ok', state['now'], f'drives {state["now"]}'
    server = running_server(respond)
    node = server.name.split('/', 2)[2]
    reply = lc.request('estop', '/' + node, 0)
    assert reply == lc.Reply('ok', 'estop', 'drives estop (quick stop and hold)') and reply.ok
    assert lc.request('state', '/' + node, 0).state == 'estop'
    assert lc.request('reset', '/' + node, 0) == lc.Reply('ok', 'waiting', 'reset; holding until a fresh motor command')
    refused = lc.request('reset', '/' + node, 0)
    assert refused.result == 'refused' and not refused.ok and 'nothing to reset' in refused.text
    with pytest.raises(ValueError, match='unknown command'):
        lc.request('launch', '/' + node, 0)


def test_an_unknown_command_on_the_wire_is_an_error_reply_and_a_second_server_is_refused(running_server):
    import socket
    server = running_server(lambda req: ('ok', 'running', ''))
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
    sock.settimeout(2)
    sock.connect(b'\0' + server.name.encode())
    sock.send(b'launch')
    reply = lc.Reply.parse(sock.recv(lc.MAX_MESSAGE))
    assert reply.result == 'error' and 'unknown command' in reply.text
    sock.send(b'state')                            # the same connection serves the next request
    assert lc.Reply.parse(sock.recv(lc.MAX_MESSAGE)).state == 'running'
    sock.close()
    with pytest.raises(lc.LocalControlError, match='already served by another process'):
        lc.LocalControlServer('/' + server.name.split('/', 2)[2], domain=0)


def test_no_server_is_unavailable_at_once():
    start = time.monotonic()
    with pytest.raises(lc.LocalControlUnavailable, match='no process serves'):
        lc.request('estop', unique('absent'), 0)
    assert time.monotonic() - start < 1.0


def test_poll_never_blocks_on_a_silent_or_vanished_peer():
    import socket
    server = lc.LocalControlServer(unique('silent'), domain=0)
    try:
        silent = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        silent.connect(b'\0' + server.name.encode())      # connects, never sends
        gone = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        gone.connect(b'\0' + server.name.encode())
        gone.send(b'estop')
        gone.close()                                       # asked, and went away
        start = time.monotonic()
        requests = []
        for _ in range(3):
            requests += server.poll()
        assert time.monotonic() - start < 0.1
        assert [r.command for r in requests] == ['estop']
        requests[0].answer('ok', 'estop', 'drives estop')  # to a closed peer: dropped, no error
        server.idle_timeout = 0.0
        server.poll()
        assert not server.peers                            # the silent one dropped after the timeout
        silent.close()
    finally:
        server.close()


def as_nobody(function):
    """Run ``function`` in a child process as uid/gid nobody; its exit code (0: it passed)."""
    pid = os.fork()
    if pid == 0:                                   # the child: never returns into pytest
        code = 1
        try:
            os.setgid(NOBODY)
            os.setuid(NOBODY)
            code = function()
        except BaseException as exc:               # noqa: BLE001 -- reported by the exit code
            print(f'child failed: {exc!r}', file=sys.stderr)
        finally:
            os._exit(code)
    _, status = os.waitpid(pid, 0)
    return os.waitstatus_to_exitcode(status)


root_only = pytest.mark.skipif(os.geteuid() != 0, reason='needs root to run a child as another user')


@root_only
def test_a_peer_of_another_user_is_refused(running_server):
    acted = []
    server = running_server(lambda req: (acted.append(req.command), ('ok', 'estop', 'drives estop'))[1])
    node = '/' + server.name.split('/', 2)[2]

    def estop_as_nobody():
        import socket
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        sock.settimeout(2)
        sock.connect(b'\0' + server.name.encode())
        sock.send(b'estop')
        reply = lc.Reply.parse(sock.recv(lc.MAX_MESSAGE))
        return 0 if reply.result == 'refused' and f'uid {NOBODY}' in reply.text else 3
    assert as_nobody(estop_as_nobody) == 0
    assert acted == [] and server.refused == 1
    assert lc.request('estop', node, 0).ok and acted == ['estop']   # its own user is served


@root_only
def test_a_server_of_another_user_is_not_trusted():
    node = unique('squatter')
    ready_r, ready_w = os.pipe()

    def squat():
        server = lc.LocalControlServer(node, domain=0)
        os.write(ready_w, b'1')
        end = time.monotonic() + 3
        while time.monotonic() < end:                # would answer "ok" to anyone of its user
            for req in server.poll():
                req.answer('ok', 'estop', 'pretending')
            time.sleep(0.004)
        return 0
    pid = os.fork()
    if pid == 0:
        code = 1
        try:
            os.setgid(NOBODY)
            os.setuid(NOBODY)
            code = squat()
        except BaseException:                          # noqa: BLE001 -- the parent must not wait
            os.write(ready_w, b'0')
        finally:
            os._exit(code)
    try:
        assert os.read(ready_r, 1) == b'1'
        with pytest.raises(lc.LocalControlUnavailable, match=f'uid {NOBODY}, not this user'):
            lc.request('estop', node, 0)
    finally:
        os.kill(pid, signal.SIGTERM)                   # the squatter this test started
        os.waitpid(pid, 0)
        os.close(ready_r)
        os.close(ready_w)
