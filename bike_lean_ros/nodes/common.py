"""
What the nodes share: parameter declaration, messages to and from model states, main().

Nodes only translate: messages, parameters and time to the ROS-free core. All sign and axis
changes go through `bike_lean_ros.conventions`.
"""

import math
import signal
import sys
import time

from bike_lean_ros import conventions, names, paths
from bike_lean_ros.model.parameters import BicycleParameters, ParameterError, \
    ros_parameters
from bike_lean_ros.model.parameters import read_yaml
from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry
import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
import rclpy
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState

TIME_MODES = ('realtime', 'lockstep')
STOP_POLL = 0.1    # [s wall] how often the spin looks whether a signal asked it to stop
# Without rclpy's default QoS event handlers (two per publisher and subscription, each in
# every wait of the executor: a fifth of a node's CPU at 200 Hz). Used for the graph's own
# per-tick topics; the subscriptions of user inputs (torque_cmd, yaw_rate_ref, speed_ref,
# cmd_vel) keep them, so that an incompatible QoS of a publisher there is reported.
QUIET_PUBLISHER = PublisherEventCallbacks(use_default_callbacks=False)
# History depth of the per-tick publishers: a reliable writer keeps this many messages for a
# subscriber that falls behind (a recorder, a test) before it drops the oldest; 1000 ticks
# is 5 s at 200 Hz (a lockstep run goes as fast as the controller answers, not as the
# slowest subscriber reads).
TICK_QUEUE = 1000
QUIET_SUBSCRIPTION = SubscriptionEventCallbacks(use_default_callbacks=False)
FRAME_ID = 'odom'
CHILD_FRAME_ID = 'base_link'


def quiet_publisher(node, message_type, topic, depth=TICK_QUEUE):
    """Create a publisher without rclpy's default QoS event handlers (QUIET_PUBLISHER)."""
    return node.create_publisher(message_type, topic, depth, event_callbacks=QUIET_PUBLISHER)


def quiet_subscription(node, message_type, topic, callback, depth):
    """Create a subscription without rclpy's default QoS event handlers."""
    return node.create_subscription(message_type, topic, callback, depth,
                                    event_callbacks=QUIET_SUBSCRIPTION)


def declare(node, name, default, description):
    """Declare a parameter with its description and return its value."""
    try:
        node.declare_parameter(name, default, ParameterDescriptor(description=description))
    except InvalidParameterTypeException as error:
        raise ParameterError(f'ROS parameters of {node.get_fully_qualified_name()}: {name}: '
                             f'expected the type of {default!r} ({error})') from None
    return node.get_parameter(name).value


def declare_bicycle_parameters(node):
    """Declare the bicycle's parameters (defaults: config/bicycle.yaml) and validate them."""
    defaults = ros_parameters(read_yaml(paths.config_file('bicycle.yaml')), 'bicycle.yaml')
    values = {name: declare(node, name, float(value), f'bicycle parameter {name} (SI units, '
                            'Meijaard 2007 / Peterson & Hubbard 2008 Table 2)')
              for name, value in defaults.items()}
    return BicycleParameters(values, source=f'ROS parameters of {node.get_fully_qualified_name()}')


def declare_rate(node, use):
    """Declare `rate`, the control rate [Hz] of controller.yaml, and check it is positive."""
    rate = declare(node, 'rate', 200.0, f'control rate [Hz] (from controller.yaml): {use}')
    if not (math.isfinite(rate) and rate > 0.0):
        raise ParameterError(f'ROS parameters of {node.get_fully_qualified_name()}: rate: '
                             f'must be a positive number, got {rate!r}')
    return rate


def declare_time_mode(node):
    """Declare time_mode (realtime or lockstep) and check it."""
    mode = declare(node, 'time_mode', 'realtime',
                   'realtime: paced to the wall clock; lockstep: one control period per '
                   'command, as fast as the machine allows')
    if mode not in TIME_MODES:
        raise ParameterError(f'ROS parameters of {node.get_fully_qualified_name()}: '
                             f'time_mode: expected realtime or lockstep, got {mode!r}')
    return mode


class BadMessage(ValueError):
    """A message that cannot be used; `kind` groups it for throttled warnings."""

    def __init__(self, kind, message):
        super().__init__(message)
        self.kind = kind


class Warnings:
    """
    Warnings throttled per kind: each kind at most once per `period` wall seconds.

    rclpy's throttling is per call site, which would hide a second kind of bad input behind
    the first; here each kind (e.g. 'speed clamped') has its own clock, and the count of
    the warnings held back is told with the next one.
    """

    def __init__(self, logger, period=1.0):
        self.logger = logger
        self.period = period
        self.last = {}
        self.held = {}

    def __call__(self, kind, message):
        now = time.monotonic()
        if now - self.last.get(kind, -math.inf) >= self.period:
            held = self.held.pop(kind, 0)
            self.logger.warning(message + (f' ({held} more like it held back)' if held else ''))
            self.last[kind] = now
        else:
            self.held[kind] = self.held.get(kind, 0) + 1


def stamp_from_nanoseconds(nanoseconds):
    """Return the builtin_interfaces/Time of a count of nanoseconds."""
    return Time(sec=int(nanoseconds // 1_000_000_000), nanosec=int(nanoseconds % 1_000_000_000))


def nanoseconds_of(stamp):
    """Return the nanoseconds of a builtin_interfaces/Time."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


S = names.FULL_STATE_INDEX


def joint_state_message(stamp, state, rates, torques):
    """Build the plant's sensor_msgs/JointState: steer, rider_lean, rear_wheel, front_wheel."""
    from bike_lean_ros.model.bicycle import COORDINATE_INDEX
    model_positions = {'steer': state[S['steer']], 'rider_lean': state[S['rider_lean']],
                       'rear_wheel': state[S['rear_wheel_angle']],
                       'front_wheel': state[S['front_wheel_angle']]}
    model_rates = {'steer': state[S['steer_rate']],
                   'rider_lean': state[S['rider_lean_rate']],
                   'rear_wheel': state[S['rear_wheel_rate']],
                   'front_wheel': rates[COORDINATE_INDEX['front_wheel_angle']]}
    model_efforts = {'steer': 0.0, 'rider_lean': torques[0], 'rear_wheel': torques[1],
                     'front_wheel': 0.0}
    msg = JointState()
    msg.header.stamp = stamp
    msg.name = list(conventions.JOINTS)
    signs = conventions.JOINT_SIGNS
    msg.position = [signs[j] * float(model_positions[j]) for j in conventions.JOINTS]
    msg.velocity = [signs[j] * float(model_rates[j]) for j in conventions.JOINTS]
    msg.effort = [signs[j] * float(model_efforts[j]) for j in conventions.JOINTS]
    return msg


def odometry_message(stamp, state, q, rates):
    """Build the nav_msgs/Odometry of the rear contact point (base_link) in odom, REP 103."""
    from bike_lean_ros.model.bicycle import COORDINATE_INDEX as C
    msg = Odometry()
    msg.header.stamp = stamp
    msg.header.frame_id = FRAME_ID
    msg.child_frame_id = CHILD_FRAME_ID
    yaw, lean, pitch = q[C['yaw']], q[C['lean']], q[C['pitch']]
    msg.pose.pose.position.x = float(q[C['x']])
    msg.pose.pose.position.y = conventions.YAW_SIGN * float(q[C['y']])
    quaternion = conventions.quaternion_from_model(yaw, lean, pitch)
    o = msg.pose.pose.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in quaternion)
    linear = conventions.body_linear_velocity(yaw, lean, pitch, rates[C['x']], rates[C['y']])
    angular = conventions.body_angular_velocity(lean, pitch, rates[C['yaw']],
                                                rates[C['lean']], rates[C['pitch']])
    t = msg.twist.twist
    t.linear.x, t.linear.y, t.linear.z = (float(v) for v in linear)
    t.angular.x, t.angular.y, t.angular.z = (float(v) for v in angular)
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
    x = np.zeros(len(names.STATES))
    values = {'lean': lean, 'steer': joint('steer', 'position'),
              'rider_lean': joint('rider_lean', 'position'), 'lean_rate': lean_rate,
              'rear_wheel_rate': joint('rear_wheel', 'velocity'),
              'steer_rate': joint('steer', 'velocity'),
              'rider_lean_rate': joint('rider_lean', 'velocity')}
    for name, value in values.items():
        x[names.STATE_INDEX[name]] = value
    z = np.array([yaw_rate, x[names.STATE_INDEX['rear_wheel_rate']]])
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(z))):
        raise ValueError('state messages hold non-finite values')
    return x, z


def torque_message(stamp, torques):
    """Build the torque_cmd sensor_msgs/JointState of the two torques [N m], ROS signs."""
    msg = JointState()
    msg.header.stamp = stamp
    msg.name = list(conventions.TORQUE_JOINTS)
    msg.effort = [conventions.JOINT_SIGNS[j] * float(t)
                  for j, t in zip(conventions.TORQUE_JOINTS, torques)]
    return msg


def torques_from_message(msg):
    """Return the model torques of a torque_cmd; BadMessage says what is wrong with it."""
    if len(msg.effort) != len(msg.name):
        raise BadMessage('length', f'{len(msg.name)} names but {len(msg.effort)} efforts')
    if sorted(msg.name) != sorted(conventions.TORQUE_JOINTS):
        raise BadMessage('names', f'joint names {list(msg.name)}, expected exactly '
                         f'{list(conventions.TORQUE_JOINTS)}')
    efforts = dict(zip(msg.name, msg.effort))
    if not all(math.isfinite(v) for v in efforts.values()):
        raise BadMessage('non-finite', f'non-finite effort {list(msg.effort)}')
    return np.array([conventions.JOINT_SIGNS[j] * efforts[j]
                     for j in conventions.TORQUE_JOINTS])


def run(node_class, args=None):
    """
    Build the node and spin it until Ctrl-C or SIGTERM, always cleaning up.

    A signal stops the spin between callbacks, never inside one (within STOP_POLL s), so
    that a tick's messages all go out or none do. Returns 0, or 2 when the node's
    parameters are invalid (one line on stderr).
    """
    args = list(sys.argv if args is None else args)
    if not any(a.startswith('/clock:=') for a in args):
        # rclpy's time source listens on /clock; the plant publishes the relative `clock`,
        # so under a namespace each graph keeps its own time.
        args += ['--ros-args', '-r', '/clock:=clock']
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = []
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda number, frame: stop.append(number))
    node = None
    try:
        node = node_class()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop and rclpy.ok():
            executor.spin_once(timeout_sec=STOP_POLL)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ParameterError as error:
        print(f'{node_class.__name__}: error: {error}', file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
