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


def env_rollout(duration, make_policy=envs.LQRPolicy):
    """Return ({tick: the policy's action, model signs}, rate) of the paper in the env."""
    env = gym.make('BikeLean/TrackYawRate-v0', scenario='paper', duration=duration)
    policy = make_policy(env)
    task = env.unwrapped.task
    observation, _ = env.reset(seed=0)
    actions, truncated, tick = {}, False, 0
    while not truncated:
        observation, _, terminated, truncated, info = env.step(policy(observation))
        # What the plant was given: the action clipped to the limits (as serve clips it).
        actions[tick] = np.array([info['torques'][n] for n in task.inputs]) * task.action_signs
        assert not terminated
        tick += 1
    return actions, task.rate


def served_answers(graph, policy, duration, rate, env=None):
    """Serve `policy` beside a lockstep bringup of the paper; return {tick: torques}."""
    graph.env.update(env or {})          # the environment of the processes it starts
    server = graph.start('serve', 'bike_lean_ros.envs.serve', args=(policy,))
    assert graph.spin(120, until=lambda: 'waiting for the plant' in graph.log('serve')), \
        graph.log('serve')
    bag = graph.tmp_path / 'served'
    bringup = graph.start('bringup', 'bike_lean_ros.bringup', args=(
        '--controller', 'external', '--mode', 'lockstep', '--no-markers', '--quiet',
        '--duration', str(duration), '--record', str(bag)))
    assert graph.spin(300, until=lambda: bringup.poll() is not None), graph.log('bringup')
    assert bringup.returncode == 0, graph.log('bringup')
    summary = graph.log('bringup')
    assert 'fell                no' in summary and 'ignored commands 0' in summary, summary
    assert server.poll() is None and 'Traceback' not in graph.log('serve'), graph.log('serve')
    answers = {}
    for _, m in bags.read(bag).messages['torque_cmd']:
        answers.setdefault(bags.nanoseconds(m.header.stamp), m)
    dt_ns = round(1e9 / rate)
    ticks = range(round(duration * rate))        # the last tick's state needs no answer
    assert [k for k in ticks if k * dt_ns not in answers] == []
    torques = {}
    for k in ticks:
        msg = answers[k * dt_ns]
        assert list(msg.name) == list(conventions.TORQUE_JOINTS)
        efforts = dict(zip(msg.name, msg.effort))
        torques[k] = [conventions.JOINT_SIGNS[j] * efforts[j] for j in conventions.TORQUE_JOINTS]
    return torques


def worst_difference(answers, expected):
    """Return the largest difference of the graph's torques from the environment's actions."""
    return max(np.abs(np.subtract(torques, expected[k][:len(names.INPUTS)])).max()
               for k, torques in answers.items())


def test_the_lqr_policy_served_in_the_graph_answers_as_the_environment_within_1e_9(graph):
    expected, rate = env_rollout(DURATION)
    answers = served_answers(graph, 'bike_lean_ros.envs:LQRPolicy', DURATION, rate)
    assert worst_difference(answers, expected) < 1e-9
    assert max(np.abs(a).max() for a in expected.values()) > 1.0     # torques of N m


def test_a_trained_residual_policy_served_in_the_graph_answers_as_the_environment(
        graph, tmp_path, monkeypatch):
    from test_envs import trained_residual
    example, out = trained_residual(tmp_path, monkeypatch)
    duration = 1.5
    expected, rate = env_rollout(duration, example.Served)
    lqr, _ = env_rollout(duration)
    assert worst_difference({k: v[:2] for k, v in lqr.items()}, expected) > 1e-6   # it learned
    answers = served_answers(graph, 'examples.train_residual_policy:Served', duration, rate,
                             env={'BIKE_LEAN_RESIDUAL': str(out / 'model.zip')})
    assert worst_difference(answers, expected) < 1e-9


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
