"""Running `bike-lean` as a user does, for the command-line tests."""

import contextlib
import io
import signal
import subprocess
import sys

from conftest import ROOT
import domains

TIMEOUT = 120           # [s] no command of a test may take longer (a hang fails)


def command(*args):
    """Return the argument list that runs `bike-lean ARGS` with this interpreter."""
    return [sys.executable, '-m', 'bike_lean_ros', *map(str, args)]


def ros_env():
    """
    Return the environment of a command (a leased ROS domain, localhost only).

    Only replay starts rclpy; it must stay on this machine and in its own domain.
    """
    return domains.ros_env()


def run(args, **kwargs):
    """Run `bike-lean ARGS` to its end; return the CompletedProcess (text)."""
    return subprocess.run(command(*args), cwd=ROOT, capture_output=True, text=True,
                          timeout=TIMEOUT, env=ros_env(), **kwargs)


def run_in_process(args):
    """
    Run bike-lean's `cli.main(ARGS)` in this process; return a CompletedProcess (text).

    The code the console script and `python -m bike_lean_ros` run, without a Python start
    and its imports (a few milliseconds, not a few tenths of a second): for the many cases
    that end on an argument or file check. argparse's SystemExit is its exit status.
    """
    from bike_lean_ros import cli
    argv = [str(a) for a in args]
    handler = signal.getsignal(signal.SIGINT)
    out, err = io.StringIO(), io.StringIO()
    with contextlib.chdir(ROOT), contextlib.redirect_stdout(out), \
            contextlib.redirect_stderr(err):
        try:
            status = cli.main(argv)
        except SystemExit as stop:
            status = stop.code if isinstance(stop.code, int) else int(stop.code is not None)
    # A command that ends normally leaves this process's SIGINT handler as it found it.
    assert signal.getsignal(signal.SIGINT) is handler, (argv, signal.getsignal(signal.SIGINT))
    return subprocess.CompletedProcess(argv, status, out.getvalue(), err.getvalue())


def write_bag(path, topics):
    """Write a rosbag2 bag (MCAP) with one message per (topic, type, message)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        for i, (topic, msgtype, message) in enumerate(topics):
            connection = writer.add_connection(topic, msgtype, typestore=store)
            writer.write(connection, 1000 + i,
                         bytes(store.serialize_cdr(message, msgtype)))
