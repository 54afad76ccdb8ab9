# The controller of Peterson & Hubbard 2008 (Eqn 12-15, reconstructed): LQR with output
# weighting on z = (yaw rate, rear wheel rate), designed at 7 m/s, no torque limits.
# Also a ROS 2 params file: `ros2 run bike_lean_ros controller --ros-args --params-file ...`.
# Every setting, its unit and meaning: bike_lean_ros/control/config.py.
/**:
  ros__parameters:
    mode: lqr                          # lqr (the paper) | lqi | scheduled | lean_steer | steer
    rate: 200.0                        # control rate [Hz]
    design_speed: 7.0                  # linearization speed [m/s] (theta_R_dot = -23.3 rad/s)
    output_weights: [10000.0, 100.0]   # Q = diag(yaw rate, rear wheel rate)
    input_weights: [1.0, 1.0]          # R = diag(rider lean torque, rear wheel torque)
    steer_input_weight: 1.0            # lean_steer, steer: R of the steer torque (R = I)
    reference_model: true              # lean_steer: steps through its reference model
    reference_time_constant: 0.8       # lean_steer: each of the two lags of the reference [s]
    reference_model_rider_lean_weight: 20.0  # lean_steer: rider lean weight of its model
    integral_action: false             # lean_steer, steer: lqi's integral action too
    gain_schedule: false               # lean_steer (no reference model), steer: scheduled
    integral_weights: [100000.0, 1000.0] # lqi: weights of the integrated output errors
    integral_limit: [0.02, 0.2]        # lqi anti-windup bound of each integral [rad]
    schedule_speeds: [1.0, 10.0, 91.0] # scheduled: grid of design speeds [m/s], points
    actuator_enabled: false            # torque saturation and actuator lag, any mode
    torque_limits: [50.0, 20.0]        # [N m] rider lean, rear wheel
    steer_torque_limit: 20.0           # [N m] lean_steer, steer: steer torque saturation
    actuator_time_constant: 0.02       # first-order actuator lag [s]
    speed_range: [1.0, 12.0]           # accepted speed references [m/s]
    yaw_rate_limit: 0.7                # accepted |yaw rate reference| [rad/s]
    max_lateral_acceleration: 3.0      # and |speed * yaw rate| [m/s^2] (about 17 deg of lean)
