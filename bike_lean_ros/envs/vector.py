"""
The native vector environments: N bicycles a step, in one compiled call across the cores.

`gym.make_vec("BikeLean/TrackYawRate-v0", num_envs=N, vectorization_mode=
"vector_entry_point")` builds one of these: the states of all N bicycles in arrays, stepped
by `model.batch.step` (the plant's own `dop853.integrate` for each bicycle, in numba's
`prange`), with what `sim.Plant` and the lockstep `sim.Ticker` do for one bicycle done for
all (the fall, the tick count, the end at the episode's last tick) and Gymnasium 1.x's
next-step autoreset: the step after a bicycle's episode ends starts its next episode
(reward 0, not terminated, its action unused). Bicycle i of `reset(seed=s)` is seeded with
s + i, so it plays what a single environment reset with seed s + i plays (tested to 1e-12).
"""

import math

from bike_lean_ros.core import names
from bike_lean_ros.envs import spec
from bike_lean_ros.model import batch
from bike_lean_ros.model.status import Status
from bike_lean_ros.sim.plant import ATOL, DEFAULT_LEAN_LIMIT, DEFAULT_RIDER_LEAN_LIMIT, \
    initial_state, RTOL
from bike_lean_ros.sim.ticker import Ticker
import gymnasium as gym
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space
import numpy as np

_OK, _FELL = int(Status.OK), int(Status.FELL)
_STATE_COUNT = len(names.FULL_STATES)
_PAPER_STATES = len(names.STATES)
_S = names.FULL_STATE_INDEX
MAX_ENVS = 1 << 20
# Below this many bicycles a step runs in one thread: waking the others costs more.
PARALLEL_FROM = 32


class BikeLeanVector(gym.vector.VectorEnv):
    """N bicycles of one task (spec.Task), stepped together; see the module's docstring."""

    metadata = {'autoreset_mode': AutoresetMode.NEXT_STEP, 'render_modes': []}
    task_name = None

    def __init__(self, num_envs=1, render_mode=None, **options):
        unknown = sorted(set(options) - set(spec.OPTIONS))
        if unknown:
            raise spec.EnvError(f'{unknown[0]}: unknown option of BikeLean/{self.task_name}-v0 '
                                f'(expected {", ".join(spec.OPTIONS)})')
        if render_mode is not None:
            raise spec.EnvError('render_mode: the vector environment draws nothing (render '
                                'a single environment)')
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) \
                or not 1 <= num_envs <= MAX_ENVS:
            raise spec.EnvError(f'num_envs: {num_envs!r}: expected a whole number in '
                                f'[1, {MAX_ENVS}]')
        self.task = task = spec.Task(self.task_name, **options)
        self.num_envs = n = num_envs
        self.render_mode = None
        self.observation_names, self.action_names = task.observation_names, task.inputs
        bounds = np.array([spec.BOUNDS[name] for name in task.observation_names])
        self.single_observation_space = spaces.Box(-bounds, bounds, dtype=np.float64)
        self.single_action_space = spaces.Box(-task.limits, task.limits, dtype=np.float64)
        self.observation_space = batch_space(self.single_observation_space, n)
        self.action_space = batch_space(self.single_action_space, n)
        self._period_ns = Ticker('lockstep', task.rate).period_ns
        self._end_tick = Ticker('lockstep', task.rate, end_time=task.duration).end_tick
        inputs = len(task.plant_inputs)
        self.states = np.zeros((n, _STATE_COUNT))
        self._step_sizes, self._guesses = np.zeros(n), np.zeros(n)
        self._slopes = np.full((n, _STATE_COUNT), math.nan)
        self._inputs = np.full((n, _STATE_COUNT, inputs), math.nan)
        self._known_torques = np.zeros((n, inputs))
        self._status, self._end_times = np.zeros(n, dtype=np.int64), np.zeros(n)
        self._yaw_rates = np.zeros(n)
        self.ticks = np.zeros(n, dtype=np.int64)
        self._fallen = np.zeros(n, dtype=bool)
        self._ended = np.zeros(n, dtype=bool)
        self._ref_times = np.full((n, 1), math.inf)
        self._refs = np.zeros((n, 1, 2))
        self._rngs = [None] * n
        self._started = False
        self._tolerances = (RTOL, ATOL)
        self._limits = (DEFAULT_LEAN_LIMIT, DEFAULT_RIDER_LEAN_LIMIT)
        parallel = n >= PARALLEL_FROM
        self._step_kernel = batch.step if parallel else batch.serial_step
        self._outputs_kernel = batch.outputs if parallel else batch.serial_outputs

    # -- episodes -----------------------------------------------------------------------------
    def reset(self, *, seed=None, options=None):
        """Start every bicycle's episode; `seed` s seeds bicycle i with s + i."""
        if options:
            raise spec.EnvError(f'reset options: {sorted(options)}: none are accepted')
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f'seed: {len(seeds)} seeds for {self.num_envs} bicycles')
        for i, s in enumerate(seeds):
            if s is not None or self._rngs[i] is None:
                self._rngs[i], _ = seeding.np_random(s)
        everyone = np.ones(self.num_envs, dtype=bool)
        self._start(everyone)
        self._started = True
        return self._observe(), self._info(np.zeros(self.num_envs, dtype=np.int64))

    def _start(self, chosen):
        """Draw the next episode of each chosen bicycle; its state as a new Plant has it."""
        task = self.task
        indices = np.flatnonzero(chosen)
        episodes = [task.episode(self._rngs[i]) for i in indices]
        width = max([len(e.times) for e in episodes] + [self._ref_times.shape[1]])
        if width > self._ref_times.shape[1]:
            grow = width - self._ref_times.shape[1]
            self._ref_times = np.pad(self._ref_times, ((0, 0), (0, grow)),
                                     constant_values=math.inf)
            self._refs = np.pad(self._refs, ((0, 0), (0, grow), (0, 0)))
        for i, episode in zip(indices, episodes):
            self.states[i] = initial_state(task.model, episode.initial)
            self._ref_times[i] = math.inf
            self._ref_times[i, :len(episode.times)] = episode.times
            self._refs[i, :len(episode.times)] = episode.references
        self._step_sizes[chosen] = task.period
        self._guesses[chosen] = 0.0          # a fresh model's, as a single environment's
        self._slopes[chosen] = math.nan
        self.ticks[chosen] = 0
        self._fallen[chosen] = False
        self._ended[chosen] = False
        # Twice, as a Plant does: check_start, then the observation's outputs.
        for _ in range(2):
            self._outputs_kernel(self.states, chosen, self._guesses,
                                 task.model.kernel_model, self._yaw_rates)
        lean, rider = np.abs(self.states[:, _S['lean']]), np.abs(self.states[:, _S['rider_lean']])
        bad = chosen & ~((lean < self._limits[0]) & (rider < self._limits[1])
                         & np.isfinite(self._yaw_rates))
        if bad.any():
            raise spec.EnvError(f'initial state of bicycle {int(np.argmax(bad))}: past the '
                                'fall limits, or no pitch grounds its front wheel')

    # -- a step -------------------------------------------------------------------------------
    def _check_actions(self, actions):
        values = np.asarray(actions, dtype=float)
        k = len(self.task.inputs)
        if values.shape != (self.num_envs, k):
            raise ValueError(f'actions: expected shape ({self.num_envs}, {k}) (torques '
                             f'{", ".join(self.task.inputs)} [N m]), got shape {values.shape}')
        bad = ~np.isfinite(values)
        if bad.any():
            i, j = np.argwhere(bad)[0]
            raise ValueError(f'actions[{i}, {j}] ({self.task.inputs[j]}): {values[i, j]}: not '
                             'finite; nothing was stepped')
        return values

    def step(self, actions):
        """Step every bicycle one control period (those whose episode ended: start anew)."""
        if not self._started:
            raise gym.error.ResetNeeded('step() before reset(): call reset() first')
        task = self.task
        wanted = self._check_actions(actions)
        restarting = self._ended.copy()
        stepping = ~restarting
        applied = task.saturate(wanted)
        clipped = np.count_nonzero(applied != wanted, axis=1)
        torques = np.zeros((self.num_envs, len(task.plant_inputs)))
        torques[:, task.columns] = applied * task.action_signs
        self._step_kernel(self.states, torques, stepping, task.period, self._step_sizes,
                          self._guesses, self._slopes, self._inputs, self._known_torques,
                          task.model.kernel_model, self._tolerances, self._limits,
                          self._status, self._end_times, self._yaw_rates)
        failed = stepping & (self._status != _OK)
        if failed.any():         # a fall, or a failed integration: fallen, its state frozen
            self._fallen |= failed
            self._outputs_kernel(self.states, failed, self._guesses,
                                 task.model.kernel_model, self._yaw_rates)
        self.ticks[stepping] += 1
        terminated = stepping & self._fallen
        truncated = stepping & ~self._fallen & (self.ticks >= self._end_tick)
        if restarting.any():
            self._start(restarting)
        observation = self._observe()
        rewards = np.where(stepping, task.reward(observation, applied, terminated), 0.0)
        self._ended = terminated | truncated
        clipped[restarting] = 0
        return observation, rewards, terminated, truncated, self._info(clipped)

    # -- what the agents see ------------------------------------------------------------------
    def _times(self):
        return (self.ticks * self._period_ns) * 1e-9

    def _observe(self):
        task = self.task
        observation = np.empty((self.num_envs, len(task.observation_names)))
        observation[:, :_PAPER_STATES] = self.states[:, :_PAPER_STATES]
        observation[:, _PAPER_STATES] = self._yaw_rates
        if task.name == 'TrackYawRate':
            due = self._times()[:, None] + 1e-9
            index = np.count_nonzero(self._ref_times <= due, axis=1) - 1
            observation[:, _PAPER_STATES + 1:] = self._refs[np.arange(self.num_envs), index]
        return observation * task.observation_signs

    def _info(self, clipped):
        every = np.ones(self.num_envs, dtype=bool)
        state = self.states * np.array([spec.SIGNS[n] for n in names.FULL_STATES])
        return {'time': self._times(), '_time': every, 'clipped': clipped, '_clipped': every,
                'state': {name: state[:, i] for i, name in enumerate(names.FULL_STATES)},
                '_state': every}

    def memory_per_bicycle(self):
        """Return the bytes the batch keeps for each bicycle (its arrays, not the episodes)."""
        arrays = (self.states, self._step_sizes, self._guesses, self._slopes, self._inputs,
                  self._known_torques, self._status, self._end_times, self._yaw_rates,
                  self.ticks, self._fallen, self._ended, self._ref_times, self._refs)
        return sum(a.nbytes for a in arrays) / self.num_envs


class TrackYawRateVector(BikeLeanVector):
    """N bicycles of `BikeLean/TrackYawRate-v0` (single.TrackYawRate tells the task)."""

    task_name = 'TrackYawRate'


class BalanceVector(BikeLeanVector):
    """N bicycles of `BikeLean/Balance-v0` (single.Balance tells the task)."""

    task_name = 'Balance'
