"""
The ROS 2 layer: the spin loop, messages, parameters, the nodes, replay.

rclpy finds its middleware through AMENT_PREFIX_PATH: when it is unset (a `pip install .`
into an environment, with no ROS set-up sourced), it is set here to the environment the
package is installed in, before anything imports rclpy.
"""

from bike_lean_ros.core.paths import ensure_ament_prefix

ensure_ament_prefix()
