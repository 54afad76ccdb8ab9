"""Path following (issue 12): the path files, their checks, and the closed loop on them."""

import csv
import json
import subprocess
import sys

from bike_lean_ros.control import config, modes, path, path_following
from bike_lean_ros.sim import path_loop
from conftest import ROOT
import numpy as np
import pytest

PATHS = ROOT / 'config' / 'paths'


def bike_lean(*args):
    return subprocess.run([sys.executable, '-m', 'bike_lean_ros', *args], cwd=ROOT,
                          capture_output=True, text=True)


def _straight(n=5, spacing=0.5):
    return [[i * spacing, i * spacing, 0.0] for i in range(n)]


def _points_text(points):
    return 'speed: 5.0\npoints:\n' + ''.join(f'  - [{s}, {x}, {y}]\n' for s, x, y in points)


def _arc_points(radius, n=20, spacing=0.25):
    points = []
    for i in range(n):
        angle = i * spacing / radius
        points.append([i * spacing, radius * np.sin(angle), radius * (1 - np.cos(angle))])
    # The chords are a hair shorter than the arc: use the polyline's length as s.
    xy = np.array([p[1:] for p in points])
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    return [[float(a), float(b), float(c)] for a, (b, c) in zip(s, xy)]


@pytest.mark.parametrize('text, words', [
    ('', 'empty path file'),
    ('speed: 5.0\npoints: []\n', 'at least 3'),
    (_points_text([[0.0, 0.0, 0.0], [0.5, 0.5, 0.0], [0.4, 1.0, 0.0]]), 'does not increase'),
    (_points_text([[0.0, 0.0, 0.0], [0.5, 0.5, 0.0], [1.0, 1.0, 0.0]]).replace(
        '[0.5, 0.5, 0.0]', '[0.5, .nan, 0.0]'), 'not a finite number'),
    (_points_text(_arc_points(5.0)), 'too tight for 5 m/s'),
    (_points_text([[0.0, 0.0, 0.0], [0.5, 0.5, 0.0], [2.0, 1.0, 0.0]]), 'length along'),
    ('speed: .inf\npoints: []\n', 'speed'),
])
def test_a_bad_path_file_is_one_line_naming_it_and_exit_2(tmp_path, text, words):
    bad = tmp_path / 'bad_path.yaml'
    bad.write_text(text)
    result = bike_lean('simulate', '--path', str(bad))
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and 'Traceback' not in result.stderr
    assert str(bad) in lines[0] and words in lines[0], lines[0]


def test_a_wide_enough_arc_passes_the_radius_check():
    # 10 m at 5 m/s: 2.5 m/s^2, under the 3 m/s^2 of the controller's clamp.
    points = _arc_points(10.0)
    loaded = path.parse({'speed': 5.0, 'points': points}, 'arc')
    assert loaded.min_radius() == pytest.approx(10.0, rel=1e-3)


@pytest.mark.parametrize('name', ['circle', 'figure_eight', 'double_lane_change'])
def test_the_project_paths_are_what_their_generator_writes_and_pass_the_checks(name):
    text = path.project_paths()[f'{name}.yaml']
    assert (PATHS / f'{name}.yaml').read_text() == text
    loaded = path.load(PATHS / f'{name}.yaml')
    assert loaded.speed == 5.0


def test_figure_eight_radius_is_10_m_and_turns_both_ways():
    loaded = path.load(PATHS / 'figure_eight.yaml')
    curvature = loaded.curvature
    assert loaded.min_radius() == pytest.approx(10.0, rel=1e-3)
    assert curvature.max() == pytest.approx(0.1, rel=1e-3)
    assert curvature.min() == pytest.approx(-0.1, rel=1e-3)


def test_cross_track_error_is_positive_to_the_right_of_the_path(parameters):
    straight = path.parse({'speed': 5.0, 'points': _straight(20)}, 'straight')
    follower = path_following.PathFollower(straight, parameters['rR'], 0.005)
    follower(2.0, 0.3, 0.0)             # 0.3 m to the right (benchmark y right)
    assert follower.errors.cross_track == pytest.approx(0.3)
    yaw_rate, _ = follower(2.0, 0.3, 0.1)
    assert follower.errors.heading == pytest.approx(0.1)
    assert yaw_rate < 0.0               # turn back left


@pytest.fixture(scope='module')
def figure_eight_run(free):
    settings = config.validate(dict(config.load(ROOT / 'config' / 'controller.yaml'),
                                    mode='lean_steer', design_speed=5.0,
                                    reference_model=False))
    loaded = path.load(PATHS / 'figure_eight.yaml')
    follower = path_following.PathFollower(loaded, free.parameters['rR'], 0.005, 'lean_steer')
    return path_loop.closed_loop(free, modes.build(free, settings), follower, 200.0)


def test_lean_steer_follows_the_figure_eight_within_0_1_m_rms(figure_eight_run):
    summary = figure_eight_run.summary()
    assert not figure_eight_run.run.fallen
    assert summary['rms_cross_track_error'] <= 0.1
    # The path is 155.7 m at 5 m/s: 31.1 s.
    assert summary['completion_time'] == pytest.approx(155.66 / 5.0, abs=0.5)


def test_simulate_path_adds_the_error_columns_and_the_summary(tmp_path):
    out = tmp_path / 'lane.csv'
    result = bike_lean('simulate', '--path', str(PATHS / 'double_lane_change.yaml'),
                       '--output', str(out))
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary['controller'] == 'lean_steer' and summary['event'] == 'completed'
    for key in ('rms_cross_track_error', 'max_cross_track_error', 'completion_time'):
        assert key in summary
    with out.open() as f:
        rows = list(csv.reader(f))
    assert rows[0][-2:] == ['cross_track_error [m] (REP 103)', 'heading_error [rad] (REP 103)']
    errors = np.array([float(r[-2]) for r in rows[1:]])
    assert np.sqrt(np.mean(errors[:int(summary['completion_time'] * 200) + 1] ** 2)) == \
        pytest.approx(summary['rms_cross_track_error'], rel=1e-9)
