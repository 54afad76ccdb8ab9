"""One sign convention for users: scenario files, --initial, simulate's CSV and summary."""

import csv
import json

from bike_lean_ros import sim
from bike_lean_ros.analysis import animation
from bike_lean_ros.control import fleet, scenario
from bike_lean_ros.core import conventions, names, paths
from bike_lean_ros.model.parameters import ParameterError
from cli_util import run_in_process
import pytest
import yaml

RADIUS = 0.3
PAPER = paths.config_file('scenarios/paper.yaml')
# The paper's run as the scenario files of earlier versions held it: the benchmark's signs
# (a positive yaw rate turns right, a negative rear wheel rate rolls forward).
PAPER_BENCHMARK = """duration: 8.0
initial: {rear_wheel_rate: -21.3}
steps:
  - {time: 0.0, yaw_rate: 0.0, rear_wheel_rate: -21.3}
  - {time: 1.0, yaw_rate: 0.2, rear_wheel_rate: -23.3}
"""


def test_the_paper_in_rep103_is_the_benchmark_file_read_with_signs_benchmark(tmp_path):
    old = tmp_path / 'old.yaml'
    old.write_text('signs: benchmark\n' + PAPER_BENCHMARK)
    new = scenario.load(PAPER, RADIUS)
    assert (new.duration, new.initial, new.steps) == (
        8.0, {'rear_wheel_rate': -21.3}, [(0.0, 0.0, -21.3), (1.0, 0.2, -23.3)])
    read = scenario.load(old, RADIUS)
    assert (read.initial, read.steps) == (new.initial, new.steps)
    # The references the nodes publish: REP 103, the right-hand turn negative.
    assert new.rep103_reference(2.0, RADIUS) == pytest.approx((-0.2, 23.3 * RADIUS))


def test_a_file_without_signs_is_refused_in_one_line_saying_how_to_convert(tmp_path):
    old = tmp_path / 'old.yaml'
    old.write_text(PAPER_BENCHMARK)
    result = run_in_process(['simulate', '--scenario', old])
    assert result.returncode == 2 and result.stdout == ''
    lines = result.stderr.splitlines()
    assert len(lines) == 1, lines
    for words in (str(old), 'signs: missing', '`signs: rep103`', '`signs: benchmark`',
                  'negate its yaw_rate, rear_wheel_rate'):
        assert words in lines[0]


def test_a_description_that_is_not_text_is_refused():
    with pytest.raises(ParameterError, match=r'description: expected text, got \[1\]'):
        scenario.parse({'signs': 'rep103', 'duration': 1.0, 'steps': [{'time': 0.0}],
                        'description': [1]}, RADIUS)


@pytest.mark.parametrize('value', ['REP103', 'ros', '1', '[rep103]'])
def test_an_unknown_signs_value_is_refused(tmp_path, value):
    path = tmp_path / 's.yaml'
    path.write_text(f'signs: {value}\nduration: 1\nsteps: [{{time: 0}}]\n')
    with pytest.raises(ParameterError, match='signs: expected rep103 or benchmark'):
        scenario.load(path, RADIUS)


@pytest.mark.parametrize('signs, y, steer, wheel', [
    ('rep103', 2.0, 0.1, 20.0), ('benchmark', -2.0, -0.1, -20.0)])
def test_initial_states_are_read_in_the_files_signs(signs, y, steer, wheel):
    play = scenario.parse({'signs': signs, 'duration': 1.0,
                           'initial': {'y': y, 'steer': steer, 'lean': 0.05,
                                       'rear_wheel_rate': wheel},
                           'steps': [{'time': 0.0, 'yaw_rate': 0.0}]}, RADIUS)
    assert play.initial == {'y': -2.0, 'steer': -0.1, 'lean': 0.05, 'rear_wheel_rate': -20.0}


def test_initial_takes_speed_as_steps_do():
    data = {'signs': 'rep103', 'duration': 1.0, 'initial': {'speed': 6.0},
            'steps': [{'time': 0.0, 'speed': 6.0}]}
    play = scenario.parse(data, RADIUS)
    assert play.initial == {'rear_wheel_rate': -20.0}
    assert play.steps == [(0.0, 0.0, -20.0)]
    for bad, words in (({'speed': 6.0, 'rear_wheel_rate': 20.0}, 'not both'),
                       ({'speed': -6.0}, 'initial.speed: must be positive'),
                       ({'speed': 1e6}, 'initial.speed: must be in [0.1, 30] m/s')):
        with pytest.raises(ParameterError) as error:
            scenario.parse(dict(data, initial=bad), RADIUS)
        assert words in str(error.value)


def test_simulate_writes_rep103_and_its_summary_says_so(tmp_path):
    out = tmp_path / 'run.csv'
    result = run_in_process(['simulate', '--scenario', PAPER, '--output', out])
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary['signs'] == 'REP 103: positive yaw rate turns left'
    rows = list(csv.reader(out.open()))
    header, last = rows[0], [float(v) for v in rows[-1]]
    value = {name: last[header.index(sim.columns.csv_column(name))]
             for name in ('yaw_rate', 'yaw_rate_ref', 'rear_wheel_rate', 'speed')}
    # The right-hand turn of the paper: a negative yaw rate and reference in REP 103, and a
    # positive rear wheel rate that rolls forward.
    assert value['yaw_rate_ref'] == -0.2 and value['yaw_rate'] == pytest.approx(-0.2023, abs=1e-4)
    assert value['rear_wheel_rate'] == pytest.approx(value['speed'] / RADIUS)
    assert summary['final_yaw_rate_error'] == value['yaw_rate'] - value['yaw_rate_ref']


def test_a_rep103_csv_reads_back_in_model_signs_and_an_old_one_as_it_was(tmp_path, free):
    play = scenario.load(PAPER, free.parameters['rR'])
    play.duration = 0.5
    from bike_lean_ros.control import config, modes
    settings = config.load(paths.config_file('controller.yaml'))
    run = sim.closed_loop(free, modes.build(free, settings), play, settings['rate'])
    new = tmp_path / 'new.csv'
    run.write_csv(new)
    assert 'yaw [rad] (REP 103)' in new.read_text().splitlines()[0]
    old = tmp_path / 'old.csv'
    old.write_text(','.join(names.column(n) for n in sim.CSV_COLUMNS) + '\n'
                   + ''.join(','.join('%.17g' % v for v in row) + '\n' for row in run.rows))
    for path in (new, old):
        read = animation.read_csv(path)
        for name in ('y', 'yaw', 'steer', 'pitch', 'rear_wheel_torque', 'lean'):
            assert (read[name] == run.column(name)).all(), (path, name)


def test_a_fleet_files_initial_is_rep103_over_either_scenarios_signs(tmp_path):
    benchmark = tmp_path / 'benchmark.yaml'
    benchmark.write_text('signs: benchmark\n' + PAPER_BENCHMARK)
    spec = tmp_path / 'fleet.yaml'
    spec.write_text(yaml.safe_dump({'bicycles': [
        {'scenario': str(PAPER), 'initial': {'y': 4.0}},
        {'scenario': str(benchmark), 'initial': {'y': 4.0, 'speed': 6.0}}]}))
    bicycles = fleet.load(spec, RADIUS)
    written = fleet.write_scenarios(bicycles, tmp_path)
    for path in written:
        play = scenario.load(path, RADIUS)
        assert play.initial['y'] == -4.0      # model signs: 4 m to the left is y = -4
    assert scenario.load(written[1], RADIUS).initial['rear_wheel_rate'] == -20.0


def test_every_signed_quantity_converts_through_conventions():
    for name, sign in conventions.REP103_SIGNS.items():
        assert sign in (1.0, -1.0)
        assert conventions.model_value(name, conventions.rep103_value(name, 0.7)) == 0.7
    # A negated zero is 0.0, not -0.0 (a CSV shows no "-0").
    assert str(conventions.rep103_value('yaw_rate', 0.0)) == '0.0'
    assert conventions.REP103_SIGNS['yaw_rate'] == conventions.YAW_SIGN
    assert conventions.REP103_SIGNS['rear_wheel_rate'] == conventions.JOINT_SIGNS['rear_wheel']
