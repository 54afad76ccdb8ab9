# The reference node (bike_lean_ros/ros/nodes/reference.py).
/**:
  ros__parameters:
    time_mode: realtime   # realtime | paced | lockstep (lockstep also publishes the stamped reference)
    scenario: ''          # scenario file ('' = scenarios/paper.yaml)
