"""
Drive the bicycle from Python, without the `ros2` command line: a left turn on cmd_vel.

Beside a running graph that leaves the references to you (in another terminal:
`bike-lean-bringup --mode paced --no-reference`), `python examples/drive_turn.py` asks for
6 m/s and a yaw rate of +0.2 rad/s (REP 103, as every topic: positive turns left) on
`cmd_vel`, ten times a second, and prints once a simulated second what `odom` says: the
time, the position and the yaw rate. `--seconds N` (default 8) ends it after N simulated
seconds; Ctrl-C ends it at once.
"""

import argparse
import sys

from bike_lean_ros.ros import external
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.node import Node

SPEED, YAW_RATE = 6.0, 0.2     # [m/s], [rad/s] REP 103: positive turns left


class Driver(Node):
    """Publishes the turn on cmd_vel; prints odom once a simulated second."""

    seconds = 8.0

    def __init__(self):
        super().__init__('drive_turn')
        self.command = self.create_publisher(Twist, 'cmd_vel', 10)
        self.create_subscription(Odometry, 'odom', self.on_odom, 10)
        self.create_timer(0.1, self.drive)
        self.printed = -1
        print('drive_turn: waiting for odom (is a graph running?)', flush=True)

    def drive(self):
        twist = Twist()
        twist.linear.x, twist.angular.z = SPEED, YAW_RATE
        self.command.publish(twist)

    def on_odom(self, msg):
        time = external.stamp_of(msg) * 1e-9    # [s] simulated
        if int(time) > self.printed:
            self.printed = int(time)
            p = msg.pose.pose.position
            print(f'drive_turn: t = {time:5.2f} s  x = {p.x:7.2f} m  y = {p.y:7.2f} m  '
                  f'yaw rate {msg.twist.twist.angular.z:+.3f} rad/s', flush=True)
        if time >= self.seconds:
            raise SystemExit(0)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--seconds', type=float, default=8.0,
                        help='simulated seconds to drive (default 8)')
    Driver.seconds = parser.parse_args().seconds
    try:
        return external.run(Driver, args=[])
    except SystemExit as end:
        return end.code


if __name__ == '__main__':
    sys.exit(main())
