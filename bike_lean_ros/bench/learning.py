"""
Item 10 of `bike-lean bench`: the learning environments' speed, beside its references.

    python -m bike_lean_ros.bench.learning [--quick]

runs only these rows. Each figure beside a reference measured in the same run:

- bicycle-steps per second of the native vector environment (`gym.make_vec(...,
  vectorization_mode="vector_entry_point")`, TrackYawRate under the batched LQR policy) for
  N = 1, 64, 1024 and 8192, beside Gymnasium's `SyncVectorEnv` of the single environment
  (N = 1, 64, 1024) and Gymnasium's CartPole vector environment (a yardstick);
- the floor: the plant's compiled step of one bicycle in a compiled loop of 10,000 ticks
  (`dop853.integrate` under the paper's LQR, a 0.2 rad/s turn from upright at 6 m/s, in
  numba), and that loop run on each of the cores numba uses at once (what the cores give
  in this run, on a machine that others may share: the vector rows' reference);
  `sim.Plant.step` from Python on the same turn; a single environment's `step` (its
  episodes of random steps, under the LQR);
- the memory per bicycle of the batch: its arrays, and all that 8192 bicycles hold (the
  Python allocations tracemalloc sees: the arrays and each bicycle's episode).
"""

import argparse
import math
import sys
import time

from bike_lean_ros.bench.common import log, row, table
from bike_lean_ros.model import dop853
import numba
import numpy as np

ENV_ID = 'BikeLean/TrackYawRate-v0'
COUNTS = (1, 64, 1024, 8192)
SYNC_COUNTS = (1, 64, 1024)
TARGET_COUNT = 1024         # the N of the targets
MEMORY_COUNT = 8192         # the N whose resident memory is measured
FLOOR_TICKS = 10_000
SIZES = {'full': {'steps': 2.0, 'floor_repeats': 3}, 'quick': {'steps': 0.3, 'floor_repeats': 1}}


@numba.njit(cache=True, error_model='numpy')
def _ticks(state, count, dt, guess, model, tolerances, limits, gains, feedforward, reference):
    """Run `count` ticks of one bicycle under the LQR: torques, then `dop853.integrate`."""
    slope = np.full(state.shape[0], math.nan)
    matrix = np.full((state.shape[0], 2), math.nan)
    torques, previous = np.zeros(2), np.zeros(2)
    step = dt
    for _ in range(count):
        for i in range(2):
            u = feedforward[i, 0] * reference[0] + feedforward[i, 1] * reference[1]
            for j in range(gains.shape[1]):
                u -= gains[i, j] * state[j]
            torques[i] = u
        advanced = dop853.integrate(state, torques, dt, step, guess, model, tolerances,
                                    limits, (slope, matrix, previous))
        state, step, guess = advanced.state, advanced.step_size, advanced.pitch_guess
        slope, matrix, previous = advanced.end_slope, advanced.end_input, torques.copy()
    return state


@numba.njit(parallel=True, cache=True, error_model='numpy')
def _ticks_on_each_core(states, count, dt, model, tolerances, limits, gains, feedforward,
                        reference):
    """Run `_ticks` for each row of `states` at once, one a thread (numba's prange)."""
    for i in numba.prange(states.shape[0]):
        states[i] = _ticks(states[i].copy(), count, dt, 0.0, model, tolerances, limits, gains,
                           feedforward, reference)


def floor_per_tick(task, repeats, cores=1):
    """
    Return the seconds a tick of the compiled loop of one bicycle takes (best of repeats).

    With `cores` > 1: that many loops at once, one a core: the seconds of a tick of all of
    them, divided by `cores` (what the cores give now, on a machine that others share).
    """
    from bike_lean_ros.sim.plant import ATOL, DEFAULT_LEAN_LIMIT, DEFAULT_RIDER_LEAN_LIMIT, \
        RTOL
    gains = task.controller.gains
    state = task.model.upright_state(6.0)
    reference = np.array([0.2, state[4]])      # a right turn at 6 m/s (benchmark signs)
    args = (task.model.kernel_model, (RTOL, ATOL), (DEFAULT_LEAN_LIMIT,
            DEFAULT_RIDER_LEAN_LIMIT), np.ascontiguousarray(gains.K),
            np.ascontiguousarray(gains.feedforward), reference)
    states = np.array([state] * cores)

    def run(count):
        if cores == 1:
            _ticks(state.copy(), count, task.period, 0.0, *args)
        else:
            _ticks_on_each_core(states.copy(), count, task.period, *args)
    run(2)                                       # compiled (or loaded) before timing
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        run(FLOOR_TICKS)
        best = min(best, (time.perf_counter() - start) / FLOOR_TICKS / cores)
    return best


def plant_step_per_tick(task, ticks=4000):
    """Return the seconds of `sim.Plant.step` from Python, a tick, as the compiled loop runs."""
    from bike_lean_ros.sim.plant import Plant
    gains = task.controller.gains
    plant = Plant(task.new_model(), task.model.upright_state(6.0))
    reference = np.array([0.2, plant.state[4]])
    spent = 0.0
    for _ in range(ticks):
        torques = -gains.K @ plant.state[:len(gains.K[0])] + gains.feedforward @ reference
        start = time.perf_counter()
        plant.step(torques, task.period)
        spent += time.perf_counter() - start
    return spent / ticks


def _steps_per_second(env, policy, seconds, count):
    """Bicycle-steps per second of a vector env stepped for about `seconds` of wall time."""
    observation, _ = env.reset(seed=0)
    observation, *_ = env.step(policy(observation))     # first-call costs out of the way
    steps, start = 0, time.perf_counter()
    while True:
        observation, *_ = env.step(policy(observation))
        steps += 1
        elapsed = time.perf_counter() - start
        if elapsed >= seconds and steps >= 3:
            return steps * count / elapsed


def single_step_seconds(seconds):
    """Return the seconds of a single environment's `step` (gym.make's, under the LQR)."""
    import gymnasium as gym

    from bike_lean_ros import envs
    env = gym.make(ENV_ID)
    policy = envs.LQRPolicy(env)
    observation, _ = env.reset(seed=0)
    steps, spent, start = 0, 0.0, time.perf_counter()
    while time.perf_counter() - start < seconds or steps < 100:
        action = policy(observation)
        tick = time.perf_counter()
        observation, _, terminated, truncated, _ = env.step(action)
        spent += time.perf_counter() - tick
        steps += 1
        if terminated or truncated:
            observation, _ = env.reset()
    return spent / steps


def vector_figures(seconds):
    """Return {N: (native, sync or nan, cartpole)} bicycle-steps (or cart-steps) per second."""
    import gymnasium as gym

    from bike_lean_ros import envs
    figures = {}
    for count in COUNTS:
        native = gym.make_vec(ENV_ID, num_envs=count, vectorization_mode='vector_entry_point')
        value = _steps_per_second(native, envs.LQRPolicy(native), seconds, count)
        sync = math.nan
        if count in SYNC_COUNTS:
            vector = gym.make_vec(ENV_ID, num_envs=count, vectorization_mode='sync')
            policy = envs.LQRPolicy(vector.envs[0])
            sync = _steps_per_second(vector, policy, seconds, count)
            vector.close()
        carts = gym.make_vec('CartPole-v1', num_envs=count,
                             vectorization_mode='vector_entry_point')
        cart = _steps_per_second(carts, lambda o: np.zeros(len(o), dtype=np.int64), seconds,
                                 count)
        figures[count] = (value, sync, cart)
        log(f'10. {count} bicycles: {value:.0f} bicycle-steps/s (sync {sync:.0f}, CartPole '
            f'{cart:.0f})')
    return figures


def memory_per_bicycle(count):
    """Return (bytes of the batch's arrays, bytes all of it holds) per bicycle of `count`."""
    import tracemalloc

    import gymnasium as gym
    tracemalloc.start()
    try:
        native = gym.make_vec(ENV_ID, num_envs=count, vectorization_mode='vector_entry_point')
        native.reset(seed=0)
        native.step(np.zeros(native.action_space.shape))
        held, _ = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return native.unwrapped.memory_per_bicycle(), held / count


def learning_rows(size='full', raw=None):
    """
    Return the rows of item 10 (none without gymnasium); raw['learning'] takes the figures.

    raw['learning']['targets'] holds the target lines.
    """
    raw = {} if raw is None else raw
    try:
        import gymnasium  # noqa: F401 (only whether it is there)
    except ImportError:
        log('10. skipped: the learning environments need gymnasium (pip install ".[rl]")')
        raw['learning'] = {'skipped': 'gymnasium is not installed', 'targets': []}
        return []
    from bike_lean_ros.envs import spec
    sizes = SIZES[size]
    task = spec.Task('TrackYawRate')
    cores = numba.get_num_threads()
    floor = floor_per_tick(task, sizes['floor_repeats'])
    floor_cores = floor_per_tick(task, sizes['floor_repeats'], cores)
    plant = plant_step_per_tick(task)
    single = single_step_seconds(sizes['steps'])
    figures = vector_figures(sizes['steps'])
    arrays, resident = memory_per_bicycle(MEMORY_COUNT)
    rows = [row('10', 'compiled loop of one bicycle (LQR, 10,000 ticks), a tick', floor * 1e6,
                'us', note='the floor of one bicycle on one core'),
            row('10', '`sim.Plant.step` from Python, a tick (the same turn)', plant * 1e6, 'us',
                'the compiled loop, a tick', floor * 1e6),
            row('10', 'single environment `step` (gym.make, LQR policy)', single * 1e6, 'us',
                'the compiled loop, a tick', floor * 1e6, 'target: at most 2x')]
    rows.append(row('10', f'the compiled loop on each of the {cores} cores at once, '
                    'bicycle-ticks/s', 1.0 / floor_cores, '1/s',
                    f'the compiled loop of one bicycle x {cores}', cores / floor,
                    'what the cores give now: the reference of the vector rows'))
    per_core_floor = 1.0 / floor_cores
    for count, (value, sync, cart) in figures.items():
        rows.append(row('10', f'vector environment, N = {count}: bicycle-steps/s', value,
                        '1/s', f'the compiled loop on each of the {cores} cores', per_core_floor,
                        f'SyncVectorEnv {sync:.0f}/s; CartPole vector {cart:.0f}/s'))
        if count in SYNC_COUNTS:
            rows.append(row('10', f'vector environment, N = {count}, against SyncVectorEnv',
                            value, '1/s', 'SyncVectorEnv of the single environment', sync))
    rows.append(row('10', 'memory per bicycle of the batch (its arrays)', arrays, 'B',
                    f'all that {MEMORY_COUNT} bicycles hold (tracemalloc: the episodes too), '
                    'per bicycle', resident))
    at, n = figures[TARGET_COUNT], TARGET_COUNT
    checks = [(f'N = {n}: >= 50,000 bicycle-steps/s', at[0], 50_000, True),
              (f'N = {n}: >= 3x SyncVectorEnv', at[0] / at[1], 3.0, True),
              (f'N = {n}: within 1.5x of the compiled loop on each of the {cores} cores '
               f'({per_core_floor:.0f}/s)', per_core_floor / at[0], 1.5, False),
              ("single environment's step <= 2x the compiled loop's tick", single / floor, 2.0,
               False)]
    lines = [f'- target {text}: {value:.3g} ({"met" if (value >= limit if at_least else value <= limit) else "NOT met"})'  # noqa: E501
             for text, value, limit, at_least in checks]
    raw['learning'] = {'cores': cores, 'floor_s': floor, 'floor_cores_s': floor_cores,
                       'plant_step_s': plant,
                       'single_step_s': single, 'vector': {str(k): v for k, v in figures.items()},
                       'memory': [arrays, resident], 'targets': lines}
    return rows


def main(argv=None):
    """Run item 10 alone; print its table and targets."""
    parser = argparse.ArgumentParser(prog='python -m bike_lean_ros.bench.learning')
    parser.add_argument('--quick', action='store_true', help='short measurements')
    args = parser.parse_args(argv)
    raw = {}
    rows = learning_rows('quick' if args.quick else 'full', raw)
    print(table(rows) + '\n\n' + '\n'.join(raw['learning']['targets']))
    return 0


if __name__ == '__main__':
    sys.exit(main())
