"""bringup: the whole graph in one process or a process per node, its summary, its signals."""

import contextlib
import json
import math
import re
import signal
import subprocess
import sys
import time

from bike_lean_ros import sim
from bike_lean_ros.control import config, modes, references, scenario, tracking
from bike_lean_ros.core import conventions, paths, reports
from bike_lean_ros.model.bicycle import Bicycle
from bike_lean_ros.model.parameters import BicycleParameters
from bike_lean_ros.ros import diagnostics as diagnostics_msgs
from cli_util import run_in_process
from conftest import ROOT
from diagnostic_msgs.msg import DiagnosticArray
from graph_util import Graph
from nav_msgs.msg import Odometry
import pids
import pytest

pytestmark = pytest.mark.graph
STARTED = 'started: publishing tick 0'


def wait_for(condition, timeout, what):
    """Poll `condition` until it holds (a bounded wait on a condition, not a sleep)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return
        time.sleep(0.05)
    raise AssertionError(f'timed out after {timeout} s waiting for {what}')


@contextlib.contextmanager
def running_bringup(tmp_path, *args, graph=None):
    """Start bringup with `args`; at the end stop it and whatever it started, by pid."""
    g = graph or Graph(tmp_path)   # for its environment (domain, discovery range)
    if graph is None:
        g.stop()
    log = tmp_path / 'bringup.log'
    with open(log, 'w') as out:
        process = subprocess.Popen([sys.executable, '-m', 'bike_lean_ros.bringup', '--quiet',
                                    *args], cwd=ROOT, env=g.env, stdout=out,
                                   stderr=subprocess.STDOUT, start_new_session=True)
    children = []
    try:
        yield process, log, children
    finally:
        children += pids.children(process.pid)
        pids.kill([process.pid] + children)
        process.wait(10)


def summary_values(text):
    """Return the numbers of bringup's summary lines that the tests compare."""
    def number(pattern):
        match = re.search(pattern, text)
        assert match, (pattern, text)
        return float(match.group(1))
    return {
        'time': number(r'simulated time +([-0-9.]+) s'),
        'final_error': number(r'yaw-rate error +([-0-9.]+) rad/s final'),
        'rms': number(r'final, ([-0-9.]+) rad/s RMS'),
        'peak_rider': number(r'peak torques +([-0-9.]+) N m rider lean'),
        'peak_wheel': number(r'rider lean, ([-0-9.]+) N m rear wheel'),
        'zero_torque': number(r'zero-torque ticks +([0-9]+)'),
    }


@pytest.mark.parametrize('processes', ['one', 'per-node'])
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_bringup_stops_every_node_on_a_signal_and_exits_0(tmp_path, sig, processes):
    with running_bringup(tmp_path, '--processes', processes) as (process, log, children):
        wait_for(lambda: STARTED in log.read_text(), 120, 'the first tick')
        children += pids.children(process.pid)
        # The markers node always in a process of its own (off the graph's GIL).
        assert len(children) == (4 if processes == 'per-node' else 1), children
        process.send_signal(sig)
        assert process.wait(30) == 0, log.read_text()
        assert not [c for c in children if pids.alive(c)]
        text = log.read_text()
        assert 'bike_lean_ros run summary' in text and 'Traceback' not in text


def test_bringup_exits_1_naming_a_node_that_died(tmp_path):
    with running_bringup(tmp_path, '--processes', 'per-node') as (process, log, children):
        wait_for(lambda: STARTED in log.read_text(), 120, 'the first tick')
        children += pids.children(process.pid)
        plant = [c for c in children if 'nodes.plant' in open(f'/proc/{c}/cmdline').read()]
        subprocess.run(['kill', '-KILL', str(plant[0])])
        assert process.wait(30) == 1
        assert 'node plant exited with status -9' in log.read_text()
        assert not [c for c in children if pids.alive(c)]


def ros_free_tracking(name='paper.yaml'):
    """
    Return the tracking figures of the ROS-free closed loop of a shipped scenario.

    Its references shaped as the controller node shapes them (the same function).
    """
    parameters = BicycleParameters.from_yaml(paths.config_file('bicycle.yaml'))
    model = Bicycle(parameters)
    settings = config.load(paths.config_file('controller.yaml'))
    play = scenario.load(paths.config_file(f'scenarios/{name}'), parameters['rR'])
    controller = modes.build(model, settings)
    shaping = references.References.of_controller(model, controller, settings)
    run = sim.closed_loop(model, controller, play, settings['rate'], shaping=shaping)
    return tracking.of_run(run)


def assert_summary_is(text, expected):
    """Assert that the summary shows the ROS-free run's figures (to 4 and 3 decimals)."""
    values = summary_values(text)
    # REP 103 signs flip the yaw-rate error.
    assert values['final_error'] == pytest.approx(
        conventions.YAW_SIGN * expected.final_yaw_rate_error, abs=5e-5)
    assert values['rms'] == pytest.approx(expected.rms_yaw_rate_error, abs=5e-5)
    assert values['peak_rider'] == pytest.approx(expected.peak_rider_lean_torque, abs=5e-4)
    assert values['peak_wheel'] == pytest.approx(expected.peak_rear_wheel_torque, abs=5e-4)
    assert f'over {expected.ticks} states to t = ' in text
    assert values['zero_torque'] == 0


@pytest.mark.parametrize('processes', ['one', 'per-node'])
def test_lockstep_summary_is_the_ros_free_runs_over_every_tick(tmp_path, processes):
    with running_bringup(tmp_path, '--mode', 'lockstep', '--duration', '8', '--processes',
                         processes) as (process, log, _):
        assert process.wait(300) == 0, log.read_text()
    assert summary_values(log.read_text())['time'] == 8.0
    assert_summary_is(log.read_text(), ros_free_tracking())


def test_a_scenario_ends_at_its_end_with_the_summary_of_simulate(tmp_path):
    # speed_change starts at 4 m/s, below the envelope of the gains: both front ends clamp
    # it, by the same function. No --duration: the scenario's 12 s, as simulate runs.
    with running_bringup(tmp_path, '--mode', 'lockstep', '--scenario',
                         paths.config_file('scenarios/speed_change.yaml')) as (process, log, _):
        assert process.wait(300) == 0, log.read_text()
    assert summary_values(log.read_text())['time'] == 12.0
    assert_summary_is(log.read_text(), ros_free_tracking('speed_change.yaml'))
    # simulate's summary of the same run: the same signed yaw-rate error (REP 103 in both).
    result = run_in_process(['simulate', '--scenario',
                             paths.config_file('scenarios/speed_change.yaml')])
    assert result.returncode == 0, result.stderr
    assert summary_values(log.read_text())['final_error'] == pytest.approx(
        json.loads(result.stdout)['final_yaw_rate_error'], abs=5e-5)


def test_a_fall_is_in_the_summary_and_fail_on_fall_exits_3(tmp_path):
    start = tmp_path / 'shove.yaml'
    # A shove of 6 rad/s in lean at 2 m/s: no 200 Hz LQR designed at 7 m/s recovers.
    start.write_text('signs: benchmark\nduration: 3.0\n'
                     'initial: {rear_wheel_rate: -6.67, lean_rate: 6.0}\n'
                     'steps: [{time: 0.0, yaw_rate: 0.0, rear_wheel_rate: -6.67}]\n')
    with running_bringup(tmp_path, '--mode', 'lockstep', '--duration', '3', '--scenario',
                         str(start), '--fail-on-fall') as (process, log, _):
        assert process.wait(300) == 3, log.read_text()
    text = log.read_text()
    match = re.search(r'fell +yes, at t = ([0-9.]+) s \(lean ([-+0-9.]+) rad', text)
    assert match, text
    assert 0.0 < float(match.group(1)) < 3.0
    assert abs(float(match.group(2))) >= math.radians(60.0) - 1e-6
    assert text.count('the bicycle fell at t =') == 1      # the plant's one error line


def test_the_monitor_ignores_another_graphs_odom_and_diagnostics(tmp_path):
    graph = Graph(tmp_path)
    try:
        odom = graph.node.create_publisher(Odometry, 'odom', 10)
        diagnostics = graph.node.create_publisher(DiagnosticArray, 'diagnostics', 10)
        foreign = Odometry()
        foreign.header.stamp.sec = 500
        other = reports.PlantReport(message='finished', finished=True, time=500.0,
                                    stamp=500 * 10**9)
        impostor = diagnostics_msgs.array_of(other, '/other/plant')
        impostor.header.stamp.sec = 500

        def publish():
            odom.publish(foreign)
            diagnostics.publish(impostor)
        graph.node.create_timer(0.05, publish)
        with running_bringup(tmp_path, '--mode', 'lockstep', '--duration', '4',
                             graph=graph) as (process, log, _):
            graph.spin(300, until=lambda: process.poll() is not None)
            assert process.wait(10) == 0, log.read_text()
        assert summary_values(log.read_text())['time'] == 4.0
    finally:
        graph.stop()


def test_paced_run_beside_two_busy_processes_stays_upright_with_no_zero_torque(tmp_path):
    busy = [subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(2)]
    try:
        with running_bringup(tmp_path, '--mode', 'paced', '--duration', '6',
                             '--fail-on-fall') as (process, log, _):
            assert process.wait(600) == 0, log.read_text()
    finally:
        for p in busy:
            p.kill()
            p.wait()
    text = log.read_text()
    assert re.search(r'fell +no', text), text
    assert summary_values(text)['zero_torque'] == 0
    assert summary_values(text)['time'] == 6.0


def test_bad_options_are_refused_before_any_node_starts(tmp_path):
    cases = [
        (['--duration', 'nan'], '--duration: expected a number of seconds in (0, 3600]'),
        (['--duration', '-1'], '--duration:'),
        (['--namespace', 'bad name!'], '--namespace:'),
        (['--record', str(tmp_path / 'missing' / 'bag')], '--record:'),
        (['--params', str(tmp_path / 'nowhere')], '--params:'),
        (['--stall-timeout', 'nan'], '--stall-timeout: expected a number of seconds in (0, '),
        (['--stall-timeout', '0'], '--stall-timeout:'),
        (['--stall-timeout', '-inf'], '--stall-timeout:'),
        (['--stall-timeout', '1e300'], '--stall-timeout:'),
    ]
    for args, message in cases:
        result = subprocess.run([sys.executable, '-m', 'bike_lean_ros.bringup', *args],
                                cwd=ROOT, capture_output=True, text=True, timeout=120)
        assert result.returncode == 2, (args, result.stderr)
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and message in lines[0], (args, result.stderr)
        assert 'started' not in result.stdout + result.stderr
    assert not (tmp_path / 'missing').exists()
