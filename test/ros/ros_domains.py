"""A ROS_DOMAIN_ID no other test on this machine holds while the test runs.

Fixed numbers collide when two test sessions (two checkouts, a CI job beside a developer)
run the same graph test at once: their nodes see each other's topics.  An exclusive
``flock`` on a file per domain (in the temp directory) is released when the test ends,
or when its process dies, so a killed session leaves nothing held; and a domain whose
UDP ports anyone has bound (a `cdsm run` started by hand, another program) is skipped."""
from __future__ import annotations

import fcntl
import tempfile
from pathlib import Path

# 1-100: domains whose Fast DDS ports stay below 32768 for up to 120 participants each
DOMAINS = range(1, 101)


def bound_udp_ports() -> set[int]:
    """Local UDP ports bound on this machine (IPv4 and IPv6), from /proc/net."""
    ports = set()
    for table in ('/proc/net/udp', '/proc/net/udp6'):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local = line.split()[1]
            ports.add(int(local.rsplit(':', 1)[1], 16))
    return ports


def domain_in_use(domain: int, bound: set[int]) -> bool:
    """RTPS (section 9.6.1.1) puts every port of a domain in [7400 + 250 d, 7400 + 250 d + 250)."""
    base = 7400 + 250 * domain
    return any(base <= port < base + 250 for port in bound)


def claim_domain() -> tuple[int, object]:
    """The first free domain and its lock file (close it to release)."""
    folder = Path(tempfile.gettempdir())
    bound = bound_udp_ports()
    for domain in DOMAINS:
        if domain_in_use(domain, bound):
            continue
        handle = open(folder / f'cdsm_test_ros_domain_{domain}.lock', 'w')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            continue
        return domain, handle
    raise RuntimeError(f'every ROS_DOMAIN_ID in {DOMAINS} is held by another test')


