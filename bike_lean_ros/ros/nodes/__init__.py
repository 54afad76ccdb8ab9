"""The ROS 2 nodes: thin shells that translate messages, parameters and time to the core."""

from bike_lean_ros.core import blas

blas.single_threaded()     # before any node module loads numpy
