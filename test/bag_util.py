"""Shared by the bag tests: graph processes stopped by pid, commands, tick checks."""

import os
import pathlib
import subprocess
import sys

from bike_lean_ros import sim
from bike_lean_ros.analysis import bags
from bike_lean_ros.control import config, modes, scenario
from bike_lean_ros.core import paths
from bike_lean_ros.model.bicycle import Bicycle
from bike_lean_ros.model.parameters import BicycleParameters
import domains
import pids
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
DURATION = 8.0
RATE = 200.0
TICKS = round(DURATION * RATE) + 1
TOLERANCE = 1e-9
RUN_TIMEOUT = 300.0      # [s wall] for one lockstep run of the paper scenario
# One message per tick, each stamped with its tick (the stamped reference: a tick ahead).
PER_TICK = ('clock', 'joint_states', 'odom', 'torque_cmd', 'reference')
PERIOD_NS = round(1e9 / RATE)


def graph_env():
    """Return an environment for one graph: a leased ROS_DOMAIN_ID, localhost only."""
    return domains.ros_env(AMENT_PREFIX_PATH=os.environ.get('AMENT_PREFIX_PATH', sys.prefix))


class Processes:
    """Processes started for one test; stop() ends them (and their children) by pid."""

    def __init__(self):
        self.started = []

    def start(self, command, env, **kwargs):
        process = subprocess.Popen(command, env=env, cwd=str(ROOT), stdout=subprocess.PIPE,
                                   stderr=subprocess.PIPE, text=True, **kwargs)
        self.started.append(process)
        return process

    def stop(self):
        for process in reversed(self.started):
            if process.poll() is None:
                pids.stop(process, grace=20)


@pytest.fixture
def processes():
    started = Processes()
    try:
        yield started
    finally:
        started.stop()


def bringup(*args):
    return [sys.executable, '-m', 'bike_lean_ros.bringup', '--quiet', *args]


def bike_lean(*args):
    return [sys.executable, '-m', 'bike_lean_ros', *args]


def run_to_end(process, timeout=RUN_TIMEOUT):
    out, err = process.communicate(timeout=timeout)
    assert process.returncode == 0, f'exit {process.returncode}\n{out}\n{err}'
    return out, err


def tick_stamps(recording, name):
    """Return the stamps [ns] of a per-tick topic's messages, in the order recorded."""
    return [bags.nanoseconds(m.clock if name == 'clock' else m.header.stamp)
            for _, m in recording.messages[name]]


def assert_each_tick_once(recording, ticks):
    """Assert that every per-tick topic holds each of `ticks` ticks once, and nothing else."""
    for name in PER_TICK:
        count = ticks + 1 if name == 'reference' else ticks   # the reference: a tick ahead
        stamps = tick_stamps(recording, name)
        assert len(stamps) == len(set(stamps)), f'{name}: a tick recorded twice'
        assert sorted(stamps) == [k * PERIOD_NS for k in range(count)], name


@pytest.fixture(scope='module')
def ros_free_run():
    """Return (the paper's ROS-free closed loop at RATE, the rear wheel radius [m])."""
    parameters = BicycleParameters.from_yaml(paths.config_file('bicycle.yaml'))
    model = Bicycle(parameters)
    settings = config.load(paths.config_file('controller.yaml'))
    assert settings['rate'] == RATE
    play = scenario.load(paths.config_file('scenarios/paper.yaml'), parameters['rR'])
    return sim.closed_loop(model, modes.build(model, settings), play, RATE), parameters['rR']
