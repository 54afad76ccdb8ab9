"""
A fleet (issue 13): `bringup --bicycles N [--fleet FILE]`, N graphs under /bike0 ... /bike{N-1}.

The fleet file's keys are each checked (one line naming the file and the key, exit 2, before
anything starts); the graphs run under their namespaces without crosstalk (each summary
line is its own bicycle's, equal to its scenario's ROS-free run), Ctrl-C stops all of them
(exit 0), a graph that dies stops the rest (exit 1, naming it), nothing is left behind.
"""

import dataclasses
import re
import signal
import subprocess
import sys

from bike_lean_ros import sim
from bike_lean_ros.control import config, fleet, modes, references, scenario, tracking
from bike_lean_ros.core import paths
from bike_lean_ros.model.bicycle import Bicycle
from bike_lean_ros.model.parameters import ParameterError
from conftest import ROOT
import pids
import pytest
from test_bringup import running_bringup, STARTED, wait_for

THREE = ROOT / 'config' / 'fleets' / 'three.yaml'


# -- the fleet file (ROS-free) ---------------------------------------------------------------
def test_the_three_bicycle_fleet_file_gives_namespaces_scenarios_and_initial_states(
        parameters, tmp_path):
    bicycles = fleet.load(THREE, parameters['rR'])
    assert [b.namespace for b in bicycles] == ['/bike0', '/bike1', '/bike2']
    assert bicycles[1].initial == {'y': -4.0}
    written = fleet.write_scenarios(bicycles, tmp_path)
    played = [scenario.load(path, parameters['rR']) for path in written]
    # The scenario's own initial state with the fleet's merged over it.
    paper = scenario.load(paths.config_file('scenarios/paper.yaml'), parameters['rR'])
    assert played[0].initial == paper.initial
    assert played[2].initial == dict(paper.initial, y=4.0, lean=0.05)
    assert played[2].steps == paper.steps
    assert [b.namespace for b in fleet.load(THREE, parameters['rR'], 2, '/fleet')] == [
        '/fleet/bike0', '/fleet/bike1']
    lanes = fleet.lanes(3)
    assert [b.initial for b in lanes] == [{}, {'y': fleet.LANE}, {'y': 2 * fleet.LANE}]


@pytest.mark.parametrize('text, key', [
    ('bicycles: [{scenario: ../nowhere.yaml}]', 'bicycles[0].scenario'),
    ('bicycles: [{}, {initial: {lean: .nan}}]', 'bicycles[1].initial.lean'),
    ('bicycles: [{initial: {lean: 1e300}}]', 'bicycles[0].initial.lean'),
    ('bicycles: [{initial: {wobble: 1.0}}]', 'bicycles[0].initial.wobble'),
    ('bicycles: [{initial: [1, 2]}]', 'bicycles[0].initial'),
    ('bicycles: [{colour: red}]', 'bicycles[0].colour'),
    ('bicycles: [3]', 'bicycles[0]'),
    ('bicycles: [{scenario: 7}]', 'bicycles[0].scenario'),
    ('bicycles: []', 'bicycles'),
    ('bicycles: {a: 1}', 'bicycles'),
    ('bikes: [{}]', 'bikes'),
    ('description: [1]\nbicycles: [{}]', 'description'),
    ('[1, 2]', 'expected a mapping'),
    ('bicycles: [' + ', '.join(['{}'] * 65) + ']', 'at most 64'),
    ('bicycles: [{}, {}]\nbicycles: [{}]', 'bicycles'),     # a duplicate key
])
def test_every_key_of_a_fleet_file_is_checked(parameters, tmp_path, text, key):
    path = tmp_path / 'fleet.yaml'
    path.write_text(text)
    with pytest.raises(ParameterError) as error:
        fleet.load(path, parameters['rR'])
    message = str(error.value)
    assert str(path) in message and key in message and '\n' not in message, message


def bringup(*args):
    return subprocess.run([sys.executable, '-m', 'bike_lean_ros.bringup', *map(str, args)],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)


def test_bad_fleet_options_are_one_line_and_exit_2_before_anything_starts(tmp_path):
    binary = tmp_path / 'binary.yaml'
    binary.write_bytes(b'\x00\xff\xfe' * 100)
    cases = [
        (['--bicycles', '0'], '--bicycles: expected an integer in [1, 64]'),
        (['--bicycles', 'nan'], '--bicycles:'),
        (['--bicycles', '1e9'], '--bicycles:'),
        (['--bicycles', '4', '--fleet', THREE], f'--bicycles: 4, but {THREE}'),
        (['--fleet', tmp_path / 'missing.yaml'], 'missing.yaml'),
        (['--fleet', binary], 'binary.yaml'),
        (['--fleet', tmp_path], str(tmp_path)),
        (['--fleet', THREE, '--scenario', paths.config_file('scenarios/paper.yaml')],
         '--scenario: not with --fleet'),
    ]
    for args, message in cases:
        result = bringup(*args)
        assert result.returncode == 2, (args, result.stderr)
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and message in lines[0], (args, result.stderr)
        assert 'Traceback' not in result.stderr and 'started' not in result.stdout


# -- the fleet's graphs ----------------------------------------------------------------------
def ros_free_tracking(path, parameters):
    """Return the tracking figures of a scenario file's ROS-free closed loop."""
    model = Bicycle(parameters)
    settings = config.load(paths.config_file('controller.yaml'))
    play = dataclasses.replace(scenario.load(path, parameters['rR']), duration=2.0)
    controller = modes.build(model, settings)
    shaping = references.References.of_controller(model, controller, settings)
    run = sim.closed_loop(model, controller, play, settings['rate'], shaping=shaping)
    return tracking.of_run(run)


@pytest.mark.graph
def test_a_fleet_file_runs_each_bicycle_under_its_namespace(tmp_path, parameters):
    with running_bringup(tmp_path, '--fleet', THREE, '--mode', 'lockstep', '--duration', '2',
                         '--no-markers') as (process, log, _):
        assert process.wait(600) == 0, log.read_text()
    text = log.read_text()
    lines = [line for line in text.splitlines() if re.match(r'/bike\d: ', line)]
    assert [line.split(':')[0] for line in lines] == ['/bike0', '/bike1', '/bike2'], text
    written = fleet.write_scenarios(fleet.load(THREE, parameters['rR']), tmp_path)
    rms = [float(re.search(r'yaw-rate error RMS ([0-9.]+) rad/s', line).group(1))
           for line in lines]
    for line in lines:
        assert 't 2.000 s' in line and 'fell no' in line and 'zero-torque ticks 0' in line
    # Each graph's own figures: its scenario's ROS-free run (printed to 4 decimals), its
    # references shaped as the controller shapes them (bike1's speed_change starts below the
    # envelope of the gains).
    for k in range(3):
        expected = ros_free_tracking(written[k], parameters).rms_yaw_rate_error
        assert rms[k] == pytest.approx(expected, abs=5e-5), lines[k]
    # Three different figures, each pair compared (bike1's against both).
    assert len(set(rms)) == 3 and rms[1] > 0.1, lines


@pytest.mark.graph
def test_ctrl_c_stops_every_bicycle_and_exits_0(tmp_path):
    with running_bringup(tmp_path, '--bicycles', '2') as (process, log, children):
        wait_for(lambda: log.read_text().count(STARTED) >= 2, 300, 'both first ticks')
        children += pids.children(process.pid)
        assert len(children) == 2, children
        process.send_signal(signal.SIGINT)
        assert process.wait(60) == 0, log.read_text()
        assert not [c for c in children if pids.alive(c)]
    text = log.read_text()
    assert 'fleet summary: 2 bicycles' in text and 'Traceback' not in text
    assert re.search(r'^/bike0: t ', text, re.M) and re.search(r'^/bike1: t ', text, re.M)


@pytest.mark.graph
def test_a_bicycle_that_dies_stops_the_fleet_with_exit_1_naming_it(tmp_path):
    with running_bringup(tmp_path, '--bicycles', '2') as (process, log, children):
        wait_for(lambda: log.read_text().count(STARTED) >= 2, 300, 'both first ticks')
        children += pids.children(process.pid)
        bike1 = [c for c in children if '/bike1' in open(f'/proc/{c}/cmdline').read()]
        # bike1's markers process too: it must not outlive its killed bringup.
        grandchildren = [g for c in children for g in pids.children(c)]
        assert len(grandchildren) == 2, grandchildren
        subprocess.run(['kill', '-KILL', str(bike1[0])])
        assert process.wait(60) == 1
        assert 'bicycle /bike1 exited with status -9' in log.read_text()
        wait_for(lambda: not [p for p in children + grandchildren if pids.alive(p)], 60,
                 'every process of the fleet to end')


# -- the fleet benchmark's window (ROS-free) --------------------------------------------------
def test_the_fleet_benchmark_counts_ticks_only_where_every_bicycle_ticks():
    from bike_lean_ros.bench.fleet import window_figures
    # bike0 ticks at 200/s from t = 0, bike1 at 100/s from t = 2 s; bike0 ends at 10 s and
    # bike1 at 12 s: both tick from 2 to 10 s (sampled once a second, as diagnostics are).
    samples = {'/bike0': [(t, 200.0 * t, t) for t in range(0, 11)],
               '/bike1': [(t, 100.0 * (t - 2), 0.5 * (t - 2)) for t in range(2, 13)]}
    cpu = [(t, 1.5 * t) for t in range(0, 13)]
    figures = window_figures(samples, cpu, 'synthetic')
    assert figures['window_s'] == 8.0
    assert figures['ticks_per_s'] == pytest.approx(300.0)
    assert figures['factors'] == pytest.approx([1.0, 0.5]) and figures['slowest_factor'] == 0.5
    # 1.5 CPU s per wall second over 1.5 simulated s per wall second.
    assert figures['cpu_per_simulated_s'] == pytest.approx(1.0)


def test_the_paced_fleet_target_counts_the_bicycles_held_before_the_first_slow_fleet():
    from bike_lean_ros.bench.fleet import FLEET_TARGET, target_lines, TARGET_FACTOR
    assert (FLEET_TARGET, TARGET_FACTOR) == (3, 0.98)       # issue: 3 bicycles, each >= 0.98

    def raw(*slowest):
        return {'paced': {n: {'slowest_factor': f} for n, f in enumerate(slowest, start=1)}}
    assert target_lines({}) == []          # the fleet's ROS rows did not run
    assert target_lines(raw(1.0, 0.99, 0.985, 0.97)) == [
        '- target 3 bicycles in paced mode, each >= x0.98 real time: 3 held (met)']
    assert target_lines(raw(1.0, 0.99, 0.979)) == [
        '- target 3 bicycles in paced mode, each >= x0.98 real time: 2 held (NOT met)']
    # A later fleet that holds again does not count past the first one that did not.
    assert target_lines(raw(1.0, 0.9, 0.99, 0.99))[0].endswith(': 1 held (NOT met)')
    assert target_lines(raw(1.0, 0.99))[0].endswith(
        ': 2 held (not measured: the runs went up to 2 (--quick))')
    assert target_lines(raw(1.0, 0.5))[0].endswith(': 1 held (NOT met)')


def test_the_fleet_bench_refuses_an_out_it_cannot_write_before_it_runs(tmp_path, capsys):
    from bike_lean_ros.bench import fleet
    afile = tmp_path / 'a_file'
    afile.write_text('mine')
    assert fleet.main(['--quick', '--out', str(afile)]) == 2
    assert capsys.readouterr().err == (f'bench.fleet: error: --out: {afile} exists and is not '
                                       'a directory\n')
    assert afile.read_text() == 'mine'


@pytest.mark.graph
def test_sigusr1_prints_the_stacks_of_a_running_graph_and_it_runs_on(tmp_path):
    # What a fleet sends a bicycle that does not stop before it kills it.
    with running_bringup(tmp_path, '--mode', 'paced') as (process, log, children):
        wait_for(lambda: STARTED in log.read_text(), 300, 'the first tick')
        process.send_signal(signal.SIGUSR1)
        wait_for(lambda: 'most recent call first' in log.read_text(), 60, 'the stacks')
        assert process.poll() is None                    # it runs on
        process.send_signal(signal.SIGINT)
        assert process.wait(60) == 0, log.read_text()[-3000:]
    assert 'in main' in log.read_text()              # bringup.main, on the main thread


def test_a_fleet_asks_the_graphs_that_did_not_stop_for_their_stacks(monkeypatch, capsys):
    from bike_lean_ros.bringup import fleet as ros_fleet

    class Stuck:
        def __init__(self):
            self.signals = []

        def poll(self):
            return None

        def send_signal(self, number):
            self.signals.append(number)

    running = ros_fleet.Fleet.__new__(ros_fleet.Fleet)
    stuck, done = Stuck(), Stuck()
    running.processes = {'/bike0': done, '/bike1': stuck}
    monkeypatch.setattr(ros_fleet, 'STACKS_WAIT', 0.0)
    running._show_stacks([stuck])
    assert stuck.signals == [signal.SIGUSR1] and done.signals == []
    assert capsys.readouterr().err == (
        'bringup: /bike1 did not stop within 20 s of SIGINT; the stacks of its threads '
        'follow, then SIGKILL\n')
