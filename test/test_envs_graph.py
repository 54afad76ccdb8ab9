"""A policy of the environments in the ROS graph: `python -m bike_lean_ros.envs.serve`."""

import subprocess
import sys

from bike_lean_ros import envs
from bike_lean_ros.analysis import bags
from bike_lean_ros.core import conventions, names
from conftest import ROOT
import gymnasium as gym
import numpy as np
import pytest

DURATION = 3.0     # [s] the paper's steps at 1 s, and 2 s of turning


@pytest.fixture(autouse=True)
def own_design_cache(tmp_path, monkeypatch):
    """Keep the designs in a directory of the test (this process and the graph's)."""
    monkeypatch.setenv('BIKE_LEAN_ROS_DESIGN_CACHE', str(tmp_path / 'designs'))


def env_rollout(duration):
    """Return {tick: the LQR policy's action in model signs} of the paper in the environment."""
    env = gym.make('BikeLean/TrackYawRate-v0', scenario='paper', duration=duration)
    policy = envs.LQRPolicy(env)
    task = env.unwrapped.task
    observation, _ = env.reset(seed=0)
    actions, truncated, tick = {}, False, 0
    while not truncated:
        action = policy(observation)
        actions[tick] = action * task.action_signs
        observation, _, terminated, truncated, _ = env.step(action)
        assert not terminated
        tick += 1
    return actions, task.rate


def test_the_lqr_policy_served_in_the_graph_answers_as_the_environment_within_1e_9(graph):
    expected, rate = env_rollout(DURATION)
    server = graph.start('serve', 'bike_lean_ros.envs.serve',
                         args=('bike_lean_ros.envs:LQRPolicy',))
    assert graph.spin(120, until=lambda: 'waiting for the plant' in graph.log('serve')), \
        graph.log('serve')
    bag = graph.tmp_path / 'served'
    bringup = graph.start('bringup', 'bike_lean_ros.bringup', args=(
        '--controller', 'external', '--mode', 'lockstep', '--no-markers', '--quiet',
        '--duration', str(DURATION), '--record', str(bag)))
    assert graph.spin(300, until=lambda: bringup.poll() is not None), graph.log('bringup')
    assert bringup.returncode == 0, graph.log('bringup')
    summary = graph.log('bringup')
    assert 'fell                no' in summary and 'ignored commands 0' in summary, summary
    assert server.poll() is None and 'Traceback' not in graph.log('serve'), graph.log('serve')
    answers = {}
    for _, m in bags.read(bag).messages['torque_cmd']:
        answers.setdefault(bags.nanoseconds(m.header.stamp), m)
    dt_ns = round(1e9 / rate)
    ticks = range(round(DURATION * rate))        # the last tick's state needs no answer
    assert [k for k in ticks if k * dt_ns not in answers] == []
    worst = 0.0
    for k in ticks:
        msg = answers[k * dt_ns]
        assert list(msg.name) == list(conventions.TORQUE_JOINTS)
        efforts = dict(zip(msg.name, msg.effort))
        ours = [conventions.JOINT_SIGNS[j] * efforts[j] for j in conventions.TORQUE_JOINTS]
        worst = max(worst, np.abs(np.subtract(ours, expected[k][:len(names.INPUTS)])).max())
    assert worst < 1e-9, worst
    assert max(np.abs(a).max() for a in expected.values()) > 1.0     # torques of N m


@pytest.mark.parametrize('policy, words', [
    ('nomodule', 'expected module:callable'),
    ('no_such_module_here:policy', 'cannot import no_such_module_here'),
    ('bike_lean_ros.envs:nothing', 'bike_lean_ros.envs has no callable nothing'),
])
def test_a_policy_that_cannot_be_loaded_is_one_line_and_exit_2(policy, words):
    result = subprocess.run([sys.executable, '-m', 'bike_lean_ros.envs.serve', policy],
                            cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, result.stderr
    assert words in result.stderr and len(result.stderr.strip().splitlines()) == 1, \
        result.stderr
