"""
Messages to and from model states: joint states, odometry, torques, stamps.

Nodes only translate: messages, parameters and time to the ROS-free core. All sign and axis
changes go through `bike_lean_ros.core.conventions`; how a node spins is `ros/runtime.py`.
"""

import math

from bike_lean_ros.core import conventions, names, topics
from bike_lean_ros.model.layout import COORDINATE_INDEX as C
from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from sensor_msgs.msg import JointState


# Without rclpy's default QoS event handlers (two per publisher and subscription, each in
# every wait of the executor: a fifth of a node's CPU at 200 Hz). Used for the graph's own
# per-tick topics; the subscriptions of user inputs (torque_cmd, yaw_rate_ref, speed_ref,
# cmd_vel) keep them, so that an incompatible QoS of a publisher there is reported.
QUIET_PUBLISHER = PublisherEventCallbacks(use_default_callbacks=False)


QUIET_SUBSCRIPTION = SubscriptionEventCallbacks(use_default_callbacks=False)


FRAME_ID = 'odom'


CHILD_FRAME_ID = 'base_link'


def quiet_publisher(node, message_type, topic, depth=topics.TICK_DEPTH):
    """
    Create a publisher without rclpy's default QoS event handlers (QUIET_PUBLISHER).

    The depth by default is the per-tick topics' (`core.topics.TICK_DEPTH`): a reliable
    writer keeps that many messages for a subscriber that falls behind (a recorder, a test)
    before it drops the oldest; a lockstep run goes as fast as the controller answers, not
    as the slowest subscriber reads.
    """
    return node.create_publisher(message_type, topic, depth, event_callbacks=QUIET_PUBLISHER)


def quiet_subscription(node, message_type, topic, callback, depth):
    """Create a subscription without rclpy's default QoS event handlers."""
    return node.create_subscription(message_type, topic, callback, depth,
                                    event_callbacks=QUIET_SUBSCRIPTION)


class BadMessage(ValueError):
    """A message that cannot be used; `kind` groups it for throttled warnings."""

    def __init__(self, kind, message):
        super().__init__(message)
        self.kind = kind


# Stamps to and from nanoseconds by hand, in this one place: rclpy.time.Time.from_msg and
# to_msg do the same but cost 17 to 21 us a conversion on this machine (measured against
# 5 us for building the message itself), and a lockstep tick makes five of them.
def stamp_from_nanoseconds(nanoseconds):
    """Return the builtin_interfaces/Time of a count of nanoseconds."""
    return Time(sec=int(nanoseconds // 1_000_000_000), nanosec=int(nanoseconds % 1_000_000_000))


def set_stamp(stamp, nanoseconds):
    """Set a builtin_interfaces/Time in place to a count of nanoseconds (no new message)."""
    stamp.sec, stamp.nanosec = (int(part) for part in divmod(nanoseconds, 1_000_000_000))


def nanoseconds_of(stamp):
    """Return the nanoseconds of a builtin_interfaces/Time."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


S = names.FULL_STATE_INDEX


def new_joint_state():
    """Return the plant's sensor_msgs/JointState, its names set, for `fill_joint_state`."""
    return JointState(name=list(conventions.JOINTS))


def fill_joint_state(msg, stamp, state, rates, torques):
    """
    Fill the plant's JointState of steer, rider_lean, rear_wheel, front_wheel in place.

    The efforts are the torques applied (two, or three with the steer torque; model order).
    """
    signs = conventions.JOINT_SIGNS   # the joints in conventions.JOINTS order
    msg.header.stamp = stamp
    msg.position = [signs['steer'] * float(state[S['steer']]),
                    signs['rider_lean'] * float(state[S['rider_lean']]),
                    signs['rear_wheel'] * float(state[S['rear_wheel_angle']]),
                    signs['front_wheel'] * float(state[S['front_wheel_angle']])]
    msg.velocity = [signs['steer'] * float(state[S['steer_rate']]),
                    signs['rider_lean'] * float(state[S['rider_lean_rate']]),
                    signs['rear_wheel'] * float(state[S['rear_wheel_rate']]),
                    signs['front_wheel'] * float(rates[C['front_wheel_angle']])]
    steer = float(torques[names.INPUT_INDEX['steer_torque']]) if len(torques) > 2 else 0.0
    msg.effort = [signs['steer'] * steer, signs['rider_lean'] * float(torques[0]),
                  signs['rear_wheel'] * float(torques[1]), 0.0]
    return msg


def new_odometry():
    """Return the plant's nav_msgs/Odometry, its frames set, for `fill_odometry`."""
    msg = Odometry()
    msg.header.frame_id = FRAME_ID
    msg.child_frame_id = CHILD_FRAME_ID
    return msg


def fill_odometry(msg, stamp, q, rates):
    """Fill the Odometry of the rear contact point (base_link) in odom in place, REP 103."""
    msg.header.stamp = stamp
    yaw, lean, pitch = float(q[C['yaw']]), float(q[C['lean']]), float(q[C['pitch']])
    msg.pose.pose.position.x = float(q[C['x']])
    msg.pose.pose.position.y = conventions.YAW_SIGN * float(q[C['y']])
    quaternion = conventions.quaternion_from_model(yaw, lean, pitch)
    o = msg.pose.pose.orientation
    o.x, o.y, o.z, o.w = quaternion
    linear = conventions.body_linear_velocity(yaw, lean, pitch, float(rates[C['x']]),
                                              float(rates[C['y']]))
    angular = conventions.body_angular_velocity(lean, pitch, float(rates[C['yaw']]),
                                                float(rates[C['lean']]),
                                                float(rates[C['pitch']]))
    t = msg.twist.twist
    t.linear.x, t.linear.y, t.linear.z = linear
    t.angular.x, t.angular.y, t.angular.z = angular
    return msg


def model_state_from_messages(joint_state, odometry):
    """
    Return the paper's seven states and the outputs z = (yaw rate, wheel rate), model signs.

    Raises ValueError if a joint is missing or a value is not finite.
    """
    index = {name: i for i, name in enumerate(joint_state.name)}
    missing = [j for j in conventions.JOINTS[:3] if j not in index]
    if missing:
        raise ValueError(f'joint_states lacks {", ".join(missing)}')
    if len(joint_state.position) != len(joint_state.name) or len(
            joint_state.velocity) != len(joint_state.name):
        raise ValueError('joint_states has position or velocity of the wrong length')
    signs = conventions.JOINT_SIGNS

    def joint(name, field):
        return signs[name] * getattr(joint_state, field)[index[name]]
    o = odometry.pose.pose.orientation
    _, lean, pitch = conventions.model_angles_from_quaternion((o.x, o.y, o.z, o.w))
    w = odometry.twist.twist.angular
    yaw_rate, lean_rate, _ = conventions.model_rates_from_body_angular_velocity(
        lean, pitch, (w.x, w.y, w.z))
    values = {'lean': lean, 'steer': joint('steer', 'position'),
              'rider_lean': joint('rider_lean', 'position'), 'lean_rate': lean_rate,
              'rear_wheel_rate': joint('rear_wheel', 'velocity'),
              'steer_rate': joint('steer', 'velocity'),
              'rider_lean_rate': joint('rider_lean', 'velocity')}
    x = [values[name] for name in names.STATES]
    z = [yaw_rate, values['rear_wheel_rate']]
    if not all(math.isfinite(v) for v in x + z):
        raise ValueError('state messages hold non-finite values')
    return np.array(x), np.array(z)


def torque_message(stamp, torques, inputs=names.INPUTS, msg=None):
    """
    Build the torque_cmd sensor_msgs/JointState of a law's torques [N m], ROS signs.

    `torques` are in names.ALL_INPUTS order (two: the paper's, or three); `inputs` names the
    ones the law drives (control.modes.MODE_INPUTS), which become the message's joints.
    `stamp`: a builtin_interfaces/Time, or nanoseconds. Given `msg`, fills it in place.
    """
    msg = JointState() if msg is None else msg
    if isinstance(stamp, int):
        set_stamp(msg.header.stamp, stamp)
    else:
        msg.header.stamp = stamp
    joints = [conventions.ALL_TORQUE_JOINTS[names.INPUT_INDEX[i]] for i in inputs]
    msg.name = joints
    msg.effort = [conventions.JOINT_SIGNS[j] * float(torques[names.INPUT_INDEX[i]])
                  for i, j in zip(inputs, joints)]
    return msg


# The joint sets a torque_cmd may name: the torques of a controller (names.INPUT_SETS).
ACCEPTED_TORQUE_JOINTS = sorted(tuple(sorted(conventions.ALL_TORQUE_JOINTS[
    names.INPUT_INDEX[i]] for i in inputs)) for inputs in names.INPUT_SETS)


def torques_from_message(msg):
    """
    Return the model torques of a torque_cmd; BadMessage says what is wrong with it.

    Two efforts (rider_lean, rear_wheel: the paper's) give the two torques of names.INPUTS;
    a set with the steer effort (rider_lean, rear_wheel, steer; or rear_wheel, steer, the
    rider's hinge passive) gives the three of names.ALL_INPUTS, a joint not named zero.
    """
    if len(msg.effort) != len(msg.name):
        raise BadMessage('length', f'{len(msg.name)} names but {len(msg.effort)} efforts')
    if tuple(sorted(msg.name)) not in ACCEPTED_TORQUE_JOINTS:
        raise BadMessage('names', f'joint names {list(msg.name)}, expected one of '
                         f'{[list(s) for s in ACCEPTED_TORQUE_JOINTS]}')
    efforts = dict(zip(msg.name, msg.effort))
    if not all(math.isfinite(v) for v in efforts.values()):
        raise BadMessage('non-finite', f'non-finite effort {list(msg.effort)}')
    joints = (conventions.TORQUE_JOINTS if 'steer' not in efforts
              else conventions.ALL_TORQUE_JOINTS)
    return np.array([conventions.JOINT_SIGNS[j] * efforts.get(j, 0.0) for j in joints])
