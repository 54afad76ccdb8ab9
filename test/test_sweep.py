"""
`bike-lean sweep` (issue 13): specs, points, the physical rider, one row a point, resuming.

The rows are compared with the bare ROS-free loop (`sim.closed_loop` and
`control.tracking.of_run`) of the same inputs: a sweep adds no physics of its own. Runs
are short (1-2 s simulated) and use at most 2 workers.
"""

import csv
import math
import os
import signal
import subprocess
import sys
import time

from bike_lean_ros import sim
from bike_lean_ros.analysis import sweep
from bike_lean_ros.control import config, modes
from bike_lean_ros.control.tracking import of_run
from bike_lean_ros.core import paths
from bike_lean_ros.model.bicycle import Bicycle
from bike_lean_ros.model.parameters import BicycleParameters
from conftest import ROOT
import numpy as np
import pytest

SPEEDS = ROOT / 'config' / 'sweeps' / 'speeds.yaml'
RIDER = ROOT / 'config' / 'sweeps' / 'rider.yaml'
TIMEOUT = 300            # [s] for a sweep subprocess on the loaded 2-core machine


@pytest.fixture(scope='module')
def settings():
    return config.load(paths.config_file('controller.yaml'))


@pytest.fixture(scope='module')
def context(parameters, settings):
    return {'id': 'test', 'parameters': dict(parameters.values), 'settings': settings,
            'scenarios': {'turn': None}, 'duration': 3.0}


def load(path, settings, parameters):
    return sweep.load_spec(path, settings, parameters['rR'])


def bike_lean(*args, **kwargs):
    return subprocess.run([sys.executable, '-m', 'bike_lean_ros', *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=TIMEOUT, **kwargs)


def rows_of(path):
    with open(path, newline='') as f:
        return list(csv.DictReader(f))


# -- specs and points --------------------------------------------------------------------------
def test_the_speeds_spec_grids_speed_design_speed_and_modes(settings, parameters):
    spec = load(SPEEDS, settings, parameters)
    speeds = [2.0 + k for k in range(9)]
    designs = [4.0 + k for k in range(7)]
    # lqr and lqi at every design speed; scheduled has no design speed: once a speed.
    assert len(spec.points) == 9 * 7 * 2 + 9
    for mode in ('lqr', 'lqi'):
        cells = {(p.speed, p.design_speed) for p in spec.points if p.mode == mode}
        assert cells == {(v, d) for v in speeds for d in designs}
    assert {(p.speed, p.design_speed) for p in spec.points if p.mode == 'scheduled'} == {
        (v, None) for v in speeds}
    assert len({p.key for p in spec.points}) == len(spec.points)


def test_a_seeded_monte_carlo_draws_the_same_riders_at_every_grid_point(settings, parameters):
    spec = load(RIDER, settings, parameters)
    assert len(spec.points) == 5 * 2 * 12
    again = load(RIDER, settings, parameters)
    assert [p.key for p in again.points] == [p.key for p in spec.points]
    riders = {}
    for p in spec.points:
        riders.setdefault(p.sample, set()).add((p.rider_mass, p.hinge_height,
                                                p.rider_inertia))
    assert sorted(riders) == list(range(12))
    assert all(len(draws) == 1 for draws in riders.values())   # one rider per sample
    draws = np.array([next(iter(d)) for d in riders.values()])
    assert np.all(np.abs(draws - 1.0) <= 0.2)
    assert len(np.unique(draws[:, 0])) == 12       # 12 different masses
    assert np.ptp(draws, axis=0).min() > 0.1       # each factor spread over its range


def test_a_monte_carlo_axis_is_drawn_uniformly_within_its_range(tmp_path, settings,
                                                                parameters):
    path = tmp_path / 'mc.yaml'
    path.write_text('monte_carlo: {samples: 50, seed: 3, speed: [4.0, 9.0], '
                    'mode: [lqr, lqi]}\n')
    spec = load(path, settings, parameters)
    speeds = np.array([p.speed for p in spec.points])
    assert len(spec.points) == 50
    assert speeds.min() >= 4.0 and speeds.max() <= 9.0 and np.ptp(speeds) > 3.0
    assert {p.mode for p in spec.points} == {'lqr', 'lqi'}
    assert {p.rider_mass for p in spec.points} == {1.0}    # no uncertainty asked for


def test_the_rider_stays_physical_under_every_draw(parameters):
    nominal = parameters.values
    gap = -nominal['zBR'] - nominal['hR']
    for mass, hinge, inertia in [(0.1, 0.1, 0.1), (1.9, 1.9, 1.9), (0.8, 1.2, 1.2),
                                 (1.2, 0.8, 0.8)]:
        values = sweep.perturbed(nominal, mass, hinge, inertia)
        checked = BicycleParameters(values)     # raises if not physical
        assert checked['mBR'] == pytest.approx(nominal['mBR'] * mass, rel=1e-15)
        assert checked['hR'] == pytest.approx(nominal['hR'] * hinge, rel=1e-15)
        # The upper body rides on the hinge: its mass centre keeps its height above it.
        assert -checked['zBR'] - checked['hR'] == pytest.approx(gap, abs=1e-15)
        assert np.allclose(checked.inertia_matrix('BR'),
                           inertia * parameters.inertia_matrix('BR'), rtol=1e-15)
        for key in ('mBF', 'IBFxx', 'xBR', 'w', 'rR'):
            assert checked[key] == nominal[key]
    assert sweep.perturbed(nominal) == nominal


def test_a_scenario_file_is_scaled_to_the_operating_speed(parameters):
    radius = parameters['rR']
    data = {'signs': 'benchmark', 'duration': 12.0, 'initial': {'rear_wheel_rate': -4.0 / radius},
            'steps': [{'time': 0.0, 'yaw_rate': 0.0, 'speed': 4.0},
                      {'time': 1.0, 'yaw_rate': 0.2, 'speed': 9.0}]}
    point = sweep.Point(8.0, 7.0, 'lqr', 'change.yaml', None)
    play = sweep.scenario_of(point, data, radius)
    assert -play.initial['rear_wheel_rate'] * radius == pytest.approx(8.0, rel=1e-15)
    np.testing.assert_allclose([(t, yaw, -wheel * radius) for t, yaw, wheel in play.steps],
                               [(0.0, 0.0, 8.0), (1.0, 0.2, 18.0)], rtol=1e-15)
    assert sweep.scenario_speed(sweep.Point(None, 7.0, 'lqr', 'change.yaml', None), data,
                                radius) == pytest.approx(4.0, rel=1e-15)


def test_heat_map_cells_run_midway_between_uneven_values():
    # rider.yaml's speeds: 4, 4.5, 5, 7, 9 m/s; each cell is centred on its value.
    edges = sweep.cell_edges(np.array([4.0, 4.5, 5.0, 7.0, 9.0]))
    np.testing.assert_allclose(edges, [3.75, 4.25, 4.75, 6.0, 8.0, 10.0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(sweep.cell_edges(np.array([7.0])), [6.5, 7.5])


# -- one row a point ---------------------------------------------------------------------------
@pytest.mark.parametrize('speed, upright', [(7.0, 1), (2.0, 0)])
def test_a_row_holds_the_bare_loops_tracking_figures(context, parameters, settings, speed,
                                                     upright):
    point = sweep.Point(speed, 7.0, 'lqr', 'turn', 0.2)
    row = sweep.run_point(point, context)
    # The same run without the sweep: the paper's gains at 7 m/s, the turn at `speed`.
    model = Bicycle(parameters)
    controller = modes.build(model, dict(settings, mode='lqr', design_speed=7.0))
    run = sim.closed_loop(model, controller, sweep.scenario_of(point, None, parameters['rR'],
                                                               3.0), settings['rate'])
    tracking = of_run(run)
    assert row['error'] == ''
    assert row['upright'] == upright == int(not run.fallen)
    assert row['yaw_rate_error_rms [rad/s]'] == tracking.rms_yaw_rate_error
    assert row['yaw_rate_error_final [rad/s] (REP 103)'] == -tracking.final_yaw_rate_error
    assert row['peak_rider_lean_torque [N m]'] == tracking.peak_rider_lean_torque
    assert row['peak_rear_wheel_torque [N m]'] == tracking.peak_rear_wheel_torque
    assert row['ticks'] == len(run.rows)
    if upright:
        assert math.isnan(row['fall_time [s]']) and row['ticks'] == 601
    else:
        # At 2 m/s the 7 m/s gains drop the bicycle (their envelope starts at 4.4 m/s).
        assert 1.0 < row['fall_time [s]'] == run.fall_time < 3.0


def test_a_point_that_raises_is_a_row_with_its_error(context):
    # A scenario file that starts at rest has no speed to scale to: the run raises.
    data = {'signs': 'benchmark', 'duration': 1.0,
            'steps': [{'time': 0.0, 'yaw_rate': 0.0, 'rear_wheel_rate': 0}]}
    point = sweep.Point(5.0, 7.0, 'lqr', 'rest.yaml', None)
    row = sweep.run_point(point, dict(context, scenarios={'rest.yaml': data}))
    assert row['error'].startswith('ValueError: rest.yaml: starts at rest')
    assert row['upright'] == '' and row['point'] == point.key


def test_the_perturbed_rider_changes_the_run_but_not_the_design(context):
    nominal = sweep.run_point(sweep.Point(7.0, 7.0, 'lqr', 'turn', 0.2), context)
    heavy = sweep.run_point(sweep.Point(7.0, 7.0, 'lqr', 'turn', 0.2, 1, 1.2, 1.2, 1.2),
                            context)
    assert heavy['rider_mass [kg]'] == pytest.approx(1.2 * nominal['rider_mass [kg]'])
    assert heavy['hinge_height [m]'] == pytest.approx(1.2 * nominal['hinge_height [m]'])
    assert heavy['yaw_rate_error_rms [rad/s]'] != nominal['yaw_rate_error_rms [rad/s]']
    assert heavy['upright'] == nominal['upright'] == 1


# -- the command -------------------------------------------------------------------------------
TINY = """
description: a test sweep
duration: 1.0
grid:
  speed: [3.0, 7.0]
  design_speed: [7.0]
  mode: [lqr, scheduled]
"""


def test_sweep_writes_rows_figures_summary_and_resumes(tmp_path):
    spec = tmp_path / 'tiny.yaml'
    spec.write_text(TINY)
    out = tmp_path / 'out'
    result = bike_lean('sweep', spec, '--out', out, '--workers', 2)
    assert result.returncode == 0, result.stderr[-3000:]
    assert 'Traceback' not in result.stderr
    rows = rows_of(out / 'sweep.csv')
    assert len(rows) == 4
    assert {(r['speed [m/s]'], r['mode']) for r in rows} == {
        ('3', 'lqr'), ('7', 'lqr'), ('3', 'scheduled'), ('7', 'scheduled')}
    by = {(r['speed [m/s]'], r['mode']): r for r in rows}
    assert by['7', 'lqr']['upright'] == '1' and by['7', 'scheduled']['upright'] == '1'
    assert all(r['error'] == '' and r['ticks'] == '201' for r in rows if r['upright'] == '1')
    for name in ('upright.png', 'yaw_rate_error.png', 'summary.md'):
        assert (out / name).stat().st_size > 1000
    summary = (out / 'summary.md').read_text()
    assert '4 run in this invocation (LocalCluster, 2 workers)' in summary
    assert '| scheduled | turn | schedule |' in summary
    assert result.stdout.startswith('4 points (4 run now')

    # Resumed: nothing to run, the rows as they were.
    before = (out / 'sweep.csv').read_text()
    again = bike_lean('sweep', spec, '--out', out, '--workers', 1, '--quiet')
    assert again.returncode == 0, again.stderr[-3000:]
    assert again.stdout.startswith('4 points (0 run now')
    assert (out / 'sweep.csv').read_text() == before

    # Two rows lost (one of them torn by a kill): those two, and only those, run again.
    lines = before.splitlines(keepends=True)
    (out / 'sweep.csv').write_text(''.join(lines[:3]) + lines[3][:20])
    third = bike_lean('sweep', spec, '--out', out, '--workers', 1, '--quiet')
    assert third.returncode == 0, third.stderr[-3000:]
    assert third.stdout.startswith('4 points (2 run now')
    again_rows = {r['point']: r for r in rows_of(out / 'sweep.csv')}
    assert sorted(again_rows) == sorted(r['point'] for r in rows)
    for r in rows:
        same = {k: v for k, v in r.items() if k != 'run_time [s]'}
        assert {k: v for k, v in again_rows[r['point']].items() if k != 'run_time [s]'} == same


def test_another_sweeps_directory_is_refused(tmp_path):
    spec = tmp_path / 'tiny.yaml'
    spec.write_text(TINY)
    out = tmp_path / 'out'
    out.mkdir()
    (out / 'spec.json').write_text('{"identity": "someone else", "spec": "other.yaml"}\n')
    result = bike_lean('sweep', spec, '--out', out)
    assert result.returncode == 2
    assert result.stderr.splitlines() == [result.stderr.strip()]
    assert 'holds another sweep' in result.stderr and str(out) in result.stderr


def test_ctrl_c_keeps_the_rows_done_and_exits_130(tmp_path):
    spec = tmp_path / 'long.yaml'
    spec.write_text('duration: 2.0\ngrid:\n  speed: {from: 5.0, to: 9.0, step: 0.1}\n')
    out = tmp_path / 'out'
    process = subprocess.Popen([sys.executable, '-m', 'bike_lean_ros', 'sweep', str(spec),
                                '--out', str(out), '--workers', '2', '--quiet'], cwd=ROOT,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)
    try:
        deadline = time.monotonic() + TIMEOUT
        while not ((out / 'sweep.csv').exists() and len(rows_of(out / 'sweep.csv')) >= 3):
            assert process.poll() is None, process.communicate()
            assert time.monotonic() < deadline, 'no rows'
            time.sleep(0.1)
        # As a terminal does: SIGINT to the whole foreground group, workers included.
        os.killpg(process.pid, signal.SIGINT)
        _, err = process.communicate(timeout=TIMEOUT)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    assert process.returncode == 130, err[-3000:]
    assert 'Traceback' not in err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith('bike-lean: interrupted; '), err[-3000:]
    kept = rows_of(out / 'sweep.csv')
    assert 3 <= len(kept) < 41
    assert f'keeps the {len(kept)} rows done of 41' in lines[0]
    assert all(len(r) == len(sweep.COLUMNS) and r['upright'] in ('0', '1') for r in kept)


def test_a_task_that_fails_on_its_worker_is_a_row(tmp_path, monkeypatch, settings,
                                                  parameters, context):
    # An in-process scheduler: the workers are threads of this process, so that the
    # patched run_point is theirs; --scheduler's path (an address) is the one taken.
    from distributed import LocalCluster
    spec = tmp_path / 'tiny.yaml'
    spec.write_text(TINY)
    loaded = load(spec, settings, parameters)
    broken = loaded.points[1].key
    real = sweep.run_point

    def run_point(point, context):
        if point.key == broken:
            raise MemoryError('the worker ran out of memory')
        return real(point, context)
    monkeypatch.setattr(sweep.cluster, 'run_point', run_point)   # where run_sweep finds it
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster:
        rows, new, _ = sweep.run_sweep(loaded, tmp_path / 'out', dict(context, duration=1.0),
                                       scheduler=cluster.scheduler_address, progress=False)
    assert len(rows) == len(new) == 4
    failed = [r for r in rows if r['point'] == broken]
    assert failed[0]['error'] == 'MemoryError: the worker ran out of memory'
    assert failed[0]['upright'] == ''
    assert all(r['upright'] in ('0', '1') for r in rows if r['point'] != broken)


# -- bad specs ---------------------------------------------------------------------------------
BAD_SPECS = [
    ('binary', b'grid: {speed: 5}\n\x00', 'binary file'),
    ('latin1', 'grid: {speed: 5} # caf\xe9\n'.encode('latin-1'), 'not UTF-8'),
    ('not_yaml', 'grid: [1, 2\n', 'not valid YAML'),
    ('no_grid', 'description: nothing\n', 'grid: missing'),
    ('top_list', '- grid\n', 'expected a mapping with description, duration, grid'),
    ('unknown_step_key', 'grid: {speed: {from: 2, to: 5, step: 1, by: 2}}\n',
     'grid.speed.by: unknown key (expected from, to, step)'),
    ('unknown_draw', 'monte_carlo: {samples: 2, riders: 3}\n', 'monte_carlo.riders: unknown key'),
    ('empty_axis', 'grid: {speed: []}\n', 'grid.speed: expected at least one value'),
    ('empty_modes', 'grid: {mode: []}\n', 'grid.mode: expected at least one value'),
    ('numeric_mode', 'grid: {mode: [3]}\n', 'grid.mode[0]: expected a name, got 3'),
    ('drawn_mode', 'monte_carlo: {samples: 2, mode: [pid]}\n',
     'monte_carlo.mode[0]: expected one of lqr, lqi, scheduled'),
    ('unknown_key', 'grid: {speed: 5}\nworkers: 4\n', 'workers: unknown key'),
    ('unknown_axis', 'grid: {speeds: [5]}\n', 'grid.speeds: unknown key'),
    ('nan_speed', 'grid: {speed: [5, .nan]}\n', 'grid.speed[1]: expected a finite number'),
    ('absurd_speed', 'grid: {speed: 1e6}\n', 'grid.speed[0]: must be in [0.1, 30] m/s'),
    ('negative_step', 'grid: {speed: {from: 2, to: 10, step: -1}}\n',
     'grid.speed.step: must be positive'),
    ('missing_to', 'grid: {speed: {from: 2, step: 1}}\n', 'grid.speed.to: missing'),
    ('tiny_step', 'grid: {speed: {from: 2, to: 10, step: 1e-300}}\n',
     'grid.speed: 8e+300 values; an axis has at most 10000'),
    ('too_many_points', 'grid: {speed: {from: 1, to: 30, step: 0.01}, '
     'design_speed: {from: 1, to: 30, step: 0.01}}\n', 'points (grid x samples); a sweep has '
     'at most 50000'),
    ('too_many_samples', 'grid: {speed: [5, 6]}\nmonte_carlo: {samples: 30000}\n',
     '60000 points'),
    ('bad_mode', 'grid: {mode: [lqr, pid]}\n', 'grid.mode[1]: expected one of lqr, lqi, '
     "scheduled, got 'pid'"),
    ('no_samples', 'monte_carlo: {seed: 1}\n', 'monte_carlo.samples: missing'),
    ('zero_samples', 'monte_carlo: {samples: 0}\n', 'monte_carlo.samples: expected a whole'),
    ('huge_uncertainty', 'monte_carlo: {samples: 2, rider_mass: 5}\n',
     'monte_carlo.rider_mass: must be in [0, 0.9]'),
    ('both_axes', 'grid: {speed: [5]}\nmonte_carlo: {samples: 2, speed: [4, 9]}\n',
     'monte_carlo.speed: also in grid'),
    ('bad_range', 'monte_carlo: {samples: 2, speed: [9, 4]}\n', 'monte_carlo.speed: 4 is '
     'below 9'),
    ('missing_scenario', 'grid: {scenario: [nowhere.yaml]}\n',
     'grid.scenario: ', 'nowhere.yaml: cannot read'),
    ('bad_scenario', 'grid: {scenario: [bad_scenario_file.yaml]}\n',
     'grid.scenario: bad_scenario_file.yaml: signs: missing'),
    ('zero_duration', 'duration: 0\ngrid: {speed: 5}\n', 'duration: must be in (0, 3600] s'),
]


@pytest.mark.parametrize('case', BAD_SPECS, ids=[c[0] for c in BAD_SPECS])
def test_a_bad_spec_gets_one_line_naming_file_and_key_and_exit_2(tmp_path, case):
    name, content, *words = case
    path = tmp_path / f'{name}.yaml'
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    (tmp_path / 'bad_scenario_file.yaml').write_text('steps: []\n')
    result = bike_lean('sweep', path, '--out', tmp_path / 'out')
    assert result.returncode == 2, result.stderr[-2000:]
    assert 'Traceback' not in result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f'bike-lean: error: {path}'), lines
    for word in words:
        assert word in lines[0], (word, lines[0])
    assert not (tmp_path / 'out' / 'sweep.csv').exists()


@pytest.mark.parametrize('args, words', [
    (['--workers', '0'], '--workers: must be in [1, 64], got 0'),
    (['--workers', 'many'], "--workers: expected a whole number, got 'many'"),
    (['--workers', '2', '--scheduler', 'tcp://127.0.0.1:1'], '--workers: a scheduler'),
])
def test_bad_options_get_one_line_and_exit_2(tmp_path, args, words):
    spec = tmp_path / 'tiny.yaml'
    spec.write_text(TINY)
    result = bike_lean('sweep', spec, '--out', tmp_path / 'out', *args)
    assert result.returncode == 2, result.stderr[-2000:]
    assert len(result.stderr.splitlines()) == 1 and words in result.stderr, result.stderr


def test_an_unreachable_scheduler_gets_one_line_and_exit_2(tmp_path):
    spec = tmp_path / 'tiny.yaml'
    spec.write_text(TINY)
    # Port 1 on this machine: nothing listens there (a refused connection, retried until
    # the connect timeout).
    result = bike_lean('sweep', spec, '--out', tmp_path / 'out', '--scheduler',
                       'tcp://127.0.0.1:1', '--connect-timeout', '0.5', '--quiet')
    assert result.returncode == 2, result.stderr[-2000:]
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        'bike-lean: error: --scheduler: cannot connect to tcp://127.0.0.1:1'), lines


@pytest.mark.parametrize('args, message', [
    (['--connect-timeout', '0.5'], '--connect-timeout: it is the time to reach a '
     '--scheduler; give it with --scheduler'),
    (['--scheduler', 'tcp://127.0.0.1:1', '--connect-timeout', 'nan'],
     "argument --connect-timeout: expected a finite number in (0, 600] s, got 'nan'"),
    (['--scheduler', 'tcp://127.0.0.1:1', '--connect-timeout', '0'],
     "argument --connect-timeout: must be in (0, 600] s, got '0'"),
])
def test_a_bad_connect_timeout_gets_one_line_and_exit_2(tmp_path, args, message):
    spec = tmp_path / 'tiny.yaml'
    spec.write_text(TINY)
    result = bike_lean('sweep', spec, '--out', tmp_path / 'out', '--quiet', *args)
    assert result.returncode == 2, result.stderr[-2000:]
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and message in lines[0], lines
