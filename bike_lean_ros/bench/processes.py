"""
The benchmark's processes: start and stop by pid, CPU and memory, busy load, a probe node.

And the bare rclpy helpers (HELPER) that are the references of the graph items.
"""

import contextlib
import math
import os
import pathlib
import signal
import subprocess
import sys
import threading
import time

from bike_lean_ros.bench.common import BenchError, GRAPH_NODES
from bike_lean_ros.core import graph, reports
import psutil


# -- processes -----------------------------------------------------------------------------
def ros_env():
    """
    Return the environment of every ROS process of the benchmark (and set ours).

    The bench's own probes take the graph's Fast DDS profile too (`runtime.dds_profile`):
    a graph that starts after a probe hears of it within the probe's next announcement,
    every 250 ms, not 3 s, and the probe sees the run from its first tick.
    """
    from bike_lean_ros.ros import runtime
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', '0')
    runtime.dds_profile(os.environ)
    return dict(os.environ, PYTHONUNBUFFERED='1', RCUTILS_LOGGING_BUFFERED_STREAM='0')


# Every process `start` started: an interrupt stops those still running (stop_started).
_STARTED = []


@contextlib.contextmanager
def interrupts_held():
    """
    Hold a Ctrl-C back inside: the handler it would have met takes it on the way out.

    A KeyboardInterrupt raised inside Popen, after the fork (while it waits for the exec),
    would leave a child running that nobody knows of; held, it comes once the child is in
    _STARTED. Held by a handler of Python's, not by the signal mask, which the child
    would inherit (and keep through the exec: it would not stop on SIGINT).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    came = []
    handler = signal.signal(signal.SIGINT, lambda signum, frame: came.append(frame))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, handler)
        if came and callable(handler):
            handler(signal.SIGINT, came[0])
        elif came and handler == signal.SIG_DFL:
            raise KeyboardInterrupt


def start(command, log_path):
    """Start a process in its own session, output to a log file; see stop_started."""
    with open(log_path, 'ab') as out, interrupts_held():
        process = subprocess.Popen(command, stdout=out, stderr=subprocess.STDOUT,
                                   env=ros_env(), start_new_session=True)
        _STARTED.append(process)
    return process


def stop_started():
    """Stop every process `start` started that still runs: the way out of an interrupt."""
    while _STARTED:
        process = _STARTED.pop()
        if process.poll() is None:
            stop(process)


def stop(process, pids=(), timeout=20.0):
    """Stop a process by its id (SIGINT, then SIGTERM, SIGKILL), then any `pids` left."""
    for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
        if process.poll() is not None:
            break
        with contextlib.suppress(ProcessLookupError):
            process.send_signal(sig)
        with contextlib.suppress(subprocess.TimeoutExpired):
            process.wait(wait)
    for pid in pids:
        for sig in (signal.SIGINT, signal.SIGKILL):
            if not alive(pid):
                break
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, sig)
            deadline = time.monotonic() + 5.0
            while alive(pid) and time.monotonic() < deadline:
                time.sleep(0.05)


def alive(pid):
    """Whether a process exists and is not a zombie."""
    try:
        return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.Error:
        return False


def cpu_seconds(pid):
    """User + system CPU time [s] of a process (nan once gone)."""
    try:
        times = psutil.Process(pid).cpu_times()
    except psutil.Error:
        return math.nan
    return times.user + times.system


def rss_mb(pid):
    """Resident memory [MB] of a process (nan once gone)."""
    try:
        return psutil.Process(pid).memory_info().rss / 2**20
    except psutil.Error:
        return math.nan


def node_pids(bringup, names=GRAPH_NODES, timeout=180.0):
    """Node name -> pid of the node processes that bringup started (its children)."""
    deadline = time.monotonic() + timeout
    found = {}
    modules = {graph.NODES[name].module: name for name in names}
    while time.monotonic() < deadline and bringup.poll() is None:
        try:
            children = psutil.Process(bringup.pid).children()
        except psutil.Error:
            break
        for child in children:
            try:
                command = child.cmdline()
            except psutil.Error:
                continue
            # `python -m bike_lean_ros.ros.nodes.<name> ...`: the module is one argument.
            found.update((modules[arg], child.pid) for arg in command if arg in modules)
        if all(n in found for n in names):
            return found
        time.sleep(0.1)
    raise BenchError(f'bringup did not start its node processes (found {sorted(found)} of '
                     f'{list(names)})')


def tail(path, lines=15):
    """Return the last lines of a log file."""
    try:
        return '\n'.join(pathlib.Path(path).read_text(errors='replace').splitlines()[-lines:])
    except OSError:
        return ''


@contextlib.contextmanager
def busy_processes(count):
    """Run `count` CPU-bound processes (`while True: pass`) for the duration; kill by pid."""
    busy = [subprocess.Popen([sys.executable, '-c', 'while True: pass'],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             start_new_session=True) for _ in range(count)]
    try:
        yield busy
    finally:
        for process in busy:
            with contextlib.suppress(ProcessLookupError):
                process.kill()
            process.wait(10)


class Probe:
    """A node in this process, in the benchmark's domain, that records what arrives."""

    def __init__(self, name='bench_probe'):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        ros_env()
        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(args=['bench'], context=self.context,
                   domain_id=int(os.environ['ROS_DOMAIN_ID']))
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        # (arrival perf_counter [s], stamp [ns], source timestamp [ns, the publisher's
        # system clock]) of each new stamp
        self.arrivals = []
        self.plant = []        # (arrival perf_counter [s], PlantReport) of the plant's
        self.controller = []   # the same of the controller's
        self.on_plant = None   # called with (arrival, PlantReport) of each plant status

    def follow_clock(self, topic='clock'):
        """Record the arrival (and source time) of every /clock message with a new stamp."""
        from rosgraph_msgs.msg import Clock

        def on_clock(msg, info):
            now = time.perf_counter()
            stamp = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
            if not self.arrivals or stamp > self.arrivals[-1][1]:
                self.arrivals.append((now, stamp, int(info['source_timestamp'])))
        self.node.create_subscription(Clock, topic, on_clock, 1000)

    def follow_diagnostics(self):
        """Record the plant's and the controller's diagnostics (1 Hz and on change)."""
        from diagnostic_msgs.msg import DiagnosticArray

        def on_diagnostics(msg):
            now = time.perf_counter()
            for _, report in reports.read_array(msg):
                if isinstance(report, reports.PlantReport):
                    self.plant.append((now, report))
                    if self.on_plant is not None:
                        self.on_plant(now, report)
                elif isinstance(report, reports.ControllerReport):
                    self.controller.append((now, report))
        self.node.create_subscription(DiagnosticArray, 'diagnostics', on_diagnostics, 100)

    def spin(self, timeout):
        """Handle what arrived, waiting up to `timeout` [s]."""
        self.executor.spin_once(timeout_sec=timeout)

    def close(self):
        """Destroy the node and shut its context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


# The bare rclpy processes of the references (rclpy and message packages only), each on the
# executor named: `echo` sends every JointState of `ping` back on `pong`; `ping COUNT` sends
# a JointState on `ping` and the next as soon as it is back on `pong`, COUNT times after 50
# warm-up trips, then prints the round trips [s] as JSON; `ticker` publishes a Clock on
# `tick` from a wall timer at RATE [Hz]; `start` imports numpy too (what every node of the
# graph imports), makes its node, prints the wall time (time.time) and ends.
HELPER = """
import json
import sys
import time
if sys.argv[1] == 'start':
    import numpy
import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

kind, rate, executor_kind, count = sys.argv[1], float(sys.argv[2]), sys.argv[3], int(sys.argv[4])
WARM = 50
rclpy.init()
node = rclpy.create_node('bench_' + kind)
if executor_kind == 'events':
    from rclpy.experimental import EventsExecutor
    executor = EventsExecutor()
else:
    executor = SingleThreadedExecutor()
executor.add_node(node)
done = [kind == 'start']
if kind == 'start':
    print(json.dumps(time.time()), flush=True)
elif kind == 'echo':
    pub = node.create_publisher(JointState, 'pong', 10)
    node.create_subscription(JointState, 'ping', pub.publish, 10)
elif kind == 'ping':
    pub = node.create_publisher(JointState, 'ping', 10)
    trips, state = [], {'index': -WARM, 'sent': 0.0}

    def send():
        msg = JointState(name=['steer', 'rider_lean', 'rear_wheel', 'front_wheel'],
                         position=[float(state['index']), 0.1, 0.1, 0.1],
                         velocity=[0.2] * 4, effort=[0.3] * 4)
        state['sent'] = time.perf_counter()
        pub.publish(msg)

    def on_pong(msg):
        now = time.perf_counter()
        if msg.position[0] != state['index']:
            return
        if state['index'] >= 0:
            trips.append(now - state['sent'])
        state['index'] += 1
        if len(trips) >= count:
            done[0] = True
        else:
            send()
    node.create_subscription(JointState, 'pong', on_pong, 10)

    def retry():    # until the echo is matched (and for a lost message)
        if not done[0] and time.perf_counter() - state['sent'] > 0.5:
            send()
    node.create_timer(0.1, retry)
else:
    pub = node.create_publisher(Clock, 'tick', 10)
    period_ns = round(1e9 / rate)
    ticks = [0]

    def tick():
        ticks[0] += 1
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(ticks[0] * period_ns, 1000000000)
        pub.publish(msg)
    node.create_timer(1.0 / rate, tick)
try:
    while not done[0] and rclpy.ok():
        executor.spin_once(timeout_sec=0.1)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
finally:
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()
if kind == 'ping':
    print(json.dumps(trips))
"""


def helper_command(kind, rate=200.0, executor='events', count=0):
    """Command line of a bare rclpy helper process (`echo`, `ping`, `ticker` or `start`)."""
    return [sys.executable, '-c', HELPER, kind, f'{rate:g}', executor, str(count)]


def bringup_command(mode, duration, extra=()):
    """Command line of bringup."""
    return [sys.executable, '-m', 'bike_lean_ros.bringup', '--mode', mode, '--duration',
            f'{duration:g}', '--quiet', *extra]
