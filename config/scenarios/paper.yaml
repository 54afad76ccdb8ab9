description: >
  Peterson & Hubbard 2008, Figures 3-4: start upright at 6.39 m/s (the paper's
  theta_R_dot = -21.3 rad/s) with zero yaw-rate reference, then simultaneous steps to a
  right-hand turn of 0.2 rad/s (the yaw-rate axis of Figure 3, in the paper's signs, spans
  -0.1..0.3 rad/s) and to 7 m/s (theta_R_dot = -23.3 rad/s), 8 s in all. REP 103 signs:
  a positive yaw rate turns left, so the right-hand turn is -0.2; a positive rear wheel
  rate rolls forward.
signs: rep103
duration: 8.0
initial:
  rear_wheel_rate: 21.3
steps:
  - {time: 0.0, yaw_rate: 0.0, rear_wheel_rate: 21.3}
  - {time: 1.0, yaw_rate: -0.2, rear_wheel_rate: 23.3}
