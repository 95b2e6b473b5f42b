"""A ROS_DOMAIN_ID no other test on this machine holds while the test runs.

Fixed numbers collide when two test sessions (two checkouts, a CI job beside a developer)
run the same graph test at once: their nodes see each other's topics.  An exclusive
``flock`` on a file per domain (in the temp directory) is released when the test ends,
or when its process dies, so a killed session leaves nothing held."""
from __future__ import annotations

import fcntl
import tempfile
from pathlib import Path

# 1-100: domains whose Fast DDS ports stay below 32768 for up to 120 participants each
DOMAINS = range(1, 101)


def claim_domain() -> tuple[int, object]:
    """The first free domain and its lock file (close it to release)."""
    folder = Path(tempfile.gettempdir())
    for domain in DOMAINS:
        handle = open(folder / f'cdsm_test_ros_domain_{domain}.lock', 'w')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            continue
        return domain, handle
    raise RuntimeError(f'every ROS_DOMAIN_ID in {DOMAINS} is held by another test')


