# The plant node (bike_lean_ros/nodes/plant.py). Its step rate is `rate` of controller.yaml,
# which bringup passes to every node, so the control period is stated in one place.
/**:
  ros__parameters:
    time_mode: realtime          # realtime | lockstep (bringup --mode sets it)
    real_time_factor: 1.0        # realtime: simulated seconds per wall second
    lean_limit: 1.0471975511965976  # |lean| [rad] (60 deg) at which the bicycle has fallen
    rider_lean_limit: 1.0471975511965976  # |rider lean| [rad] (60 deg) past which the rider fell
    watchdog_ticks: 3            # realtime: ticks without a fresh command -> zero torque
    scenario: ''                 # its initial state starts the run ('' = scenarios/paper.yaml)
    end_time: 0.0                # stop advancing at this simulated time [s] (0 = never)
    lockstep_subscribers: 1      # lockstep: state subscribers to wait for before stepping
    lockstep_resend_period: 0.2  # lockstep: wall seconds before an unanswered state is re-sent
