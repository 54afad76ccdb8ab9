description: >
  Peterson & Hubbard 2008, Figures 3-4: start upright at theta_R_dot = -21.3 rad/s
  (6.39 m/s) with zero yaw-rate reference, then simultaneous steps to a right-hand turn
  of 0.2 rad/s (the yaw-rate axis of Figure 3 spans -0.1..0.3 rad/s) and to
  theta_R_dot = -23.3 rad/s (7 m/s), 8 s in all. Benchmark signs: positive yaw turns right.
duration: 8.0
initial:
  rear_wheel_rate: -21.3
steps:
  - {time: 0.0, yaw_rate: 0.0, rear_wheel_rate: -21.3}
  - {time: 1.0, yaw_rate: 0.2, rear_wheel_rate: -23.3}
