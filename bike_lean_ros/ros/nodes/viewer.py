"""
The viewer node: the run, live, in a browser (Rerun's web viewer; `bringup --view`).

It starts a Rerun server (`analysis.live.Server`: the web viewer on `view_host`,
127.0.0.1 by default, port `view_port`, 0 for a free one), prints `viewer: open URL` on its
standard output, and logs the description of `view.layout` (the same as `bike-lean
view BAG`) for the graphs of `namespaces` ('' is the node's own; a fleet: /bike0, ...).

Per graph it follows joint_states and odom (paired by stamp), reference (lockstep),
yaw_rate_ref, speed_ref and path. It never slows the graph: its subscriptions are best effort
with a short queue (a viewer that falls behind loses messages; the plant does not wait for
it), each state costs a conversion, a ground-track point and, at most PLOT_RATE times per
simulated second, a plot sample; a wall timer logs at most FRAME_RATE frames a second (the
newest state of each bicycle: frames are dropped, not ticks) with the plot samples since the
last one. The plots show every torque of the mode: joint_states' efforts that are not all
zero. A Rerun server that exits stops the node with one error line (exit 1).
"""

import collections
import math
import sys
import time

from bike_lean_ros.core import arguments, conventions
from bike_lean_ros.core.errors import BadInput, EXIT_FAILURE, quote
from bike_lean_ros.model import visual
from bike_lean_ros.model.parameters import ParameterError
from bike_lean_ros.ros import messages, preamble, runtime, wiring
from bike_lean_ros.ros.nodes.markers import state_from_messages
from bike_lean_ros.sim.answering import StampPairs
from bike_lean_ros.view import layout, live
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry, Path
from rclpy.clock import Clock as SteadyClock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

UNPAIRED = 50       # states of one topic kept waiting for the other's of their stamp


class Bicycle:
    """What the viewer keeps of one graph between frames."""

    def __init__(self, name, radius):
        self.name = name
        self.radius = radius
        self.pairs = StampPairs(keep=UNPAIRED)   # joint_states and odom by stamp
        self.plot_clock = visual.MarkerClock(layout.PLOT_RATE)
        self.track = visual.GroundTrack()
        self.latest = None                    # (time [s], state, pitch) not drawn yet
        self.samples = collections.defaultdict(list)
        self.times = []
        self.references = {}                  # model signs: yaw_rate_ref, speed_ref
        self.torques = set()                  # joints whose effort was not zero
        self.path = None

    def add_state(self, stamp, joint_state, odometry):
        """Take one tick's pair: the track, the newest state and maybe a plot sample."""
        state, pitch = state_from_messages(joint_state, odometry)
        _, outputs = messages.model_state_from_messages(joint_state, odometry)
        self.track.add(*layout.contact_point(state))
        time_s = stamp * 1e-9
        self.latest = (time_s, state, pitch)
        if not self.plot_clock.due(stamp):
            return
        index = {name: i for i, name in enumerate(joint_state.name)}
        model = {'lean': state[layout.S['lean']], 'steer': state[layout.S['steer']],
                 'rider_lean': state[layout.S['rider_lean']], 'yaw_rate': outputs[0],
                 'speed': -self.radius * outputs[1], **self.references}
        for joint in layout.TORQUE_JOINTS:
            if joint in index and len(joint_state.effort) == len(joint_state.name):
                effort = joint_state.effort[index[joint]]
                if effort != 0.0 and math.isfinite(effort):
                    self.torques.add(joint)
                if joint in self.torques:
                    model[f'{joint}_torque'] = effort
        self.times.append(time_s)
        for key, value in layout.plot_values(model).items():
            self.samples[key].append(float(value))
        for values in self.samples.values():       # a line that started late: NaN before
            values[:0] = [math.nan] * (len(self.times) - len(values))

    def take_samples(self):
        times, samples = self.times, self.samples
        self.times, self.samples = [], collections.defaultdict(list)
        return times, samples


class ViewerNode(Node):
    """Shows the graphs of `namespaces` live in Rerun's web viewer."""

    NAME = 'viewer'

    def __init__(self, **node_options):
        super().__init__(self.NAME, **node_options)
        self.closed = False
        parameters, values = preamble.begin(self)
        self.parameters = parameters
        namespaces, host, port = (values[k] for k in ('namespaces', 'view_host', 'view_port'))
        try:
            if not namespaces or len(set(namespaces)) != len(namespaces):
                raise ParameterError(f'namespaces: expected distinct names, got {namespaces}')
            for namespace in namespaces:      # before rclpy, which raises on a bad name
                problem = arguments.namespace_problem(namespace)
                if problem:
                    raise ParameterError(f'namespaces: {quote(namespace)}: {problem}')
            self.server = live.Server(live.check_host(host), live.check_port(port),
                                      memory=live.LIVE_MEMORY)
            self.server.start()
        except BadInput as error:
            raise ParameterError(str(error)) from None
        self.bicycles = [Bicycle(layout.bike_name(ns), parameters['rR']) for ns in namespaces]
        self.sink = live.Sink(self.server.grpc_url, [b.name for b in self.bicycles])
        for namespace, bicycle in zip(namespaces, self.bicycles):
            self.subscribe(namespace.rstrip('/') + '/' if namespace else '', bicycle)
        self.next_track = self.next_plots = time.monotonic()
        self.create_timer(1.0 / layout.FRAME_RATE, self.draw,
                          clock=SteadyClock(clock_type=ClockType.STEADY_TIME))
        print(f'viewer: open {self.server.url}', flush=True)

    def subscribe(self, prefix, bike):
        def pair(take):
            def callback(msg):
                stamp = messages.nanoseconds_of(msg.header.stamp)
                paired = take(stamp, msg)
                if paired is None:
                    return
                joint_state, odometry = paired
                try:
                    bike.add_state(stamp, joint_state, odometry)
                except (messages.BadMessage, ValueError, ArithmeticError) as error:
                    self.warn('state', f'{bike.name}: state of stamp {stamp} ns not shown: '
                              f'{error}')
            return callback
        for message_type, topic, callback in (     # QoS: the graph's table (core/graph.py)
                (JointState, 'joint_states', pair(bike.pairs.first)),
                (Odometry, 'odom', pair(bike.pairs.second)),
                (TwistStamped, 'reference', lambda m: self.on_reference(bike, m)),
                (Float64, 'yaw_rate_ref', lambda m: self.on_float(bike, 'yaw_rate_ref', m)),
                (Float64, 'speed_ref', lambda m: self.on_float(bike, 'speed_ref', m)),
                (Path, 'path', lambda m: self.on_path(bike, m))):
            wiring.subscription(self, message_type, topic, callback, prefix=prefix)

    def on_reference(self, bike, msg):
        self.set_references(bike, msg.twist.angular.z, msg.twist.linear.x)

    def on_float(self, bike, key, msg):
        if key == 'yaw_rate_ref':
            self.set_references(bike, msg.data, None)
        else:
            self.set_references(bike, None, msg.data)

    @staticmethod
    def set_references(bike, yaw_rate, speed):
        """Keep the references (REP 103 on the topics) in model signs; skip non-finite."""
        if yaw_rate is not None and math.isfinite(yaw_rate):
            bike.references['yaw_rate_ref'] = conventions.YAW_SIGN * yaw_rate
        if speed is not None and math.isfinite(speed):
            bike.references['speed_ref'] = speed

    def on_path(self, bike, msg):
        points = [(p.pose.position.x, p.pose.position.y) for p in msg.poses]
        if len(points) >= 2 and all(math.isfinite(v) for p in points for v in p):
            self.sink.log_path(bike.name, points)

    def draw(self):
        """Log the newest state of each bicycle and the plot samples since the last frame."""
        if not self.server.alive():
            print(f'viewer: error: {self.server.exit_reason()}', file=sys.stderr)
            self.exit_status = EXIT_FAILURE
            return
        now = time.monotonic()
        track = now >= self.next_track
        plots = now >= self.next_plots
        if track:
            self.next_track = now + layout.TRACK_PERIOD
        if plots:
            self.next_plots = now + layout.PLOT_PERIOD
        for bike in self.bicycles:
            if bike.latest is not None:
                time_s, state, pitch = bike.latest
                bike.latest = None
                try:
                    shapes = layout.shapes(self.parameters, state, pitch)
                except (ValueError, ArithmeticError) as error:
                    self.warn('pose', f'{bike.name}: state not drawn: {error}')
                else:
                    self.sink.log_frame(bike.name, time_s, shapes, bike.track.points, track)
            if plots:
                self.sink.log_plots(bike.name, *bike.take_samples())

    def close(self):
        """Send what was logged, then stop the Rerun server (once)."""
        if self.closed:
            return
        self.closed = True
        try:
            self.sink.flush(timeout=5.0)
        except Exception:       # a server that went away: nothing more to send
            pass
        self.server.stop()

    def destroy_node(self):
        self.close()
        super().destroy_node()


def main(args=None):
    """Run the viewer node in this process."""
    return runtime.run(ViewerNode, args)


if __name__ == '__main__':
    runtime.exit_now(main())
