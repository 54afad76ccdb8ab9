"""Your own controller: examples/ in the loop beside `bringup --controller external`."""

import importlib.util
import re
import shutil
import subprocess
import sys

from bike_lean_ros import sim
from bike_lean_ros.analysis import bags
from bike_lean_ros.control import scenario
from bike_lean_ros.core import conventions
from conftest import ROOT
from graph_util import Graph
import numpy as np
import pytest
from test_graph import ros_free_run

EXAMPLES = ROOT / 'examples'
# The paper's scenario, from 0.05 rad of lean: the paper's own start is an equilibrium that
# zero torque holds too, so it cannot show that a law holds the bicycle upright.
LEANING = """signs: benchmark
duration: 8.0
initial: {rear_wheel_rate: -21.3, lean: 0.05}
steps:
  - {time: 0.0, yaw_rate: 0.0, rear_wheel_rate: -21.3}
  - {time: 1.0, yaw_rate: 0.2, rear_wheel_rate: -23.3}
"""


def example(name):
    """Import examples/<name>.py as a module (without running its node)."""
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f'{name}.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# The examples of your own controller node (the training example of the learning
# environments, examples/train_residual_policy.py, is test_envs.py's).
CONTROLLERS = sorted(p for p in EXAMPLES.glob('*.py') if p.name != 'train_residual_policy.py')


@pytest.mark.parametrize('path', CONTROLLERS, ids=lambda p: p.name)
def test_each_example_is_short_and_imports_only_the_documented_helper(path):
    lines = path.read_text().splitlines()
    assert len(lines) <= 80, f'{path.name}: {len(lines)} lines'
    imported = {m for line in lines
                for m in re.findall(r'^(?:from|import) (bike_lean_ros[.\w]*)', line)}
    assert imported == {'bike_lean_ros.ros'}, imported
    assert 'from bike_lean_ros.ros import external' in lines


class PD:
    """The PD example's law as a controller of the ROS-free closed loop."""

    torque_count = 2

    def __init__(self, torques, radius, zero=False):
        self.torques, self.radius, self.zero = torques, radius, zero

    def reset(self):
        pass

    def __call__(self, x, z, r):
        return np.zeros(2) if self.zero else self.torques(x, r[1])


def test_the_pd_law_rights_a_leaning_bicycle_that_falls_without_it(free, tmp_path):
    path = tmp_path / 'leaning.yaml'
    path.write_text(LEANING)
    play = scenario.load(path, free.parameters['rR'])
    law = example('pd_lean_controller').torques
    falls = sim.closed_loop(free, PD(law, free.parameters['rR'], zero=True), play, 200.0)
    assert falls.fallen
    rides = sim.closed_loop(free, PD(law, free.parameters['rR']), play, 200.0)
    assert not rides.fallen
    assert abs(rides.column('lean')[-1]) < 1e-4
    assert rides.column('rear_wheel_rate')[-1] == pytest.approx(-23.3, abs=0.01)


def run_beside_bringup(graph, name, *bringup_args):
    """Start examples/<name>.py first, then bringup --controller external; return its rc."""
    graph.logs[name] = graph.tmp_path / f'{name}.log'
    with open(graph.logs[name], 'w') as log:    # as a user starts it: python examples/...
        controller = graph.processes[name] = subprocess.Popen(
            [sys.executable, f'examples/{name}.py'], cwd=ROOT, env=graph.env, stdout=log,
            stderr=subprocess.STDOUT, start_new_session=True)
    assert graph.spin(60, until=lambda: 'waiting for the plant' in graph.log(name)), \
        graph.log(name)
    bringup = graph.start('bringup', 'bike_lean_ros.bringup', args=(
        '--controller', 'external', '--mode', 'lockstep', '--no-markers', '--quiet',
        *bringup_args))
    assert graph.spin(300, until=lambda: bringup.poll() is not None), graph.log('bringup')
    assert bringup.returncode == 0, graph.log('bringup')
    assert controller.poll() is None, graph.log(name)      # it waits for the next graph
    log = graph.log(name)
    assert log.count('waiting for the plant') == 1 and 'Traceback' not in log, log
    return graph.log('bringup')


def test_the_lqr_example_answers_every_tick_as_the_built_in_lqr_within_1e_9(graph, free):
    run, rate = ros_free_run(free)
    duration = 3.0     # the steps of the paper's scenario at 1 s, and 2 s of turning
    # The answers as recorded: the plant waits for bringup's recorder from tick 0 (a probe
    # of this process may be discovered only after a short run has ended).
    bag = graph.tmp_path / 'lqr_run'
    summary = run_beside_bringup(graph, 'lqr_from_python_control', '--duration', str(duration),
                                 '--record', str(bag))
    answers = {}
    for _, m in bags.read(bag).messages['torque_cmd']:
        answers.setdefault(bags.nanoseconds(m.header.stamp), m)
    assert 'fell                no' in summary and 'ignored commands 0' in summary, summary
    columns = [sim.CSV_COLUMNS.index(n) for n in ('rider_lean_torque', 'rear_wheel_torque')]
    expected = run.table[:, columns]
    dt_ns = round(1e9 / rate)
    ticks = range(round(duration * rate))      # the last tick's state needs no answer
    assert [k for k in ticks if k * dt_ns not in answers] == []
    worst = 0.0
    for k in ticks:
        msg = answers[k * dt_ns]
        assert list(msg.name) == ['rider_lean', 'rear_wheel']
        efforts = dict(zip(msg.name, msg.effort))
        ours = [conventions.JOINT_SIGNS[j] * efforts[j] for j in conventions.TORQUE_JOINTS]
        worst = max(worst, np.abs(np.subtract(ours, expected[k])).max())
    assert worst < 1e-9, worst
    assert np.abs(expected[:len(ticks)]).max() > 1.0     # the law did work: torques of N m


def test_the_pd_example_rides_upright_from_a_lean_in_the_graph(graph, tmp_path):
    path = tmp_path / 'leaning.yaml'
    path.write_text(LEANING)
    bag = tmp_path / 'pd_run'
    summary = run_beside_bringup(graph, 'pd_lean_controller', '--scenario', str(path),
                                 '--duration', '5', '--record', str(bag))
    odometry = {'last': max(bags.read(bag).messages['odom'],
                            key=lambda item: bags.nanoseconds(item[1].header.stamp))[1]}
    assert 'fell                no' in summary, summary
    speed = float(re.search(r'final speed +([0-9.]+) m/s', summary).group(1))
    assert speed == pytest.approx(7.0, abs=0.05)
    o = odometry['last'].pose.pose.orientation
    _, lean, _ = conventions.model_angles_from_quaternion((o.x, o.y, o.z, o.w))
    assert abs(lean) < 2e-3, lean       # from 0.05 rad


@pytest.mark.graph
def test_external_without_a_controller_names_what_the_plant_waits_for(tmp_path):
    params = tmp_path / 'params'
    shutil.copytree(ROOT / 'config', params)
    (params / 'plant.yaml').write_text(
        '/**:\n  ros__parameters:\n    start_timeout: 2.0\n')
    g = Graph(tmp_path)
    g.stop()      # for its environment only: no probe, which would hold no torque_cmd
    done = subprocess.run([sys.executable, '-m', 'bike_lean_ros.bringup', '--controller',
                           'external', '--params', str(params), '--quiet', '--no-markers',
                           '--no-reference', '--mode', 'lockstep'],
                          cwd=ROOT, env=g.env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 1, done.stderr
    assert 'waiting for the controller (a torque_cmd publisher)' in done.stderr
    assert 'no controller appeared: start one beside bringup, e.g. `python ' \
        'examples/pd_lean_controller.py`' in done.stderr
    assert 'Traceback' not in done.stderr


@pytest.mark.parametrize('option', [['--path', 'config/paths/figure_eight.yaml'],
                                    ['--bicycles', '2']])
def test_external_refuses_what_it_does_not_go_with_in_one_line(option):
    done = subprocess.run([sys.executable, '-m', 'bike_lean_ros.bringup', '--controller',
                           'external', *option], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        f'bringup: error: --controller external: not with {option[0]} (one graph, its '
        'references from the reference node or from you)']


def test_the_driving_example_turns_left_beside_a_graph(graph):
    # A pip-only user's driving: python examples/drive_turn.py beside a paced graph.
    graph.logs['drive'] = graph.tmp_path / 'drive.log'
    with open(graph.logs['drive'], 'w') as log:
        driver = graph.processes['drive'] = subprocess.Popen(
            [sys.executable, 'examples/drive_turn.py', '--seconds', '4'], cwd=ROOT,
            env=graph.env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    assert graph.spin(60, until=lambda: 'waiting for odom' in graph.log('drive')), \
        graph.log('drive')
    bringup = graph.start('bringup', 'bike_lean_ros.bringup', args=(
        '--mode', 'paced', '--no-reference', '--no-markers', '--quiet', '--duration', '5'))
    assert graph.spin(300, until=lambda: bringup.poll() is not None), graph.log('bringup')
    assert bringup.returncode == 0, graph.log('bringup')
    assert driver.wait(30) == 0, graph.log('drive')
    last = graph.log('drive').splitlines()[-1]
    match = re.search(r't = +([0-9.]+) s .* y = +([-0-9.]+) m +yaw rate ([-+0-9.]+)', last)
    assert match, last
    time, y, yaw_rate = map(float, match.groups())
    # REP 103: a positive yaw rate turns left, towards positive y.
    assert time == 4.0 and y > 1.0 and yaw_rate == pytest.approx(0.2, abs=0.03), last
    assert 'reference 0.2000, REP 103' in graph.log('bringup')
