"""
Start graph processes for tests and talk to them from a probe node, as a user would.

Every process gets its own ROS_DOMAIN_ID (one per test, leased: test/domains.py), discovery
on localhost only, its own process group, and is stopped by its process id when the test
ends.
"""

import pathlib
import signal
import subprocess
import sys
import time

import domains
import pids
import rclpy
from rclpy.experimental import EventsExecutor

ROOT = pathlib.Path(__file__).resolve().parents[1]


class Graph:
    """Processes of one test, all in one ROS domain, and a probe node in that domain."""

    def __init__(self, tmp_path):
        self.domain = domains.lease()
        self.env = domains.ros_env(self.domain, PYTHONUNBUFFERED='1',
                                   RCUTILS_LOGGING_BUFFERED_STREAM='0')
        self.tmp_path = tmp_path
        self.processes = {}
        self.logs = {}
        self.holders = []       # (context, node): participant IDs held (hold_participant_id)
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=self.domain)
        self.node = rclpy.create_node('test_probe', context=self.context)
        # The nodes' executor (C++): a probe on rclpy's Python executor took a third of the
        # graph's CPU to keep up with three per-tick topics, and on a loaded machine fell
        # behind a lockstep run by more than the publishers' history (ticks lost to it).
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)

    def start(self, name, module, *ros_args, namespace='', args=()):
        """Start `python -m <module> [args] --ros-args <ros_args>` as process `name`."""
        command = [sys.executable, '-m', module, *args]
        if ros_args or namespace:
            command.append('--ros-args')
            command += list(ros_args)
            if namespace:
                command += ['-r', f'__ns:={namespace}']
        log = open(self.tmp_path / f'{name}.log', 'a')   # a restarted node adds to it
        self.logs[name] = self.tmp_path / f'{name}.log'
        self.processes[name] = subprocess.Popen(command, cwd=ROOT, env=self.env,
                                                stdout=log, stderr=subprocess.STDOUT,
                                                start_new_session=True)
        log.close()
        return self.processes[name]

    def start_node(self, node, *ros_args, namespace='', executor='events'):
        """Start one of the package's nodes with the package's parameter files."""
        params = []
        for name in dict.fromkeys(('bicycle.yaml', 'controller.yaml', f'{node}.yaml')):
            path = ROOT / 'config' / name
            if path.is_file():
                params += ['--params-file', str(path)]
        return self.start(f'{node}{namespace.replace("/", "_")}',
                          f'bike_lean_ros.ros.nodes.{node}', *params, *ros_args,
                          namespace=namespace,
                          args=('--executor', executor))

    def wait_matched(self, *publishers, seconds=30):
        """Spin until each probe publisher has matched a subscriber; return whether it did."""
        return self.spin(seconds, until=lambda: all(p.get_subscription_count() >= 1
                                                    for p in publishers))

    def call(self, service_type, name, request, seconds=60, attempts=3):
        """
        Call a service of the graph from the probe and return its response.

        The client sees the service once it has matched the server; the server may not have
        matched the client's response reader yet when it answers (rmw_fastrtps waits for it
        the response writer's max_blocking_time, 100 ms, which a loaded machine can exceed;
        rclpy then warns `failed to send response (timeout)`), and the response is lost: a
        request unanswered for `seconds / attempts` is sent again, as `ros2 service call` run
        again would. The requests of these tests may come twice: setting a parameter to the value
        it has, pausing a paused plant, describing a parameter. One that must not (a reset)
        goes through a client made before its server starts, matched long before the call.
        """
        client = self.node.create_client(service_type, name)
        try:
            assert client.wait_for_service(timeout_sec=seconds), name
            for _ in range(attempts):
                future = client.call_async(request)
                if self.spin(seconds / attempts, until=future.done):
                    return future.result()
                client.remove_pending_request(future)
            raise AssertionError(f'{name}: no response to {attempts} requests')
        finally:
            self.node.destroy_client(client)

    def set_parameter(self, node, name, value):
        """Set one parameter with the node's set_parameters service (as `ros2 param set`)."""
        from rclpy.parameter import Parameter
        from rcl_interfaces.srv import SetParameters
        request = SetParameters.Request(
            parameters=[Parameter(name, value=value).to_parameter_msg()])
        return self.call(SetParameters, f'{node}/set_parameters', request).results[0]

    def get_parameter(self, node, name):
        """Return one parameter's value with the node's get_parameters service."""
        import rcl_interfaces.msg
        from rclpy.parameter import Parameter
        from rcl_interfaces.srv import GetParameters
        response = self.call(GetParameters, f'{node}/get_parameters',
                             GetParameters.Request(names=[name]))
        return Parameter.from_parameter_msg(
            rcl_interfaces.msg.Parameter(name=name, value=response.values[0])).value

    def log(self, name):
        """Return what process `name` printed so far."""
        return self.logs[name].read_text()

    def spin(self, seconds, until=None):
        """Spin the probe for up to `seconds`, or until `until()` is true; return until()."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.02)
            if until is not None and until():
                return True
        return until() if until is not None else None

    def kill(self, name, sig=signal.SIGKILL):
        """
        Send a signal to process `name` and wait for it.

        After a SIGKILL a node of this process takes the dead one's participant ID for the
        rest of the test (`hold_participant_id`), so that the node started next gets one of
        its own.
        """
        process = self.processes[name]
        process.send_signal(sig)
        process.wait(10)
        if sig == signal.SIGKILL:
            self.hold_participant_id()

    def hold_participant_id(self):
        """
        Take the lowest free Fast DDS participant ID of the domain with an idle node.

        A SIGKILLed process leaves its shared-memory port behind, and the participant that
        starts next takes its ID (the lowest free one), and so that port. Fast DDS 2.14 then
        resets the port's segment, and a process that sent to the dead one can go on writing
        into the old segment for good (eProsima/Fast-DDS issue 5053; here once in 300
        restarts): the new participant never hears it (docs/robustness.md). Held
        here, the ID goes to a node that takes no topic of the graph.
        """
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=self.domain)
        self.holders.append((context, rclpy.create_node(
            f'test_id_holder_{len(self.holders)}', context=context)))

    def stop(self):
        """Stop every process by its id (SIGINT, then SIGKILL) and the probe."""
        for process in self.processes.values():
            if process.poll() is None:
                process.send_signal(signal.SIGINT)     # all at once; then wait for each
        for process in self.processes.values():
            pids.stop(process)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        for context, node in self.holders:
            node.destroy_node()
            rclpy.try_shutdown(context=context)
