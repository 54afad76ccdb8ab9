"""
Stopping what a test started, by process id: one helper for every test.

`stop(process)` asks with SIGINT, as a user's Ctrl-C does, waits, then kills the process
and the children it started (found before the signal, since a dying parent hands them to
init), and reaps it so that no zombie stays behind. `children(pid)` and `alive(pid)` are
what the tests use to check that nothing is left.
"""

import contextlib
import os
import signal
import subprocess
import time


def children(pid):
    """Return the process ids whose parent is `pid`."""
    out = subprocess.run(['ps', '-o', 'pid=', '--ppid', str(pid)], capture_output=True,
                         text=True).stdout
    return [int(p) for p in out.split()]


def alive(pid):
    """Whether process `pid` exists and is not a zombie."""
    try:
        with open(f'/proc/{pid}/stat') as stat:
            return stat.read().rsplit(')', 1)[1].split()[0] != 'Z'
    except (OSError, IndexError):
        return False


def kill(ids):
    """SIGKILL each of the process ids `ids` that is still alive."""
    for pid in ids:
        if alive(pid):
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)


def stop(process, grace=10.0, first=signal.SIGINT):
    """
    Stop a Popen by its id: `first` (SIGINT), up to `grace` s, then SIGKILL; reap it.

    Returns what the process still had to say on its pipes (stdout, stderr) if it has any,
    else (None, None). Its own children are killed too if they outlive it.
    """
    left = children(process.pid)
    out = err = None
    if process.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            process.send_signal(first)
    try:
        out, err = process.communicate(timeout=grace)
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL) if _leads_group(process) else process.kill()
        out, err = process.communicate(timeout=10)
    deadline = time.monotonic() + 5.0
    while any(alive(p) for p in left) and time.monotonic() < deadline:
        time.sleep(0.05)
    kill(left)
    return out, err


def _leads_group(process):
    """Whether the process leads its own process group (started with start_new_session)."""
    try:
        return os.getpgid(process.pid) == process.pid
    except ProcessLookupError:
        return False
