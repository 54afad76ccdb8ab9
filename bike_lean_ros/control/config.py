"""
The controller's settings: one table of names, defaults, units and checks.

`config/controller.yaml` holds them (plain or ROS params-file YAML); the ROS controller
node declares the same names from this table. The defaults are the paper's design.
"""

from dataclasses import dataclass
import math

from bike_lean_ros.model.parameters import check_number, ParameterError, read_yaml, \
    ros_parameters

MODES = ('lqr', 'lqi', 'scheduled')


@dataclass(frozen=True)
class Setting:
    """One controller setting: its default, what it means, and the length of a list."""

    name: str
    default: object
    description: str
    length: int = 0            # list settings: their length; 0 for a scalar
    minimum: float = None      # inclusive lower bound of every number
    positive: bool = False     # every number strictly positive


SETTINGS = (
    Setting('mode', 'lqr', 'controller mode: lqr (the paper), lqi (integral action) or '
            'scheduled (gains interpolated over speed)'),
    Setting('rate', 200.0, 'control rate [Hz]', positive=True),
    Setting('design_speed', 7.0, 'linearization speed of the lqr and lqi designs [m/s]',
            positive=True),
    Setting('output_weights', [10000.0, 100.0],
            'Q diagonal: weights of yaw rate and rear wheel rate', length=2, minimum=0.0),
    Setting('input_weights', [1.0, 1.0],
            'R diagonal: weights of rider lean torque and rear wheel torque', length=2,
            positive=True),
    Setting('integral_weights', [100000.0, 1000.0],
            'lqi: weights of the integrated yaw-rate and wheel-rate errors', length=2,
            minimum=0.0),
    Setting('integral_limit', [0.02, 0.2],
            'lqi anti-windup: bound of each integrated error [rad]', length=2, positive=True),
    Setting('schedule_speeds', [1.0, 10.0, 91.0],
            'scheduled: first and last design speed [m/s] and the number of grid points',
            length=3, positive=True),
    Setting('actuator_enabled', False,
            'apply the torque limits and the actuator lag (any mode)'),
    Setting('torque_limits', [50.0, 20.0],
            'saturation of rider lean and rear wheel torque [N m]', length=2, positive=True),
    Setting('actuator_time_constant', 0.02, 'first-order actuator lag [s] (0: none)',
            minimum=0.0),
    Setting('speed_range', [1.0, 12.0],
            'accepted speed references [m/s]; others are clamped', length=2, minimum=0.0),
    Setting('yaw_rate_limit', 0.7,
            'largest accepted |yaw rate reference| [rad/s]; others are clamped',
            positive=True),
    Setting('max_lateral_acceleration', 3.0,
            'yaw rate references are clamped to this lateral acceleration, speed * yaw rate '
            '[m/s^2] (3 m/s^2: about 17 deg of lean)', positive=True),
)
BY_NAME = {s.name: s for s in SETTINGS}


def defaults():
    """Return the default settings (the paper's design) as a dict."""
    return {s.name: (list(s.default) if isinstance(s.default, list) else s.default)
            for s in SETTINGS}


def validate(values, source='<controller settings>'):
    """Return complete, checked settings; ParameterError names the file and the key."""
    unknown = sorted(str(k) for k in values if k not in BY_NAME)
    if unknown:
        raise ParameterError(f'{source}: {unknown[0]}: unknown controller setting (expected '
                             f'one of {", ".join(BY_NAME)})')
    out = defaults()
    for name, value in values.items():
        setting = BY_NAME[name]
        if name == 'mode':
            if value not in MODES:
                raise ParameterError(f'{source}: mode: expected one of {", ".join(MODES)}, '
                                     f'got {value!r}')
        elif isinstance(setting.default, bool):
            if not isinstance(value, bool):
                raise ParameterError(f'{source}: {name}: expected true or false, '
                                     f'got {value!r}')
        elif setting.length:
            if not isinstance(value, (list, tuple)) or len(value) != setting.length:
                raise ParameterError(f'{source}: {name}: expected a list of {setting.length} '
                                     f'numbers, got {value!r}')
            value = [check_number(v, source, name) for v in value]
        else:
            value = check_number(value, source, name)
        numbers = value if isinstance(value, list) else [value]
        if not isinstance(value, (bool, str)):
            if setting.positive and min(numbers) <= 0:
                raise ParameterError(f'{source}: {name}: must be positive, got {value!r}')
            if setting.minimum is not None and min(numbers) < setting.minimum:
                raise ParameterError(f'{source}: {name}: must be at least {setting.minimum}, '
                                     f'got {value!r}')
        out[name] = value
    low, high, points = out['schedule_speeds']
    if not (low < high and points >= 2 and float(points).is_integer()):
        raise ParameterError(f'{source}: schedule_speeds: expected [first, last, points] '
                             f'with first < last and a whole number of points >= 2, got '
                             f'{out["schedule_speeds"]!r}')
    if not out['speed_range'][0] < out['speed_range'][1]:
        raise ParameterError(f'{source}: speed_range: expected [low, high] with low < high, '
                             f'got {out["speed_range"]!r}')
    if not math.isfinite(out['rate']) or out['rate'] > 10000.0:
        raise ParameterError(f'{source}: rate: expected at most 10000 Hz, got {out["rate"]!r}')
    return out


def load(path):
    """Load and validate a controller settings file."""
    return validate(ros_parameters(read_yaml(path) or {}, path), source=path)
