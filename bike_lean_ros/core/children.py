"""
Child processes that end with their parent (Linux: prctl PR_SET_PDEATHSIG; stdlib only).

bringup starts node processes (the markers node, the recorder, per-node nodes) and a fleet
starts bringups, each in a session of its own so that a terminal's Ctrl-C reaches only the
parent, which stops them in order. If the parent itself is killed (SIGKILL), it cannot: then
the kernel sends each child SIGTERM, which every node takes as a stop (the recorder closes
its bag), so that no process is left behind.
"""

import ctypes
import os
import signal

PR_SET_PDEATHSIG = 1


def die_with_parent():
    """Return a Popen preexec_fn: SIGTERM to the child when the parent that started it dies."""
    parent = os.getpid()

    def preexec():
        try:
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
        except (OSError, AttributeError):    # not Linux: the parent's own stop remains
            return
        if os.getppid() != parent:           # the parent died before the prctl
            os.kill(os.getpid(), signal.SIGTERM)
    return preexec
