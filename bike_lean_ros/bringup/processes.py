"""
The nodes of a run that are processes of their own: how bringup stops them.

A child runs in a session of its own (a Ctrl-C at the terminal reaches bringup only, which
ends the run first) and dies with bringup (`core/children.die_with_parent`). Stopping is
SIGINT (a node drains and closes, the recorder writes its bag), then SIGTERM and SIGKILL
for the stubborn.
"""

import signal
import subprocess
import time


def signal_children(children, sig=signal.SIGINT):
    """Send `sig` to every child still running (stop_children then waits for them)."""
    for p in children.values():
        if p.poll() is None:
            try:
                p.send_signal(sig)
            except ProcessLookupError:
                pass


def stop_children(children, timeout=5.0, signalled=False):
    """
    SIGINT every child still running, then SIGTERM and SIGKILL the stubborn ones.

    `signalled`: `signal_children` has sent the SIGINT already (a second one would ask a
    node to stop at once, without draining).
    """
    for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
        alive = [p for p in children.values() if p.poll() is None]
        if not alive:
            return
        if not (signalled and sig == signal.SIGINT):
            signal_children({p.pid: p for p in alive}, sig)
        deadline = time.monotonic() + wait
        for p in alive:
            try:
                p.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
