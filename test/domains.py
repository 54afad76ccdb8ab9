"""
ROS domains for tests, leased machine-wide, so that no two tests ever hear each other.

A test that starts ROS processes leases a ROS_DOMAIN_ID with `lease()` (or `ros_env()`,
which gives every process of a test the same one) and the lease ends with the test
(conftest's autouse fixture calls `release_all()`). A lease is an exclusive `flock` on a
file in the temporary directory: two test sessions on one machine (two clones, a CI run
beside a developer's run) never get the same domain, and a session that dies releases its
leases with its file descriptors. Discovery stays on localhost.
"""

import fcntl
import itertools
import os
import pathlib
import tempfile

# ROS 2 on Linux: domain ids 0..101 fit the DDS port ranges; 0 is every user's default.
DOMAINS = range(1, 102)
LEASES = pathlib.Path(tempfile.gettempdir()) / 'bike_lean_ros-test-domains'
_next = itertools.count(os.getpid())      # where this session starts looking
_held = {}                                 # domain -> file descriptor of its lock


def lease():
    """Return a ROS_DOMAIN_ID that no other test on this machine holds; hold it."""
    LEASES.mkdir(mode=0o777, exist_ok=True)
    start = next(_next)
    for offset in range(len(DOMAINS)):
        domain = DOMAINS[(start + offset) % len(DOMAINS)]
        fd = os.open(LEASES / f'{domain}.lock', os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            continue
        _held[domain] = fd
        return domain
    raise RuntimeError(f'every ROS domain in {DOMAINS} is leased (see {LEASES})')


def release_all():
    """End this session's leases (the tests that held them have stopped their processes)."""
    while _held:
        _, fd = _held.popitem()
        os.close(fd)


def of_this_test():
    """Return the domain this test holds (its first lease), leasing one if it holds none."""
    return next(iter(_held)) if _held else lease()


def ros_env(domain=None, **extra):
    """Return os.environ for processes of one test: its domain, localhost only."""
    domain = of_this_test() if domain is None else domain
    return dict(os.environ, ROS_DOMAIN_ID=str(domain),
                ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', **extra)
