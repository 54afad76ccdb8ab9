"""
`BikeLean/TrackYawRate-v0` and `BikeLean/Balance-v0`: one bicycle, one control period a step.

Each step is a tick of the ROS-free closed loop (`sim.loop.run`, what `bike-lean simulate`
and the graph in lockstep run): a lockstep `sim.Ticker` takes the action as the tick's
command and says when to step, `sim.Plant` steps the nonlinear model one period with the
torques held and stops it where it falls. Nothing of the physics, the fall rule or the
time rules is here; `spec.py` says what the observation, the action and the reward are.
"""

from bike_lean_ros.core import names
from bike_lean_ros.envs import spec
from bike_lean_ros.model.bicycle import PitchError
from bike_lean_ros.model.layout import COORDINATE_INDEX
from bike_lean_ros.sim.loop import advance
from bike_lean_ros.sim.plant import initial_state, Plant
from bike_lean_ros.sim.ticker import Do, Ticker
import gymnasium as gym
from gymnasium import spaces
import numpy as np

_YAW = COORDINATE_INDEX['yaw']


def render_available():
    """Return whether the live view can run (its SDK installed), without importing it."""
    from bike_lean_ros.view import live
    return not live.available()


_STATE_SIGNS = np.array([spec.SIGNS[n] for n in names.FULL_STATES])


class BikeLeanEnv(gym.Env):
    """The bicycle of Peterson & Hubbard 2008 as a Gymnasium environment (one task of spec)."""

    # "human" is the live view, where its extra (rerun-sdk) is installed.
    metadata = {'render_modes': ['rgb_array'] + (['human'] if render_available() else []),
                'render_fps': 20}
    task_name = None

    def __init__(self, render_mode=None, **options):
        unknown = sorted(set(options) - set(spec.OPTIONS))
        if unknown:
            raise spec.EnvError(f'{unknown[0]}: unknown option of BikeLean/{self.task_name}-v0 '
                                f'(expected {", ".join(spec.OPTIONS)})')
        if render_mode not in (None, *self.metadata['render_modes']):
            raise spec.EnvError(f'render_mode: {render_mode!r}: expected None, '
                                f'{", ".join(self.metadata["render_modes"])}')
        self.render_mode = render_mode
        self.task = spec.Task(self.task_name, **options)
        self.observation_names = self.task.observation_names
        self.action_names = self.task.inputs
        bounds = np.array([spec.BOUNDS[name] for name in self.observation_names])
        self.observation_space = spaces.Box(-bounds, bounds, dtype=np.float64)
        self.action_space = spaces.Box(-self.task.limits, self.task.limits, dtype=np.float64)
        self.metadata = dict(self.metadata, render_fps=min(20, self.task.rate))
        self._plant = None
        self._ended = False
        self._history = []
        self._view = None

    # -- the episode ------------------------------------------------------------------------
    def reset(self, *, seed=None, options=None):
        """Start an episode (seeded: the same seed, the same episode)."""
        super().reset(seed=seed)
        if options:
            raise spec.EnvError(f'reset options: {sorted(options)}: none are accepted (give '
                                'the options to gym.make)')
        task = self.task
        self._episode = task.episode(self.np_random)
        # A fresh model: a Newton solve's guess from the last episode would change the
        # rounding of this one (seeded episodes are the same to the bit).
        model = task.new_model()
        self._plant = Plant(model, initial_state(model, self._episode.initial))
        self._ticker = Ticker('lockstep', task.rate, end_time=self._episode.duration)
        self._ticker.open_gate()
        if self._plant.check_start():
            raise spec.EnvError(f'initial state: {self._plant.fall_description()}')
        self._ended = False
        self._clipped = 0
        self._history = []
        observation = self._observe()
        applied = np.zeros(len(task.inputs))
        self._remember(applied)
        return observation, self._info(applied, 0)

    def step(self, action):
        """Apply `action` (torques [N m], REP 103) for one control period."""
        if self._plant is None or self._ended:
            raise gym.error.ResetNeeded('step() after the episode ended (or before the first '
                                        'reset()): call reset() first')
        task = self.task
        wanted = task.check_action(action)
        applied = task.saturate(wanted)
        clipped = int(np.count_nonzero(applied != wanted))
        self._clipped += clipped
        decision = self._ticker.on_command(self._ticker.stamp_ns,
                                           spec.plant_torques(task, applied))
        if decision.do is Do.STEP:
            advance(self._plant, self._ticker, decision.torques)
        fell = self._plant.fallen
        observation = self._observe()
        truncated = not fell and self._ticker.at_end
        self._ended = fell or truncated
        self._remember(applied)
        return (observation, float(task.reward(observation, applied, fell)), fell, truncated,
                self._info(applied, clipped))

    # -- what the agent sees ----------------------------------------------------------------
    def _reference(self):
        if self.task.name != 'TrackYawRate':
            return None
        return self._episode.references[self._episode.reference_at(self._ticker.time)]

    def _yaw_rate(self):
        try:
            return self._plant.outputs()['yaw_rate']
        except PitchError:         # a failed integration, frozen: its last known rates
            return self._plant.kinematics()[1][_YAW]

    def _observe(self):
        self._yaw = self._yaw_rate()
        self._ref = self._reference()
        return spec.observation(self.task, self._plant.state, self._yaw, self._ref)

    def _info(self, applied, clipped):
        """Return the tick's time, named state and reference (REP 103), the torques applied."""
        state = self._plant.state * _STATE_SIGNS
        info = {'time': self._ticker.time,
                'state': dict(zip(names.FULL_STATES, state.tolist())),
                'yaw_rate': spec.SIGNS['yaw_rate'] * self._yaw,
                'torques': dict(zip(self.task.inputs, applied.tolist())),
                'clipped': clipped, 'clipped_total': self._clipped}
        if self._ref is not None:
            info['reference'] = {name: spec.SIGNS[name] * value
                                 for name, value in zip(spec.REFERENCE, self._ref)}
        if self._plant.fallen:
            info['fall'] = self._plant.fall_description()
        return info

    # -- drawing ----------------------------------------------------------------------------
    def _remember(self, applied):
        if self.render_mode is None:
            return
        pitch = self._plant.kinematics()[0][COORDINATE_INDEX['pitch']]
        self._history.append((self._ticker.time, self._plant.state.copy(), pitch,
                              spec.plant_torques(self.task, applied)))

    def render(self):
        """rgb_array: the frame `bike-lean animate` draws now; human: the live view."""
        if self.render_mode is None or not self._history:
            return None
        from bike_lean_ros.envs import render
        if self.render_mode == 'rgb_array':
            return render.frame(self.task, self._history)
        if self._view is None:
            self._view = render.LiveView(self.task)
        self._view.show(self._history[-1])
        return None

    def close(self):
        """Forget the episode (and close the live view)."""
        self._plant = None
        if self._view is not None:
            self._view.close()
            self._view = None


class TrackYawRate(BikeLeanEnv):
    """
    Track steps of yaw rate and speed: the paper's task, `BikeLean/TrackYawRate-v0`.

    Observation (float64, REP 103 signs, SI; names in `observation_names`): lean, steer,
    rider_lean [rad], lean_rate, rear_wheel_rate, steer_rate, rider_lean_rate, yaw_rate
    [rad/s] and the reference yaw_rate_ref, rear_wheel_rate_ref [rad/s]. A positive yaw rate
    turns left; a positive rear wheel rate rolls forward (speed = rear_wheel_rate * rR).
    Action: the torques of `inputs` [N m] (default rider_lean_torque, rear_wheel_torque), in
    the joints' REP 103 signs as torque_cmd carries them, within the actuator limits
    (torque_limits, steer_torque_limit; outside: clipped, counted in info['clipped']).
    Reward of a tick: -dt (Q_y e_y^2 + Q_w e_w^2 + sum R_j u_j^2) with the LQR's weights
    (output_weights 1e4, 100; input_weights 1, 1), e the tracking errors [rad/s] and u the
    torques [N m]; a fall costs fall_penalty (100) more. Terminated on a fall (|lean| or
    |rider lean| 60 deg); truncated at `duration` (10 s). Each episode starts straight at a
    speed inside the envelope of the paper's gains and steps every 1.5-3 s to a yaw rate
    within its bound and a speed at most 1 m/s away (inside the envelope), or plays
    `scenario` ("paper": the paper's run, as `bike-lean simulate` does).
    """

    task_name = 'TrackYawRate'


class Balance(BikeLeanEnv):
    """
    Stay upright from a disturbed start: `BikeLean/Balance-v0`.

    Each episode starts at a seeded speed in 3-7 m/s with a seeded lean and steer in
    +-0.05 rad and their rates in +-0.3 rad/s. Observation: as TrackYawRate's without the
    reference (REP 103 signs). Action: the torques of `inputs` [N m] (default
    rear_wheel_torque, steer_torque; REP 103 signs: a positive steer torque turns the
    handlebar left). Reward of a tick: dt (1 - (lean / 0.2 rad)^2 - 0.1 sum (u_j /
    limit_j)^2); a fall costs fall_penalty (10) more; terminated on a fall, truncated at
    `duration` (10 s).
    """

    task_name = 'Balance'
