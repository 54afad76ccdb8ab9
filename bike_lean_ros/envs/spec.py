"""
What a learning task is, without Gymnasium: its options, episodes, observation and reward.

The environments (`single.py`, `vector.py`) and the policy server (`serve.py`) build on
this. Signs are REP 103's, as on the graph's topics (a positive yaw rate turns left; the
rear wheel rate is positive forward; the steer angle, its rate and the steer torque are
about the steer joint's axis, which points up), converted from the model's benchmark signs
with the signs of `core/conventions.py` only; units are SI.
"""

from dataclasses import dataclass
import math
import pathlib

from bike_lean_ros.control import config, modes, scenario as scenarios
from bike_lean_ros.core import conventions, names, paths
from bike_lean_ros.core.errors import BadInput, quote
from bike_lean_ros.model.parameters import ParameterError
import numpy as np

TASKS = ('TrackYawRate', 'Balance')
# What an observation holds, in this order (REP 103 signs): the paper's seven states, the
# measured yaw rate, then (TrackYawRate) the reference.
MEASURED = names.STATES + ('yaw_rate',)
REFERENCE = ('yaw_rate_ref', 'rear_wheel_rate_ref')
# The sign that takes each model quantity to REP 103 (core/conventions.py): the frame's roll
# and the rider's hinge share the x axis; the joints and the yaw take their signs there.
_JOINT_OF = {'steer': 'steer', 'rider_lean': 'rider_lean', 'rear_wheel': 'rear_wheel',
             'front_wheel': 'front_wheel'}
SIGNS = {'lean': 1.0, 'lean_rate': 1.0, 'x': 1.0,
         'y': conventions.YAW_SIGN, 'yaw': conventions.YAW_SIGN,
         'yaw_rate': conventions.YAW_SIGN, 'yaw_rate_ref': conventions.YAW_SIGN}
for _name in names.FULL_STATES + ('rear_wheel_rate_ref',) + names.ALL_INPUTS:
    for _joint in _JOINT_OF:
        if _name.startswith(_joint):
            SIGNS.setdefault(_name, conventions.JOINT_SIGNS[_joint])
INPUT_SIGNS = {name: SIGNS[name] for name in names.ALL_INPUTS}
# The bounds of the observation space: angles within a half turn, rates within 100 rad/s
# (30 m/s on the rear wheel is 90 rad/s); a bicycle far outside them has long fallen.
BOUNDS = dict({name: math.pi for name in ('lean', 'steer', 'rider_lean')},
              **{name: 100.0 for name in names.STATES[3:] + ('yaw_rate',) + REFERENCE})
# Options of an episode's draw: Balance's speeds [m/s] and the bounds of its disturbed start
# (uniform in +-bound); TrackYawRate's step times [s] apart.
BALANCE_SPEEDS = (3.0, 7.0)
BALANCE_START = {'lean': 0.05, 'steer': 0.05, 'lean_rate': 0.3, 'steer_rate': 0.3}
STEP_GAP = (1.5, 3.0)
SPEED_CHANGE = 1.0          # [m/s] TrackYawRate's largest change of speed at a step
DEFAULT_DURATION = 10.0     # [s] an episode of random steps, or of Balance
FALL_PENALTY = {'TrackYawRate': 100.0, 'Balance': 10.0}
BALANCE_LEAN_SCALE = 0.2    # [rad] the lean at which Balance's reward of a tick is zero
BALANCE_EFFORT = 0.1        # weight of the squared torques over their limits in Balance
OPTIONS = ('bicycle', 'rider', 'rate', 'inputs', 'torque_limits', 'steer_torque_limit',
           'duration', 'scenario', 'fall_penalty', 'render_mode')
SCENARIO_NAMES = ('paper', 'speed_change')


class EnvError(BadInput):
    """An option of an environment that cannot be used: one line naming it."""


def load_bicycle(bicycle=None, rider=None):
    """
    Return the parameters (model/parameters.py) of a bicycle and its rider.

    As the command line takes them (`model.catalog.load_bicycle`): `bicycle` None (the
    package's config/bicycle.yaml), a name of `bike-lean bicycles` or a file; `rider` None
    or a rider's name (`jason`). The one place the environments choose a bicycle.
    """
    from bike_lean_ros.model import catalog
    for option, value in (('bicycle', bicycle), ('rider', rider)):
        if value is not None and not isinstance(value, (str, pathlib.Path)):
            raise EnvError(f'{option}: {quote(value)}: expected None, a name or a file')
    try:
        parameters = catalog.load_bicycle(None if bicycle is None else str(bicycle), rider)
    except (ParameterError, OSError, UnicodeDecodeError) as error:
        text = str(error)     # the catalogue's words name the command line's options
        for option in ('bicycle', 'rider'):
            if text.startswith(f'--{option}: '):
                raise EnvError(f'{option}: {text[len(option) + 4:]}') from None
        raise EnvError(f'bicycle: {text}') from None
    if not parameters.has_rider:      # a measured bicycle alone: no upper body to lean
        raise EnvError(f'bicycle: {quote(bicycle)} has no rider to lean (a Whipple bicycle): '
                       f'give rider= one of {", ".join(catalog.RIDERS)}')
    return parameters


def check_inputs(inputs, task):
    """Return the input set (a tuple of names.INPUT_SETS) an `inputs` option names."""
    default = names.INPUTS if task == 'TrackYawRate' else names.STEER_INPUTS
    chosen = default if inputs is None else tuple(inputs) if isinstance(
        inputs, (list, tuple)) else inputs
    if chosen not in names.INPUT_SETS:
        accepted = '; '.join(', '.join(s) for s in names.INPUT_SETS)
        raise EnvError(f'inputs: {quote(inputs)}: expected one of the input sets ({accepted})')
    return chosen


def settings_of(rate, torque_limits, steer_torque_limit, task):
    """Return the controller settings of the options (control/config.py checks each)."""
    values = {'rate': rate}
    if torque_limits is not None:
        values['torque_limits'] = list(torque_limits) if isinstance(
            torque_limits, (list, tuple, np.ndarray)) else torque_limits
    if steer_torque_limit is not None:
        values['steer_torque_limit'] = steer_torque_limit
    try:
        return config.validate(values, source=f'BikeLean/{task}-v0')
    except ParameterError as error:
        raise EnvError(str(error)) from None


def load_scenario(name, radius):
    """Return the control.scenario.Scenario of a name (config/scenarios) or a file."""
    if isinstance(name, str) and name in SCENARIO_NAMES:
        path = paths.config_file(f'scenarios/{name}.yaml')
    elif isinstance(name, (str, pathlib.Path)) and pathlib.Path(name).is_file():
        path = name
    else:
        raise EnvError(f'scenario: {quote(name)}: expected None (random steps), one of '
                       f'{", ".join(SCENARIO_NAMES)} or the path of a scenario file')
    try:
        return scenarios.load(path, radius)
    except (ParameterError, OSError, UnicodeDecodeError) as error:
        raise EnvError(f'scenario: {error}') from None


def check_duration(duration, rate):
    """Return a whole number of control periods' duration [s] of an episode."""
    from bike_lean_ros.sim import check_steps
    try:
        value = float(duration)
        check_steps(value, 1.0 / rate)
    except (TypeError, ValueError) as error:
        raise EnvError(f'duration: {quote(duration)}: {error}') from None
    if value > config.MAX_DURATION:
        raise EnvError(f'duration: {value:g} s: at most {config.MAX_DURATION:g} s')
    return value


@dataclass
class Episode:
    """
    What one episode plays: its initial state (names) and its references, shaped.

    `times` [s] and `references` (rows of the model reference: yaw rate, rear wheel rate
    [rad/s], benchmark signs) as the controller's shaping (`control.references`) gives them
    for each step of the scenario; `reference_at` picks the one in force as
    `Scenario.reference` does. Balance has no reference (an empty table).
    """

    initial: dict
    duration: float
    times: np.ndarray
    references: np.ndarray

    def reference_at(self, time):
        """Return the index of the step in force at `time` [s] (-1: none)."""
        return int(np.searchsorted(self.times, time + 1e-9, side='right')) - 1


def shaped_steps(play, shaping):
    """
    Return (times, references) of a scenario's steps, each through `shaping`.

    The shaping of `sim.closed_loop`'s tick (REP 103 in, model reference out), once per
    step: a step that names a positive speed makes it a function of that step alone.
    """
    times, rows = [], []
    for time, _, wheel in play.steps:
        yaw_rate, speed = play.rep103_reference(time, shaping.radius)
        if not speed > 0:
            raise EnvError(f'scenario: {play.source}: the step at {time:g} s has no forward '
                           'speed; the environments need one at every step')
        shaped, _ = shaping.update(yaw_rate=yaw_rate, speed=speed)
        times.append(time)
        rows.append(shaped)
    return np.array(times, dtype=float), np.array(rows, dtype=float)


def random_steps(rng, envelope, duration, radius):
    """
    Return the scenario of an episode of seeded steps inside the envelope of the gains.

    It starts straight at a speed drawn in the envelope; every 1.5-3 s the speed changes by
    at most SPEED_CHANGE (within the envelope) and the yaw rate is drawn within the bound
    of that speed.
    """
    low, high = envelope.speed_low, envelope.speed_high
    speed = float(rng.uniform(low, high))
    steps, time = [{'time': 0.0, 'yaw_rate': 0.0, 'speed': speed}], 0.0
    while True:
        time = round(time + float(rng.uniform(*STEP_GAP)), 3)
        if time >= duration:
            break
        speed = float(np.clip(speed + rng.uniform(-SPEED_CHANGE, SPEED_CHANGE), low, high))
        bound = envelope.yaw_rate_bound(speed)
        steps.append({'time': time, 'yaw_rate': float(rng.uniform(-bound, bound)),
                      'speed': speed})
    return scenarios.parse({'signs': 'rep103', 'duration': duration,
                            'initial': {'speed': steps[0]['speed']}, 'steps': steps}, radius,
                           source='<random steps>')


def balance_start(rng, radius):
    """Return the disturbed initial state (names) of a Balance episode."""
    speed = float(rng.uniform(*BALANCE_SPEEDS))
    start = {name: float(rng.uniform(-bound, bound)) for name, bound in BALANCE_START.items()}
    start['rear_wheel_rate'] = conventions.speed_to_rear_wheel_rate(speed, radius)
    return start


class Task:
    """
    One task and its options, checked: the model, the limits, the design, the episodes.

    Built once per environment (and once for a vector of them): `episode(rng)` draws one.
    """

    def __init__(self, task, bicycle=None, rider=None, rate=200.0, inputs=None,
                 torque_limits=None, steer_torque_limit=None, duration=None, scenario=None,
                 fall_penalty=None):
        if task not in TASKS:
            raise EnvError(f'task: {quote(task)}: expected one of {", ".join(TASKS)}')
        self.name = task
        self.parameters = load_bicycle(bicycle, rider)
        self.radius = self.parameters['rR']
        self.settings = settings_of(rate, torque_limits, steer_torque_limit, task)
        self.rate = self.settings['rate']
        self.period = 1.0 / self.rate
        self.inputs = check_inputs(inputs, task)
        everything = modes.torque_limits(self.settings, 'lean_steer')
        self.limits = np.array([everything[names.INPUT_INDEX[n]] for n in self.inputs])
        # The torques the plant takes: the paper's two, or all three (the others zero).
        self.plant_inputs = names.INPUTS if self.inputs == names.INPUTS else names.ALL_INPUTS
        self.columns = [self.plant_inputs.index(n) for n in self.inputs]
        self.action_signs = np.array([INPUT_SIGNS[n] for n in self.inputs])
        # The controller's saturation at these limits (control/modes.py's Actuator, no lag).
        self.saturate = modes.Actuator(self.limits, 0.0, self.period).saturate
        self.fall_penalty = _number('fall_penalty', FALL_PENALTY[task] if fall_penalty is None
                                    else fall_penalty)
        self.observation_names = MEASURED + (REFERENCE if task == 'TrackYawRate' else ())
        self.observation_signs = np.array([SIGNS[n] for n in self.observation_names])
        from bike_lean_ros.model.bicycle import Bicycle
        self.model = Bicycle(self.parameters)
        self.scenario = None if scenario is None else load_scenario(scenario, self.radius)
        if duration is None:
            duration = (self.scenario.duration if self.scenario is not None
                        else DEFAULT_DURATION)
        self.duration = check_duration(duration, self.rate)
        self._design()

    def _design(self):
        """Design the paper's LQR at these settings: its gains, the envelope of the steps."""
        from bike_lean_ros.control import designs
        from bike_lean_ros.control.lqr import DesignError
        from bike_lean_ros.control.stability import EnvelopeError
        try:
            self.controller, self.envelope = designs.designed(self.model, self.settings)
        except (DesignError, EnvelopeError) as error:
            raise EnvError(f'bicycle: {error}') from None
        self.weights = (np.array(self.settings['output_weights'], dtype=float),
                        np.array(modes.input_weights(self.settings, 'lean_steer'),
                                 dtype=float)[[names.INPUT_INDEX[n] for n in self.inputs]])

    def new_model(self):
        """Return a fresh model of the bicycle (its pitch guess at zero: an episode's own)."""
        return type(self.model)(self.parameters)

    def shaping(self):
        """Return a fresh reference shaping of the controller (control/references.py)."""
        from bike_lean_ros.control import references
        return references.References(self.settings, self.radius, self.envelope)

    def episode(self, rng):
        """Return the Episode that `rng` (a numpy Generator) draws."""
        if self.name == 'Balance':
            return Episode(balance_start(rng, self.radius), self.duration, np.zeros(0),
                           np.zeros((0, 2)))
        play = self.scenario or random_steps(rng, self.envelope, self.duration, self.radius)
        times, references = shaped_steps(play, self.shaping())
        return Episode(dict(play.initial), self.duration, times, references)

    def check_action(self, action):
        """Return an action as a float array of the right shape; ValueError names the fault."""
        try:
            values = np.asarray(action, dtype=float)
        except (TypeError, ValueError) as error:
            raise ValueError(f'action: {quote(action)}: not numbers ({error})') from None
        if values.shape != (len(self.inputs),):
            raise ValueError(f'action: expected shape ({len(self.inputs)},) (torques '
                             f'{", ".join(self.inputs)} [N m]), got shape {values.shape}')
        for i, value in enumerate(values):
            if not math.isfinite(value):
                raise ValueError(f'action[{i}] ({self.inputs[i]}): {value}: not finite; '
                                 'nothing was stepped')
        return values

    def reward(self, observed, torques, fell):
        """
        Return the reward of a tick: `observed` after it, `torques` the action applied.

        TrackYawRate: -dt (Q_y e_y^2 + Q_w e_w^2 + sum R_j u_j^2), the LQR's own cost (its
        output and input weights; e the errors of yaw rate and rear wheel rate [rad/s] to
        the reference, u the torques [N m]); Balance: dt (1 - (lean / 0.2 rad)^2 - 0.1 sum
        (u_j / limit_j)^2). A fall costs `fall_penalty` more. On one tick, or on a batch.
        """
        dt = self.period
        if self.name == 'TrackYawRate':
            q, r = self.weights
            i = len(MEASURED)
            yaw_error = observed[..., i - 1] - observed[..., i]
            wheel_error = (observed[..., names.STATE_INDEX['rear_wheel_rate']]
                           - observed[..., i + 1])
            cost = (q[0] * yaw_error ** 2 + q[1] * wheel_error ** 2
                    + np.sum(r * torques ** 2, axis=-1))
            reward = -dt * cost
        else:
            lean = observed[..., names.STATE_INDEX['lean']]
            effort = np.sum((torques / self.limits) ** 2, axis=-1)
            reward = dt * (1.0 - (lean / BALANCE_LEAN_SCALE) ** 2 - BALANCE_EFFORT * effort)
        # Works on one tick or a batch (`fell` a bool or an array of them).
        return reward - self.fall_penalty * np.asarray(fell, dtype=float)


def _number(name, value):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise EnvError(f'{name}: {quote(value)}: expected a number') from None
    if not (math.isfinite(value) and value >= 0):
        raise EnvError(f'{name}: {value}: expected a finite number >= 0')
    return value


def observation(task, state, yaw_rate, reference):
    """
    Return the REP 103 observation of a model state, its yaw rate and reference.

    `state` the full model state, `yaw_rate` its yaw rate [rad/s], `reference` the model
    reference (yaw rate, rear wheel rate) or None (Balance).
    """
    values = list(state[:len(names.STATES)]) + [yaw_rate]
    if reference is not None:
        values += list(reference)
    return np.array(values, dtype=float) * task.observation_signs


def plant_torques(task, action):
    """Return the model torques (task.plant_inputs order) of a clipped REP 103 action."""
    torques = np.zeros(len(task.plant_inputs))
    torques[task.columns] = action * task.action_signs
    return torques
