"""The Gymnasium environments: Gymnasium's checker, the rules of the interface, bad input."""

import math
import subprocess
import sys
import warnings

from bike_lean_ros import envs
from bike_lean_ros.core import names
from bike_lean_ros.envs import spec
import cli_util
from conftest import ROOT
import gymnasium as gym
from gymnasium.utils.env_checker import check_env
import numpy as np
import pytest


@pytest.fixture(autouse=True, scope='module')
def own_design_cache(tmp_path_factory):
    """Keep the designs the environments make in a directory of the test, not the user's."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv('BIKE_LEAN_ROS_DESIGN_CACHE', str(tmp_path_factory.mktemp('designs')))
        yield


def make(env_id='BikeLean/TrackYawRate-v0', **options):
    """Return an environment as gym.make makes it."""
    return gym.make(env_id, **options)


@pytest.mark.parametrize('env_id', envs.IDS)
def test_gymnasiums_checker_passes(env_id):
    env = make(env_id)
    with warnings.catch_warnings():
        # Gymnasium recommends [-1, 1] actions; these are torques [N m] within the limits.
        warnings.filterwarnings('ignore', message='.*symmetric and normalized')
        check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize('env_id', envs.IDS)
def test_the_same_seed_gives_the_same_episode_and_another_seed_another(env_id):
    def rollout(seed):
        env = make(env_id)
        observation, _ = env.reset(seed=seed)
        rows = [observation]
        for _ in range(50):
            observation, *_ = env.step(np.zeros(env.action_space.shape))
            rows.append(observation)
        return np.array(rows)
    first, again, other = rollout(3), rollout(3), rollout(4)
    assert np.array_equal(first, again)
    assert not np.allclose(first, other)


def test_observation_action_and_info_are_named_in_rep103_signs():
    env = make(scenario='paper')
    observation, info = env.reset(seed=0)
    unwrapped = env.unwrapped
    assert unwrapped.observation_names == names.STATES + ('yaw_rate', 'yaw_rate_ref',
                                                          'rear_wheel_rate_ref')
    assert unwrapped.action_names == names.INPUTS
    radius = unwrapped.task.radius
    # The paper starts at 6.39 m/s, forward: a positive rear wheel rate in REP 103.
    wheel = observation[names.STATE_INDEX['rear_wheel_rate']]
    assert wheel == pytest.approx(21.3) and wheel * radius == pytest.approx(6.39, abs=0.01)
    assert info['state']['rear_wheel_rate'] == wheel
    for _ in range(int(4.0 * unwrapped.task.rate)):     # into the right turn (after 1 s)
        observation, _, _, _, info = env.step(envs.LQRPolicy(env)(observation))
    # The paper's turn is to the right (0.2 rad/s in benchmark signs): negative in REP 103.
    assert info['reference']['yaw_rate_ref'] == pytest.approx(-0.2)
    assert observation[-2] == pytest.approx(-0.2)
    assert info['yaw_rate'] < 0 and observation[names.STATE_INDEX['lean']] > 0
    assert info['state']['y'] < 0            # turning right: y (left) negative
    # Torques in the joints' signs: the rear wheel drives forward with a positive torque.
    assert info['torques']['rear_wheel_torque'] > 0


def test_an_lqr_rollout_of_the_paper_equals_bike_lean_simulate_row_for_row(tmp_path):
    csv = tmp_path / 'paper.csv'
    result = subprocess.run(cli_util.command('simulate', '--controller', 'lqr', '--output', csv),
                            cwd=ROOT, capture_output=True, text=True, timeout=cli_util.TIMEOUT,
                            env={**cli_util.ros_env(),
                                 'BIKE_LEAN_ROS_DESIGN_CACHE': str(tmp_path / 'designs')})
    assert result.returncode == 0, result.stderr
    table = np.loadtxt(csv, delimiter=',', skiprows=1)
    header = csv.read_text().splitlines()[0].split(',')
    column = {h.split(' [')[0]: i for i, h in enumerate(header)}

    env = make(scenario='paper')
    policy = envs.LQRPolicy(env)
    observation, info = env.reset(seed=0)
    rows = []
    while True:
        action = policy(observation)
        rows.append((info, action))
        if len(rows) == len(table):
            break
        observation, _, terminated, truncated, info = env.step(action)
        assert not terminated
    assert truncated and len(rows) == len(table) == 1601
    # Both speak REP 103 (the CSV's headers say so; the environment's names and signs are
    # spec.SIGNS, from core/conventions.py as the CSV's).
    assert all(h.endswith('(REP 103)') for h in header if h.split(' [')[0] in spec.SIGNS)
    for name in names.FULL_STATES:
        env_column = [i['state'][name] for i, _ in rows]
        assert np.max(np.abs(env_column - table[:, column[name]])) <= 1e-12, name
    for k, name in enumerate(names.INPUTS):
        env_column = [a[k] for _, a in rows]
        assert np.max(np.abs(env_column - table[:, column[name]])) <= 1e-12, name
    for name in ('yaw_rate_ref', 'rear_wheel_rate_ref'):
        env_column = [i['reference'][name] for i, _ in rows]
        assert np.max(np.abs(env_column - table[:, column[name]])) <= 1e-12, name
    env_yaw = [i['yaw_rate'] for i, _ in rows]
    assert np.max(np.abs(env_yaw - table[:, column['yaw_rate']])) <= 1e-12
    assert [i['time'] for i, _ in rows] == table[:, column['time']].tolist()


def test_the_reward_is_the_lqrs_cost_and_a_fall_terminates_with_its_penalty():
    env = make(duration=5.0)
    observation, _ = env.reset(seed=1)
    task = env.unwrapped.task
    action = np.array([1.0, -2.0])
    after, reward, terminated, truncated, _ = env.step(action)
    q, r = (10000.0, 100.0), (1.0, 1.0)
    cost = (q[0] * (after[7] - after[8]) ** 2 + q[1] * (after[4] - after[9]) ** 2
            + r[0] * 1.0 + r[1] * 4.0)
    assert reward == pytest.approx(-cost / 200.0, rel=1e-12)
    # Full rider lean torque one way: the bicycle falls before the 5 s are over.
    steps = 0
    while not (terminated or truncated):
        observation, reward, terminated, truncated, info = env.step(np.array([50.0, 0.0]))
        steps += 1
    assert terminated and not truncated and steps < 5 * 200
    assert reward < -task.fall_penalty + 1e-9 and 'fell' in info['fall']
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(2))


def test_an_episode_is_truncated_at_its_duration():
    env = make('BikeLean/Balance-v0', duration=0.05)
    env.reset(seed=0)
    ends = [env.step(np.zeros(2))[3] for _ in range(10)]
    assert ends == [False] * 9 + [True]


def test_actions_outside_the_box_are_clipped_and_counted():
    env = make('BikeLean/TrackYawRate-v0', torque_limits=[5.0, 2.0], inputs=names.ALL_INPUTS)
    assert env.action_space.high.tolist() == [5.0, 2.0, 20.0]
    env.reset(seed=0)
    *_, info = env.step(np.array([7.0, -1.0, -30.0]))
    assert info['torques'] == {'rider_lean_torque': 5.0, 'rear_wheel_torque': -1.0,
                               'steer_torque': -20.0}
    assert info['clipped'] == 2 and info['clipped_total'] == 2


@pytest.mark.parametrize('action, words', [
    ([math.nan, 0.0], 'action[0] (rider_lean_torque): nan: not finite'),
    ([0.0, math.inf], 'action[1] (rear_wheel_torque): inf: not finite'),
    ([0.0, 0.0, 0.0], 'expected shape (2,)'),
    ([[0.0, 0.0]], 'expected shape (2,)'),
    (['a', 'b'], 'action:'),
])
def test_a_bad_action_raises_naming_it_and_steps_nothing(action, words):
    env = make()
    env.reset(seed=0)
    before = env.unwrapped._plant.state.copy()
    with pytest.raises(ValueError, match=None) as raised:
        env.step(action)
    assert words in str(raised.value) and '\n' not in str(raised.value)
    assert np.array_equal(env.unwrapped._plant.state, before)
    assert env.unwrapped._ticker.tick == 0


@pytest.mark.parametrize('options, words', [
    ({'speed': 3}, 'speed: unknown option of BikeLean/TrackYawRate-v0 (expected bicycle'),
    ({'scenario': 'nowhere'}, "scenario: 'nowhere': expected None (random steps), one of "
                              'paper, speed_change'),
    ({'bicycle': '/no/such.yaml'}, 'bicycle: /no/such.yaml: cannot read: No such file'),
    ({'bicycle': 'nope'}, "bicycle: unknown bicycle 'nope' (known: benchmark, browser,"),
    ({'bicycle': 3}, 'bicycle: 3: expected None, a name or a file'),
    ({'rider': 'nobody'}, "rider: unknown rider 'nobody'"),
    ({'bicycle': 'browser'}, "bicycle: 'browser' has no rider to lean (a Whipple bicycle): "
                             'give rider= one of jason, luke'),
    ({'rate': math.nan}, 'rate'),
    ({'rate': 0.5}, 'rate: must be in [1, 10000] Hz'),
    ({'torque_limits': [-1.0, 2.0]}, 'torque_limits: must be positive'),
    ({'inputs': ('steer_torque',)}, "inputs: ('steer_torque',): expected one of the input "
                                    'sets'),
    ({'duration': 0.0013}, 'duration: 0.0013: duration 0.0013 s is not a whole number'),
    ({'duration': -1}, 'must be positive and finite'),
    ({'fall_penalty': math.inf}, 'fall_penalty: inf: expected a finite number'),
    ({'render_mode': 'ascii'}, "render_mode: 'ascii': expected None, rgb_array"),
])
def test_a_bad_option_raises_one_line_naming_it(options, words):
    with pytest.raises(envs.EnvError) as raised:
        make(**options)
    assert words in str(raised.value), str(raised.value)
    assert '\n' not in str(raised.value)


def test_a_bicycle_file_that_is_not_one_is_named(tmp_path):
    junk = tmp_path / 'junk.yaml'
    junk.write_bytes(b'\x00\xff\xfe binary')
    with pytest.raises(envs.EnvError, match='bicycle: .*junk.yaml'):
        make(bicycle=junk)
    assert make(bicycle=ROOT / 'config' / 'bicycle.yaml').unwrapped.task.radius == 0.3


def test_a_measured_bicycle_with_a_rider_by_name_rides_as_the_command_line_takes_them():
    from bike_lean_ros.model import catalog
    env = make(bicycle='Browser', rider='jason')
    assert env.unwrapped.task.radius == catalog.load_bicycle('browser', 'jason')['rR'] != 0.3
    env.reset(seed=1)
    observation, *_ = env.step(np.zeros(env.action_space.shape))
    assert np.all(np.isfinite(observation))


def test_rgb_array_renders_the_frame_of_bike_lean_animate():
    env = make('BikeLean/Balance-v0', render_mode='rgb_array')
    env.reset(seed=0)
    for _ in range(20):
        env.step(np.zeros(2))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape == (480, 576, 3)
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 20      # a drawing, not a blank


def test_the_package_imports_without_gymnasium_and_envs_says_how_to_install():
    script = ('import sys; sys.modules["gymnasium"] = None\n'
              'import bike_lean_ros.sim, bike_lean_ros.control.modes\n'
              'try:\n    import bike_lean_ros.envs\n'
              'except ImportError as error:\n    print(error)\n')
    result = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                            timeout=120, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == ('bike_lean_ros.envs needs gymnasium: pip install ".[rl]" '
                                     '(or pip install gymnasium)')


def make_vec(env_id, count, **options):
    """Return the native vector environment of `count` bicycles."""
    return gym.make_vec(env_id, num_envs=count, vectorization_mode='vector_entry_point',
                        **options)


@pytest.mark.parametrize('env_id', envs.IDS)
def test_the_vector_environment_equals_single_environments_seeded_s_plus_i(env_id):
    # Short episodes, and full torque on two bicycles: falls, truncations and next-step
    # autoresets.
    count, seed = 5, 11
    vector = make_vec(env_id, count, duration=1.5)
    singles = [make(env_id, duration=1.5) for _ in range(count)]
    observations, _ = vector.reset(seed=seed)
    single = [env.reset(seed=seed + i)[0] for i, env in enumerate(singles)]
    assert np.max(np.abs(observations - np.array(single))) <= 1e-12
    rng = np.random.default_rng(0)
    ended, worst, seen = [False] * count, 0.0, {'fell': 0, 'end': 0, 'restart': 0}
    for _ in range(700):
        actions = rng.uniform(-0.02, 0.02, (count, 2)) * vector.single_action_space.high
        actions[:2] = vector.single_action_space.high
        observations, rewards, terminated, truncated, info = vector.step(actions)
        for i, env in enumerate(singles):
            if ended[i]:          # Gymnasium's next-step autoreset: a new episode, reward 0
                observation, reward, done, cut = env.reset()[0], 0.0, False, False
                seen['restart'] += 1
            else:
                observation, reward, done, cut, _ = env.step(actions[i])
            worst = max(worst, np.max(np.abs(observation - observations[i])),
                        abs(reward - rewards[i]))
            assert (done, cut) == (terminated[i], truncated[i])
            seen['fell'] += done
            seen['end'] += cut
            ended[i] = done or cut
    assert worst <= 1e-12
    assert min(seen.values()) > 0, seen


def test_the_vector_environment_rejects_bad_actions_and_options():
    vector = make_vec('BikeLean/TrackYawRate-v0', 3)
    vector.reset(seed=0)
    before = vector.unwrapped.states.copy()
    with pytest.raises(ValueError, match=r'actions\[1, 0\] \(rider_lean_torque\): nan'):
        vector.step(np.array([[0.0, 0.0], [math.nan, 0.0], [0.0, 0.0]]))
    with pytest.raises(ValueError, match=r'expected shape \(3, 2\)'):
        vector.step(np.zeros((2, 2)))
    assert np.array_equal(vector.unwrapped.states, before)
    with pytest.raises(envs.EnvError, match='num_envs: 0: expected a whole number'):
        make_vec('BikeLean/Balance-v0', 0)
    with pytest.raises(envs.EnvError, match='speed: unknown option'):
        make_vec('BikeLean/Balance-v0', 2, speed=3)


def test_the_learning_bench_gives_every_row_and_target(monkeypatch):
    from bike_lean_ros.bench import learning
    monkeypatch.setattr(learning, 'COUNTS', (1, 8))
    monkeypatch.setattr(learning, 'SYNC_COUNTS', (1, 8))
    monkeypatch.setattr(learning, 'TARGET_COUNT', 8)
    monkeypatch.setattr(learning, 'MEMORY_COUNT', 8)
    monkeypatch.setattr(learning, 'FLOOR_TICKS', 200)
    monkeypatch.setitem(learning.SIZES, 'quick', {'steps': 0.05, 'floor_repeats': 1})
    raw = {}
    rows = learning.learning_rows('quick', raw)
    assert len(rows) == 4 + 2 * 2 + 1
    assert all(math.isfinite(r.value) and r.value > 0 for r in rows)
    lines = raw['learning']['targets']
    assert raw['learning']['memory'][0] > 12 * 8 and raw['learning']['cores'] >= 1
    assert len(lines) == 4 and all(line.endswith(('(met)', '(NOT met)')) for line in lines)


def training_example():
    """Import examples/train_residual_policy.py (stable-baselines3 installed, else skip)."""
    pytest.importorskip('stable_baselines3', reason='the training libraries of '
                        'requirements-rl.txt are not installed (scripts/test installs them '
                        'where it can)')
    import importlib.util
    path = ROOT / 'examples' / 'train_residual_policy.py'
    spec_ = importlib.util.spec_from_file_location('train_residual_policy', path)
    module = importlib.util.module_from_spec(spec_)
    spec_.loader.exec_module(module)
    return module


def trained_residual(tmp_path, monkeypatch):
    """Train the example's residual for 2048 steps; return (the example, its output dir)."""
    example = training_example()
    monkeypatch.setattr(example, 'EVAL_SEEDS', range(1))
    out = tmp_path / 'residual'
    monkeypatch.setattr(sys, 'argv', ['train', '--steps', '2048', '--every', '2048',
                                      '--out', str(out)])
    example.main()
    monkeypatch.setenv('BIKE_LEAN_RESIDUAL', str(out / 'model.zip'))
    return example, out


def test_the_training_example_is_short_and_uses_the_package_through_envs():
    lines = (ROOT / 'examples' / 'train_residual_policy.py').read_text().splitlines()
    assert len(lines) <= 100
    assert [line for line in lines if 'bike_lean_ros' in line and 'import' in line] == [
        'from bike_lean_ros import envs']


def test_the_training_example_trains_saves_and_serves_a_residual_policy(tmp_path,
                                                                        monkeypatch):
    example, out = trained_residual(tmp_path, monkeypatch)
    curve = np.loadtxt(out / 'curve.csv', delimiter=',', skiprows=1)
    assert curve.shape == (2, 3) and curve[-1, 0] >= 2048 and np.isfinite(curve).all()
    assert (out / 'curve.png').stat().st_size > 10_000
    env = make()
    served, lqr = example.Served(env), envs.LQRPolicy(env)
    observation, _ = env.reset(seed=0)
    action = served(observation)
    assert action.shape == (2,) and np.all(np.abs(action - lqr(observation)) <= example.SCALE)


def test_human_logs_to_the_live_view_where_it_is_installed_and_close_stops_it():
    from bike_lean_ros.envs import single
    if not single.render_available():
        assert 'human' not in single.BikeLeanEnv.metadata['render_modes']
        pytest.skip('the live view (rerun-sdk, requirements-view.txt) is not installed')
    env = make('BikeLean/Balance-v0', render_mode='human')
    env.reset(seed=0)
    env.step(np.zeros(2))
    assert env.render() is None
    server = env.unwrapped._view.server
    assert server.alive()
    env.close()
    assert not server.alive()
