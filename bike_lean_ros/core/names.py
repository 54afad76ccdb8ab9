"""
The one place that names the model's states, inputs and outputs, and their order.

Every JSON key, CSV column, ROS parameter and array index in the project comes from
here. Units are SI; angles follow the benchmark convention of Meijaard et al. 2007
(x forward, y right, z down; a positive yaw rate turns right).
"""

# The seven states of Peterson & Hubbard 2008, in the paper's order:
# x = [phi, delta, phi_R, phi_dot, theta_R_dot, delta_dot, phi_R_dot].
STATES = (
    'lean',             # phi: frame roll angle [rad]
    'steer',            # delta: steer angle about the steer axis [rad]
    'rider_lean',       # phi_R: rider upper body lean relative to the frame [rad]
    'lean_rate',        # phi_dot [rad/s]
    'rear_wheel_rate',  # theta_R_dot: rear wheel rate relative to the frame [rad/s]
    'steer_rate',       # delta_dot [rad/s]
    'rider_lean_rate',  # phi_R_dot [rad/s]
)

# Kinematic states that only odometry needs: the dynamics do not depend on them.
KINEMATIC_STATES = (
    'x',                  # rear contact point, forward axis of the ground frame [m]
    'y',                  # rear contact point, right axis of the ground frame [m]
    'yaw',                # heading of the rear frame [rad]
    'rear_wheel_angle',   # rear wheel angle relative to the frame [rad]
    'front_wheel_angle',  # front wheel angle relative to the fork [rad]
)

# The integrated state: the paper's seven states, then the kinematic ones.
FULL_STATES = STATES + KINEMATIC_STATES

INPUTS = (
    'rider_lean_torque',  # tau_phi_r: on the upper body, reaction on the frame [N m]
    'rear_wheel_torque',  # tau_theta_r: on the rear wheel, reaction on the frame [N m]
)

# Every input the model takes: the paper's two, then the steer torque of its future work
# (the steer torque), which the lean-only controllers leave at zero.
ALL_INPUTS = INPUTS + (
    'steer_torque',       # tau_delta: on the fork and handlebar about the steer axis,
                          # reaction on the frame, positive in the benchmark's positive
                          # steer direction [N m]
)

# The torques of the steer mode: the rider's hinge passive (no rider lean torque).
STEER_INPUTS = ('rear_wheel_torque', 'steer_torque')

OUTPUTS = (
    'yaw_rate',         # psi_dot [rad/s]
    'rear_wheel_rate',  # theta_R_dot [rad/s]
)

UNITS = {
    'time': 's',
    'lean': 'rad', 'steer': 'rad', 'rider_lean': 'rad',
    'lean_rate': 'rad/s', 'rear_wheel_rate': 'rad/s', 'steer_rate': 'rad/s',
    'rider_lean_rate': 'rad/s',
    'x': 'm', 'y': 'm', 'yaw': 'rad', 'pitch': 'rad',
    'rear_wheel_angle': 'rad', 'front_wheel_angle': 'rad',
    'yaw_rate': 'rad/s', 'pitch_rate': 'rad/s', 'front_wheel_rate': 'rad/s',
    'rider_lean_torque': 'N m', 'rear_wheel_torque': 'N m', 'steer_torque': 'N m',
    'yaw_rate_ref': 'rad/s', 'rear_wheel_rate_ref': 'rad/s',
    'speed': 'm/s', 'energy': 'J',
}

# The controller's modes (control/modes.py builds each) and the torques each drives: the
# paper's LQR, with integral action, gain-scheduled over speed, and the two with the steer
# torque.
MODE_INPUTS = {
    'lqr': INPUTS, 'lqi': INPUTS, 'scheduled': INPUTS,
    'lean_steer': ALL_INPUTS,
    'steer': STEER_INPUTS,
}
CONTROLLER_MODES = tuple(MODE_INPUTS)
# bringup --controller external: no controller node; yours publishes torque_cmd
# (docs/your-controller.md).
EXTERNAL_CONTROLLER = 'external'
# The sets of torques a controller drives (and torque_cmd may carry): the paper's two, all
# three, or the steer mode's.
INPUT_SETS = tuple(dict.fromkeys(MODE_INPUTS.values()))
# The modes whose torques include the steer torque.
STEER_MODES = tuple(mode for mode, inputs in MODE_INPUTS.items() if 'steer_torque' in inputs)

# How the graph's simulation time relates to the wall clock (sim/ticker.py keeps the rules):
# lockstep: one control period per command, as fast as the machine allows; paced: lockstep
# no faster than the wall clock at real_time_factor; realtime: a wall timer, the latest
# command (lateness is the experiment).
TIME_MODES = ('lockstep', 'paced', 'realtime')

# The rclpy executors a node spins on: EventsExecutor (C++) or SingleThreadedExecutor.
EXECUTORS = ('events', 'single')
# How bringup places the nodes of a graph: one process (one executor), or a process each.
PROCESS_LAYOUTS = ('one', 'per-node')

# Index of each name in its tuple, so that nothing indexes a state by a bare number.
STATE_INDEX = {name: i for i, name in enumerate(STATES)}
FULL_STATE_INDEX = {name: i for i, name in enumerate(FULL_STATES)}
INPUT_INDEX = {name: i for i, name in enumerate(ALL_INPUTS)}
OUTPUT_INDEX = {name: i for i, name in enumerate(OUTPUTS)}


def column(name):
    """Return the CSV header of a quantity: its name and its unit, e.g. 'lean [rad]'."""
    return f'{name} [{UNITS[name]}]'
