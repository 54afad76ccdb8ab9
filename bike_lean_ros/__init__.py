"""bike_lean_ros: a ROS 2 simulator of a hands-free bicycle whose rider leans (Peterson 2008)."""

import sys

# `python -m bike_lean_ros.ros.nodes.<node>`: a Ctrl-C while its modules still import ends
# it quietly (core/quick_exit.py), from the package's first line on, as early as any code
# of the package can take a signal (ros/nodes/__init__.py says so again for the nodes).
if sys.argv[:1] == ['-m'] and any(argument.startswith('bike_lean_ros.ros.nodes.')
                                  for argument in getattr(sys, 'orig_argv', ())):
    from bike_lean_ros.core import quick_exit
    quick_exit.quiet_interrupt()
