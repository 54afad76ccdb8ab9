"""
The markers node (issue 13): MarkerArray messages received from it, as RViz would get them.

The probe publishes the plant's joint_states and odom of known states (built with the
plant's own message functions) and checks what comes back against the model's constraints:
at rest the wheel centres at their radii above the ground a wheelbase apart, in a leaned
turn both wheel contact points on the ground within 1 mm, the rider's roll relative to the
frame equal to the rider lean; stable namespaces and ids, frame odom, the simulated-time
rate, the bounded ground track, and bad messages that never kill the node. The ROS-free
parts (`model.visual`) first.
"""

import math

from bike_lean_ros.core import conventions, names
from bike_lean_ros.model import geometry, visual
from bike_lean_ros.model.layout import COORDINATE_COUNT, COORDINATE_INDEX as C
from bike_lean_ros.ros import messages
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker, MarkerArray

S = names.FULL_STATE_INDEX
TIMEOUT = 120.0           # [s wall] for anything a loaded machine does
PERIOD_NS = 5_000_000     # the plant's 200 Hz ticks
BODIES = {('wheels', 0), ('wheels', 1), ('frame', 0), ('fork', 0), ('handlebar', 0),
          ('rider', 0)}


# -- ROS-free: the simulated-time rate and the ground track ---------------------------------
def test_the_marker_clock_takes_one_stamp_per_period_of_simulated_time():
    clock = visual.MarkerClock(30.0)
    due = [k * PERIOD_NS for k in range(201) if clock.due(k * PERIOD_NS)]   # 0 .. 1 s
    # The first stamp, then the first at or past each 1/30 s: 31 frames in [0, 1] s.
    assert len(due) == 31
    assert due[:3] == [0, 35_000_000, 70_000_000]
    assert all(b - a >= round(1e9 / 30) - PERIOD_NS for a, b in zip(due, due[1:]))
    assert not clock.went_back(due[-1])
    assert clock.went_back(0) and clock.due(0)       # a restarted plant: time went back


def test_the_ground_track_is_bounded_and_spaced():
    track = visual.GroundTrack(max_points=5, spacing=0.095)
    for k in range(100):
        track.add(0.01 * k, 0.0)           # 1 m in 1 cm steps: a point every 10 cm
    assert len(track.points) == 5
    xs = [p[0] for p in track.points]
    assert xs[-1] == pytest.approx(0.9) and np.diff(xs) == pytest.approx([0.1] * 4)
    track.resize(3)
    assert [p[0] for p in track.points] == pytest.approx(xs[-3:])


# -- the node --------------------------------------------------------------------------------
def full_state(**values):
    out = np.zeros(len(names.FULL_STATES))
    for name, value in values.items():
        out[S[name]] = value
    return out


def plant_messages(state, pitch, stamp_ns):
    """Return the plant's (joint_states, odom) of a full state at `pitch`, stamped."""
    q, rates = np.zeros(COORDINATE_COUNT), np.zeros(COORDINATE_COUNT)
    for name in ('x', 'y', 'yaw', 'lean', 'steer', 'rider_lean'):
        q[C[name]] = state[S[name]]
    q[C['pitch']] = pitch
    stamp = messages.stamp_from_nanoseconds(stamp_ns)
    joint = messages.fill_joint_state(messages.new_joint_state(), stamp, state, rates,
                                      np.zeros(2))
    return joint, messages.fill_odometry(messages.new_odometry(), stamp, q, rates)


class MarkersProbe:
    """Publishes joint_states and odom on the probe; collects the markers by stamp."""

    def __init__(self, graph, *ros_args):
        self.graph = graph
        self.arrays = {}
        node = graph.node
        self.joint_pub = node.create_publisher(JointState, 'joint_states', 100)
        self.odom_pub = node.create_publisher(Odometry, 'odom', 100)
        self.subscription = node.create_subscription(MarkerArray, 'markers', self.on_markers,
                                                     100)
        self.process = graph.start_node('markers', *ros_args)
        assert graph.spin(TIMEOUT, until=lambda: self.joint_pub.get_subscription_count() >= 1
                          and self.odom_pub.get_subscription_count() >= 1
                          and self.subscription.get_publisher_count() >= 1), graph.log('markers')

    def on_markers(self, msg):
        self.arrays[messages.nanoseconds_of(msg.markers[0].header.stamp)] = msg

    def send(self, joint, odom, wait=True):
        stamp = messages.nanoseconds_of(odom.header.stamp)
        self.joint_pub.publish(joint)
        self.odom_pub.publish(odom)
        if wait:
            assert self.graph.spin(TIMEOUT, until=lambda: stamp in self.arrays), \
                self.graph.log('markers')
            return self.by_body(self.arrays[stamp])

    @staticmethod
    def by_body(array):
        return {(m.ns, m.id): m for m in array.markers}


def rotation(pose):
    o = pose.orientation
    return np.array(conventions.rotation_from_quaternion((o.x, o.y, o.z, o.w)))


def lowest_rim_point(marker):
    """Return the lowest point of a wheel cylinder's mid-plane circle, in odom (z up)."""
    axle = rotation(marker.pose)[:, 2]
    down = np.cross(axle, np.cross([0.0, 0.0, -1.0], axle))
    centre = np.array([marker.pose.position.x, marker.pose.position.y,
                       marker.pose.position.z])
    return centre + 0.5 * marker.scale.x * down / np.linalg.norm(down)


def test_markers_at_rest_in_a_leaned_turn_and_of_the_rider(graph, parameters, free):
    probe = MarkersProbe(graph)
    # At rest: upright, at the origin.
    rest = probe.send(*plant_messages(full_state(), free.pitch(0.0, 0.0), 0))
    assert set(rest) == BODIES
    rear, front = rest['wheels', 0], rest['wheels', 1]
    for marker in rest.values():
        assert marker.header.frame_id == 'odom' and marker.action == Marker.ADD
    assert (rear.type, front.type, rest['rider', 0].type) == (Marker.CYLINDER,) * 3
    assert rest['frame', 0].type == Marker.LINE_STRIP
    assert rear.pose.position.z == pytest.approx(parameters['rR'], abs=1e-9)
    assert front.pose.position.z == pytest.approx(parameters['rF'], abs=1e-9)
    assert front.pose.position.x - rear.pose.position.x == pytest.approx(parameters['w'],
                                                                         abs=1e-9)
    assert abs(front.pose.position.y) < 1e-9 and abs(rear.pose.position.y) < 1e-9
    assert (rear.scale.x, front.scale.x) == (2 * parameters['rR'], 2 * parameters['rF'])
    # A leaned, steered turn, well after the first frame (the next period of 30 Hz).
    lean, steer, rider = 0.35, 0.25, -0.2
    turning = full_state(lean=lean, steer=steer, rider_lean=rider, yaw=1.1, x=5.0, y=-2.0)
    turn = probe.send(*plant_messages(turning, free.pitch(lean, steer), 100_000_000))
    for wheel in (turn['wheels', 0], turn['wheels', 1]):
        assert abs(lowest_rim_point(wheel)[2]) < 1e-3               # the 1 mm
    # REP 103: the rear contact at (x, -y) of the model's (x, y).
    assert lowest_rim_point(turn['wheels', 0]) == pytest.approx([5.0, 2.0, 0.0], abs=1e-9)
    # The rider's roll relative to the frame (the rear wheel's cylinder turned back).
    frame = rotation(turn['wheels', 0].pose) @ geometry.rotation('x', math.pi / 2)
    relative = frame.T @ rotation(turn['rider', 0].pose)
    assert math.atan2(relative[2, 1], relative[1, 1]) == pytest.approx(rider, abs=1e-9)
    assert relative == pytest.approx(geometry.rotation('x', rider), abs=1e-9)
    # The ground track from the first frame's contact point to this one.
    track = turn['track', 0]
    assert track.type == Marker.LINE_STRIP and len(track.points) == 2
    assert (track.points[-1].x, track.points[-1].y, track.points[-1].z) == pytest.approx(
        (5.0, 2.0, 0.0), abs=1e-12)


def test_markers_come_at_the_rate_of_simulated_time_with_a_bounded_track(graph, free):
    probe = MarkersProbe(graph, '-p', 'track_points:=10')
    pitch = free.pitch(0.0, 0.0)
    speed, ticks = 7.0, 201                      # 1 s of 200 Hz ticks at 7 m/s
    expected = visual.MarkerClock(30.0)
    for k in range(ticks):
        # Wait for each frame, so that no message is dropped from a full queue unseen.
        probe.send(*plant_messages(full_state(x=speed * k * 0.005), pitch, k * PERIOD_NS),
                   wait=expected.due(k * PERIOD_NS))
    last = (ticks - 1) * PERIOD_NS
    assert graph.spin(TIMEOUT, until=lambda: last in probe.arrays), graph.log('markers')
    assert len(probe.arrays) == 31               # 0, 35 ms, ... 1 s: 30 Hz, first included
    track = probe.by_body(probe.arrays[last])['track', 0]
    assert len(track.points) == 10                # track_points
    assert track.points[-1].x == pytest.approx(7.0)
    # Live: a wrong value is refused with the reason, a good one applies.

    def set_parameter(name, value):
        return graph.call(SetParameters, '/markers/set_parameters', SetParameters.Request(
            parameters=[Parameter(name, value=value).to_parameter_msg()]),
            seconds=TIMEOUT).results[0]
    refused = set_parameter('marker_rate', -1.0)
    assert not refused.successful and 'marker_rate' in refused.reason
    assert not set_parameter('track_points', 1).successful
    assert set_parameter('track_points', 4).successful
    stamp = last + 10 * PERIOD_NS
    after = probe.send(*plant_messages(full_state(x=7.5), pitch, stamp))
    assert len(after['track', 0].points) == 4


def test_bad_joint_states_and_odom_never_kill_the_markers_node(graph, free):
    probe = MarkersProbe(graph)
    pitch = free.pitch(0.0, 0.0)
    good = plant_messages(full_state(x=1.0), pitch, 0)
    probe.send(*good)
    stamp = PERIOD_NS * 10
    for spoil in ('nan_position', 'zero_quaternion', 'inf_joint', 'missing_joint',
                  'short_positions', 'huge'):
        stamp += PERIOD_NS * 10       # each one a frame of its own
        joint, odom = plant_messages(full_state(x=2.0), pitch, stamp)
        if spoil == 'nan_position':
            odom.pose.pose.position.x = math.nan
        elif spoil == 'zero_quaternion':
            o = odom.pose.pose.orientation
            o.x = o.y = o.z = o.w = 0.0
        elif spoil == 'inf_joint':
            joint.position = [math.inf, 0.0, 0.0, 0.0]
        elif spoil == 'missing_joint':
            joint.name, joint.position = ['rear_wheel'], [0.0]
            joint.velocity, joint.effort = [0.0], [0.0]
        elif spoil == 'short_positions':
            joint.position = [0.0]
        else:                          # far away, but a pose: drawn
            odom.pose.pose.position.x = 1e300
        probe.send(joint, odom, wait=False)
    # The node is alive and draws the next good state (the huge one was drawn, not fatal).
    final = probe.send(*plant_messages(full_state(x=3.0), pitch, stamp + PERIOD_NS * 10))
    assert final['wheels', 0].pose.position.x == pytest.approx(3.0)
    assert probe.process.poll() is None
    log = graph.log('markers')
    assert 'Traceback' not in log
    for text in ('non-finite', 'zero quaternion', 'lacks steer', 'positions'):
        assert text in log, (text, log)


def test_the_markers_node_takes_the_states_only_while_someone_watches(graph, free):
    node = graph.node
    joint_pub = node.create_publisher(JointState, 'joint_states', 100)
    odom_pub = node.create_publisher(Odometry, 'odom', 100)
    graph.start_node('markers')

    def state_subscribers():
        return joint_pub.get_subscription_count(), odom_pub.get_subscription_count()

    # Up (its markers publisher seen) and unwatched: no subscription to the plant's topics
    # in five of its looks for a watcher.
    assert graph.spin(TIMEOUT, until=lambda: node.count_publishers('markers') >= 1), \
        graph.log('markers')
    assert not graph.spin(0.5, until=lambda: state_subscribers() != (0, 0))
    arrays = []
    watcher = node.create_subscription(MarkerArray, 'markers', arrays.append, 100)
    assert graph.spin(TIMEOUT, until=lambda: state_subscribers() == (1, 1)), \
        graph.log('markers')
    joint, odom = plant_messages(full_state(x=1.0), free.pitch(0.0, 0.0), 0)
    joint_pub.publish(joint)
    odom_pub.publish(odom)
    assert graph.spin(TIMEOUT, until=lambda: len(arrays) == 1), graph.log('markers')
    node.destroy_subscription(watcher)
    assert graph.spin(TIMEOUT, until=lambda: state_subscribers() == (0, 0)), \
        graph.log('markers')
    assert 'Traceback' not in graph.log('markers')
