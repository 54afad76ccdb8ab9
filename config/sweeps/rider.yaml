# How robust are the 7 m/s designs to the rider they were not designed for? A seeded Monte
# Carlo of 12 riders, each +-20 % (uniform) on the upper body's mass, the hinge height and
# the upper body's inertia (the controller keeps the nominal design), the same 12 at every
# speed and mode; 5 speeds x 2 modes x 12 riders = 120 runs:
#   bike-lean sweep config/sweeps/rider.yaml --out sweep_rider --workers 2
description: >
  Monte Carlo: lqr and lqi designed at 7 m/s on the nominal bicycle, ridden by 12 riders
  with +-20 % on mass, hinge height and inertia of the upper body, at 4..9 m/s; the
  built-in turn (a right turn of 0.2 rad/s, REP 103 yaw rate -0.2, from 1 s), 8 s.
grid:
  speed: [4.0, 4.5, 5.0, 7.0, 9.0]      # 4..4.5 m/s: the edge of the gains' envelope (4.42)
  design_speed: [7.0]
  mode: [lqr, lqi]
monte_carlo:
  samples: 12
  seed: 2008
  rider_mass: 0.2
  hinge_height: 0.2
  rider_inertia: 0.2
