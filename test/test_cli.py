"""The bike-lean command line: JSON and CSV outputs, fallen events, bad options."""

import csv
import json
import subprocess
import sys

from bike_lean_ros import sim
from bike_lean_ros.control import config, modes, references, scenario
from bike_lean_ros.core import conventions, names
from bike_lean_ros.model.bicycle import Bicycle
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


def test_linearize_steer_torque_gives_b_with_three_named_columns():
    data = json.loads(bike_lean('linearize', '--speed', '5', '--steer-torque', '--json').stdout)
    assert data['inputs'] == ['rider_lean_torque', 'rear_wheel_torque', 'steer_torque']
    assert np.array(data['B']).shape == (7, 3)
    rigid = json.loads(bike_lean('linearize', '--speed', '5', '--steer-torque',
                                 '--rigid-rider', '--json').stdout)
    assert rigid['inputs'] == ['rear_wheel_torque', 'steer_torque']
    # With the rider locked, the steer column is the benchmark's M^-1 [0, 1]'.
    published = np.linalg.inv(reference('whipple_benchmark.json')['M'])[:, 1]
    b = np.array(rigid['B'])
    rows = [rigid['states'].index(n) for n in ('lean_rate', 'steer_rate')]
    np.testing.assert_allclose(b[rows, 1], published, rtol=1e-11)


def test_simulate_writes_a_csv_with_named_columns_and_units(tmp_path):
    out = tmp_path / 'run.csv'
    result = bike_lean('simulate', '--duration', '0.5', '--dt', '0.01', '--initial',
                       '{"rear_wheel_rate": 16.0, "lean": 0.01}', '--output', str(out))
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)['event'] == 'completed'
    with out.open() as f:
        rows = list(csv.reader(f))
    assert rows[0] == [sim.columns.csv_column(c) for c in sim.CSV_COLUMNS]
    # Every column with a sign says its convention: REP 103, as the topics.
    for column in ('time [s]', 'lean [rad] (REP 103)', 'rear_wheel_rate [rad/s] (REP 103)',
                   'yaw_rate [rad/s] (REP 103)', 'energy [J]',
                   'rider_lean_torque [N m] (REP 103)'):
        assert column in rows[0]
    # In REP 103 a positive rear wheel rate rolls forward: 16 rad/s is 4.8 m/s ahead.
    speed = rows[0].index('speed [m/s]')
    wheel = rows[0].index('rear_wheel_rate [rad/s] (REP 103)')
    assert float(rows[1][wheel]) == 16.0 and float(rows[1][speed]) == pytest.approx(4.8)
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


def test_simulate_shapes_the_references_as_the_controller_node_does(tmp_path, parameters):
    # speed_change starts at 4 m/s, below the envelope of the paper's gains (4.4166 m/s):
    # clamped, as the controller node clamps it, by the same function; said once.
    path = ROOT / 'config' / 'scenarios' / 'speed_change.yaml'
    out = tmp_path / 'run.csv'
    result = bike_lean('simulate', '--scenario', str(path), '--output', str(out))
    assert result.returncode == 0, result.stderr
    assert result.stderr.splitlines() == [
        'bike-lean: warning: speed reference 4.0 m/s clamped to 4.4166 m/s: outside '
        '[4.4166, 12] m/s']
    # A model of its own, as the command's: one that ran before may start a pitch solve
    # elsewhere (the same run to about 1e-15, not bit for bit).
    free = Bicycle(parameters)
    settings = config.load(ROOT / 'config' / 'controller.yaml')
    controller = modes.build(free, settings)
    shaping = references.References.of_controller(free, controller, settings)
    expected = sim.closed_loop(free, controller, scenario.load(path, free.parameters['rR']),
                               settings['rate'], shaping=shaping).table
    written = np.loadtxt(out, delimiter=',', skiprows=1)
    # The CSV in REP 103 signs, every bit (%.17g) of the model's row with each sign applied.
    signs = np.array([conventions.REP103_SIGNS.get(name, 1.0) for name in sim.CSV_COLUMNS])
    assert np.array_equal(written, expected * signs)
    wheel_ref = written[:, sim.CSV_COLUMNS.index('rear_wheel_rate_ref')]
    assert wheel_ref[0] == -conventions.speed_to_rear_wheel_rate(
        shaping.envelope.speed_low, free.parameters['rR'])


def test_simulate_holds_a_step_below_the_envelope_upright(tmp_path):
    # Unshaped, the paper's gains fall at 1.2 m/s (test_references.py); shaped, upright.
    path = tmp_path / 'slow_turn.yaml'
    path.write_text('signs: benchmark\nduration: 8.0\ninitial: {rear_wheel_rate: -21.3}\nsteps:\n'
                    '  - {time: 0.0, yaw_rate: 0.0, rear_wheel_rate: -21.3}\n'
                    '  - {time: 1.0, yaw_rate: 0.2, speed: 1.2}\n')
    result = bike_lean('simulate', '--scenario', str(path), '--fail-on-fall')
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)['event'] == 'completed'
    assert result.stderr.splitlines() == [
        'bike-lean: warning: speed reference 1.2 m/s clamped to 4.4166 m/s: outside '
        '[4.4166, 12] m/s']
