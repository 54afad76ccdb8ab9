"""
Paths as nav_msgs/Path, to and from the ROS-free `control.path.Path`.

A path on the `path` topic is a nav_msgs/Path in frame `odom` (REP 105: x forward, y left,
metres): its poses' positions are the path's points in order; their orientations give the
path's heading there (REP 103, for viewers; the follower computes its own from the
points); z and the poses' stamps are not used. A message carries no speed: the follower
rides it at its `speed` parameter. `path_from_message` checks it with the checks of a path
file (`control.path.from_points`: at least three points, finite, no repeated point, at most
2 m apart, no turn too tight for the speed) and the frame. The path is latched
(`LATCHED`: transient local, reliable), so that a follower or a recorder that joins later
gets the last one.
"""

import math

from bike_lean_ros.control import path as paths
from bike_lean_ros.core import conventions
from bike_lean_ros.model.parameters import ParameterError
from bike_lean_ros.ros.messages import FRAME_ID
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def path_message(path):
    """Return the nav_msgs/Path (frame odom, REP 103) of a checked `control.path.Path`."""
    msg = Path()
    msg.header.frame_id = FRAME_ID
    for x, y, heading in zip(path.x, path.y, path.heading):
        pose = PoseStamped()
        pose.header.frame_id = FRAME_ID
        pose.pose.position.x = float(x)
        pose.pose.position.y = conventions.YAW_SIGN * float(y)
        yaw = conventions.YAW_SIGN * float(heading)
        pose.pose.orientation.z = math.sin(0.5 * yaw)
        pose.pose.orientation.w = math.cos(0.5 * yaw)
        msg.poses.append(pose)
    return msg


def path_from_message(msg, speed, source='path message'):
    """Return the checked Path of a nav_msgs/Path at `speed` [m/s]; ParameterError if bad."""
    frames = {msg.header.frame_id} | {p.header.frame_id for p in msg.poses}
    wrong = sorted(frames - {FRAME_ID, ''}) or ([] if msg.header.frame_id else [''])
    if wrong:
        raise ParameterError(f'{source}: frame {wrong[0]!r:.60}: expected {FRAME_ID!r} (the '
                             "plant's odometry frame)")
    x = [p.pose.position.x for p in msg.poses]
    y = [conventions.YAW_SIGN * p.pose.position.y for p in msg.poses]
    return paths.from_points(x, y, speed, source)
