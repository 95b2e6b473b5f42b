"""Local control of a hardware process: ``estop``, ``reset`` and ``state`` over a UNIX socket.

Why: a ROS service call from a new process (``cdsm estop`` beside the running graph) must
first discover the graph -- a new DDS participant, seconds on a loaded 2-core machine where
the SCHED_FIFO nodes starve it.  A local socket needs no discovery: the request reaches the
hardware process as soon as the caller runs.  The ROS services (``~/estop``, ``~/reset``)
stay for remote callers; this is the path on the same machine.  Standard library only (no
ROS, no numpy): ``cdsm estop`` loads this file before anything heavy, and a real driver
process, in any language, can serve the same protocol.

Protocol (version 1):

* **Name**: a Linux *abstract* UNIX socket (``sun_path`` starting with a NUL byte, no file:
  nothing stale is left when the process is killed, the kernel frees the name with the last
  descriptor), ``cdsm-local-control/<ROS_DOMAIN_ID>/<node's fully qualified name>``, e.g.
  ``@cdsm-local-control/0/hardware_node`` (:func:`socket_name`; ROS_DOMAIN_ID unset = 0, as
  ROS takes it; the leading ``/`` of the node name dropped).  Abstract names are per network
  namespace.  One server per name: a second hardware node of the same name in the same domain
  fails to bind (EADDRINUSE) and says so.
* **Socket**: ``SOCK_SEQPACKET``: connected, reliable, and every message arrives whole, so the
  framing is the message itself.
* **Request**: one message, ASCII, the command word alone -- ``estop``, ``reset`` or ``state``
  -- at most :data:`MAX_MESSAGE` bytes.  Several requests may follow on one connection.
* **Reply**: one message per request, UTF-8, ``<result> <state> <text>``: ``result`` is ``ok``
  (done), ``refused`` (understood, not done: e.g. a reset with nothing to reset, a peer of
  another user) or ``error`` (not understood); ``state`` is the drives' state *after the
  command acted* (``running``, ``waiting``, ``safe``, ``estop``, ``inactive``, or
  ``unconfigured`` / ``configured`` before the drives' cycle runs; ``-`` when refused before
  reading the request); ``text`` says it for a person, e.g. ``ok estop drives estop (quick stop
  and hold)``.  The hardware node acts on a request at the start of a tick (the e-stop trips
  its supervisor before that tick's write or hold) and answers after the tick, when the
  drives hold.
* **Peer check** (both ways): the server reads the connecting process's credentials with
  ``SO_PEERCRED`` and serves only a peer of its own user (effective uid); any other gets
  ``refused -`` and the connection closed.  The client checks the server the same way before
  it sends, and will not take an answer from a process of another user (one could have taken
  the name first and answer ``ok`` while nothing stopped).  Why SO_PEERCRED on a connected
  socket: an abstract name has no file and so no permissions -- any process in the network
  namespace can connect -- and the credentials a connected UNIX socket gives are the kernel's,
  taken at ``connect()``/``listen()``, not anything the peer says; a datagram socket has no
  peer to ask.

Serving costs the hardware node's loop one ``poll(2)`` with a zero timeout per tick
(:meth:`LocalControlServer.poll`: ~2 us with nothing waiting; bench/estop.py measures it);
nothing in it ever blocks.
"""
from __future__ import annotations

import errno
import os
import select
import socket
import struct
import time

PROTOCOL = 1
COMMANDS = ('estop', 'reset', 'state')
RESULTS = ('ok', 'refused', 'error')
MAX_MESSAGE = 4096          # bytes, request or reply
PREFIX = 'cdsm-local-control'
_UCRED = struct.Struct('3i')    # struct ucred: pid, uid, gid
_MAX_NAME = 100             # abstract names share sun_path's 108 bytes; longer ones are hashed


class LocalControlUnavailable(OSError):
    """No hardware process serves the name (or not one to trust): use another path."""


class LocalControlError(RuntimeError):
    """The socket could not be served (the name is taken, or the system refuses it)."""


def domain_id(environ=None) -> int:
    """The ROS domain as ROS takes it from the environment (ROS_DOMAIN_ID; unset or empty: 0)."""
    text = (os.environ if environ is None else environ).get('ROS_DOMAIN_ID', '').strip()
    return int(text) if text else 0


def socket_name(node: str = '/hardware_node', domain: int | None = None) -> str:
    """The abstract socket name (without its leading NUL) of the node ``node`` (a fully
    qualified name, ``/ns/name``; a bare name is taken as ``/name``) in ROS domain ``domain``
    (None: ROS_DOMAIN_ID)."""
    domain = domain_id() if domain is None else int(domain)
    node = node if node.startswith('/') else '/' + node
    name = f'{PREFIX}/{domain}{node}'
    if len(name.encode()) > _MAX_NAME:
        import hashlib                 # only here: it loads OpenSSL (tens of ms)
        name = f'{PREFIX}/{domain}/#{hashlib.sha1(node.encode()).hexdigest()}'
    return name


def _address(name: str) -> bytes:
    return b'\0' + name.encode()


def peer_credentials(sock: socket.socket) -> tuple[int, int, int]:
    """(pid, uid, gid) of the process at the other end of a connected UNIX socket (SO_PEERCRED)."""
    return _UCRED.unpack(sock.getsockopt(socket.SOL_SOCKET, socket.SO_PEERCRED, _UCRED.size))


class Reply:
    """One reply: ``result`` (ok, refused, error), ``state`` (the drives' state after the
    command; '-': none read), ``text``.  A plain class: dataclasses would import inspect and
    re, tens of ms of the client's start-up."""

    __slots__ = ('result', 'state', 'text')

    def __init__(self, result: str, state: str, text: str):
        self.result, self.state, self.text = result, state, text

    def __eq__(self, other) -> bool:
        return isinstance(other, Reply) and (self.result, self.state, self.text) == (other.result, other.state,
                                                                                     other.text)

    def __repr__(self) -> str:
        return f'Reply({self.result!r}, {self.state!r}, {self.text!r})'

    @classmethod
    def parse(cls, data: bytes) -> 'Reply':
        parts = data.decode('utf-8', 'replace').strip().split(' ', 2)
        if len(parts) < 2 or parts[0] not in RESULTS:
            raise ValueError(f'not a local-control reply: {data[:80]!r}')
        return cls(parts[0], parts[1], parts[2] if len(parts) > 2 else '')

    def encode(self) -> bytes:
        state = self.state.split()[0] if self.state.strip() else '-'
        return f'{self.result} {state} {self.text}'.encode()[:MAX_MESSAGE]

    @property
    def ok(self) -> bool:
        return self.result == 'ok'


# ---------------------------------------------------------------------- the client
def request(command: str, node: str = '/hardware_node', domain: int | None = None,
            timeout: float = 2.0) -> Reply:
    """Send ``command`` to the hardware process serving ``node`` in ``domain`` and return its
    reply.  :class:`LocalControlUnavailable` when no process serves the name, when the one
    that does runs as another user, or when it does not answer within ``timeout`` seconds
    (the caller then takes another path: the ROS service)."""
    if command not in COMMANDS:
        raise ValueError(f'unknown command {command!r}; one of {", ".join(COMMANDS)}')
    name = socket_name(node, domain)
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET | socket.SOCK_CLOEXEC)
    try:
        sock.settimeout(timeout)
        try:
            sock.connect(_address(name))
        except (FileNotFoundError, ConnectionRefusedError):
            raise LocalControlUnavailable(errno.ECONNREFUSED, f'no process serves @{name}') from None
        except OSError as exc:
            raise LocalControlUnavailable(exc.errno, f'@{name}: {exc.strerror or exc}') from None
        pid, uid, _ = peer_credentials(sock)
        if uid != os.geteuid():
            raise LocalControlUnavailable(errno.EPERM, f'@{name} is served by pid {pid} of uid {uid}, not '
                                                       f'this user (uid {os.geteuid()}): not trusted')
        try:
            sock.sendall(command.encode())
            data = sock.recv(MAX_MESSAGE)
        except socket.timeout:
            raise LocalControlUnavailable(errno.ETIMEDOUT, f'@{name} (pid {pid}) did not answer within '
                                                           f'{timeout:g} s') from None
        except OSError as exc:
            raise LocalControlUnavailable(exc.errno, f'@{name}: {exc.strerror or exc}') from None
        if not data:
            raise LocalControlUnavailable(errno.ECONNRESET, f'@{name} (pid {pid}) closed without an answer')
        try:
            return Reply.parse(data)
        except ValueError as exc:
            raise LocalControlUnavailable(errno.EPROTO, f'@{name} (pid {pid}): {exc}') from None
    finally:
        sock.close()


# ---------------------------------------------------------------------- the server
class Request:
    """One command read from a peer; :meth:`answer` it once it has acted."""

    def __init__(self, server: 'LocalControlServer', conn: socket.socket, command: str, peer):
        self.server, self.conn, self.command, self.peer = server, conn, command, peer
        self.answered = False

    @property
    def who(self) -> str:
        pid, uid, _ = self.peer
        return f'pid {pid}, uid {uid}'

    def answer(self, result: str, state: str, text: str) -> None:
        """Send the reply (non-blocking: a peer that went away is dropped, never waited for)."""
        if self.answered:
            return
        self.answered = True
        self.server._send(self.conn, Reply(result, state, text))


class LocalControlServer:
    """The listening end, polled by its owner's loop (:meth:`poll`): never blocks.

    ``node``: the serving node's fully qualified name; ``domain``: its ROS domain (None:
    ROS_DOMAIN_ID).  Raises :class:`LocalControlError` if the name is already served."""

    #: peers connected but silent this long are dropped [s]; at most this many are kept
    idle_timeout = 2.0
    max_peers = 16

    def __init__(self, node: str = '/hardware_node', domain: int | None = None, backlog: int = 8):
        self.name = socket_name(node, domain)
        self.uid = os.geteuid()
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET | socket.SOCK_NONBLOCK | socket.SOCK_CLOEXEC)
        try:
            sock.bind(_address(self.name))
            sock.listen(backlog)
        except OSError as exc:
            sock.close()
            if exc.errno == errno.EADDRINUSE:
                raise LocalControlError(f'local control socket @{self.name} is already served by another '
                                        'process: a node of this name already runs in this ROS domain') from None
            raise LocalControlError(f'local control socket @{self.name}: {exc}') from None
        self.sock = sock
        self.peers: dict[socket.socket, tuple[tuple[int, int, int], float]] = {}   # conn -> (cred, since)
        self._poller = select.poll()     # the listening socket and the peers: one syscall a tick
        self._poller.register(sock.fileno(), select.POLLIN)
        self.refused = 0            # peers of another user
        self.served = 0             # requests read

    def fileno(self) -> int:
        return self.sock.fileno()

    def poll(self) -> list[Request]:
        """Accept what is waiting and read what the peers sent, without blocking: the requests
        to act on (each to :meth:`Request.answer`).  Peers of another user are answered
        ``refused`` and dropped here."""
        if self.sock is None:
            return []
        ready = {fd for fd, _ in self._poller.poll(0)}
        if not ready and not self.peers:
            return []
        new = set()
        while self.sock.fileno() in ready:
            try:
                conn, _ = self.sock.accept()
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                break
            conn.setblocking(False)
            new.add(conn)
            cred = peer_credentials(conn)
            foreign = cred[1] != self.uid
            if foreign:
                # answered at once; kept until its request is read (closing with it unread
                # would reset the connection, and the refusal with it)
                self.refused += 1
                self._send(conn, Reply('refused', '-', f'peer pid {cred[0]} runs as uid {cred[1]}, not this '
                                                       f'process\'s user (uid {self.uid})'))
                if conn.fileno() < 0:          # already gone (the send failed and closed it)
                    continue
            if len(self.peers) >= self.max_peers:
                oldest = min(self.peers, key=lambda c: self.peers[c][1])
                self._drop(oldest)
            self.peers[conn] = (cred, time.monotonic())
            self._poller.register(conn.fileno(), select.POLLIN)
        if not self.peers:
            return []
        requests = []
        now = time.monotonic()
        for conn, (cred, since) in list(self.peers.items()):
            if conn not in new and conn.fileno() not in ready:
                if now - since > self.idle_timeout:
                    self._drop(conn)
                continue
            try:
                data = conn.recv(MAX_MESSAGE)
            except (BlockingIOError, InterruptedError):
                if now - since > self.idle_timeout:
                    self._drop(conn)
                continue
            except OSError:
                self._drop(conn)
                continue
            if not data or cred[1] != self.uid:     # the peer closed, or one refused: its request unread
                self._drop(conn)
                continue
            self.peers[conn] = (cred, now)
            command = data.decode('ascii', 'replace').strip()
            self.served += 1
            if command not in COMMANDS:
                self._send(conn, Reply('error', '-', f'unknown command {command[:40]!r}; one of '
                                                     f'{", ".join(COMMANDS)} (protocol {PROTOCOL})'))
                continue
            requests.append(Request(self, conn, command, cred))
        return requests

    def _send(self, conn: socket.socket, reply: Reply) -> None:
        try:
            conn.send(reply.encode(), socket.MSG_DONTWAIT)
        except OSError:
            self._drop(conn)

    def _drop(self, conn: socket.socket) -> None:
        if self.peers.pop(conn, None) is not None:
            try:
                self._poller.unregister(conn.fileno())
            except (KeyError, ValueError, OSError):
                pass
        try:
            conn.close()
        except OSError:
            pass

    def close(self) -> None:
        for conn in list(self.peers):
            self._drop(conn)
        if self.sock is not None:
            self.sock.close()
            self.sock = None
