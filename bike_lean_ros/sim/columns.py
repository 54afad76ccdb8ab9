"""The rows of a run: CSV_COLUMNS, one row of a state, and the CSV text of rows."""

import math

from bike_lean_ros.core import names
from bike_lean_ros.model.bicycle import PitchError

_WHEEL_RATE = names.FULL_STATE_INDEX['rear_wheel_rate']
CSV_COLUMNS = (('time',) + names.FULL_STATES + ('pitch', 'yaw_rate', 'pitch_rate',
               'front_wheel_rate') + names.INPUTS
               + ('yaw_rate_ref', 'rear_wheel_rate_ref', 'speed', 'energy'))


_NO_OUTPUTS = {name: math.nan for name in ('pitch', 'yaw_rate', 'pitch_rate',
                                           'front_wheel_rate', 'energy')}


def record(model, time, state, torques, reference, out=None):
    """One row of the simulation output, in the order of CSV_COLUMNS (`out`: outputs)."""
    if out is None:
        try:
            out = model.outputs(state)
        except PitchError:
            out = _NO_OUTPUTS      # a state that no pitch grounds: outputs unknown
    speed = -state[_WHEEL_RATE] * model.parameters['rR']
    return [time, *state.tolist(), out['pitch'], out['yaw_rate'], out['pitch_rate'],
            out['front_wheel_rate'], *torques, *reference, speed, out['energy']]


def csv_header():
    """Return the CSV header line (without newline): each column's name and unit."""
    return ','.join(names.column(name) for name in CSV_COLUMNS)


def csv_line(row):
    """One CSV line of a row (with newline), formatted as `Run.write_csv` formats it."""
    return ','.join('%.17g' % value for value in row) + '\n'
