"""
sweep.csv and its directory: the columns of a row, reading, writing and resuming.

The CSV is appended as rows arrive, so that a sweep interrupted or killed resumes where it
was: DIR/spec.json records which sweep the directory holds (another's is refused rather
than mixed) and a line cut by a kill is dropped and run again.
"""

import csv
import json
import math
import os
import pathlib

from bike_lean_ros.analysis.sweep.spec import SweepError
from bike_lean_ros.core.errors import quote
from bike_lean_ros.model.parameters import ParameterError, read_json, read_text

CSV_NAME, SPEC_NAME = 'sweep.csv', 'spec.json'
MAX_CSV_BYTES = 256 << 20       # a sweep's most points (50 000) take about 15 MiB
# The columns of sweep.csv, inputs first, then the results (names.column style units).
INPUT_COLUMNS = ('point', 'speed [m/s]', 'design_speed [m/s]', 'mode', 'scenario',
                 'yaw_rate [rad/s] (REP 103)', 'sample', 'rider_mass [kg]', 'hinge_height [m]',
                 'rider_inertia_scale')
RESULT_COLUMNS = ('upright', 'fall_time [s]', 'yaw_rate_error_rms [rad/s]',
                  'yaw_rate_error_final [rad/s] (REP 103)', 'peak_rider_lean_torque [N m]',
                  'peak_rear_wheel_torque [N m]', 'ticks', 'run_time [s]', 'error')
COLUMNS = INPUT_COLUMNS + RESULT_COLUMNS


def cell(value):
    """Return a value as sweep.csv writes it (a float to 12 digits, nan empty)."""
    if isinstance(value, float):
        return '' if math.isnan(value) else '%.12g' % value
    return str(value)


def read_rows(path):
    """Return the complete rows of a sweep.csv (dicts of strings); SweepError if foreign."""
    try:
        text = read_text(path, MAX_CSV_BYTES, 'CSV text')
    except ParameterError as error:
        raise SweepError(f'--out: {error}; give another --out') from None
    lines = text.splitlines(keepends=True)
    if not lines:
        return []
    header = next(csv.reader([lines[0]]))
    if tuple(header) != COLUMNS:
        raise SweepError(f'--out: {path} has other columns than a sweep of this version; '
                         'give another --out')
    rows = []
    # A line without its newline was cut by a kill: it is run again.
    for fields in csv.reader([line for line in lines[1:] if line.endswith('\n')]):
        if len(fields) == len(COLUMNS):
            rows.append(dict(zip(COLUMNS, fields)))
    return rows


def _write_rows(path, rows):
    tmp = path.with_name(path.name + '.tmp')
    with open(tmp, 'w', newline='', encoding='utf-8') as f:
        writer = csv.writer(f, lineterminator='\n')
        writer.writerow(COLUMNS)
        writer.writerows([[r[c] for c in COLUMNS] for r in rows])
    os.replace(tmp, path)


def prepare_output(out, spec, identity):
    """
    Return the rows already done in `out` (resuming), after checking it is this sweep's.

    DIR/spec.json records the spec's and the settings' hashes; another sweep's directory is
    refused rather than mixed. Torn lines are dropped (rewriting the CSV without them).
    """
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    stamp, table = out / SPEC_NAME, out / CSV_NAME
    if stamp.exists():
        try:
            recorded = read_json(stamp)
        except ParameterError as error:
            raise SweepError(f'--out: {error}; give another --out') from None
        if not isinstance(recorded, dict):
            raise SweepError(f'--out: {stamp}: expected a JSON object of a sweep, got '
                             f'{quote(recorded)}; give another --out')
        if recorded.get('identity') != identity:
            raise SweepError(f'--out: {out} holds another sweep (its {SPEC_NAME} records '
                             f'another spec or other settings: '
                             f'{quote(recorded.get("spec"))}); give another --out')
    elif table.exists():
        raise SweepError(f'--out: {table} exists without {SPEC_NAME}; give another --out')
    rows = read_rows(table) if table.exists() else []
    _write_rows(table, rows)
    stamp.write_text(json.dumps({'identity': identity, 'spec': spec.source,
                                 'points': len(spec.points)}, indent=1) + '\n',
                     encoding='utf-8')
    return rows
