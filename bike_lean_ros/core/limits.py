"""
Bounds of speeds, rates, durations and yaw rates: one table for every reader of them.

The command line (`bike-lean`), the controller settings (`control.config.validate`), the
scenario files (`control.scenario`) and through those the ROS nodes apply the same limits,
and each error states the bound it broke. Far outside what a bicycle does, inside what the
numerics take. No imports: `bike-lean --help` loads this and nothing heavy.
"""

MIN_SPEED = 0.1             # [m/s] lowest speed reference or speed_range bound
MIN_DESIGN_SPEED = 0.5      # [m/s] LQR design speed: below it the gains pass 1e4
MAX_SPEED = 30.0            # [m/s] highest speed anywhere (108 km/h)
MIN_RATE = 1.0              # [Hz] control rate
MAX_RATE = 10000.0          # [Hz]
MIN_STEP = 1.0 / MAX_RATE   # [s] output step of a torque-free simulation
FREE_RUN_STEP = 0.005       # [s] its default (simulate --dt)
MAX_STEP = 1.0 / MIN_RATE   # [s]
MAX_DURATION = 3600.0       # [s] simulated time of one run
MAX_TICKS = 2_000_000       # control periods (or output steps) of one run: about 2 min of CPU
MAX_YAW_RATE = 10.0         # [rad/s] largest yaw rate anywhere (a scenario step, a limit)
MAX_SCHEDULE_POINTS = 500   # a 91-point schedule takes 0.38 s to design, 500 about 2 s
