"""
A chosen bicycle through the ROS graph: `bike-lean-bringup --bicycle NAME --rider jason`.

The lockstep graph runs the same closed loop as `bike-lean simulate --bicycle NAME --rider
jason` (the law re-designed for that bicycle, its envelope shaping the references): every
tick within 1e-9. A node refuses a bicycle it cannot ride with one line, exit 2.
"""

import subprocess
import sys

from bag_util import bringup, graph_env, Processes, run_to_end, TOLERANCE
from bike_lean_ros import sim
from bike_lean_ros.analysis import bags
from bike_lean_ros.control import config, designs, references, scenario
from bike_lean_ros.core import conventions, names, paths
from bike_lean_ros.model import catalog
from bike_lean_ros.model.bicycle import Bicycle
from conftest import ROOT
import numpy as np
import pytest

DURATION = 8.0
BICYCLE = ('crescendo', 'jason')


def simulate_run(bicycle, rider):
    """Return the ROS-free run `bike-lean simulate --bicycle B --rider R --controller` makes."""
    parameters = catalog.load_bicycle(bicycle, rider)
    model = Bicycle(parameters)
    settings = config.load(paths.config_file('controller.yaml'))
    controller, envelope = designs.designed(model, settings)
    shaping = references.References(settings, parameters['rR'], envelope)
    play = scenario.load(paths.config_file('scenarios/paper.yaml'), parameters['rR'])
    return sim.closed_loop(model, controller, play, settings['rate'], shaping=shaping), \
        parameters['rR']


@pytest.mark.graph
def test_the_lockstep_graph_rides_a_chosen_bicycle_as_simulate_does(tmp_path):
    bag = tmp_path / 'bag'
    started = Processes()
    try:
        process = started.start(bringup('--mode', 'lockstep', '--duration', str(DURATION),
                                        '--bicycle', BICYCLE[0], '--rider', BICYCLE[1],
                                        '--record', str(bag)), graph_env())
        run_to_end(process)
    finally:
        started.stop()
    run, radius = simulate_run(*BICYCLE)
    assert not run.fallen
    curves = bags.curves(bags.read(bag), radius)
    assert np.max(np.abs(curves['time'] - run.column('time'))) < 1e-12
    for name in ('lean', 'steer', 'rider_lean', 'lean_rate', 'rear_wheel_rate', 'steer_rate',
                 'rider_lean_rate', 'yaw_rate', 'yaw_rate_ref', 'rear_wheel_rate_ref', 'x'):
        assert np.max(np.abs(curves[name] - run.column(name))) < TOLERANCE, name
    assert np.max(np.abs(curves['y'] - conventions.YAW_SIGN * run.column('y'))) < TOLERANCE
    for name in names.INPUTS:
        assert np.max(np.abs(curves[name] - run.column(name))) < TOLERANCE, name


@pytest.mark.parametrize('args,words', [
    (['--bicycle', 'fisher'], 'fisher is a Whipple bicycle'),
    (['--bicycle', 'fisher', '--rider', 'jason'], 'jason cannot be seated on the Fisher'),
    (['--bicycle', 'penny'], "unknown bicycle 'penny'"),
    (['--rider', 'zed'], "unknown rider 'zed'"),
])
def test_bringup_refuses_a_bicycle_it_cannot_ride_in_one_line(args, words):
    result = subprocess.run([sys.executable, '-m', 'bike_lean_ros.bringup', *args],
                            capture_output=True, text=True, cwd=ROOT, timeout=120,
                            env=graph_env())
    assert result.returncode == 2, result
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and words in lines[0], result.stderr


@pytest.mark.graph
def test_a_node_given_a_bicycle_it_cannot_ride_refuses_to_start(tmp_path):
    """`ros2 run bike_lean_ros plant --ros-args -p bicycle:=fisher`: one line, exit 2."""
    command = [sys.executable, '-m', 'bike_lean_ros.ros.nodes.plant', '--ros-args', '-p',
               'bicycle:=fisher']
    result = subprocess.run(command, capture_output=True, text=True, cwd=ROOT, timeout=120,
                            env=graph_env())
    assert result.returncode == 2, result
    assert 'fisher is a Whipple bicycle' in result.stderr and 'Traceback' not in result.stderr
