"""The ROS 2 nodes: thin shells that translate messages, parameters and time to the core."""

import sys

from bike_lean_ros.core import blas, quick_exit

blas.single_threaded()     # before any node module loads numpy
if sys.argv[:1] == ['-m']:     # `python -m bike_lean_ros.ros.nodes.<node>`, still importing
    quick_exit.quiet_interrupt()
