"""
bringup's entry point: check the options, start the graph, follow it, stop it, summarize.

`main(argv)` returns the exit status (tests call it in-process); `entry` is the executable
(`bike-lean-bringup`, `ros2 run bike_lean_ros bringup`, `python -m bike_lean_ros.bringup`),
which ends the process at once once it has cleaned up (core/quick_exit.py). The package's
docstring (`bike_lean_ros/bringup/__init__.py`) says what a run is.
"""

import faulthandler
import signal
import sys
import time

from bike_lean_ros.bringup import arguments, live_view, options
from bike_lean_ros.bringup.graph import Graph
from bike_lean_ros.core import blas
from bike_lean_ros.core.errors import EXIT_BAD_INPUT, EXIT_FAILURE, EXIT_FELL, \
    EXIT_STALLED
from bike_lean_ros.core.quick_exit import exit_now
from bike_lean_ros.model.parameters import ParameterError

CHECK_PERIOD = 0.02   # [s wall] how often the run's end, a dead node and progress are looked at
EXTERNAL_HINT = ('start one beside bringup, e.g. `python examples/pd_lean_controller.py` '
                 '(docs/your-controller.md)')


def follow(graph, args, stop, start):
    """Spin until the run ends, a node dies or a signal comes; return the exit status."""
    monitor = graph.monitor
    tty = sys.stderr.isatty() and not args.quiet
    last_print = 0.0
    while not stop:
        until = time.monotonic() + CHECK_PERIOD
        while time.monotonic() < until and not stop:
            graph.spin_once(0.05)
        dead = graph.dead()
        if dead:
            # A plant that stopped for another graph said why in its last report.
            deadline = time.monotonic() + 0.5
            while dead[0] == 'plant' and not monitor.spoiled and time.monotonic() < deadline:
                graph.spin_once(0.05)
            print(f'\nbringup: error: node {dead[0]} exited with status {dead[1]}; '
                  'stopping the graph', file=sys.stderr)
            if args.external and dead[0] == 'plant' and not monitor.plant.ticks:
                print(f'bringup: no controller appeared: {EXTERNAL_HINT}', file=sys.stderr)
            return EXIT_FAILURE
        if monitor.finished():      # at --duration, or the end a replay or a user set
            break
        if monitor.spoiled:
            print(f'\nbringup: error: {monitor.namespace}/plant: {monitor.spoiled}',
                  file=sys.stderr)
            return EXIT_FAILURE
        now = time.monotonic()
        stalled = monitor.check_stall(now)
        if stalled:
            print(('\n' if tty else '') + stalled, file=sys.stderr, flush=True)
        if tty and now - last_print > 0.5:
            print('\r' + monitor.progress(now - start), end='', file=sys.stderr, flush=True)
            last_print = now
    if tty:
        print(file=sys.stderr)
    return 0


def recording_note(path, plant, one_line):
    """Return what the closed bag lacks of the plant's ticks, for the summary."""
    from bike_lean_ros.analysis import bags
    started = not plant.message.startswith(('waiting', 'starting'))
    try:
        lost = bags.lost_text(bags.lost_ticks(path, plant.ticks + 1 if started else 0))
    except bags.BagError as error:
        lost = str(error)
    if one_line:
        return f', recorded ticks lost {lost}'
    return f'\n  recorded ticks lost {lost:>10}  (of clock, joint_states, odom, in {path})'


def main(argv=None):
    """Run the graph; returns the exit status."""
    blas.single_threaded()   # before the nodes load numpy
    # `kill -USR1 PID` prints the stack of each thread: where a graph that does not stop
    # hangs (a fleet asks its stuck bicycles so before it kills them).
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    from bike_lean_ros.ros.runtime import StopFlag
    stop = StopFlag()      # from here on a signal only asks the loops to stop
    start = time.monotonic()
    args = options.build_parser().parse_args(argv)
    try:
        args = options.describe(args)
        view = live_view.start(args, args.params, arguments.graph_arguments(args.namespace))
    except ParameterError as error:
        print(f'bringup: error: {error}', file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.fleet_bicycles:
        from bike_lean_ros.bringup import fleet
        return live_view.hold(view, stop, fleet.run(args, stop))
    if args.external:
        print(f'bringup: --controller external: the plant holds time at 0 until your '
              f'controller publishes torque_cmd; {EXTERNAL_HINT}', file=sys.stderr, flush=True)
    graph = Graph(args)
    try:
        status = run_graph(graph, args, stop, start)
    finally:
        graph.teardown()      # after the summary: a middleware hang in it ends the process
    return live_view.hold(view, stop, status)


def run_graph(graph, args, stop, start):
    """Start the graph, follow it, stop it and print its summary; return the exit status."""
    status = 0
    try:
        from bike_lean_ros.ros import runtime
        try:
            graph.start()
        except (ParameterError, *runtime.rcl_errors()) as error:
            print(f'bringup: error: {runtime.ros_error_line(error)}', file=sys.stderr)
            return EXIT_BAD_INPUT
        status = follow(graph, args, stop, start)
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        monitor = graph.monitor
        if status == 0:
            graph.finish()
        report = monitor and (monitor.summary_line if args.summary_line else monitor.summary)
        summary = report(time.monotonic() - start) if monitor else None
        graph.stop()
    if summary and args.record:
        summary += recording_note(args.record, monitor.plant, args.summary_line)
    if summary:
        print(summary, flush=True)
    if status == 0 and args.fail_on_fall and monitor.fell() is not None:
        status = EXIT_FELL
    elif status == 0 and args.fail_on_stall and monitor.stall_count()[0]:
        status = EXIT_STALLED
    return status


def entry():
    """Run bringup as its executable: main, then end the process at once (core/quick_exit.py)."""
    exit_now(main())


if __name__ == '__main__':
    entry()
