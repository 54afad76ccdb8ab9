"""
Where each quantity of the model sits in its arrays.

The coordinates, the speeds the constraints make dependent, and the blocks of the
generated terms' flat outputs.

The one place for these index facts; `bicycle.py` (Python, any number type) and
`kernels.py` (numba, real numbers) both read them.
"""

from bike_lean_ros.core import names
from bike_lean_ros.model import _generated_eom as eom
import numpy as np

COORDINATE_INDEX = {name: i for i, name in enumerate(eom.COORDINATES)}
COORDINATE_COUNT = len(eom.COORDINATES)
# Coordinates whose rates the constraints make dependent.
DEPENDENT = tuple(COORDINATE_INDEX[n] for n in ('x', 'y', 'yaw', 'pitch', 'front_wheel_angle'))
# Independent speeds of the model with a free rider, in the order of the paper's states;
# the rigid-rider model uses the first three.
INDEPENDENT = tuple(COORDINATE_INDEX[n] for n in ('lean', 'rear_wheel_angle', 'steer',
                                                  'rider_lean'))
# The state's entries of the independent speeds, in the order of INDEPENDENT.
SPEED_STATES = tuple(names.FULL_STATE_INDEX[n] for n in (
    'lean_rate', 'rear_wheel_rate', 'steer_rate', 'rider_lean_rate'))
# Coordinates taken from the state as they are.
KINEMATIC_STATE_NAMES = ('x', 'y', 'rear_wheel_angle', 'front_wheel_angle')
KINEMATIC_COORDINATES = tuple(COORDINATE_INDEX[n] for n in KINEMATIC_STATE_NAMES)
KINEMATIC_STATES = tuple(names.FULL_STATE_INDEX[n] for n in KINEMATIC_STATE_NAMES)
# The configuration tuple (yaw, lean, pitch, steer, rider lean) of the generated functions.
CONFIG_COORDINATES = tuple(COORDINATE_INDEX[n] for n in ('yaw', 'lean', 'pitch', 'steer',
                                                         'rider_lean'))
# d(state)/dt: coordinates' rates for the angle-like states, accelerations for the rates.
ANGLE_STATES, ANGLE_COORDINATES = (tuple(v) for v in zip(*(
    (names.FULL_STATE_INDEX[n], COORDINATE_INDEX[n]) for n in (
        'lean', 'steer', 'rider_lean', 'x', 'y', 'yaw', 'rear_wheel_angle',
        'front_wheel_angle'))))
RATE_STATES, RATE_COORDINATES = (tuple(v) for v in zip(*(
    (names.FULL_STATE_INDEX[n + '_rate'], COORDINATE_INDEX[c]) for n, c in (
        ('lean', 'lean'), ('steer', 'steer'), ('rider_lean', 'rider_lean'),
        ('rear_wheel', 'rear_wheel_angle')))))


def _slices(layout):
    """Return {block: (start, stop, rows, columns)} of a flat generated output."""
    out, start = {}, 0
    for key, (rows, columns) in layout:
        out[key] = (start, start + rows * columns, rows, columns)
        start += rows * columns
    return out


CONFIGURATION_BLOCKS = _slices(eom.CONFIGURATION_LAYOUT)
VELOCITY_BLOCKS = _slices(eom.VELOCITY_LAYOUT)
CONFIGURATION_SIZE = sum(r * c for _, (r, c) in eom.CONFIGURATION_LAYOUT)
VELOCITY_SIZE = sum(r * c for _, (r, c) in eom.VELOCITY_LAYOUT)
CONFIGURATION_NONZERO = np.array(eom.CONFIGURATION_NONZERO)
VELOCITY_NONZERO = np.array(eom.VELOCITY_NONZERO)
INPUT_FORCES = np.array(eom.INPUT_FORCES, dtype=float)
