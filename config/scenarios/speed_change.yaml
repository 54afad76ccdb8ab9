description: >
  Gain scheduling test: upright at 4 m/s, then at 1 s a right-hand turn of 0.2 rad/s (REP
  103: yaw_rate -0.2, a positive yaw rate turns left) and a speed step to 9 m/s, far from
  the 7 m/s design speed of the fixed gains.
signs: rep103
duration: 12.0
initial:
  speed: 4.0
steps:
  - {time: 0.0, yaw_rate: 0.0, speed: 4.0}
  - {time: 1.0, yaw_rate: -0.2, speed: 9.0}
