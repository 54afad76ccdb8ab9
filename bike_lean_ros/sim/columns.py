"""
The rows of a run: CSV_COLUMNS, one row of a state, and the CSV text of rows.

A row holds the model's (benchmark) signs; the CSV is written in REP 103 signs, as the
topics, its header saying so of every column with a sign (`csv_column`).
"""

import math

from bike_lean_ros.core import conventions, names
from bike_lean_ros.model.bicycle import PitchError

_WHEEL_RATE = names.FULL_STATE_INDEX['rear_wheel_rate']
CSV_COLUMNS = (('time',) + names.FULL_STATES + ('pitch', 'yaw_rate', 'pitch_rate',
               'front_wheel_rate') + names.ALL_INPUTS
               + ('yaw_rate_ref', 'rear_wheel_rate_ref', 'speed', 'energy'))


_NO_STEER_TORQUE = (0.0,) * len(names.ALL_INPUTS)
_NO_OUTPUTS = {name: math.nan for name in ('pitch', 'yaw_rate', 'pitch_rate',
                                           'front_wheel_rate', 'energy')}


def record(model, time, state, torques, reference, out=None):
    """
    One row of the simulation output, in the order of CSV_COLUMNS (`out`: outputs).

    `torques` are two (no steer torque: its column is zero) or three (names.ALL_INPUTS).
    """
    if out is None:
        try:
            out = model.outputs(state)
        except PitchError:
            out = _NO_OUTPUTS      # a state that no pitch grounds: outputs unknown
    speed = -state[_WHEEL_RATE] * model.parameters['rR']
    return [time, *state.tolist(), out['pitch'], out['yaw_rate'], out['pitch_rate'],
            out['front_wheel_rate'], *torques, *_NO_STEER_TORQUE[len(torques):], *reference,
            speed, out['energy']]


def csv_column(name, unit=None):
    """
    Return the CSV header of a column: its name and unit, then its signs if it has any.

    'yaw_rate [rad/s] (REP 103)': the CSV speaks REP 103 (`rep103_line`), and a column
    whose sign depends on the axes says so; 'time [s]', 'speed [m/s]' have no sign to say.
    """
    text = names.column(name) if unit is None else f'{name} [{unit}]'
    return text + SIGNS_MARK if name in conventions.REP103_SIGNS else text


SIGNS_MARK = ' (REP 103)'


def csv_header(columns=CSV_COLUMNS, units=None):
    """Return the CSV header line (without newline): each column's name, unit and signs."""
    units = units or {}
    return ','.join(csv_column(name, units.get(name)) for name in columns)


def csv_line(row, columns=CSV_COLUMNS):
    """One CSV line (with newline) of a row in model signs, written in REP 103 signs."""
    return ','.join('%.17g' % value for value in conventions.rep103_row(columns, row)) + '\n'
