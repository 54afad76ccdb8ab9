"""
The reference node: plays a scenario file on yaw_rate_ref and speed_ref in simulation time.

On every clock tick it looks up the scenario's reference at that time (`Scenario.reference`,
the same lookup the ROS-free loop makes) and publishes yaw_rate_ref [rad/s, REP 103:
positive turns left] and speed_ref [m/s] when they change, and once a simulated second
while the scenario lasts (after it, references published by others hold). In
lockstep it also publishes the stamped `reference` (geometry_msgs/TwistStamped) of every
tick, which the controller waits for, so that runs are deterministic. It sends each one a
tick ahead (on /clock t, the reference of t + 1/rate; on the first /clock also that of t),
so that the controller has it when the state of that tick arrives and this node is not on
the path of every tick. In realtime and paced the controller takes the latest reference
(this node's or anyone's), so only changes and the heartbeat go out. It needs no clock of its
own: the plant's `clock` messages are its time (use_sim_time true is refused).
"""


from bike_lean_ros.control import scenario
from bike_lean_ros.core import paths
from bike_lean_ros.ros import messages, preamble, runtime, wiring
from geometry_msgs.msg import TwistStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64


class ReferenceNode(Node):
    """Publishes the references of a scenario at the simulation time of /clock."""

    NAME = 'reference'

    def __init__(self, **node_options):
        super().__init__(self.NAME, **node_options)
        parameters, values = preamble.begin(self)
        self.time_mode, path, rate = values['time_mode'], values['scenario'], values['rate']
        self.radius = parameters['rR']
        self.period_ns = round(1e9 / rate)
        self.sent_ahead = None    # [ns] stamp of the last reference sent a tick ahead
        self.scenario = scenario.load(path or paths.config_file('scenarios/paper.yaml'),
                                      self.radius)
        self.yaw_pub = wiring.publisher(self, Float64, 'yaw_rate_ref')
        self.speed_pub = wiring.publisher(self, Float64, 'speed_ref')
        if self.time_mode == 'lockstep':
            self.stamped_pub = wiring.publisher(self, TwistStamped, 'reference')
            self.stamped = TwistStamped()     # filled in place each tick, as the plant's
        wiring.subscription(self, Clock, 'clock', self.on_clock)
        self.last = None
        self.last_heartbeat = None
        self.first_clock = None
        self.get_logger().info(f'playing {self.scenario.source} '
                               f'({self.scenario.duration} s, {self.time_mode})')

    def ros_reference(self, time):
        """Return (yaw rate REP 103 [rad/s], speed [m/s]) of the scenario at `time` [s]."""
        return self.scenario.rep103_reference(time, self.radius)

    def on_clock(self, msg):
        nanoseconds = messages.nanoseconds_of(msg.clock)
        yaw_rate, speed = self.ros_reference(nanoseconds * 1e-9)
        heartbeat = nanoseconds // 1_000_000_000
        if self.first_clock is None:
            self.first_clock = nanoseconds
        # Once a simulated second while the scenario lasts (and in the first seconds after
        # this node starts), for nodes that join late; after it only changes, so that
        # references from others hold.
        playing = (nanoseconds <= round(self.scenario.duration * 1e9)
                   or nanoseconds - self.first_clock < 3_000_000_000)
        if (yaw_rate, speed) != self.last or (playing and heartbeat != self.last_heartbeat):
            self.yaw_pub.publish(Float64(data=yaw_rate))
            self.speed_pub.publish(Float64(data=speed))
            self.last, self.last_heartbeat = (yaw_rate, speed), heartbeat
        if self.time_mode == 'lockstep':
            if nanoseconds != self.sent_ahead:   # the first /clock, or one come again
                self.publish_stamped(nanoseconds, yaw_rate, speed)
            self.sent_ahead = nanoseconds + self.period_ns
            self.publish_stamped(self.sent_ahead,
                                 *self.ros_reference(self.sent_ahead * 1e-9))

    def publish_stamped(self, nanoseconds, yaw_rate, speed):
        """Publish the stamped reference of the tick at `nanoseconds`."""
        stamped = self.stamped
        messages.set_stamp(stamped.header.stamp, nanoseconds)
        stamped.twist.linear.x = speed
        stamped.twist.angular.z = yaw_rate
        self.stamped_pub.publish(stamped)


def main(args=None):
    """Run the reference node."""
    return runtime.run(ReferenceNode, args)


if __name__ == '__main__':
    runtime.exit_now(main())
