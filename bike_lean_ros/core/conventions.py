"""
The one place for the sign and axis conversions between the model and ROS topics.

The model keeps the benchmark convention of Meijaard 2007 and the paper: x forward, y right,
z down; a positive yaw rate turns right. ROS topics follow REP 103 / REP 105: x forward,
y left, z up; a positive yaw rate turns left. The two frames differ by a half turn about x,
P = diag(1, -1, -1), so:

=====================  =========  ==========================================
quantity               ROS = s *  why
=====================  =========  ==========================================
x, speed, lean/roll    +1         the x axis is shared
y, yaw, yaw rate       -1         y and z flip
pitch                  -1         rotation about y, which flips
steer                  -1         the steer axis points down in the model
rider_lean             +1         rotation about the frame's x axis
rear/front wheel       -1         rotation about the axle, y: positive rolls forward in ROS
=====================  =========  ==========================================

The rear frame's orientation is yaw, then lean (roll) about the new x, then pitch about the
new y: R = Rz(yaw) Rx(lean) Ry(pitch) in the model, Rz(-yaw) Rx(lean) Ry(-pitch) in ROS.
"""

import math


# Joint names on joint_states and the sign that takes the model's angle to the ROS joint.
JOINT_SIGNS = {'steer': -1.0, 'rider_lean': 1.0, 'rear_wheel': -1.0, 'front_wheel': -1.0}
JOINTS = tuple(JOINT_SIGNS)
# The torque inputs as joints of torque_cmd: the paper's two in names.INPUTS order, and all
# three in names.ALL_INPUTS order (the steer torque acts about the steer joint). An effort
# takes the sign of its joint's angle: a positive benchmark steer torque (steering right) is
# a negative effort on the ROS steer joint, whose axis points up.
TORQUE_JOINTS = ('rider_lean', 'rear_wheel')
ALL_TORQUE_JOINTS = TORQUE_JOINTS + ('steer',)
YAW_SIGN = -1.0

# What users read and write speaks REP 103 too: scenario files (`signs: rep103`), the
# --initial of `bike-lean simulate`, its CSV and its summary. Each quantity named as the
# model names it, with the sign s of REP 103 value = s * model value; a name not listed
# (time, speed, energy) is the same in both. Every conversion of a user's number goes
# through `rep103_value` / `model_value` (the sign is its own inverse; + 0.0 makes a
# negated zero 0.0, not -0.0).
REP103_SIGNS = {
    'lean': 1.0, 'steer': JOINT_SIGNS['steer'], 'rider_lean': JOINT_SIGNS['rider_lean'],
    'lean_rate': 1.0, 'rear_wheel_rate': JOINT_SIGNS['rear_wheel'],
    'steer_rate': JOINT_SIGNS['steer'], 'rider_lean_rate': JOINT_SIGNS['rider_lean'],
    'x': 1.0, 'y': YAW_SIGN, 'yaw': YAW_SIGN, 'rear_wheel_angle': JOINT_SIGNS['rear_wheel'],
    'front_wheel_angle': JOINT_SIGNS['front_wheel'], 'pitch': -1.0, 'yaw_rate': YAW_SIGN,
    'pitch_rate': -1.0, 'front_wheel_rate': JOINT_SIGNS['front_wheel'],
    'rider_lean_torque': JOINT_SIGNS['rider_lean'],
    'rear_wheel_torque': JOINT_SIGNS['rear_wheel'], 'steer_torque': JOINT_SIGNS['steer'],
    'yaw_rate_ref': YAW_SIGN, 'rear_wheel_rate_ref': JOINT_SIGNS['rear_wheel'],
    'cross_track_error': YAW_SIGN, 'heading_error': YAW_SIGN,   # a path run's: y-like
}
# The `signs:` of a scenario file: REP 103 (the topics', positive yaw rate turns left,
# positive rear wheel rate rolls forward) or the benchmark's (the model's and the paper's,
# positive yaw rate turns right, negative rear wheel rate rolls forward).
REP103 = 'rep103'
BENCHMARK = 'benchmark'
SIGNS = (REP103, BENCHMARK)
REP103_NOTE = 'REP 103: positive yaw rate turns left'


def rep103_value(name, value):
    """Return the REP 103 value of a quantity given in the model's signs, by its name."""
    return REP103_SIGNS.get(name, 1.0) * value + 0.0


def model_value(name, value, signs=REP103):
    """Return the model's value of a quantity given in `signs` (REP103 or BENCHMARK)."""
    return value if signs == BENCHMARK else REP103_SIGNS.get(name, 1.0) * value + 0.0


def rep103_row(columns, row):
    """Return a row of values named by `columns` (model signs) in REP 103 signs."""
    return [REP103_SIGNS.get(name, 1.0) * value + 0.0 for name, value in zip(columns, row)]


# The functions below run for every message of every tick (the plant builds odom, the
# controller reads it back), so they are closed forms on Python floats: about 10x faster
# than numpy on 3-vectors, and than scipy's Rotation (which test_conventions.py checks them
# against).

def _axis_quaternion(axis, angle):
    half = 0.5 * angle
    q = [0.0, 0.0, 0.0, math.cos(half)]
    q[axis] = math.sin(half)
    return q


def _multiply(a, b):
    """Hamilton product of quaternions given as (x, y, z, w)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)


def quaternion_from_model(yaw, lean, pitch):
    """ROS orientation (x, y, z, w) of the rear frame from the model's yaw, lean, pitch [rad]."""
    return _multiply(_multiply(_axis_quaternion(2, YAW_SIGN * yaw), _axis_quaternion(0, lean)),
                     _axis_quaternion(1, -pitch))


def rotation_from_quaternion(q):
    """Rotation matrix (rows of floats) of a unit quaternion (x, y, z, w)."""
    x, y, z, w = q
    return ((1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
            (2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
            (2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)))


def model_angles_from_quaternion(q):
    """Return the model's (yaw, lean, pitch) [rad] of a ROS orientation (x, y, z, w)."""
    norm = math.sqrt(sum(v * v for v in q))
    r = rotation_from_quaternion(tuple(v / norm for v in q))
    # R = Rz(a) Rx(b) Ry(c): r[2,1] = sin b, r[0,1] = -sin a cos b, r[1,1] = cos a cos b,
    # r[2,0] = -cos b sin c, r[2,2] = cos b cos c.
    lean = math.asin(max(-1.0, min(1.0, r[2][1])))
    yaw_ros = math.atan2(-r[0][1], r[1][1])
    pitch_ros = math.atan2(-r[2][0], r[2][2])
    return YAW_SIGN * yaw_ros, lean, -pitch_ros


def body_angular_velocity(lean, pitch, yaw_rate, lean_rate, pitch_rate):
    """
    Angular velocity of the rear frame in base_link (ROS axes) [rad/s].

    In the model's body axes w = Ry(pitch)^T [(lean_rate, 0, 0) + Rx(lean)^T (0, 0,
    yaw_rate)] + (0, pitch_rate, 0); ROS axes are P = diag(1, -1, -1) of those.
    """
    cl, sl, cp, sp = math.cos(lean), math.sin(lean), math.cos(pitch), math.sin(pitch)
    return (-cl * sp * yaw_rate + cp * lean_rate,
            -(sl * yaw_rate + pitch_rate),
            -(cl * cp * yaw_rate + sp * lean_rate))


def model_rates_from_body_angular_velocity(lean, pitch, omega):
    """Invert body_angular_velocity: (yaw rate, lean rate, pitch rate) in the model's signs."""
    wx, wy, wz = omega[0], -omega[1], -omega[2]      # model body axes
    cl, sl, cp, sp = math.cos(lean), math.sin(lean), math.cos(pitch), math.sin(pitch)
    yaw_rate = (cp * wz - sp * wx) / cl
    return yaw_rate, cp * wx + sp * wz, wy - sl * yaw_rate


def body_linear_velocity(yaw, lean, pitch, x_rate, y_rate):
    """Velocity of the rear contact point in base_link (ROS axes) [m/s]."""
    r = rotation_from_quaternion(quaternion_from_model(yaw, lean, pitch))
    v = (x_rate, -y_rate)                             # ROS ground axes, no vertical part
    return tuple(r[0][i] * v[0] + r[1][i] * v[1] for i in range(3))


def speed_to_rear_wheel_rate(speed, rear_wheel_radius):
    """Model rear wheel rate [rad/s] of a forward speed [m/s] (the paper: -v / rR)."""
    return -speed / rear_wheel_radius


def rear_wheel_rate_to_speed(rate, rear_wheel_radius):
    """Forward speed [m/s] of a model rear wheel rate [rad/s]."""
    return -rate * rear_wheel_radius
