"""
The markers node: the bicycle as visualization_msgs/MarkerArray, for RViz and Foxglove.

It follows joint_states and odom (the plant's messages of one tick share a stamp) and, for
the first state and then once a `marker_rate` period of SIMULATED time (default 30 Hz),
publishes `markers` in frame `odom` (REP 103: x forward, y left, z up; metres) stamped with
the state's stamp. The poses are `model.geometry.markers` of the state (the nonlinear
kinematics: the pitch comes from odom's orientation, the front wheel goes through steer and
pitch); the ground track is a LINE_STRIP of at most `track_points` points
(`model.visual.GroundTrack`). Namespaces and ids are stable:

=========  ===  ========== ===============================================================
ns         id   type       what
=========  ===  ========== ===============================================================
wheels     0    CYLINDER   rear wheel: diameter 2 rR, about its axle
wheels     1    CYLINDER   front wheel: diameter 2 rF, about its axle (steer and pitch)
frame      0    LINE_STRIP rear frame: rear axle, bottom bracket, seat, head tube
fork       0    LINE_STRIP fork: handlebar stem, head tube, front axle
handlebar  0    LINE_STRIP the handlebar
rider      0    CYLINDER   the rider's upper body, rolled by the rider lean about the frame
track      0    LINE_STRIP the rear contact point's path on the ground (z = 0)
=========  ===  ========== ===============================================================

A message that cannot be used (a missing joint, a non-finite value, a zero quaternion) is
logged (once a second per kind) and dropped; the last good state stays. It is not on the
plant's tick path: nobody waits for it. To keep up with a lockstep run it takes both topics
raw (serialized): per tick it reads only the stamp (the first field of both messages' CDR),
and deserializes the two messages of the ticks it draws. It takes them only while someone
subscribes to `markers` (RViz, Foxglove, a recorder): unwatched, it costs a run nothing per
tick, and the ground track starts when a subscriber comes. SIGINT or SIGTERM first lets it
draw what is still queued (`core/drain.py`, at most DRAIN s), as the
recorder does, so that a recorded run has its last frames.
"""

import math
import signal
import struct

from bike_lean_ros.core import conventions, drain, names, topics
from bike_lean_ros.core.drain import Drain
from bike_lean_ros.model import geometry, visual
from bike_lean_ros.ros import declarations, messages, node_parameters, preamble, runtime, \
    wiring
from bike_lean_ros.sim.answering import StampPairs
from geometry_msgs.msg import Point
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.clock import Clock as SteadyClock, ClockType
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

LINE_WIDTH = 0.03      # [m] of the frame, fork and handlebar strips
TRACK_WIDTH = 0.02     # [m] of the ground track
# (r, g, b, a) of each namespace.
COLOURS = {'wheels': (0.15, 0.15, 0.15, 0.9), 'frame': (0.1, 0.35, 0.8, 1.0),
           'fork': (0.8, 0.3, 0.1, 1.0), 'handlebar': (0.5, 0.5, 0.5, 1.0),
           'rider': (0.9, 0.75, 0.3, 0.9), 'track': (0.2, 0.6, 0.2, 1.0)}
KINDS = {'cylinder': Marker.CYLINDER, 'line_strip': Marker.LINE_STRIP}
S = names.FULL_STATE_INDEX
WATCH_CHECK = 0.1             # [s wall] between looks for subscribers of markers
# Messages of one topic kept waiting for the other's: the executor may take one topic's
# burst before the other's (64 lost frames of a loaded lockstep fleet): as many as the
# per-tick topics keep.
UNPAIRED = topics.TICK_DEPTH
DRAIN = 5.0                   # [s wall] at most between the stop signal and the exit


def stamp_of(raw):
    """Return the header stamp [ns] of a serialized JointState or Odometry (its first field)."""
    if len(raw) < 12 or raw[:2] not in (b'\x00\x00', b'\x00\x01'):
        raise messages.BadMessage('cdr', f'not a CDR message ({len(raw)} bytes)')
    sec, nanosec = struct.unpack_from('<iI' if raw[1] == 1 else '>iI', raw, 4)
    return sec * 1_000_000_000 + nanosec


def state_from_messages(joint_state, odometry):
    """
    Return (full model state, pitch [rad]) of one tick's joint_states and odom.

    Model signs (conventions); the wheel angles and the rates, which the drawing does not
    use, stay zero. BadMessage says what is wrong with a message.
    """
    index = {name: i for i, name in enumerate(joint_state.name)}
    if 'steer' not in index or 'rider_lean' not in index:
        raise messages.BadMessage('joints', f'joint_states lacks steer or rider_lean '
                                  f'(names {list(joint_state.name)[:8]})')
    if len(joint_state.position) != len(joint_state.name):
        raise messages.BadMessage('length', f'joint_states has {len(joint_state.name)} names '
                                  f'but {len(joint_state.position)} positions')
    o, p = odometry.pose.pose.orientation, odometry.pose.pose.position
    quaternion = (o.x, o.y, o.z, o.w)
    values = (*quaternion, p.x, p.y, *joint_state.position)
    if not all(math.isfinite(v) for v in values):
        raise messages.BadMessage('non-finite', 'non-finite position or orientation')
    if sum(v * v for v in quaternion) < 1e-12:
        raise messages.BadMessage('quaternion', 'odom orientation is not a rotation (zero '
                                  'quaternion)')
    yaw, lean, pitch = conventions.model_angles_from_quaternion(quaternion)
    signs = conventions.JOINT_SIGNS
    state = np.zeros(len(names.FULL_STATES))
    state[S['x']], state[S['y']] = p.x, conventions.YAW_SIGN * p.y
    state[S['yaw']], state[S['lean']] = yaw, lean
    for joint in ('steer', 'rider_lean'):
        state[S[joint]] = signs[joint] * joint_state.position[index[joint]]
    return state, pitch


def marker_message(marker, header):
    """Return the visualization_msgs/Marker of a `geometry.Marker` (REP 103, odom)."""
    msg = Marker(header=header, ns=marker.ns, id=marker.number, type=KINDS[marker.kind],
                 action=Marker.ADD)
    msg.color = ColorRGBA(**dict(zip('rgba', COLOURS[marker.ns])))
    msg.pose.orientation.w = 1.0
    if marker.kind == 'cylinder':
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = marker.position
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = marker.orientation
        msg.scale.x, msg.scale.y, msg.scale.z = marker.scale
    else:
        msg.scale.x = TRACK_WIDTH if marker.ns == 'track' else LINE_WIDTH
        msg.points = [Point(x=x, y=y, z=z) for x, y, z in marker.points]
    return msg


class MarkersNode(Node):
    """Publishes the bicycle's markers from joint_states and odom."""

    NAME = 'markers'

    def __init__(self, **node_options):
        super().__init__(self.NAME, **node_options)
        self.parameters, values = preamble.begin(self)
        rate, points = values['marker_rate'], values['track_points']
        self.clock = visual.MarkerClock(rate)
        self.track = visual.GroundTrack(points, point=lambda x, y, z: Point(x=x, y=y, z=z))
        self.pairs = StampPairs(keep=UNPAIRED)   # joint_states and odom, raw, by stamp
        self.published = 0
        # A recorder that falls behind gets up to 300 arrays (10 s at 30 Hz; the graph's
        # table) late, not lost.
        self.publisher = wiring.publisher(self, MarkerArray, 'markers')
        self.state_subscriptions = []
        self.add_on_set_parameters_callback(self.check_parameters)
        self.drain = Drain(DRAIN)
        steady = SteadyClock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(drain.CHECK, self.stop_when_drained, clock=steady)
        self.create_timer(WATCH_CHECK, self.follow_watchers, clock=steady)
        self.get_logger().info(f'markers at {rate:g} Hz of simulated time, ground track of '
                               f'at most {points} points')

    def follow_watchers(self):
        """Take joint_states and odom while `markers` has a subscriber, and only then."""
        watched = self.publisher.get_subscription_count() > 0
        if watched and not self.state_subscriptions:
            self.pairs.clear()
            self.track.clear()
            self.state_subscriptions = [
                wiring.subscription(self, message_type, topic, callback, raw=True)
                for message_type, topic, callback in (
                    (JointState, 'joint_states', self.on_joint_states),
                    (Odometry, 'odom', self.on_odom))]
        elif not watched and self.state_subscriptions and self.drain.requested is None:
            for subscription in self.state_subscriptions:
                self.destroy_subscription(subscription)
            self.state_subscriptions = []

    def check_parameters(self, parameters):
        """Refuse what the ranges cannot (marker_rate 0); apply marker_rate and track_points."""
        result = node_parameters.check_live(self, parameters, declarations.MARKERS_SETTINGS)
        if not result.successful:
            return result
        for parameter in parameters:
            if parameter.name == 'marker_rate':
                self.clock = visual.MarkerClock(parameter.value)
            elif parameter.name == 'track_points':
                self.track.resize(parameter.value)
        return result

    def handle_signals(self):
        """Take SIGINT and SIGTERM: drain, then stop (a second signal: stop at once)."""
        def on_signal(signum, frame):
            if not self.drain.request():
                raise KeyboardInterrupt
        signal.signal(signal.SIGINT, on_signal)
        signal.signal(signal.SIGTERM, on_signal)

    def stop_when_drained(self):
        """After a stop signal, end the spin once everything sent is drawn (core/drain.py)."""
        if self.drain.done(self.count_publishers('joint_states')
                           + self.count_publishers('odom')):
            self.context.try_shutdown()

    def on_joint_states(self, raw):
        self._pair(self.pairs.first, raw)

    def on_odom(self, raw):
        self._pair(self.pairs.second, raw)

    def _pair(self, take, raw):
        """Keep a message until the other one of its stamp comes; then maybe draw them."""
        self.drain.took_message()
        try:
            stamp = stamp_of(raw)
        except messages.BadMessage as error:
            self.warn(error.kind, f'message not drawn: {error}')
            return
        pair = take(stamp, raw)
        if pair is None:
            return
        if self.clock.went_back(stamp):
            self.track.clear()
        if not self.clock.due(stamp):
            return
        joint_raw, odom_raw = pair
        try:
            joint_state = deserialize_message(joint_raw, JointState)
            state, pitch = state_from_messages(joint_state,
                                               deserialize_message(odom_raw, Odometry))
        except messages.BadMessage as error:
            self.warn(error.kind, f'state of stamp {stamp} ns not drawn: {error}')
            return
        except Exception as error:      # bytes rclpy cannot deserialize
            self.warn('cdr', f'state of stamp {stamp} ns not drawn: {error}')
            return
        self.publish(joint_state.header, state, pitch)

    def publish(self, header, state, pitch):
        """Publish the markers of one state (and the track up to it)."""
        header.frame_id = messages.FRAME_ID
        try:
            bodies = geometry.markers(self.parameters, state, pitch)
        except (ValueError, ArithmeticError) as error:   # a pose no bicycle has
            self.warn('pose', f'state not drawn: {error}')
            return
        contact = geometry.to_rep103([state[S['x']], state[S['y']], 0.0])
        self.track.add(contact[0], contact[1])
        frame = [marker_message(m, header) for m in bodies]
        if len(self.track.points) >= 2:
            track = marker_message(geometry.Marker('track', 0, 'line_strip'), header)
            track.points = list(self.track.points)     # Point messages, kept
            frame.append(track)
        self.publisher.publish(MarkerArray(markers=frame))
        self.published += 1


class DrainingMarkersNode(MarkersNode):
    """The markers node of its own process: a stop signal first draws what is queued."""

    def __init__(self, **node_options):
        super().__init__(**node_options)
        self.handle_signals()


def main(args=None):
    """Run the markers node in this process (it drains its queue on SIGINT / SIGTERM)."""
    return runtime.run(DrainingMarkersNode, args)


if __name__ == '__main__':
    runtime.exit_now(main())
