# The markers node (bike_lean_ros/ros/nodes/markers.py): visualization_msgs/MarkerArray on
# `markers`, frame odom (REP 103), for RViz and Foxglove.
/**:
  ros__parameters:
    marker_rate: 30.0            # markers per second of SIMULATED time [Hz] (live)
    track_points: 2000           # most points of the ground track's LINE_STRIP (live)
