"""
Files read back, outputs, paths, names and options that need another: one line, exit 2.

In the style of test_bad_input.py: each case must give exit status 2, exactly one line on
stderr naming the file, option or key, no traceback, and nothing written.
"""

import json
import subprocess
import sys
import types

from bike_lean_ros.analysis.sweep import rows
from bike_lean_ros.analysis.sweep.spec import SweepError
from bike_lean_ros.control import path as paths_files
from bike_lean_ros.core import arguments
from bike_lean_ros.model.parameters import ParameterError, read_json
from cli_util import ros_env, run_in_process, TIMEOUT
from conftest import ROOT
import pytest

# Where os.access says yes to root and writing fails all the same.
UNWRITABLE = '/proc/bike_lean_output'


def one_line(result, *words):
    """Assert a one-line refusal with exit 2 naming every word; return the line."""
    assert 'Traceback' not in result.stderr, result.stderr[-3000:]
    assert result.returncode == 2, (result.returncode, result.stderr[-2000:])
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr[:2000]
    for word in words:
        assert word in lines[0], (word, lines[0])
    assert result.stdout == ''
    return lines[0]


# -- files the package reads back: a sweep's directory ---------------------------------------
SPEC = types.SimpleNamespace(source='spec.yaml', points=[1])


@pytest.mark.parametrize('content, words', [
    (b'[1, 2]', 'expected a JSON object of a sweep, got [1, 2]'),
    (b'"identity"', 'expected a JSON object of a sweep'),
    (b'\xff\xfe{}', 'not UTF-8 text (byte 0xff at offset 0)'),
    (b'{"identity": 1\x00}', 'a binary file (NUL byte at offset 14), not JSON text'),
    (b'{', 'not valid JSON'),
    (b'[' * 100000, 'not valid JSON'),
])
def test_a_sweeps_spec_json_of_another_shape_or_encoding_is_one_error(tmp_path, content, words):
    (tmp_path / rows.SPEC_NAME).write_bytes(content)
    with pytest.raises(SweepError) as error:
        rows.prepare_output(tmp_path, SPEC, 'identity')
    text = str(error.value)
    assert words in text and str(tmp_path / rows.SPEC_NAME) in text and '\n' not in text
    assert (tmp_path / rows.SPEC_NAME).read_bytes() == content      # left as it was


@pytest.mark.parametrize('content, words', [
    (b'\x00\x01\xff', 'a binary file (NUL byte at offset 0), not CSV text'),
    ('point,caf\xe9\n'.encode('latin-1'), 'not UTF-8 text (byte 0xe9 at offset 9)'),
])
def test_a_sweeps_csv_that_is_not_text_is_one_error(tmp_path, content, words):
    (tmp_path / rows.SPEC_NAME).write_text(json.dumps({'identity': 'identity'}))
    (tmp_path / rows.CSV_NAME).write_bytes(content)
    with pytest.raises(SweepError, match='give another --out') as error:
        rows.prepare_output(tmp_path, SPEC, 'identity')
    assert words in str(error.value)
    assert (tmp_path / rows.CSV_NAME).read_bytes() == content


def test_a_sweep_resumed_in_a_spoiled_directory_is_one_line(tmp_path):
    spec = tmp_path / 'tiny.yaml'
    spec.write_text('duration: 0.1\ngrid: {speed: [7.0], design_speed: [7.0], mode: [lqr]}\n')
    out = tmp_path / 'out'
    out.mkdir()
    (out / rows.SPEC_NAME).write_text('[1, 2]')
    one_line(run_in_process(['sweep', spec, '--out', out, '--workers', 1]),
             f'--out: {out / rows.SPEC_NAME}: expected a JSON object')


def test_read_json_names_the_file_for_each_fault(tmp_path):
    path = tmp_path / 'x.json'
    for content, words in ((b'', 'not valid JSON'), (b'\x00', 'binary file'),
                           (b'\xe9', 'not UTF-8')):
        path.write_bytes(content)
        with pytest.raises(ParameterError, match=words):
            read_json(path)
    with pytest.raises(ParameterError, match='is a directory'):
        read_json(tmp_path)


# -- outputs: checked by trying, before the work ----------------------------------------------
@pytest.mark.parametrize('args, words', [
    (['figures', '--out', UNWRITABLE], ['--out', UNWRITABLE, 'cannot write there']),
    (['plot', ROOT / 'no_bag', '--out', UNWRITABLE], ['--out', 'cannot write there']),
    (['simulate', '--duration', 0.1, '--output', UNWRITABLE + '.csv'],
     ['--output', 'cannot write there']),
    (['bench', '--out', UNWRITABLE + '/deeper'], ['--out', 'cannot write there']),
])
def test_an_output_that_cannot_be_written_is_refused_before_the_work(args, words):
    one_line(run_in_process(args), *words)


def test_trying_an_output_directory_leaves_nothing_behind(tmp_path):
    deep = tmp_path / 'a' / 'b' / 'c'
    arguments.check_output_dir(deep)
    assert list(tmp_path.iterdir()) == []
    arguments.check_output_file(tmp_path / 'run.csv', force=False)
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(OSError):
        arguments.try_writing(UNWRITABLE)


def test_bringup_refuses_a_record_path_it_cannot_write():
    # /proc is a directory that os.access calls writable for root.
    result = subprocess.run([sys.executable, '-m', 'bike_lean_ros.bringup', '--record',
                             '/proc/bike_lean_bag'], cwd=ROOT, capture_output=True, text=True,
                            timeout=TIMEOUT, env=ros_env())
    assert result.returncode == 2, result
    assert result.stderr.splitlines() == [
        'bringup: error: --record: /proc: cannot write there: No such file or directory']


# -- path geometry ----------------------------------------------------------------------------
@pytest.mark.parametrize('points, words', [
    ([[0, 0, 0], [1, 1, 0], [2, 0, 0], [3, -1, 0]], 'points[1]: the path doubles back on '
     'itself (it turns by 180 deg there'),
    ([[0, 0, 0], [1, 1, 0], [2, 2, 0], [2.5, 1.5, 0], [3, 1, 0]], 'points[2]: the path '
     'doubles back'),
    ([[0, 0, 0], [1, 1, 0], [2, 1, 0], [3, 2, 0]], 'points[2]: 0 m from the point before: '
     'a zero-length segment'),
    ([[0, 0, 0], [1, 1, 0], [2, 1, 1], [3, 1, 2]], 'points[1]: turn radius'),
    ([[0, 0, 0], [1, 1, 0], [2, 0.5, 0.8660254037844386]], 'points[1]: the path doubles '
     'back on itself (it turns by 120 deg there; at most 90 deg'),
])
def test_a_path_that_cannot_be_ridden_is_refused_naming_the_point(tmp_path, points, words):
    path = tmp_path / 'bad_path.yaml'
    path.write_text(json.dumps({'speed': 5.0, 'points': points}))
    one_line(run_in_process(['simulate', '--path', path]), str(path), words)


def test_the_projects_paths_pass_the_geometry_checks():
    for name in ('circle', 'figure_eight', 'double_lane_change'):
        followed = paths_files.load(ROOT / 'config' / 'paths' / f'{name}.yaml')
        assert followed.min_radius() >= followed.speed ** 2 / paths_files.MAX_LATERAL_ACCELERATION


# -- names: checked before rclpy sees them ----------------------------------------------------
@pytest.mark.parametrize('name, words', [
    ('bad ns', 'not a valid ROS namespace'), ('a/1b', 'not a valid ROS namespace'),
    ('a//b', 'not a valid ROS namespace'), ('a/', 'not a valid ROS namespace'),
    ('a' * 300, '300 characters: a ROS namespace has at most 205'),
])
def test_a_namespace_rclpy_would_raise_on_is_named(name, words):
    assert words in arguments.namespace_problem(name)
    one_line(run_in_process(['replay', ROOT / 'no_bag', '--namespace', name]),
             'argument --namespace', words)


def test_the_longest_namespace_allowed_gives_names_rclpy_takes():
    from rclpy.validate_full_topic_name import validate_full_topic_name
    longest = '/' + 'a' * arguments.MAX_NAMESPACE
    assert arguments.namespace_problem(longest) is None
    validate_full_topic_name(longest + arguments.LONGEST_NAME_UNDER)
    assert arguments.namespace_problem(longest + 'a') is not None


def test_bringup_refuses_a_namespace_too_long_for_its_names():
    result = subprocess.run([sys.executable, '-m', 'bike_lean_ros.bringup', '--namespace',
                             'a' * 230], cwd=ROOT, capture_output=True, text=True,
                            timeout=TIMEOUT, env=ros_env())
    assert result.returncode == 2, result
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and '230 characters: a ROS namespace has at most 205' in lines[0]


@pytest.mark.graph
def test_the_viewer_node_refuses_a_bad_namespace_parameter_in_one_line():
    pytest.importorskip('rerun', reason='the view extra (requirements-view.txt)')
    result = subprocess.run([sys.executable, '-m', 'bike_lean_ros.ros.nodes.viewer',
                             '--ros-args', '-p', "namespaces:=['/bike0', 'bad ns']"],
                            cwd=ROOT, capture_output=True, text=True, timeout=TIMEOUT,
                            env=ros_env())
    assert result.returncode == 2, result
    assert result.stderr.splitlines() == [
        "viewer: error: namespaces: 'bad ns': not a valid ROS namespace (letters, digits, _ "
        'and /; no token starts with a digit)'], result.stderr


# -- an option that means something only with another -----------------------------------------
@pytest.mark.parametrize('args, words', [
    (['simulate', '--duration', 1, '--force'], '--force: it replaces an existing --output'),
    (['simulate', '--controller', 'lqr', '--dt', 0.01], '--dt: the output step of a run '
     'without a controller'),
    (['simulate', '--scenario', ROOT / 'config/scenarios/paper.yaml', '--dt', 0.01], '--dt'),
    (['simulate', '--duration', 1, '--rate', 100], '--rate: the control rate; give it with '
     '--controller'),
    (['simulate', '--duration', 1, '--controller-config', ROOT / 'config/controller.yaml.x'],
     '--controller-config: the controller settings; give it with --controller'),
])
def test_simulate_refuses_an_option_that_needs_another(args, words):
    one_line(run_in_process(args), words)


@pytest.mark.parametrize('args, words', [
    (['--view-port', '8080'], '--view-port: an option of the web viewer; give it with --view'),
    (['--view-host', '0.0.0.0'], '--view-host: an option of the web viewer; give it with '
     '--view'),
])
def test_bringup_refuses_an_option_that_needs_another(args, words):
    result = subprocess.run([sys.executable, '-m', 'bike_lean_ros.bringup', *args], cwd=ROOT,
                            capture_output=True, text=True, timeout=TIMEOUT, env=ros_env())
    assert result.returncode == 2, result
    assert result.stderr.splitlines() == [f'bringup: error: {words}'], result.stderr


# -- outputs that would be overwritten ---------------------------------------------------------
@pytest.mark.parametrize('command, figure', [('plot', 'fig4_torques_and_angles.png'),
                                             ('compare', 'compare_path.png')])
def test_plot_and_compare_refuse_to_overwrite_figures_without_force(tmp_path, command, figure):
    (tmp_path / figure).write_bytes(b'keep me')
    bag = tmp_path / 'no_bag'
    line = one_line(run_in_process([command, bag, '--out', tmp_path]),
                    f'--out: {tmp_path / figure} exists already; not overwriting it (add '
                    '--force')
    assert 'no_bag' not in line                    # refused before the bag is read
    # With --force the figures may be replaced: what fails then is the missing bag.
    one_line(run_in_process([command, bag, '--out', tmp_path, '--force']), 'no_bag')
    assert (tmp_path / figure).read_bytes() == b'keep me'


def test_compare_refuses_force_without_out(tmp_path):
    one_line(run_in_process(['compare', tmp_path / 'no_bag', '--force']),
             '--force: it replaces the overlays of --out; give it with --out')
