"""
The controller's settings: one table of names, defaults, units and checks.

`config/controller.yaml` holds them (plain or ROS params-file YAML); the ROS controller
node declares the same names from this table (and the other nodes' parameters are
`Setting`s too: ros/declarations.py). The defaults are the paper's design.
"""

from dataclasses import dataclass

from bike_lean_ros.core import limits, names
from bike_lean_ros.core.errors import quote, quote_text
from bike_lean_ros.model.parameters import check_number, ParameterError, read_yaml, \
    ros_parameters

MODES = names.CONTROLLER_MODES

# The bounds shared with the command line and the scenario files (see limits.py).
MIN_SPEED, MIN_DESIGN_SPEED, MAX_SPEED = limits.MIN_SPEED, limits.MIN_DESIGN_SPEED, \
    limits.MAX_SPEED
MIN_RATE, MAX_RATE = limits.MIN_RATE, limits.MAX_RATE
MAX_DURATION, MAX_TICKS = limits.MAX_DURATION, limits.MAX_TICKS
MAX_YAW_RATE, MAX_SCHEDULE_POINTS = limits.MAX_YAW_RATE, limits.MAX_SCHEDULE_POINTS


@dataclass(frozen=True)
class Setting:
    """
    One setting: its default, what it means, its bounds, a list's length, its choices.

    A ROS node declares it with these bounds as the range of its ParameterDescriptor (the
    closed interval [low, high]; an open `low` is refused by hand as well).
    """

    name: str
    default: object
    description: str
    length: int = 0            # list settings: their length; 0 for a scalar
    low: float = None          # every number >= low (> low with low_open)
    high: float = None         # every number <= high
    low_open: bool = False     # low excluded (then 'must be positive' for low = 0)
    unit: str = ''
    read_only: bool = False    # a ROS parameter fixed for the node's life
    choices: tuple = ()        # the accepted strings of a string setting


SETTINGS = (
    Setting('mode', 'lqr', 'controller mode: lqr (the paper), lqi (integral action), '
            'scheduled (gains interpolated over speed), lean_steer (lqr with the steer '
            'torque too) or steer (steer and rear wheel torque, the rider passive)',
            choices=MODES),
    # The control period is the graph's (the plant steps at it), not the controller's.
    Setting('rate', 200.0, 'control rate [Hz]', low=MIN_RATE, high=MAX_RATE, unit='Hz',
            read_only=True),
    Setting('design_speed', 7.0, 'linearization speed of the lqr and lqi designs [m/s]',
            low=MIN_DESIGN_SPEED, high=MAX_SPEED, unit='m/s'),
    Setting('output_weights', [10000.0, 100.0],
            'Q diagonal: weights of yaw rate and rear wheel rate', length=2, low=1e-2,
            high=1e8),
    Setting('input_weights', [1.0, 1.0],
            'R diagonal: weights of rider lean torque and rear wheel torque', length=2,
            low=1e-4, high=1e4),
    Setting('steer_input_weight', 1.0,
            'lean_steer, steer: R entry of the steer torque', low=1e-4, high=1e4),
    Setting('reference_model', True,
            'lean_steer: the reference drives a reference model that turns without an '
            'inverse yaw response (for steps); false: it enters as in lqr, (K F + N) r '
            '(path following, whose references are smooth already)'),
    Setting('reference_time_constant', 0.8,
            'lean_steer: time constant of each of the two lags of the reference filter [s]',
            low=0.0, high=10.0, low_open=True, unit='s'),
    Setting('reference_model_rider_lean_weight', 20.0,
            'lean_steer: weight of the rider lean angle in the reference model [1/rad^2]',
            low=0.0, high=1e8),
    Setting('integral_action', False,
            'lean_steer, steer: add the integral action of lqi on the output errors '
            '(integral_weights, integral_limit); with the reference model, on the errors '
            "from the model's outputs"),
    Setting('gain_schedule', False,
            'lean_steer (without its reference model), steer: gains designed over '
            'schedule_speeds and interpolated at the measured speed, as scheduled'),
    Setting('integral_weights', [100000.0, 1000.0],
            'lqi: weights of the integrated yaw-rate and wheel-rate errors', length=2,
            low=1e-2, high=1e9),
    Setting('integral_limit', [0.02, 0.2],
            'lqi anti-windup: bound of each integrated error [rad]', length=2, low=0.0,
            high=100.0, low_open=True, unit='rad'),
    Setting('schedule_speeds', [1.0, 10.0, 91.0],
            'scheduled: first and last design speed [m/s] and the number of grid points',
            length=3, low=0.0, low_open=True),
    Setting('actuator_enabled', False,
            'apply the torque limits and the actuator lag (any mode)'),
    Setting('torque_limits', [50.0, 20.0],
            'saturation of rider lean and rear wheel torque [N m]', length=2, low=0.0,
            high=1e4, low_open=True, unit='N m'),
    Setting('steer_torque_limit', 20.0,
            'lean_steer, steer: saturation of the steer torque [N m]', low=0.0, high=1e4,
            low_open=True, unit='N m'),
    Setting('actuator_time_constant', 0.02, 'first-order actuator lag [s] (0: none)',
            low=0.0, high=10.0, unit='s'),
    Setting('speed_range', [1.0, 12.0],
            'accepted speed references [m/s]; others are clamped', length=2, low=MIN_SPEED,
            high=MAX_SPEED, unit='m/s'),
    Setting('yaw_rate_limit', 0.7,
            'largest accepted |yaw rate reference| [rad/s]; others are clamped',
            low=0.0, high=MAX_YAW_RATE, low_open=True, unit='rad/s'),
    Setting('max_lateral_acceleration', 3.0,
            'yaw rate references are clamped to this lateral acceleration, speed * yaw rate '
            '[m/s^2] (3 m/s^2: about 17 deg of lean)', low=0.0, high=50.0, low_open=True,
            unit='m/s^2'),
)
BY_NAME = {s.name: s for s in SETTINGS}


def defaults():
    """Return the default settings (the paper's design) as a dict."""
    return {s.name: (list(s.default) if isinstance(s.default, list) else s.default)
            for s in SETTINGS}


def bounds_text(setting):
    """Return the bounds of a setting as an interval, e.g. '[1, 10000] Hz' or '(0, 10] rad/s'."""
    bracket = '(' if setting.low_open else '['
    high = f'{setting.high:g}]' if setting.high is not None else 'inf)'
    return f'{bracket}{setting.low:g}, {high}' + (f' {setting.unit}' if setting.unit else '')


def check_bounds(setting, value, source):
    """Raise ParameterError if a number of `value` is outside the setting's bounds."""
    if setting.low is None:
        return
    numbers = value if isinstance(value, list) else [value]
    lowest, highest = min(numbers), max(numbers)
    below = lowest <= setting.low if setting.low_open else lowest < setting.low
    if below or (setting.high is not None and highest > setting.high):
        positive = setting.low > 0 or setting.low_open
        what = 'must be positive (in' if positive and lowest <= 0 else 'must be in'
        close = ')' if what.endswith('(in') else ''
        raise ParameterError(f'{source}: {setting.name}: {what} {bounds_text(setting)}{close}, '
                             f'got {quote(value)}')


def validate(values, source='<controller settings>'):
    """Return complete, checked settings; ParameterError names the file and the key."""
    if not isinstance(values, dict):
        raise ParameterError(f'{source}: expected a mapping of controller settings, got '
                             f'{quote(values)}')
    unknown = sorted(str(k) for k in values if k not in BY_NAME)
    if unknown:
        raise ParameterError(f'{source}: {quote_text(unknown[0], 80)}: unknown controller setting '
                             f'(expected one of {", ".join(BY_NAME)})')
    out = defaults()
    for name, value in values.items():
        setting = BY_NAME[name]
        if name == 'mode':
            if not isinstance(value, str) or value not in MODES:
                raise ParameterError(f'{source}: mode: expected one of {", ".join(MODES)}, '
                                     f'got {quote(value)}')
        elif isinstance(setting.default, bool):
            if not isinstance(value, bool):
                raise ParameterError(f'{source}: {name}: expected true or false, '
                                     f'got {quote(value)}')
        elif setting.length:
            if not isinstance(value, (list, tuple)) or len(value) != setting.length:
                raise ParameterError(f'{source}: {name}: expected a list of {setting.length} '
                                     f'numbers, got {quote(value)}')
            value = [check_number(v, source, name) for v in value]
        else:
            value = check_number(value, source, name)
        if not isinstance(value, (bool, str)):
            check_bounds(setting, value, source)
        out[name] = value
    low, high, points = out['schedule_speeds']
    if not (low < high and points >= 2 and float(points).is_integer()):
        raise ParameterError(f'{source}: schedule_speeds: expected [first, last, points] '
                             f'with first < last and a whole number of points >= 2, got '
                             f'{quote(out["schedule_speeds"])}')
    if not (MIN_DESIGN_SPEED <= low and high <= MAX_SPEED):
        raise ParameterError(f'{source}: schedule_speeds: first and last design speed must '
                             f'be in [{MIN_DESIGN_SPEED:g}, {MAX_SPEED:g}] m/s, got '
                             f'{quote(out["schedule_speeds"])}')
    if points > MAX_SCHEDULE_POINTS:
        raise ParameterError(f'{source}: schedule_speeds: at most {MAX_SCHEDULE_POINTS} '
                             f'points, got {points:g}')
    if out['integral_action'] and out['gain_schedule']:
        raise ParameterError(f'{source}: integral_action and gain_schedule: give one (the '
                             'integral gains are designed at one speed)')
    if out['gain_schedule'] and out['reference_model'] and out['mode'] == 'lean_steer':
        raise ParameterError(f"{source}: gain_schedule: lean_steer's reference model is "
                             'designed at one speed; set reference_model: false to schedule')
    if not out['speed_range'][0] < out['speed_range'][1]:
        raise ParameterError(f'{source}: speed_range: expected [low, high] with low < high, '
                             f'got {quote(out["speed_range"])}')
    return out


def load(path):
    """Load and validate a controller settings file."""
    data = read_yaml(path)
    return validate(ros_parameters({} if data is None else data, path), source=path)
