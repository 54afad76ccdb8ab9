"""
The ROS 2 nodes: thin shells that translate messages, parameters and time to the core.

Imported before numpy in every node process and in bringup: the nodes' linear algebra is on
7x7 matrices, where OpenBLAS threads only contend with the graph's own threads for the
cores (about 10x slower per small solve on a busy 2-core machine), so a node runs it on
one thread unless the user set OPENBLAS_NUM_THREADS.
"""

import os

os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
