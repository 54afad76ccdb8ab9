"""
The path follower node: yaw-rate and speed references from a path on the ground and odom.

Inputs: `path` (nav_msgs/Path in frame odom, latched: `ros/path_messages.py` says what it
holds) and `odom` (the plant's). Outputs: yaw_rate_ref [rad/s, REP 103: positive turns left]
and speed_ref [m/s] (std_msgs/Float64) for every state, and in lockstep the stamped
`reference` (geometry_msgs/TwistStamped) of that state's tick, which the controller waits
for. The law is `control.path_following.PathFollower`, the one `bike-lean simulate --path`
runs (an LQR on cross-track and heading error with the path's curvature previewed, tuned
for the inner loop's `mode`): it answers odom of tick k with the reference of tick k, as
the ROS-free loop does, so that a lockstep run equals it.

A path that cannot be used (fewer than three poses, a non-finite value, a repeated point,
a frame other than odom, a turn too tight for `speed`) is rejected with one warning line
and the last good path stays. A new path restarts the follower at its first point. A state
sent again (the plant re-sends a state nobody answered) gets the same answer again; a stamp
that goes back (the plant restarted) or a reset of the plant (its diagnostics' `resets`)
restarts the follower. Its diagnostics (1 Hz wall, and
when the path's end is passed) carry the cross-track figures of `PathTracking`, which
bringup's summary prints.
"""

import math
import time

from bike_lean_ros.control.path_following import PathFollower, PathTracking
from bike_lean_ros.core import conventions, reports
from bike_lean_ros.model.parameters import ParameterError
from bike_lean_ros.ros import diagnostics, messages, path_messages, preamble, runtime, \
    wiring
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from std_msgs.msg import Float64


class PathFollowerNode(Node):
    """ROS shell around `control.path_following.PathFollower`."""

    NAME = 'path_follower'

    def __init__(self, **node_options):
        super().__init__(self.NAME, **node_options)
        parameters, values = preamble.begin(self, diagnostics=True)
        self.radius = parameters['rR']
        self.time_mode = values['time_mode']
        self.period = 1.0 / values['rate']
        self.mode, self.speed = values['mode'], values['speed']
        self.path_msg = None       # the last good path message
        self.follower = None
        self.tracking = PathTracking()
        self.last = None           # (stamp ns, ROS yaw rate) of the last answer
        self.pending = None        # an odom that came before any path
        self.rejected = 0
        self.last_diagnostics = -math.inf
        self.yaw_pub = wiring.publisher(self, Float64, 'yaw_rate_ref')
        self.speed_pub = wiring.publisher(self, Float64, 'speed_ref')
        self.stamped_pub = (wiring.publisher(self, TwistStamped, 'reference')
                            if self.time_mode == 'lockstep' else None)
        wiring.subscription(self, Path, 'path', self.on_path)
        wiring.subscription(self, Odometry, 'odom', self.on_odometry)
        self.resets_seen = None
        wiring.subscription(self, DiagnosticArray, 'diagnostics', self.on_diagnostics)
        self.add_on_set_parameters_callback(self.check_parameters)
        self.get_logger().info(f'following paths at {self.speed:g} m/s for the {self.mode} '
                               f'inner loop, {self.time_mode}; waiting for a path')

    def _follower(self, msg, speed):
        """Return a PathFollower of a path message at `speed`; ParameterError if unusable."""
        path = path_messages.path_from_message(msg, speed)
        return PathFollower(path, self.radius, self.period, self.mode)

    def check_parameters(self, parameters):
        """Take a new speed if it is valid and the current path can be ridden at it."""
        for parameter in parameters:
            if parameter.name != 'speed':
                continue
            speed = parameter.value     # a float in range: rcl checks it (declarations)
            try:
                follower = (self._follower(self.path_msg, speed) if self.path_msg is not None
                            else None)
            except ParameterError as error:
                return SetParametersResult(successful=False, reason=str(error))
            self.speed = speed
            if follower is not None:
                self._start(follower, f'the path again at {speed:g} m/s')
        return SetParametersResult(successful=True)

    def on_path(self, msg):
        """Check a path; follow it from its first point, or keep the last good one."""
        try:
            follower = self._follower(msg, self.speed)
        except ParameterError as error:
            self.rejected += 1
            kept = 'the last good path stays' if self.follower else 'no path yet'
            self.warn('path', f'path ignored: {error}; {kept}')
            self.publish_diagnostics(force=True)
            return
        self.path_msg = msg
        path = follower.path
        self._start(follower, f'a path of {len(path.s)} points, {path.length:.1f} m')

    def _start(self, follower, what):
        self.follower = follower
        self.tracking = PathTracking()
        self.last = None
        self.get_logger().info(f'following {what} at {follower.path.speed:g} m/s')
        if self.pending is not None:
            pending, self.pending = self.pending, None
            self.on_odometry(pending)
        self.publish_diagnostics(force=True)

    def on_diagnostics(self, msg):
        """Follow the plant: after its reset (back to the path's start) start the path again."""
        for _, plant in reports.read_array(msg, reports.PlantReport):
            if (self.resets_seen is not None and plant.resets != self.resets_seen
                    and self.follower):
                self.follower.reset()
                self.tracking = PathTracking()
                self.get_logger().info('plant reset: the path starts again')
            self.resets_seen = plant.resets

    def on_odometry(self, msg):
        """Answer each new state with the reference of its tick; a re-sent one again."""
        stamp = messages.nanoseconds_of(msg.header.stamp)
        if self.follower is None:
            self.pending = msg
            self.warn('no path', 'odom: no path to follow yet (publish one on path)')
            return
        if self.last is not None and stamp == self.last[0]:
            self.publish(*self.last)
            return
        if self.last is not None and stamp < self.last[0]:
            self.follower.reset()
            self.tracking = PathTracking()
            self.get_logger().info('simulation time went back: the path starts again')
        p, o = msg.pose.pose.position, msg.pose.pose.orientation
        yaw, _, _ = conventions.model_angles_from_quaternion((o.x, o.y, o.z, o.w))
        x, y = p.x, conventions.YAW_SIGN * p.y
        if not all(math.isfinite(v) for v in (x, y, yaw)):
            self.warn('state', 'odom ignored: non-finite pose')
            return
        yaw_rate, _ = self.follower(x, y, yaw)
        was_completed = self.tracking.completion_time is not None
        self.tracking.update(stamp * 1e-9, self.follower.errors)
        self.last = (stamp, conventions.YAW_SIGN * yaw_rate)
        self.publish(*self.last)
        if self.tracking.completion_time is not None and not was_completed:
            self.publish_diagnostics(force=True)

    def publish(self, stamp, yaw_rate):
        """Publish the reference of the tick at `stamp` [ns] (REP 103 yaw rate, speed)."""
        speed = self.follower.path.speed
        self.yaw_pub.publish(Float64(data=yaw_rate))
        self.speed_pub.publish(Float64(data=speed))
        if self.stamped_pub is not None:
            stamped = TwistStamped()
            stamped.header.stamp = messages.stamp_from_nanoseconds(stamp)
            stamped.twist.linear.x = speed
            stamped.twist.angular.z = yaw_rate
            self.stamped_pub.publish(stamped)

    def publish_diagnostics(self, force=False):
        """Publish the path and its cross-track figures once a second, or now if forced."""
        now = time.monotonic()
        if not force and now - self.last_diagnostics < 0.5 * preamble.DIAGNOSTICS_PERIOD:
            return
        self.last_diagnostics = now
        t, follower = self.tracking, self.follower
        level, message = ((reports.WARN, 'waiting for a path') if follower is None
                          else (reports.OK, 'completed' if t.completion_time
                                is not None else 'following'))
        errors = follower.errors if follower else None
        sign = conventions.YAW_SIGN
        path = follower.path if follower else None
        # REP 103 signs: positive left of the path, and heading left of its tangent.
        report = reports.FollowerReport(
            level=level, message=message, points=len(path.s) if path else 0,
            length=path.length if path else math.nan,
            speed=path.speed if path else self.speed,
            last_stamp=None if self.last is None else self.last[0], ticks=t.ticks,
            cross_track_error=sign * errors.cross_track if errors else math.nan,
            heading_error=sign * errors.heading if errors else math.nan,
            rms_cross_track_error=t.rms_cross_track,
            max_cross_track_error=t.max_cross_track,
            completion_time=t.completion_time, rejected_paths=self.rejected)
        self.diag_pub.publish(diagnostics.array_of(report, self.get_fully_qualified_name()))


def main(args=None):
    """Run the path follower node."""
    return runtime.run(PathFollowerNode, args)


if __name__ == '__main__':
    runtime.exit_now(main())
