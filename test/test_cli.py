"""The bike-lean command line: JSON and CSV outputs, fallen events, bad options."""

import csv
import json
import subprocess
import sys

from bike_lean_ros import sim
from bike_lean_ros.core import names
from conftest import reference, ROOT
import numpy as np
import pytest


def bike_lean(*args):
    return subprocess.run([sys.executable, '-m', 'bike_lean_ros', *args], cwd=ROOT,
                          capture_output=True, text=True)


def test_linearize_json_rigid_rider_prints_the_benchmark_matrices():
    result = bike_lean('linearize', '--speed', '5', '--rigid-rider', '--json')
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    for key in ('speed', 'states', 'inputs', 'A', 'B', 'G', 'eigenvalues', 'M', 'C1', 'K0',
                'K2'):
        assert key in data
    np.testing.assert_allclose(data['M'], reference('whipple_benchmark.json')['M'],
                               rtol=1e-12)


def test_linearize_json_free_rider_uses_the_papers_state_order():
    data = json.loads(bike_lean('linearize', '--speed', '7', '--json').stdout)
    assert data['states'] == list(names.STATES)
    assert data['inputs'] == list(names.INPUTS)
    assert np.array(data['A']).shape == (7, 7)
    assert 'M' not in data


def test_simulate_writes_a_csv_with_named_columns_and_units(tmp_path):
    out = tmp_path / 'run.csv'
    result = bike_lean('simulate', '--duration', '0.5', '--dt', '0.01', '--initial',
                       '{"rear_wheel_rate": -16.0, "lean": 0.01}', '--output', str(out))
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)['event'] == 'completed'
    with out.open() as f:
        rows = list(csv.reader(f))
    assert rows[0] == [names.column(c) for c in sim.CSV_COLUMNS]
    for column in ('time [s]', 'lean [rad]', 'rear_wheel_rate [rad/s]', 'yaw_rate [rad/s]',
                   'energy [J]', 'rider_lean_torque [N m]'):
        assert column in rows[0]
    assert len(rows) == 1 + 51
    assert float(rows[-1][0]) == pytest.approx(0.5)


def test_simulate_reports_a_fall_and_fails_only_when_asked(tmp_path):
    args = ('simulate', '--duration', '5', '--dt', '0.01', '--rigid-rider', '--initial',
            '{"lean": 0.3}')
    result = bike_lean(*args)
    assert result.returncode == 0
    summary = json.loads(result.stdout)
    assert summary['event'] == 'fallen' and 0 < summary['fall_time'] < 5
    assert 'fell' in result.stderr
    assert bike_lean(*args, '--fail-on-fall').returncode == 3


@pytest.mark.parametrize('initial, words', [
    ('{"wobble": 1}', '--initial: wobble: unknown state'),
    ('{"lean": "x"}', 'lean: expected a finite number'),
    ('[1, 2]', 'JSON object'),
    ('{lean: 1}', 'not valid JSON'),
])
def test_simulate_rejects_a_bad_initial_state_with_exit_2(initial, words):
    result = bike_lean('simulate', '--duration', '1', '--initial', initial)
    assert result.returncode == 2
    assert words in result.stderr and 'Traceback' not in result.stderr
