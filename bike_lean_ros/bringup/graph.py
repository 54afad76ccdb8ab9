"""
The nodes of one run: built in bringup's process or spawned, followed, ended, stopped.

`Graph(run)` starts the recorder and the markers node as processes of their own, the run's
nodes in this process on one executor (a component container's way) or as processes
(`--processes per-node`), and the monitor's node; `finish` ends a run stopped early at the
plant's current tick and waits for its last reports, `catch_up` for the recorder to have
every tick, `stop` stops the children (the recorder last) and `teardown` destroys what is
left. Which node gets what is `bringup/arguments.py`'s.
"""

import os
import subprocess
import sys
import time

from bike_lean_ros.bringup import arguments, path_run, processes
from bike_lean_ros.bringup.monitor import Monitor
from bike_lean_ros.core import graph
from bike_lean_ros.core.children import die_with_parent

# [s wall] at most, at the end of a recorded run, for the recorder to have every tick: longer
# than the heartbeat period after which a reliable writer repairs a lost message (the graph's
# Fast DDS profile: 20 ms; Fast DDS's default, under a profile of the user's own: 3 s).
CATCH_UP = 4.0
# [s wall] at most, after a signal, for the plant to end the run at its current tick and for
# the last reports of that tick to come (the summary's figures are then the last tick's).
FINISH = 3.0


class Graph:
    """The nodes of one run, in this process or in processes of their own."""

    path_publisher = None     # bringup --path: the latched publisher of the path

    def __init__(self, run):
        self.args = run         # the RunDescription: never changed
        self.params_dir = run.params
        self.children = {}      # name -> Popen (per-node nodes, the recorder)
        self.nodes = {}         # name -> Node built here
        self.context = self.executor = self.monitor = None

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
        rclpy.init(args=arguments.graph_arguments(args.namespace), context=self.context,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.executor = runtime.make_executor(args.executor, self.context)
        # The monitor's node first: the participant discovers the graph already there
        # beside the other nodes' imports and construction (the plant's start gate counts
        # its settle from here). The plant last: what it sees of the graph is then whole.
        monitor = runtime.discovering_node('bringup_monitor', self.context)
        for node in sorted(arguments.node_list(self.args), key=lambda name: name == 'plant'):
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
            context=self.context, cli_args=arguments.node_arguments(
                node, self.params_dir, self.args.mode, self.args.scenario,
                arguments.extra(self.args, node)))
        self.nodes[node] = built
        self.executor.add_node(built)

    def spawn(self, node):
        """Start one node in a process of its own (own session: bringup stops it)."""
        args = self.args
        command = [sys.executable, '-m', graph.NODES[node].module, '--executor',
                   args.executor] + arguments.graph_arguments(args.namespace) + \
            arguments.node_arguments(node, self.params_dir, args.mode, args.scenario,
                                     arguments.extra(args, node))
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
        processes.signal_children(others)
        # A child's drain ends as soon as the publishers it follows are gone (core/drain.py);
        # the nodes themselves go in `teardown`, once the run has said what it did.
        with runtime.teardown():
            for node in self.nodes.values():
                for publisher in list(node.publishers):
                    node.destroy_publisher(publisher)
        processes.stop_children(others, signalled=True)
        processes.stop_children(self.children)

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
