"""
End a command's process at once once it has cleaned up: no interpreter teardown.

A node process or bringup has stopped its nodes, shut down its ROS context and waited for
its children when its `main` returns; what is left is the interpreter's own finalization
(modules, the middleware's and numba's libraries, garbage), which costs a run about 0.7 s of
wall time (measured on this project's 2-core machine) and does nothing the run needs. The
entry points (`ros/executables.py`, each node's `__main__`) end through `exit_now`; `main`
itself returns, so that tests call it in-process.
"""

import os
import signal
import sys


def exit_now(status):
    """Flush stdout and stderr, then end the process with `status` (an int or None)."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError, AttributeError):   # closed, or a broken pipe
            pass
    os._exit(0 if status is None else int(status))


def quiet_interrupt():
    """
    Make SIGINT end this process at once with status 0 until a node takes signals over.

    A node process takes SIGINT as a stop once its node is built (ros/runtime.StopFlag). One
    that comes while the node's modules still import (bringup stopping a run it has just
    started, a Ctrl-C right after `ros2 run`) would print KeyboardInterrupt's traceback;
    nothing has started by then that needs cleaning up. A SIGINT the process was started
    ignoring (a background job of a script) stays ignored.
    """
    if signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:
        signal.signal(signal.SIGINT, lambda number, frame: exit_now(0))
