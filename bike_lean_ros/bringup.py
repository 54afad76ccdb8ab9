"""
Start the whole graph (plant, controller, reference), each in its own process.

`launch` is not on the package index, so this script does its job: every node runs as
`python -m bike_lean_ros.nodes.<node> --ros-args --params-file <params>/bicycle.yaml
--params-file <params>/controller.yaml --params-file <params>/<node>.yaml ...`, under the
namespace given, in realtime or lockstep. A small monitor node here follows /clock, odom and
torque_cmd for the progress line and the summary. SIGINT or SIGTERM stops every child and
exits 0; a child that dies stops the rest and exits 1 naming it. `--record PATH` also runs
the recorder node (a rosbag2 bag at PATH, stopped last so that it keeps all the others
sent); `--no-reference` leaves the references to another publisher (`bike-lean replay`).
"""

import argparse
import math
import os
import pathlib
import signal
import subprocess
import sys
import time

from bike_lean_ros import conventions, paths
from bike_lean_ros.model.parameters import BicycleParameters, ParameterError

NODES = ('plant', 'controller', 'reference')
# Lockstep: the recorder subscribes the states (which the plant's start waits for) only
# once it sees these publishers, so that it misses nothing of the first tick.
RECORDER_WAITS_FOR = 'clock,diagnostics,torque_cmd,reference'
EXIT_CHILD_DIED = 1
EXIT_BAD_INPUT = 2
LOCKSTEP_LINGER = 0.3   # [s wall] after the last tick is complete, before the nodes stop


class Stop(Exception):
    """SIGINT or SIGTERM reached bringup."""


def node_command(node, params_dir, mode, namespace, scenario, extra=()):
    """Return the command line that starts one node."""
    command = [sys.executable, '-m', f'bike_lean_ros.nodes.{node}', '--ros-args']
    for name in dict.fromkeys(('bicycle.yaml', 'controller.yaml', f'{node}.yaml')):
        path = params_dir / name
        if path.is_file():
            command += ['--params-file', str(path)]
    command += ['-p', f'time_mode:={mode}']
    if scenario and node in ('plant', 'reference'):
        command += ['-p', f'scenario:={scenario}']
    if namespace:
        command += ['-r', f'__ns:={namespace}']
    return command + list(extra)


class Monitor:
    """A node of bringup's own that follows the run for the progress line and summary."""

    def __init__(self, namespace, radius):
        from bike_lean_ros.nodes import common
        from diagnostic_msgs.msg import DiagnosticArray
        from nav_msgs.msg import Odometry
        import rclpy
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64

        self.rclpy = rclpy
        rclpy.init(args=['--ros-args'] + (['-r', f'__ns:={namespace}'] if namespace else []))
        self.node = rclpy.create_node('bringup_monitor')
        self.radius = radius
        self.sim_time = 0.0
        self.speed = math.nan
        self.yaw_rate = math.nan
        self.yaw_rate_ref = math.nan
        self.peak = [0.0, 0.0]
        self.answered = -math.inf   # [s] stamp of the latest torque_cmd
        self.diagnosed = -math.inf  # [s] stamp of the latest diagnostics
        self.yaw_errors = []
        common.quiet_subscription(self.node, Odometry, 'odom', self.on_odom, 10)
        common.quiet_subscription(self.node, JointState, 'torque_cmd', self.on_torque, 10)
        # The lockstep plant starts once joint_states and odom have all their subscribers
        # (lockstep_subscribers counts this node too): it follows joint_states for that.
        common.quiet_subscription(self.node, JointState, 'joint_states', lambda msg: None, 10)
        common.quiet_subscription(self.node, Float64, 'yaw_rate_ref', self.on_yaw_ref, 10)
        common.quiet_subscription(self.node, DiagnosticArray, 'diagnostics', self.on_diagnostics,
                                  10)

    def on_odom(self, msg):
        # Simulation time from the stamp (the plant stamps /clock and odom alike): one
        # subscription fewer at 200 Hz.
        self.sim_time = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self.speed = math.hypot(msg.twist.twist.linear.x, msg.twist.twist.linear.y)
        o = msg.pose.pose.orientation
        _, lean, pitch = conventions.model_angles_from_quaternion((o.x, o.y, o.z, o.w))
        w = msg.twist.twist.angular
        yaw_rate, _, _ = conventions.model_rates_from_body_angular_velocity(
            lean, pitch, (w.x, w.y, w.z))
        self.yaw_rate = conventions.YAW_SIGN * yaw_rate   # REP 103
        if math.isfinite(self.yaw_rate_ref):
            self.yaw_errors.append(self.yaw_rate - self.yaw_rate_ref)

    def on_torque(self, msg):
        self.answered = max(self.answered, msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
        for i, name in enumerate(conventions.TORQUE_JOINTS):
            if name in msg.name and len(msg.effort) == len(msg.name):
                value = abs(msg.effort[list(msg.name).index(name)])
                self.peak[i] = max(self.peak[i], value)

    def on_diagnostics(self, msg):
        self.diagnosed = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9

    def on_yaw_ref(self, msg):
        self.yaw_rate_ref = msg.data

    def spin_once(self, timeout):
        self.rclpy.spin_once(self.node, timeout_sec=timeout)

    def close(self):
        self.node.destroy_node()
        self.rclpy.try_shutdown()

    def summary(self, wall):
        """Return a one-screen summary of the run (REP 103 signs)."""
        rms = (math.sqrt(sum(e * e for e in self.yaw_errors) / len(self.yaw_errors))
               if self.yaw_errors else math.nan)
        final = self.yaw_errors[-1] if self.yaw_errors else math.nan
        return '\n'.join([
            'bike_lean_ros run summary',
            f'  simulated time      {self.sim_time:10.3f} s in {wall:.2f} s wall '
            f'(x{self.sim_time / wall if wall > 0 else math.nan:.2f} real time)',
            f'  final speed         {self.speed:10.4f} m/s',
            f'  final yaw rate      {self.yaw_rate:10.4f} rad/s (reference '
            f'{self.yaw_rate_ref:.4f}, REP 103: positive turns left)',
            f'  yaw-rate error      {final:10.4f} rad/s final, {rms:.4f} rad/s RMS',
            f'  peak torques        {self.peak[0]:10.3f} N m rider lean, '
            f'{self.peak[1]:.3f} N m rear wheel'])


def stop_children(children, timeout=5.0):
    """SIGINT every child still running, then SIGTERM and SIGKILL the stubborn ones."""
    for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
        alive = [p for p in children.values() if p.poll() is None]
        if not alive:
            return
        for p in alive:
            try:
                p.send_signal(sig)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + wait
        for p in alive:
            try:
                p.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass


def build_parser():
    """Return the argument parser of bringup."""
    parser = argparse.ArgumentParser(prog='bringup', description=__doc__.splitlines()[1])
    parser.add_argument('--mode', choices=('realtime', 'lockstep'), default='realtime',
                        help='realtime: paced to the wall clock; lockstep: deterministic, '
                        'as fast as the machine allows (default realtime)')
    parser.add_argument('--duration', type=float, default=None,
                        help='stop after this simulated time [s] (default: run until Ctrl-C)')
    parser.add_argument('--scenario', default='',
                        help='scenario file for the reference node and the initial state '
                        '(default config/scenarios/paper.yaml)')
    parser.add_argument('--namespace', default='', help='ROS namespace of the graph')
    parser.add_argument('--params', default=str(paths.config_dir()),
                        help='directory of bicycle.yaml, controller.yaml, plant.yaml, '
                        'reference.yaml (default: the package config)')
    parser.add_argument('--record', metavar='PATH', default='',
                        help='also record every topic into a rosbag2 bag (MCAP) at PATH, '
                        'which must not exist')
    parser.add_argument('--no-reference', action='store_true',
                        help='do not start the reference node (e.g. for bike-lean replay)')
    parser.add_argument('--quiet', action='store_true', help='no progress line')
    return parser


def main(argv=None):
    """Run the graph; returns the exit status."""
    args = build_parser().parse_args(argv)
    params_dir = pathlib.Path(args.params)
    try:
        if not params_dir.is_dir():
            raise ParameterError(f'{params_dir}: --params: not a directory')
        bicycle = BicycleParameters.from_yaml(params_dir / 'bicycle.yaml')
        if args.scenario:
            from bike_lean_ros.control import scenario
            scenario.load(args.scenario, bicycle['rR'])
            args.scenario = str(pathlib.Path(args.scenario).resolve())
        if args.duration is not None and not args.duration > 0:
            raise ParameterError(f'--duration: must be positive, got {args.duration}')
        if args.record:
            if pathlib.Path(args.record).exists():
                raise ParameterError(f'--record: {args.record} exists already; not '
                                     'overwriting it')
            args.record = str(pathlib.Path(args.record).resolve())
        if args.namespace and not args.namespace.startswith('/'):
            args.namespace = '/' + args.namespace
    except ParameterError as error:
        print(f'bringup: error: {error}', file=sys.stderr)
        return EXIT_BAD_INPUT

    def on_signal(signum, frame):
        raise Stop()
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)

    children = {}
    monitor = None
    status = 0
    start = time.monotonic()
    tty = sys.stderr.isatty() and not args.quiet
    try:
        nodes = tuple(n for n in NODES if not (n == 'reference' and args.no_reference)) + (
            ('recorder',) if args.record else ())
        for node in nodes:
            extra = []
            if node == 'plant':
                # The controller, this monitor and the recorder listen to the states.
                extra = ['-p', f'lockstep_subscribers:={2 + bool(args.record)}']
                if args.duration is not None:
                    extra += ['-p', f'end_time:={float(args.duration)}']
            elif node == 'recorder':
                extra = ['-p', f'path:={args.record}']
                if args.mode == 'lockstep':
                    extra += ['-p', f'wait_for:={RECORDER_WAITS_FOR}']
            command = node_command(node, params_dir, args.mode, args.namespace, args.scenario,
                                   extra)
            # Own process group: a terminal's Ctrl-C reaches bringup, which stops them.
            children[node] = subprocess.Popen(command, start_new_session=True,
                                              env=dict(os.environ))
            if node == 'plant' and args.record:
                # Recording: the plant starts alone, so that the state it sends as it starts
                # reaches no node; every node (and the bag) then sees the same re-sent states.
                monitor = Monitor(args.namespace, bicycle['rR'])
                while (monitor.node.count_publishers('clock') == 0
                       and children[node].poll() is None):
                    monitor.spin_once(0.05)
        if monitor is None:
            monitor = Monitor(args.namespace, bicycle['rR'])
        last_print = 0.0
        while True:
            monitor.spin_once(0.05)
            dead = [(n, p.returncode) for n, p in children.items() if p.poll() is not None]
            if dead:
                name, code = dead[0]
                print(f'bringup: error: node {name} exited with status {code}; stopping '
                      'the graph', file=sys.stderr)
                status = EXIT_CHILD_DIED
                break
            if args.duration is not None and monitor.sim_time >= args.duration - 1e-9:
                if args.mode != 'lockstep':
                    break
                # Lockstep: wait until the last tick is complete (its diagnostics and the
                # answer to it seen), and a little more, so that what every node sent of
                # it reaches every subscriber (the recorder) before the nodes stop.
                end = args.duration - 1e-9
                if monitor.answered >= end and monitor.diagnosed >= end:
                    linger = time.monotonic() + LOCKSTEP_LINGER
                    while time.monotonic() < linger:
                        monitor.spin_once(0.05)
                    break
            now = time.monotonic()
            if tty and now - last_print > 0.5:
                wall = now - start
                print(f'\r  t = {monitor.sim_time:8.3f} s  x{monitor.sim_time / wall:5.2f} '
                      f'real time  speed {monitor.speed:6.3f} m/s  yaw rate '
                      f'{monitor.yaw_rate:+.4f} rad/s', end='', file=sys.stderr, flush=True)
                last_print = now
    except Stop:
        pass
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        # The recorder last: it keeps recording what the others send until they are gone.
        stop_children({n: p for n, p in children.items() if n != 'recorder'})
        stop_children(children)
        if tty:
            print(file=sys.stderr)
        if monitor is not None:
            print(monitor.summary(time.monotonic() - start))
            monitor.close()
    return status


if __name__ == '__main__':
    sys.exit(main())
