"""The ROS 2 layer: the spin loop, messages, parameters, the nodes, replay."""
