"""ROS-free basics every layer uses: names, conventions, paths, errors, limits."""
