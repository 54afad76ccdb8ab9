# Where do the paper's gains hold? The three controller modes over operating speed
# (2..10 m/s) and, for lqr and lqi, design speed (4..10 m/s): every run is the built-in
# turn (upright at the operating speed, a 0.2 rad/s right turn from 1 s, 8 s in all) on
# the nominal bicycle; 135 runs: 43.9 s on this project's shared 2-core machine at a load of
# 10 (measured 2026-12-24; the runs that fall cost the most: DOP853 takes small steps as the
# bicycle goes down):
#   bike-lean sweep config/sweeps/speeds.yaml --out sweep_speeds --workers 2
description: >
  lqr, lqi and scheduled over operating speed 2..10 m/s and design speed 4..10 m/s: the
  built-in turn (a right turn of 0.2 rad/s, REP 103 yaw rate -0.2, from 1 s at the
  operating speed), 8 s.
grid:
  speed: {from: 2.0, to: 10.0, step: 1.0}
  design_speed: {from: 4.0, to: 10.0, step: 1.0}
  mode: [lqr, lqi, scheduled]
  scenario: [turn]
  yaw_rate: [-0.2]                # REP 103: the right-hand turn
