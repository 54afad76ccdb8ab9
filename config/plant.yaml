# The plant node (bike_lean_ros/ros/nodes/plant.py). Its step rate is `rate` of controller.yaml,
# which bringup passes to every node, so the control period is stated in one place.
/**:
  ros__parameters:
    time_mode: realtime          # realtime | paced | lockstep (bringup --mode sets it: paced)
    real_time_factor: 1.0        # paced, realtime: simulated seconds per wall second (live)
    lean_limit: 1.0471975511965976  # |lean| [rad] (60 deg) at which the bicycle has fallen
    rider_lean_limit: 1.0471975511965976  # |rider lean| [rad] (60 deg) past which the rider fell
    watchdog_ticks: 3            # realtime: ticks without a fresh command -> zero torque
    scenario: ''                 # its initial state starts the run ('' = scenarios/paper.yaml)
    end_time: 0.0                # stop advancing at this simulated time [s] (0 = never)
    start_subscribers: 1         # joint_states and odom subscribers to wait for at the start
    start_clock_subscribers: 0   # clock subscribers to wait for at the start
    start_timeout: 60.0          # wall seconds of waiting before the plant gives up (0 = never)
    resend_period: 1.0           # lockstep, paced: wall seconds before an unanswered state is re-sent
    diagnostics_period: 1.0      # wall seconds between diagnostics (and at once on a change)
