"""
What your own controller needs of this package: the state, the reference and the torques.

`bike-lean-bringup --controller external` starts the graph without its controller; your
node subscribes to `joint_states` and `odom` (and, in lockstep, `reference`), and answers
each tick's state with a `torque_cmd` stamped with that tick's stamp (the handshake:
docs/time-modes.md). The examples in `examples/` use only this module of the package:

    x, z = state_from_messages(joint_state, odometry)  # model states and outputs
    r = reference_from_message(twist_stamped, radius)  # lockstep's stamped reference
    r = reference(yaw_rate_ref, speed_ref, radius)     # or from the Float64 topics
    msg = torque_message(joint_state.header.stamp, [tau_rider_lean, tau_rear_wheel])
    run(MyController)                                  # rclpy.init, spin, quiet Ctrl-C

Everything is in the model's signs and SI units (Meijaard et al. 2007: x forward, y right,
z down; a positive yaw rate turns right), converted from the topics' REP 103 signs here:
`x` holds the paper's seven states in the order of `STATES`, `z` the outputs (yaw rate,
rear wheel rate) [rad/s], `r` the reference in the outputs' order. A positive rider lean
torque leans the upper body right; a negative rear wheel torque drives the bicycle forward
(forward motion is a negative rear wheel rate, -speed / rear wheel radius).
"""

from bike_lean_ros.core import conventions, names, paths, topics
from bike_lean_ros.ros import messages

STATES = names.STATES           # lean, steer, rider_lean, lean_rate, rear_wheel_rate, ...
OUTPUTS = names.OUTPUTS         # yaw_rate, rear_wheel_rate
INPUTS = names.INPUTS           # rider_lean_torque, rear_wheel_torque: the paper's two
ALL_INPUTS = names.ALL_INPUTS   # and steer_torque
# History depth of your torque_cmd publisher: the catalogue's, as the plant's per-tick
# publishers. A lockstep plant runs up to a few hundred ticks ahead of a recorder that falls
# behind (sim.ticker.RECORDER_LAG); a shallower reliable writer drops answers the recorder
# has not got, and the bag misses them.
TORQUE_QUEUE = topics.BY_NAME['torque_cmd'].depth


def state_from_messages(joint_state, odometry):
    """
    Return (x, z) of a tick: the seven states and the two outputs, numpy arrays, model signs.

    `joint_state` (sensor_msgs/JointState) and `odometry` (nav_msgs/Odometry) are the
    plant's messages of one tick (their stamps equal). Raises ValueError on a joint missing
    or a value not finite.
    """
    return messages.model_state_from_messages(joint_state, odometry)


def stamp_of(msg):
    """Return the stamp of a message's header in integer nanoseconds (a tick's key)."""
    return messages.nanoseconds_of(msg.header.stamp)


def reference(yaw_rate, speed, radius, hold=None):
    """
    Return the reference r = (yaw rate, rear wheel rate) [rad/s], model signs.

    `yaw_rate` [rad/s] and `speed` [m/s] as the topics carry them (REP 103: a positive yaw
    rate turns left); `radius` the rear wheel radius [m]. `speed` None (no speed reference
    yet): the rear wheel rate `hold` [rad/s], e.g. the measured one. The conversion of the
    package's controller, which also clamps a reference outside the speeds its gains hold
    (this does not).
    """
    wheel = hold if speed is None else conventions.speed_to_rear_wheel_rate(speed, radius)
    return conventions.YAW_SIGN * yaw_rate, wheel


def reference_from_message(msg, radius):
    """
    Return the reference r of lockstep's stamped `reference` (geometry_msgs/TwistStamped).

    linear.x is the speed [m/s], angular.z the yaw rate [rad/s] (REP 103); `radius` the rear
    wheel radius [m].
    """
    return reference(msg.twist.angular.z, msg.twist.linear.x, radius)


def speed_to_rear_wheel_rate(speed, radius):
    """Return the rear wheel rate [rad/s] of a forward speed [m/s]: -speed / radius."""
    return conventions.speed_to_rear_wheel_rate(speed, radius)


def rear_wheel_radius(bicycle_yaml=None):
    """Return the rear wheel radius rR [m] of a bicycle file (default: the package's)."""
    from bike_lean_ros.model.parameters import BicycleParameters
    return BicycleParameters.from_yaml(bicycle_yaml or paths.config_file('bicycle.yaml'))['rR']


def torque_message(stamp, torques, inputs=INPUTS):
    """
    Return the torque_cmd (sensor_msgs/JointState) of `torques` [N m], stamped `stamp`.

    `stamp` is the builtin_interfaces/Time of the state answered (its header's stamp);
    `torques` in ALL_INPUTS order, model signs: the paper's two (rider lean, rear wheel) or
    all three; `inputs` names the ones sent, which become the message's joints (the plant
    takes rider_lean + rear_wheel, all three, or rear_wheel + steer).
    """
    return messages.torque_message(stamp, torques, inputs)


def run(node_class, args=None):
    """
    Run a node of `node_class()` until Ctrl-C or the end of ROS, quietly; return 0.

    rclpy.init, spin, and a Ctrl-C that ends the node without a traceback. The process
    takes the graph's Fast DDS profile as the package's nodes do (a reliable writer's
    heartbeat every 20 ms; `ros/runtime.py: dds_profile`), unless you name a profile.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from bike_lean_ros.ros.runtime import dds_profile
    dds_profile()
    rclpy.init(args=args)
    try:
        node = node_class()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()
    return 0
