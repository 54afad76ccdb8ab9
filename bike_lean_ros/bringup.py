"""
Start the whole graph (plant, controller, reference) and follow it to a summary.

`launch` is not on the package index, so this script does its job. By default the three
nodes run in this one process on one executor, as an rclcpp component container runs its
components (`--processes one`); `--processes per-node` starts each as `python -m
bike_lean_ros.ros.nodes.<node>`. Either way every node gets `--ros-args --params-file
<params>/bicycle.yaml --params-file <params>/controller.yaml --params-file
<params>/<node>.yaml -p time_mode:=<mode>`, under the namespace given.

A monitor node follows the plant's and the controller's diagnostics (1 Hz and on change:
it is not on the per-tick path) for the progress line and the summary; the run ends when the
plant reports that its last tick (`--duration`) was answered. SIGINT or SIGTERM stops every
node and exits 0; a node that dies stops the rest and exits 1 naming it; `--fail-on-fall`
exits 3 if the bicycle fell. `--record PATH` also runs the recorder node in a process of its
own (a rosbag2 bag at PATH, stopped last so that it keeps all the others sent);
`--no-reference` leaves the references to another publisher (`bike-lean replay`).
`--controller MODE` selects the controller's mode (`external`: no controller node, yours
answers: docs/your-controller.md); `--path FILE` runs the path_follower in
place of the reference node (`ros/path_run.py`). The markers node (`markers`,
visualization_msgs/MarkerArray) always runs in a process of its own, so that its two
subscriptions per tick stay off the graph's interpreter (`--no-markers`: not at all).
`--bicycles N` / `--fleet FILE` run a fleet (`ros/fleet.py`).
"""

import argparse
import faulthandler
import os
import signal
import subprocess
import sys
import time

from bike_lean_ros.core import blas, graph, names, paths, topics
from bike_lean_ros.core.arguments import Parser
from bike_lean_ros.core.children import die_with_parent
from bike_lean_ros.core.errors import EXIT_BAD_INPUT, EXIT_FAILURE, EXIT_FELL, \
    EXIT_STALLED
from bike_lean_ros.core.quick_exit import exit_now
from bike_lean_ros.model.parameters import ParameterError
from bike_lean_ros.ros import bicycle_choice, path_run, plant_gate, view_run
from bike_lean_ros.ros.monitor import DEFAULT_STALL_TIMEOUT, Monitor

CHECK_PERIOD = 0.02   # [s wall] how often the run's end, a dead node and progress are looked at
# [s wall] at most, at the end of a recorded run, for the recorder to have every tick: longer
# than the heartbeat period after which a reliable writer repairs a lost message (the graph's
# Fast DDS profile: 20 ms; Fast DDS's default, under a profile of the user's own: 3 s).
CATCH_UP = 4.0
# [s wall] at most, after a signal, for the plant to end the run at its current tick and for
# the last reports of that tick to come (the summary's figures are then the last tick's).
FINISH = 3.0
EXTERNAL_HINT = ('start one beside bringup, e.g. `python examples/pd_lean_controller.py` '
                 '(docs/your-controller.md)')


def node_arguments(node, params_dir, mode, scenario, extra=()):
    """Return the node's own ROS arguments: params files, time mode, scenario, extras."""
    arguments = ['--ros-args']
    for name in dict.fromkeys(('bicycle.yaml', 'controller.yaml', f'{node}.yaml')):
        path = params_dir / name
        if path.is_file():
            arguments += ['--params-file', str(path)]
    arguments += ['-p', f'time_mode:={mode}']
    if scenario and node in ('plant', 'reference'):
        arguments += ['-p', f'scenario:={scenario}']
    return arguments + list(extra)


def graph_arguments(namespace):
    """ROS arguments of every node of the graph: its namespace, its relative clock."""
    arguments = ['--ros-args', '-r', '/clock:=clock']
    return arguments + (['-r', f'__ns:={namespace}'] if namespace else [])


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


def build_parser():
    """Return the argument parser of bringup."""
    parser = Parser(prog='bringup', description=__doc__.splitlines()[1])   # one-line errors
    parser.add_argument('--mode', choices=names.TIME_MODES, default='paced',
                        help='paced: lockstep paced to the wall clock (default); lockstep: '
                        'deterministic, as fast as the machine allows; realtime: wall-clock '
                        'ticks with the latest command (late commands give zero torque)')
    parser.add_argument('--duration', type=float, default=None,
                        help='stop after this simulated time [s] (default: the end of --scenario, '
                        'else run until Ctrl-C)')
    parser.add_argument('--scenario', default='',
                        help='scenario file for the reference node and the initial state '
                        '(default config/scenarios/paper.yaml)')
    parser.add_argument('--namespace', default='', help='ROS namespace of the graph')
    parser.add_argument('--params', default=str(paths.config_dir()),
                        help='directory of bicycle.yaml, controller.yaml, plant.yaml, '
                        'reference.yaml (default: the package config)')
    parser.add_argument('--processes', choices=names.PROCESS_LAYOUTS, default='one',
                        help='one: every node in this process on one executor (default); '
                        'per-node: a process per node')
    parser.add_argument('--executor', choices=names.EXECUTORS, default='events',
                        help='events: rclpy EventsExecutor (default); single: '
                        'SingleThreadedExecutor')
    parser.add_argument('--record', metavar='PATH', default='',
                        help='also record every topic into a rosbag2 bag (MCAP) at PATH, '
                        'which must not exist')
    parser.add_argument('--controller', metavar='MODE', default='',
                        help='controller mode: lqr, lqi, scheduled, lean_steer or steer '
                        "(default: controller.yaml's; lean_steer with --path); external: "
                        'no controller node, your own publishes torque_cmd')
    parser.add_argument('--path', metavar='FILE', default='',
                        help='follow this path file (config/paths/*.yaml): the path_follower '
                        'node in place of the reference node, the path published on `path`')
    parser.add_argument('--no-reference', action='store_true',
                        help='do not start the reference node (e.g. for bike-lean replay)')
    parser.add_argument('--no-markers', action='store_true',
                        help='do not start the markers node (visualization_msgs/MarkerArray '
                        'on markers, for RViz and Foxglove)')
    parser.add_argument('--fail-on-fall', action='store_true',
                        help=f'exit {EXIT_FELL} if the bicycle fell')
    parser.add_argument('--stall-timeout', metavar='S', type=float,
                        default=DEFAULT_STALL_TIMEOUT,
                        help='wall seconds of simulation time standing still (neither paused '
                        f'nor finished) that count as a stall (default {DEFAULT_STALL_TIMEOUT:g})')
    parser.add_argument('--fail-on-stall', action='store_true',
                        help=f'exit {EXIT_STALLED} if the plant stalled')
    parser.add_argument('--quiet', action='store_true', help='no progress line')
    parser.add_argument('--bicycles', metavar='N', default=None,
                        help='a fleet: N graphs under the namespaces bike0 ... bike{N-1}, '
                        'a process each (default with --fleet: every bicycle of the file)')
    parser.add_argument('--fleet', metavar='FILE', default='',
                        help="the fleet's bicycles: scenario and initial state of each "
                        '(YAML, e.g. config/fleets/three.yaml)')
    parser.add_argument('--summary-line', action='store_true', help=argparse.SUPPRESS)
    bicycle_choice.add_arguments(parser)
    view_run.add_arguments(parser)
    return parser


def check_arguments(args):
    """Check every option before any node starts: the RunDescription (ParameterError)."""
    from bike_lean_ros.ros.run_description import describe
    return describe(args)


class Graph:
    """The nodes of one run, in this process or in processes of their own."""

    path_publisher = None     # bringup --path: the latched publisher of the path

    def __init__(self, run):
        self.args = run         # the RunDescription: never changed
        self.params_dir = run.params
        self.children = {}      # name -> Popen (per-node nodes, the recorder)
        self.nodes = {}         # name -> Node built here
        self.context = self.executor = self.monitor = None

    def node_list(self):
        args = self.args
        if args.path:
            return ('plant', 'controller', 'path_follower')
        return tuple(n for n in graph.RUN if not (n == 'reference' and args.no_reference)
                     and not (n == 'controller' and args.external))

    def recorder_waits(self):
        """
        Return the topics whose publishers the run's recorder sees before the states.

        Every recorded topic that the run's nodes (with --controller external, yours in the
        controller's place) publish from their start, by the graph's table, but the states
        themselves: subscribed last, so that the bag has everything of tick 0.
        """
        args = self.args
        nodes = [*self.node_list(), *(['controller'] if args.external else []),
                 *([] if args.no_markers else ['markers'])]
        waits = {endpoint.topic for name in nodes for endpoint in graph.NODES[name].publishes
                 if endpoint.when in ('', args.mode)}
        return sorted(waits & set(topics.RECORDED) - {'joint_states', 'odom'})

    def extra(self, node):
        """Return the arguments that the run gives `node` (the plant's: its own rules)."""
        args = self.args
        if node == 'plant':
            return plant_gate.arguments(args)
        if node == 'recorder':
            return ['-p', f'path:={args.record}', '-p',
                    f'wait_for:={",".join(self.recorder_waits())}',
                    '-p', 'announce:=false']
        if node in ('controller', 'path_follower') and args.path:
            return path_run.node_arguments(node, args)
        return ['-p', f'mode:={args.controller}'] if node == 'controller' and args.controller \
            else []

    def start(self):
        """Start the recorder and the nodes; build the monitor (and the nodes, if here)."""
        import rclpy
        from rclpy.signals import SignalHandlerOptions
        from bike_lean_ros.ros import runtime
        args = self.args
        runtime.dds_profile()       # before the children start: they inherit it
        runtime.light_type_supports()
        if args.record:
            self.spawn('recorder')
        if not args.no_markers:     # off the graph's process: its GIL stays the ticks'
            self.spawn('markers')
        self.context = rclpy.Context()
        rclpy.init(args=graph_arguments(args.namespace), context=self.context,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.executor = runtime.make_executor(args.executor, self.context)
        # The monitor's node first: the participant discovers the graph already there
        # beside the other nodes' imports and construction (the plant's start gate counts
        # its settle from here). The plant last: what it sees of the graph is then whole.
        monitor = runtime.discovering_node('bringup_monitor', self.context)
        for node in sorted(self.node_list(), key=lambda name: name == 'plant'):
            if args.processes == 'one':
                self.build(node)
            else:
                self.spawn(node)
        self.monitor = Monitor(monitor, args.stall_timeout, external=args.external)
        if args.record:
            self.monitor.follow_recorder()
        self.executor.add_node(monitor)
        if args.path:
            self.path_publisher = path_run.publish_path(monitor, args.path_data)

    def build(self, node):
        """Build one node in this process, with its own arguments (a component)."""
        import importlib
        entry = graph.NODES[node]
        built = getattr(importlib.import_module(entry.module), entry.node_class)(
            context=self.context, cli_args=node_arguments(
                node, self.params_dir, self.args.mode, self.args.scenario, self.extra(node)))
        self.nodes[node] = built
        self.executor.add_node(built)

    def spawn(self, node):
        """Start one node in a process of its own (own session: bringup stops it)."""
        args = self.args
        command = [sys.executable, '-m', graph.NODES[node].module, '--executor',
                   args.executor] + graph_arguments(args.namespace) + node_arguments(
                       node, self.params_dir, args.mode, args.scenario, self.extra(node))
        self.children[node] = subprocess.Popen(command, start_new_session=True,
                                               env=dict(os.environ),
                                               preexec_fn=die_with_parent())

    def dead(self):
        """Return (name, status) of a node that stopped, or None."""
        for name, process in self.children.items():
            if process.poll() is not None:
                return name, process.returncode
        for name, node in self.nodes.items():
            if node.exit_status is not None:
                return name, node.exit_status
        return None

    def spin_once(self, timeout):
        self.executor.spin_once(timeout_sec=timeout)

    def catch_up(self):
        """
        Wait, when recording, until the recorder has every tick the plant published.

        A message that DDS lost on the way (a starved recorder's receive buffer) holds back
        the reliable reader's later ones until the writer's next heartbeat repairs it, so a
        run that ends then would lose its tail. The graph's own nodes stop taking part (no
        more ticks); the monitor alone spins, for CATCH_UP seconds at most.
        """
        if not self.args.record or self.monitor is None or self.executor is None:
            return
        plant = self.nodes.get('plant')
        last = plant.ticker.stamp_ns if plant is not None else self.monitor.plant.stamp
        for node in self.nodes.values():
            self.executor.remove_node(node)
        deadline = time.monotonic() + CATCH_UP
        while (self.monitor.recorded < last and time.monotonic() < deadline
               and self.children['recorder'].poll() is None):
            self.executor.spin_once(timeout_sec=0.05)

    def finish(self):
        """
        End a run stopped early (a signal) at the plant's current tick; wait for its reports.

        The plant's live end_time is set to the time it reported last: a time already past
        ends the run at the current tick (`Ticker.end_at`), which is then answered and, when
        recording, written like any last tick. The monitor spins, FINISH seconds at most,
        until the plant reports it finished and the controller its answer to it. Return
        whether that came (else the summary has the last reports, as they are).
        """
        monitor = self.monitor
        if (monitor is None or monitor.finished() or monitor.spoiled
                or not monitor.started()):
            return monitor is not None and monitor.finished()
        from rclpy.parameter import Parameter
        end = Parameter('end_time', Parameter.Type.DOUBLE, max(monitor.sim_time(), 1e-9))
        plant = self.nodes.get('plant')
        deadline = time.monotonic() + FINISH
        if plant is not None:
            plant.set_parameters([end])
        else:
            from rclpy.parameter_client import AsyncParameterClient
            client = AsyncParameterClient(monitor.node, 'plant')
            if not client.services_are_ready():
                self.executor.spin_once(timeout_sec=0.05)
            future = client.set_parameters([end])
            while not future.done() and time.monotonic() < deadline:
                self.executor.spin_once(timeout_sec=0.02)
        while not monitor.finished() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.02)
        return monitor.finished()

    def stop(self):
        """Stop the children, the recorder last (it keeps what the others sent)."""
        from bike_lean_ros.ros import runtime
        self.catch_up()
        # The last tick's messages reach every subscriber (the recorder, the markers node, a
        # probe in another process) before the nodes go: as long as one has not
        # acknowledged them.
        runtime.flush(self.nodes.values())
        others = {n: p for n, p in self.children.items() if n != 'recorder'}
        signal_children(others)
        # A child's drain ends as soon as the publishers it follows are gone (core/drain.py);
        # the nodes themselves go in `teardown`, once the run has said what it did.
        with runtime.teardown():
            for node in self.nodes.values():
                for publisher in list(node.publishers):
                    node.destroy_publisher(publisher)
        stop_children(others, signalled=True)
        stop_children(self.children)

    def teardown(self):
        """Destroy the nodes, the executor and the context: the last of a run (bounded)."""
        from bike_lean_ros.ros import runtime
        with runtime.teardown():
            for node in self.nodes.values():
                node.destroy_node()
            if self.executor is not None:
                self.executor.shutdown()
            if self.monitor is not None:
                self.monitor.node.destroy_node()
            if self.context is not None:
                self.context.try_shutdown()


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
    args = build_parser().parse_args(argv)
    try:
        args = check_arguments(args)
        view = view_run.start(args, args.params, graph_arguments(args.namespace))
    except ParameterError as error:
        print(f'bringup: error: {error}', file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.fleet_bicycles:
        from bike_lean_ros.ros import fleet
        return view_run.hold(view, stop, fleet.run(args, stop))
    if args.external:
        print(f'bringup: --controller external: the plant holds time at 0 until your '
              f'controller publishes torque_cmd; {EXTERNAL_HINT}', file=sys.stderr, flush=True)
    graph = Graph(args)
    try:
        status = run_graph(graph, args, stop, start)
    finally:
        graph.teardown()      # after the summary: a middleware hang in it ends the process
    return view_run.hold(view, stop, status)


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
