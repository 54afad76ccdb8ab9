"""
Every bad input to `bike-lean` is answered with one line and exit 2 (issue 10).

Each case runs `bike-lean`'s main in this process (the code of the console script; a case
of each kind also as a user does, `python -m bike_lean_ros ...` in a subprocess, with the
same line) and requires exit status 2, exactly one line on
stderr that starts 'bike-lean' and names the file, option or key, no 'Traceback', at most
about 200 characters of a bad value quoted, and nothing written. Also: --help of every
subcommand (exit 0, nothing heavy imported) and outputs checked before the run
(test_interrupts.py has Ctrl-C, test_bad_bags.py bags of unexpected types).
"""

from concurrent.futures import ThreadPoolExecutor
import csv
import json
import pathlib
import subprocess
import sys

from cli_util import run, run_in_process, TIMEOUT
from conftest import BICYCLE_YAML, ROOT
import pytest
import yaml

CONTROLLER_YAML = ROOT / 'config' / 'controller.yaml'
PAPER = ROOT / 'config' / 'scenarios' / 'paper.yaml'
MAX_LINE = 700          # characters of the one error line (a path, a key and <= 200 of value)
HEAVY = ('numpy', 'scipy', 'control', 'numba', 'matplotlib', 'rclpy', 'rosbags', 'yaml')


# -- the files -------------------------------------------------------------------------------
def _bicycle():
    return dict(yaml.safe_load(BICYCLE_YAML.read_text())['/**']['ros__parameters'])


BOMB = ''.join(f'{k}: &{k} [{", ".join(["*" + p] * 9 if p else ["lol"] * 9)}]\n'
               for p, k in zip(['', 'a', 'b', 'c', 'd', 'e', 'f', 'g'], 'abcdefgh'))
# (name, bytes or text, words in the error); written once per kind of file.
FILE_KINDS = [
    ('binary', b'rate: 200\n\x00\x01\x02', 'binary file (NUL byte at offset 10)'),
    ('latin1', 'rate: 200 # caf\xe9\n'.encode('latin-1'), 'not UTF-8 text (byte 0xe9'),
    ('huge', b'#' * (2 << 20), 'larger than 1 MiB'),
    ('alias_bomb', BOMB, 'expands to more than 100000 nodes'),
    ('recursive_alias', 'a: &a [*a]\n', 'recursive alias'),
    ('deep', '[' * 5000 + ']' * 5000 + '\n', 'nested deeper than 50 levels'),
    ('not_yaml', 'a: [1, 2\n', 'not valid YAML'),
    ('two_documents', 'a: 1\n---\nb: 2\n', 'not valid YAML'),
    ('python_tag', 'a: !!python/object/apply:os.system [echo hi]\n', 'not valid YAML'),
    ('long_integer', 'a: ' + '9' * 5000 + '\n', 'cannot be read'),
    ('bad_date', 'a: 2001-13-45\n', 'month must be in 1..12'),
    ('control_character', 'a: \x07\n', 'not valid YAML'),
    ('empty_key_list', '? [1, 2]\n: 3\n', 'a key that is not a scalar'),
]
DEVICES = [('/dev/zero', 'larger than 1 MiB'), ('/dev/urandom', 'larger than 1 MiB')]
FILE_OPTIONS = {   # which subcommand reads which file, and how
    'bicycle': ('linearize', '--speed', 5, '--params'),
    'controller': ('design', '--controller-config'),
    'scenario': ('simulate', '--duration', 0.1, '--scenario'),
}


def _duplicate(kind):
    if kind == 'bicycle':
        text = BICYCLE_YAML.read_text().replace('    rR: 0.3\n', '    rR: 0.3\n    rR: 0.4\n')
        return text, 'rR: duplicate key (line'
    if kind == 'controller':
        return 'rate: 200\nmode: lqr\nrate: 100\n', 'rate: duplicate key (line 3)'
    return ('signs: rep103\nduration: 2\nsteps:\n  - {time: 0, yaw_rate: 0.1, yaw_rate: 0.2}\n',
            'yaw_rate: duplicate key (line 4)')


def cases(tmp):
    """Yield (id, args, words in the error, files that must stay as they are)."""
    for group in (_file_cases, _number_cases, _setting_cases, _scenario_cases,
                  _period_cases, _initial_cases, _output_cases, _option_cases):
        yield from group(tmp)


def _file_cases(tmp):
    """Yield each kind of bad file: empty, binary, bombs, duplicate keys, devices, missing."""
    for kind, (*head, option) in FILE_OPTIONS.items():
        for name, content, words in FILE_KINDS:
            path = tmp / f'{kind}_{name}.yaml'
            (path.write_bytes if isinstance(content, bytes) else path.write_text)(content)
            yield f'{kind}-{name}', [*head, option, path], [str(path), words]
        text, words = _duplicate(kind)
        path = tmp / f'{kind}_duplicate.yaml'
        path.write_text(text)
        yield f'{kind}-duplicate', [*head, option, path], [str(path), words]
        for device, words in DEVICES:
            yield f'{kind}-{device}', [*head, option, device], [device, words]
        yield f'{kind}-directory', [*head, option, tmp], [str(tmp), 'is a directory']
        missing = tmp / 'none.yaml'
        yield f'{kind}-missing', [*head, option, missing], ['none.yaml', 'No such file']


def _number_cases(tmp):
    """Yield numbers on the command line: NaN, inf, huge, tiny, zero, negative, text."""
    numbers = {
        'linearize --speed': (['linearize', '--speed'], '[-30, 30] m/s'),
        'design --speed': (['design', '--speed'], '[0.5, 30] m/s'),
        'simulate --duration': (['simulate', '--controller', 'lqr', '--duration'],
                                '(0, 3600] s'),
        'simulate --dt': (['simulate', '--duration', 1, '--dt'], '[0.0001, 1] s'),
        'simulate --rate': (['simulate', '--controller', 'lqr', '--rate'], '[1, 10000] Hz'),
        'figures --rate': (['figures', '--out', tmp / 'never_figures', '--rate'],
                           '[1, 10000] Hz'),
        'envelope --rate': (['envelope', '--rate'], '[1, 10000] Hz'),
    }
    for name, (args, bound) in numbers.items():
        option = name.split()[1]
        *args, flag = args
        for value in ('nan', 'inf', '-inf', '1e308', '-1e308', '1e-300', '0', '-5', 'abc',
                      '', '1e400'):
            if value in ('1e-300', '0', '-5') and name == 'linearize --speed':
                continue     # a speed of 0, 1e-300 or -5 m/s is a valid linearization
            words = [f'argument {option}']
            if value not in ('abc', ''):
                words.append(bound)
            if (name, value) == ('simulate --duration', '1e-300'):
                words = ['--duration', 'not a whole number of steps of 0.005 s']
            # --speed=-inf: a value that starts with '-' is not taken for an option.
            yield f'{name}={value}', [*args, f'{flag}={value}'], words


def _setting_cases(tmp):
    """Yield controller settings out of bounds (the bound is in the message)."""
    settings = {
        'R near zero': ('input_weights: [1.0e-300, 1.0]\n', 'input_weights: must be in '
                        '[0.0001, 10000]'),
        'Q zero': ('output_weights: [0, 0]\n', 'output_weights: must be positive'),
        'a million schedule points': ('mode: scheduled\nschedule_speeds: [1, 10, 1e6]\n',
                                      'schedule_speeds: at most 500 points'),
        'rate 1e6': ('rate: 1e6\n', 'rate: must be in [1, 10000] Hz, got 1000000.0'),
        'rate 0.5': ('rate: 0.5\n', 'rate: must be in [1, 10000] Hz'),
        'design speed 1e9': ('design_speed: 1.0e9\n', 'design_speed: must be in [0.5, 30]'),
        'speed range from 0': ('speed_range: [0, 12]\n', 'speed_range: must be positive'),
        'yaw rate limit 1e9': ('yaw_rate_limit: 1e9\n', 'yaw_rate_limit: must be in (0, 10]'),
        'lateral acceleration nan': ('max_lateral_acceleration: .nan\n',
                                     'max_lateral_acceleration: expected a finite number'),
        'time constant 1e9': ('actuator_time_constant: 1e9\n',
                              'actuator_time_constant: must be in [0, 10] s'),
        'torque limit 1e300': ('torque_limits: [1.0e+300, 20]\n',
                               'torque_limits: must be in (0, 10000] N m'),
        'a huge mode': ('mode: ' + 'x' * 100000 + '\n', 'mode: expected one of'),
        # PyYAML takes keys of at most 1024 characters (a longer one is not valid YAML).
        'a long key': ('x' * 1000 + ': 1\n', 'unknown controller setting'),
        'a huge key': ('x' * 100000 + ': 1\n', 'not valid YAML'),
    }
    for name, (text, words) in settings.items():
        path = tmp / f'controller_{name.replace(" ", "_")}.yaml'
        path.write_text(text)
        args = ['design', '--controller-config', path]
        yield f'controller: {name}', args, [str(path), words]


def _scenario_cases(tmp):
    """Yield scenario files out of bounds: steps, durations, initial states."""
    steps = ', '.join(f'{{time: {i}}}' for i in range(10001))
    scenarios = {
        'a yaw-rate step of 50 rad/s': (
            'signs: rep103\nduration: 2\nsteps: [{time: 0}, {time: 1, yaw_rate: 50}]\n',
            'steps[1].yaw_rate: must be in [-10, 10] rad/s'),
        'a speed of 1e6': ('signs: rep103\nduration: 2\nsteps: [{time: 0, speed: 1e6}]\n',
                           'steps[0].speed: must be in [0.1, 30] m/s'),
        'a wheel rate of -1e6': ('signs: rep103\nduration: 2\n'
                                 'steps: [{time: 0, rear_wheel_rate: -1e6}]\n',
                                 'steps[0].rear_wheel_rate: must be within +-100'),
        'a duration of 1e9': ('signs: rep103\nduration: 1e9\nsteps: [{time: 0}]\n',
                              'duration: must be in (0, 3600] s'),
        'a step at 1e9 s': ('signs: rep103\nduration: 2\nsteps: [{time: 0}, {time: 1e9}]\n',
                            'steps[1].time: must be in [0, 3600] s'),
        'an initial lean of 1e9': ('signs: rep103\nduration: 2\ninitial: {lean: 1e9}\n'
                                   'steps: [{time: 0}]\n',
                                   'initial.lean: must be in [-3.14159, 3.14159] rad'),
        '10001 steps': (f'signs: rep103\nduration: 2\nsteps: [{steps}]\n',
                        'steps: at most 10000 steps'),
        'a long unknown key': ('signs: rep103\nduration: 2\nsteps: [{time: 0, '
                               + 'y' * 1000 + ': 1}]\n',
                               'steps[0].yyy'),
    }
    for i, (name, (text, words)) in enumerate(scenarios.items()):
        path = tmp / f'scenario_{i}.yaml'
        path.write_text(text)
        yield f'scenario: {name}', ['simulate', '--scenario', path], [str(path), words]


def _period_cases(tmp):
    """Yield a run of too many control periods."""
    yield 'simulate: 3600 s at 10 kHz', ['simulate', '--controller', 'lqr', '--duration',
                                         3600, '--rate', 10000], ['--duration',
                                                                  'at most 2000000 periods']


def _initial_cases(tmp):
    """Yield bad --initial JSON."""
    for name, text, words in (
            ('inf', '{"lean": 1e400}', 'lean: expected a finite number'),
            ('NaN', '{"lean": NaN}', 'lean: expected a finite number'),
            ('huge rate', '{"lean_rate": 1e300}', 'lean_rate: must be in [-100, 100] rad/s'),
            ('huge wheel rate', '{"rear_wheel_rate": -1e9}', 'rear_wheel_rate: must be '
             'within +-100 rad/s'),
            ('deep', '[' * 100000, '--initial: not usable JSON'),
            ('long integer', '{"lean": ' + '1' * 5000 + '}', '--initial: not usable JSON'),
            ('long key', '{"' + 'k' * 100000 + '": 1}', 'unknown state')):
        yield f'--initial {name}', ['simulate', '--duration', 1, '--initial', text], \
            ['--initial', words]


def _output_cases(tmp):
    """Yield bad outputs: checked before the run, never overwritten."""
    existing = tmp / 'existing.csv'
    existing.write_text('keep me\n')
    yield '--output onto an existing file', ['simulate', '--controller', 'lqr', '--output',
                                             existing], [str(existing), 'exists already',
                                                         '--force']
    yield '--output into a missing directory', [
        'simulate', '--controller', 'lqr', '--output', tmp / 'no_dir' / 'run.csv'], [
        '--output', 'does not exist']
    yield '--output onto a directory', ['simulate', '--duration', 1, '--output', tmp], [
        '--output', 'is a directory']
    for args in (['figures'], ['plot', tmp], ['compare', tmp], ['bench']):
        yield f'{args[0]} --out onto a file', [*args, '--out', existing], [
            '--out', str(existing), 'not a directory']
    yield 'figures --out under a file', ['figures', '--out', existing / 'sub'], [
        '--out', 'cannot create']


def _option_cases(tmp):
    """Yield bad options that are not numbers."""
    yield 'a huge unknown option', ['linearize', '--speed', 5, '--' + 'z' * 100000], [
        'unrecognized arguments']
    yield 'a huge invalid choice', ['simulate', '--controller', 'p' * 100000], [
        'argument --controller: invalid choice']
    yield 'replay --namespace', ['replay', tmp, '--namespace', 'a b'], [
        'argument --namespace', 'not a valid ROS namespace']
    yield 'no subcommand', [], ['the following arguments are required']
    yield 'an unknown option and no subcommand', ['--bogus'], [
        'unrecognized arguments: --bogus']
    yield 'an unknown option and a required one missing', ['linearize', '--bogus'], [
        'unrecognized arguments: --bogus']
    for command in ('plot', 'compare'):     # the bag is checked before --out is made
        yield f'{command} of a missing bag', [command, tmp / 'no_bag', '--out',
                                              tmp / f'never_{command}'], ['no_bag']
    yield 'simulate without --duration', ['simulate'], ['--duration is required']


# Cases that also run as a user runs them, `python -m bike_lean_ros` in a subprocess: one of
# each kind (a file, a number, a setting, a scenario, an output, an option, a bag).
AS_A_USER = ('bicycle-binary', 'bicycle-/dev/zero', 'controller: a huge key',
             'scenario: 10001 steps', 'simulate --duration=1e-300',
             '--output onto an existing file', 'no subcommand', 'plot of a missing bag')


@pytest.fixture(scope='module')
def results(tmp_path_factory):
    """
    Run every case; return {id: (args, words, CompletedProcess)}.

    In this process (`cli_util.run_in_process`: the same `cli.main`), but the AS_A_USER
    cases in subprocesses, two at a time; `test_a_case_gives_the_same_line_either_way`
    holds the two ways to the same line.
    """
    tmp = tmp_path_factory.mktemp('bad_input')
    found = list(cases(tmp))
    users = [case for case in found if case[0] in AS_A_USER]
    with ThreadPoolExecutor(max_workers=2) as pool:
        as_user = dict(zip([case[0] for case in users],
                           pool.map(lambda case: run(case[1]), users)))
    out = {case_id: (args, words, run_in_process(args)) for case_id, args, words in found}
    out['_as_user'] = as_user
    out['_tmp'] = tmp
    return out


def _ids():
    tmp = pathlib.Path('/nonexistent')   # ids only: the files are written by `results`
    ids = []
    for case_id, *_ in _generate_ids(tmp):
        ids.append(case_id)
    return ids


def _generate_ids(tmp):
    """Return the cases() of a path that writes no file (for their ids)."""
    class _Dry(type(tmp)):
        def write_text(self, *args, **kwargs):
            pass

        def write_bytes(self, *args, **kwargs):
            pass
    return cases(_Dry(tmp))


CASE_IDS = _ids()


def test_the_bad_input_suite_covers_each_category():
    print(f'bad inputs tested: {len(CASE_IDS)}')
    assert len(CASE_IDS) == len(set(CASE_IDS))
    assert len(CASE_IDS) >= 150


@pytest.mark.parametrize('case_id', CASE_IDS)
def test_bad_input_gets_one_line_and_exit_2(results, case_id):
    args, words, result = results[case_id]
    lines = result.stderr.splitlines()
    assert 'Traceback' not in result.stderr, result.stderr[-3000:]
    assert result.returncode == 2, (result.returncode, result.stderr[-2000:])
    assert len(lines) == 1, result.stderr[:2000]
    line = lines[0]
    assert line.startswith('bike-lean'), line[:300]
    assert len(line) <= MAX_LINE, line[:MAX_LINE + 100]
    for word in words:
        assert word in line, (word, line)
    assert result.stdout == ''


def test_a_case_gives_the_same_line_either_way(results):
    assert sorted(results['_as_user']) == sorted(AS_A_USER)
    for case_id, as_user in results['_as_user'].items():
        in_process = results[case_id][2]
        assert (as_user.returncode, as_user.stdout) == (in_process.returncode, '')
        assert 'Traceback' not in as_user.stderr, as_user.stderr[-3000:]
        assert as_user.stderr.replace('python -m bike_lean_ros', 'bike-lean') == \
            in_process.stderr, case_id


def test_nothing_was_written_by_the_bad_inputs(results):
    tmp = results['_tmp']
    assert (tmp / 'existing.csv').read_text() == 'keep me\n'
    assert not (tmp / 'never_figures').exists() or not any((tmp / 'never_figures').iterdir())
    assert not (tmp / 'no_dir').exists()
    assert not (tmp / 'never_plot').exists() and not (tmp / 'never_compare').exists()


@pytest.mark.parametrize('args, words', [
    (['--bogus'], 'unrecognized arguments: --bogus'),
    (['--mode', 'fast'], "argument --mode: invalid choice: 'fast'"),
    (['--duration', 'soon'], "argument --duration: invalid float value: 'soon'"),
    (['--namespace', 'bad ns'], "--namespace: 'bad ns': Invalid namespace: namespace must "
     "not contain characters other than alphanumerics, '_', or '/'"),
])
def test_bringup_argument_errors_are_one_line_and_exit_2(args, words):
    result = subprocess.run([sys.executable, '-m', 'bike_lean_ros.bringup', *args], cwd=ROOT,
                            capture_output=True, text=True, timeout=TIMEOUT)
    assert result.returncode == 2, result
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f'bringup: error: {words}'), result.stderr
    assert not lines[0].endswith(':'), lines[0]
    assert result.stdout == ''


# -- what is not an error --------------------------------------------------------------------
def test_rate_100_an_integer_and_1e6_a_float_are_numbers(tmp_path):
    path = tmp_path / 'controller.yaml'
    path.write_text('rate: 100\noutput_weights: [1e4, 1e2]\n')
    result = run(['design', '--controller-config', path, '--json'])
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)['Q'] == [[10000.0, 0.0], [0.0, 100.0]]


@pytest.mark.parametrize('initial, words', [
    ('{"lean": 1.2}', 'reached 60 deg'),                      # past the fall limit
    ('{"rider_lean": -1.1, "rear_wheel_rate": 20}', 'reached 60 deg'),
    ('{"lean": 2.0, "steer": 3.0}', 'fell at t = 0.0000 s'),   # on the ground
])
def test_a_state_past_the_fall_limit_falls_at_t_0(tmp_path, initial, words):
    out = tmp_path / 'run.csv'
    for extra in ([], ['--controller', 'lqr']):
        out.unlink(missing_ok=True)
        result = run_in_process(['simulate', '--duration', 1, '--initial', initial,
                                 '--output', out, *extra])
        assert result.returncode == 0, result.stderr
        assert 'Traceback' not in result.stderr
        summary = json.loads(result.stdout)
        assert (summary['event'], summary['fall_time'], summary['time']) == ('fallen', 0.0,
                                                                             0.0)
        assert words in result.stderr and len(result.stderr.splitlines()) == 1
        rows = list(csv.reader(out.open()))
        assert len(rows) == 2     # the header and the state at t = 0
    assert run_in_process(['simulate', '--duration', 1, '--initial', initial,
                           '--fail-on-fall']).returncode == 3


def test_force_replaces_an_existing_output(tmp_path):
    out = tmp_path / 'run.csv'
    out.write_text('old\n')
    result = run_in_process(['simulate', '--duration', 0.05, '--output', out, '--force'])
    assert result.returncode == 0, result.stderr
    rows = list(csv.reader(out.open()))
    assert len(rows) == 1 + 11 and rows[0][0] == 'time [s]'


SUBCOMMANDS = ('linearize', 'design', 'envelope', 'simulate', 'figures', 'bench',
               'replay', 'plot', 'compare', 'steer-report', 'sweep', 'animate')


@pytest.mark.parametrize('subcommand', (None,) + SUBCOMMANDS)
def test_help_prints_help_and_imports_nothing_heavy(subcommand):
    args = ['--help'] if subcommand is None else [subcommand, '--help']
    result = subprocess.run([sys.executable, '-X', 'importtime', '-m', 'bike_lean_ros',
                             *args], cwd=ROOT, capture_output=True, text=True,
                            timeout=TIMEOUT)
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.startswith('usage: bike-lean')
    imported = {line.split('|')[-1].strip().split('.')[0]
                for line in result.stderr.splitlines() if line.startswith('import time:')}
    assert not imported & set(HEAVY), imported & set(HEAVY)
