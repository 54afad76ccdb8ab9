"""
What your own controller needs of this package: the state, the reference and the torques.

`bike-lean-bringup --controller external` starts the graph without its controller; your
node subscribes to `joint_states` and `odom` (and, in lockstep, `reference`), and answers
each tick's state with a `torque_cmd` stamped with that tick's stamp (the handshake:
docs/time-modes.md). The examples in `examples/` use only this module of the package.
`answer_ticks(node, law)` does the whole handshake with the package's controller's own
rules (`sim/answering.py`: the two messages of a tick paired by stamp, each state answered
once, in lockstep with its tick's reference, a state sent again answered again), so that
your node is only its law `law(x, z, r) -> torques`:

    answer_ticks(self, self.law)                       # in your node's __init__
    run(MyController)                                  # rclpy.init, spin, quiet Ctrl-C

The parts, for a node that does the handshake itself:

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
from bike_lean_ros.sim.answering import Answer, Answering, Resend, StampPairs  # noqa: F401
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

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


class _Ticks:
    """The handshake of `answer_ticks` on one node: its subscriptions and the rules."""

    def __init__(self, node, law, inputs, radius):
        self.node, self.law, self.inputs = node, law, inputs
        self.radius = rear_wheel_radius() if radius is None else radius
        self.pairs, self.rules = StampPairs(keep=1), Answering(lockstep=False)
        self.latest = {'yaw_rate_ref': 0.0, 'speed_ref': None}  # [rad/s] REP 103, [m/s]
        self.hold = None     # no speed_ref yet: the first state's rear wheel rate, held
        depth = {name: topics.BY_NAME[name].depth for name in topics.BY_NAME}
        self.torque_pub = node.create_publisher(JointState, 'torque_cmd', depth['torque_cmd'])
        node.create_subscription(JointState, 'joint_states', lambda m: self.on_state(
            self.pairs.first(stamp_of(m), m)), depth['joint_states'])
        node.create_subscription(Odometry, 'odom', lambda m: self.on_state(
            self.pairs.second(stamp_of(m), m)), depth['odom'])
        node.create_subscription(TwistStamped, 'reference', lambda m: self.act(
            self.rules.reference(stamp_of(m), reference_from_message(m, self.radius))),
            depth['reference'])
        for name in self.latest:
            node.create_subscription(Float64, name, lambda m, n=name: self.latest.update(
                {n: m.data}), depth[name])

    def on_state(self, pair):
        if pair is None:                     # the other message of the tick not yet here
            return
        joint_state, odometry = pair
        try:
            x, z = state_from_messages(joint_state, odometry)
        except ValueError as error:
            self.node.get_logger().warning(f'state ignored: {error}')
            return
        # Lockstep while someone sends the stamped reference: wait for each tick's.
        self.rules.lockstep = self.node.count_publishers('reference') > 0
        self.act(self.rules.state(stamp_of(joint_state), (x, z)))

    def act(self, action):
        if isinstance(action, Resend):
            self.torque_pub.publish(action.command)
        elif isinstance(action, Answer):
            x, z = action.state
            r = action.reference
            if r is None:                    # not lockstep: the latest references
                if self.hold is None:
                    self.hold = z[1]
                r = reference(self.latest['yaw_rate_ref'], self.latest['speed_ref'],
                              self.radius, hold=self.hold)
            command = messages.torque_message(action.stamp, self.law(x, z, r), self.inputs)
            self.rules.answered(action.stamp, command)
            self.torque_pub.publish(command)


def answer_ticks(node, law, inputs=INPUTS, radius=None):
    """
    Answer every tick of the plant on `node` with `law(x, z, r) -> torques` [N m].

    Creates the publisher of torque_cmd and the subscriptions to joint_states, odom,
    reference, yaw_rate_ref and speed_ref (the catalogue's depths). `x`, `z`: the tick's
    states and outputs; `r`: in lockstep (while the stamped `reference` has a publisher)
    that tick's reference, else the latest yaw_rate_ref (0 until one comes) and speed_ref
    (until one comes: the rear wheel rate of the first state answered, held). `torques`
    in ALL_INPUTS order, `inputs` names the ones sent (see `torque_message`); `radius` the
    rear wheel radius [m] (default: the package's bicycle's). Returns the handshake's
    state (`.rules`: the `Answering`).
    """
    return _Ticks(node, law, inputs, radius)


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
