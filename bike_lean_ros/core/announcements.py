"""
Recorders that say they are there, for a plant that starts after them.

A recorder started on its own before the graph (`ros2 run bike_lean_ros recorder`) must get
tick 0, but a participant that starts later sometimes discovers one that was already there
only seconds later (Fast DDS), after a lockstep plant has ticked on. So a recorder also
says it is there out of band: one file per recorder in a directory of this machine's user
(`directory()`), named by its ROS domain, its namespace and its process. A plant that
starts counts the recorders announced for its domain and namespace (`announced`) and waits
for their subscriptions as for its run's own members (`ros/plant_gate.py`), within its
`start_timeout`. An entry whose process is gone (killed, not withdrawn) is removed by
the next reader, and an entry whose process id was taken by another process does not
count: each entry holds its process's start time.

ROS-free, standard library only.
"""

import os
import pathlib
import tempfile


def directory():
    """Return the directory of the announcements of this user on this machine."""
    base = os.environ.get('XDG_RUNTIME_DIR') or tempfile.gettempdir()
    return pathlib.Path(base) / f'bike_lean_ros-{os.getuid()}' / 'recorders'


def _name(domain, namespace, pid):
    # A namespace is /-separated ROS names: letters, digits and underscores.
    return f'{int(domain)}{namespace.replace("/", "+")}+{pid}'


def started(pid):
    """Return the start time of process `pid` as the kernel tells it ('' if unknown)."""
    try:
        stat = pathlib.Path(f'/proc/{pid}/stat').read_text()
    except OSError:
        return ''
    return stat.rsplit(')', 1)[-1].split()[19]   # field 22: starttime, in clock ticks


def alive(pid, start):
    """Return whether process `pid` runs and is the one that started at `start`."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    return started(pid) == start


def announce(domain, namespace, pid=None):
    """Say that the recorder in process `pid` (this one) records `namespace` of `domain`."""
    pid = os.getpid() if pid is None else pid
    folder = directory()
    folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    path = folder / _name(domain, namespace, pid)
    path.write_text(started(pid))
    return path


def withdraw(path):
    """Remove an announcement (it may be gone already)."""
    try:
        pathlib.Path(path).unlink()
    except OSError:              # gone already, or not ours to remove: it no longer counts
        pass


def announced(domain, namespace):
    """Return how many live recorders are announced for `namespace` of `domain`."""
    prefix = _name(domain, namespace, '')
    try:
        entries = [p for p in directory().iterdir() if p.name.startswith(prefix)]
    except OSError:              # none announced yet: no directory
        return 0
    count = 0
    for path in entries:
        pid = path.name[len(prefix):]
        try:
            start = path.read_text()
        except OSError:          # withdrawn meanwhile
            continue
        if pid.isdigit() and alive(int(pid), start):
            count += 1
        elif pid.isdigit():
            withdraw(path)       # its process is gone without withdrawing it
    return count
