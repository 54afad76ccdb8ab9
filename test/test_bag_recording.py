"""
The recorder under pressure: refusals, Ctrl-C, and a machine kept busy.

An existing path is refused; Ctrl-C in a realtime run and a lockstep run beside two busy
processes each leave a readable bag with every tick once.
"""

import signal
import subprocess
import sys
import time

from bag_util import assert_each_tick_once, bringup, graph_env, processes, RATE, \
    ros_free_run, run_to_end, tick_stamps, TOLERANCE
from bike_lean_ros.analysis import bags
import numpy as np
import pytest

__all__ = ['processes', 'ros_free_run']     # the fixtures, for pytest


@pytest.mark.graph
def test_existing_path_is_refused_with_exit_2_and_left_untouched(tmp_path, processes):
    existing = tmp_path / 'bag'
    existing.mkdir()
    (existing / 'keep.txt').write_text('mine')
    result = subprocess.run(bringup('--mode', 'lockstep', '--record', str(existing)),
                            capture_output=True, text=True, env=graph_env(), timeout=60)
    assert result.returncode == 2
    assert result.stderr.startswith('bringup: error: --record:')
    assert 'exists already' in result.stderr
    node = processes.start([sys.executable, '-m', 'bike_lean_ros.ros.nodes.recorder', '--ros-args',
                            '-p', f'path:={existing}'], graph_env())
    _, err = node.communicate(timeout=60)
    assert node.returncode == 2
    assert 'exists already' in err and 'Traceback' not in err
    assert sorted(p.name for p in existing.iterdir()) == ['keep.txt']


class ClockProbe:
    """An rclpy node in a graph's domain that follows its /clock (simulation time)."""

    def __init__(self, env):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rosgraph_msgs.msg import Clock
        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=int(env['ROS_DOMAIN_ID']))
        self.node = rclpy.create_node('test_clock_probe', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.latest = None    # [ns] the latest /clock
        self.node.create_subscription(Clock, 'clock', self.on_clock, 100)

    def on_clock(self, msg):
        self.latest = bags.nanoseconds(msg.clock)

    def spin_until(self, condition, timeout, process=None):
        """Spin until condition() (True), `timeout` [s wall] or `process` ended (False)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)
            if condition():
                return True
            if process is not None and process.poll() is not None:
                return False
        return False

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


@pytest.mark.graph
def test_sigint_to_bringup_during_a_realtime_run_leaves_a_readable_bag(tmp_path, processes):
    # Judged on simulation time, not on wall time since the bag appeared: the recorder
    # creates its bag before the nodes have even imported rclpy, and a loaded machine can
    # take most of a fixed sleep to start the graph (the old 6 s sleep then ended before
    # the reference node's first heartbeat reached the bag).
    path = tmp_path / 'realtime_bag'
    env = graph_env()
    probe = ClockProbe(env)
    try:
        # Without the markers node: recorded, it follows every tick, and a realtime graph
        # of five processes on a 2-core machine kept busy starves the recorder until DDS
        # loses messages (a realtime run does not wait; bringup's summary counts them).
        # The markers are recorded in test_bag's lockstep run.
        process = processes.start(bringup('--mode', 'realtime', '--record', str(path),
                                          '--no-markers'), env)
        seconds = 3.5     # heartbeats of the references at t = 0, 1, 2 and 3 s
        reached = probe.spin_until(
            lambda: probe.latest is not None and probe.latest >= seconds * 1e9, 120, process)
        assert reached, process.poll()
        process.send_signal(signal.SIGINT)
        _, err = process.communicate(timeout=30)
    finally:
        probe.close()
    assert process.returncode == 0, err
    recording = bags.read(path)     # every message deserializes
    for name in ('clock', 'joint_states', 'odom', 'torque_cmd', 'diagnostics'):
        assert recording.count(name) > 0, name
    # The plant started only once the recorder's state subscriptions were matched (and
    # those are opened after its others): the bag has every tick from tick 0 on.
    period = round(1e9 / RATE)
    assert all(not m for m in bags.gaps(recording, period).values()), \
        bags.gaps(recording, period)
    for name in ('clock', 'joint_states', 'odom'):
        assert min(tick_stamps(recording, name)) == 0, name
    last = max(tick_stamps(recording, 'clock'))
    assert last >= seconds * 1e9
    # The reference node sends its references on the first /clock and once a simulated
    # second: every one of them is in the bag (but perhaps that of the last half second:
    # SIGINT may stop the node between that /clock and its callback).
    heartbeats = (last - 500_000_000) // 1_000_000_000 + 1
    assert recording.count('yaw_rate_ref') >= heartbeats, recording.count('yaw_rate_ref')
    assert recording.count('speed_ref') >= heartbeats
    assert 'closed' in err and 'messages' in err   # the recorder logged its counts


@pytest.mark.graph
def test_lockstep_bag_beside_two_busy_processes_holds_each_tick_once(tmp_path, processes,
                                                                     ros_free_run):
    duration = 3.0
    ticks = round(duration * RATE) + 1
    path = tmp_path / 'busy_bag'
    busy = [subprocess.Popen([sys.executable, '-c', 'while True: pass'],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            for _ in range(2)]
    try:
        graph = processes.start(bringup('--mode', 'lockstep', '--duration', str(duration),
                                        '--record', str(path)), graph_env())
        run_to_end(graph)
        assert all(b.poll() is None for b in busy)    # they were busy all along
    finally:
        for b in busy:
            b.kill()
            b.wait(10)
    recording = bags.read(path)
    assert_each_tick_once(recording, ticks)
    # The load changes the wall time only: the run is the ROS-free one, tick for tick.
    run, radius = ros_free_run
    curves = bags.curves(recording, radius)
    assert len(curves['time']) == ticks
    assert np.max(np.abs(curves['time'] - run.column('time')[:ticks])) < 1e-12
    for name in ('lean', 'steer', 'rider_lean', 'yaw_rate', 'rear_wheel_rate',
                 'yaw_rate_ref'):
        assert np.max(np.abs(curves[name] - run.column(name)[:ticks])) < TOLERANCE, name
    assert not curves['fell']


# --- bad bags -------------------------------------------------------------------------------
