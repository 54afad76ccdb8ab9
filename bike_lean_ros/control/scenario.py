"""
Scenarios: an initial state and timed reference steps in yaw rate and speed.

A scenario file (`config/scenarios/*.yaml`) says its sign convention, REP 103 as the
topics' (a positive yaw rate turns left, a positive rear wheel rate rolls forward)::

    signs: rep103                      # or benchmark: the paper's (positive turns right)
    duration: 8.0                      # [s]
    initial: {speed: 6.39}             # states by name (or speed [m/s]), missing ones zero
    steps:                             # each holds until the next; missing values carry on
      - {time: 0.0, yaw_rate: 0.0, rear_wheel_rate: 21.3}
      - {time: 1.0, yaw_rate: -0.2, speed: 7.0}

`yaw_rate` is in rad/s; the wheel is given either as `rear_wheel_rate` [rad/s] or as
`speed` [m/s] (forward, the same in both conventions), rear_wheel_rate = speed / rR in
REP 103. `signs` is required: a file without it may be in either convention (the files of
earlier versions were in the benchmark's), and read in the wrong one it would turn the
other way without a word; the refusal says how to convert. Every value is converted to the
model's (benchmark) signs here, through `core.conventions`: a `Scenario` holds model signs.

Bounds (the same for the command line and the ROS nodes, which load scenarios here): a
duration in (0, 3600] s, at most 10000 steps at times in [0, 3600] s, |yaw_rate| <= 10
rad/s, speeds (and |rear_wheel_rate| * rR) in [0.1, 30] m/s; the initial state within
INITIAL_BOUNDS. Each error states the bound.
"""

import bisect
from dataclasses import dataclass, field
import math

from bike_lean_ros.control.config import MAX_DURATION, MAX_SPEED, MAX_YAW_RATE, MIN_SPEED
from bike_lean_ros.core import conventions, names
from bike_lean_ros.core.errors import quote, quote_text
from bike_lean_ros.model.parameters import check_number, check_range, ParameterError, \
    read_yaml

STEP_KEYS = ('time', 'yaw_rate', 'rear_wheel_rate', 'speed')
TOP_KEYS = ('signs', 'duration', 'initial', 'steps', 'description')
MAX_STEPS = 10_000
# Largest |value| of each initial state (SI units); the rear wheel rate is bounded by
# MAX_SPEED through the wheel radius. Angles past the fall limit (60 deg) are accepted: the
# run then reports the fall at t = 0.
INITIAL_BOUNDS = {
    'lean': (math.pi, 'rad'), 'steer': (math.pi, 'rad'), 'rider_lean': (math.pi, 'rad'),
    'lean_rate': (100.0, 'rad/s'), 'steer_rate': (100.0, 'rad/s'),
    'rider_lean_rate': (100.0, 'rad/s'),
    'x': (1e6, 'm'), 'y': (1e6, 'm'), 'yaw': (1e6, 'rad'),
    'rear_wheel_angle': (1e6, 'rad'), 'front_wheel_angle': (1e6, 'rad'),
}


def check_wheel_rate(value, rear_wheel_radius, source, key):
    """Return a rear wheel rate [rad/s] whose speed |rate| * rR is at most MAX_SPEED."""
    rate = check_number(value, source, key)
    limit = MAX_SPEED / rear_wheel_radius
    if abs(rate) > limit:
        raise ParameterError(f'{source}: {key}: must be within +-{limit:.6g} rad/s '
                             f'({MAX_SPEED:g} m/s at rR = {rear_wheel_radius:g} m), '
                             f'got {rate:g}')
    return rate


def check_initial(values, rear_wheel_radius, source, prefix='initial.',
                  signs=conventions.REP103):
    """
    Return {state name: float, model signs} of a mapping of initial states in `signs`.

    Each within its bound; `speed` [m/s] stands for the rear wheel rate of that speed.
    """
    if not isinstance(values, dict):
        raise ParameterError(f'{source}: {prefix.rstrip(".")}: expected a mapping of state '
                             f'names, got {quote(values)}')
    if 'speed' in values and 'rear_wheel_rate' in values:
        raise ParameterError(f'{source}: {prefix.rstrip(".")}: give speed or '
                             'rear_wheel_rate, not both')
    out = {}
    for key, value in values.items():
        where = f'{prefix}{quote_text(key, 80)}'
        if key == 'speed':
            out['rear_wheel_rate'] = conventions.speed_to_rear_wheel_rate(
                _check_speed(value, source, where), rear_wheel_radius)
            continue
        if key not in names.FULL_STATE_INDEX:
            raise ParameterError(f'{source}: {where}: unknown state (expected speed or one '
                                 f'of {", ".join(names.FULL_STATES)})')
        if key == 'rear_wheel_rate':
            value = check_wheel_rate(value, rear_wheel_radius, source, where)
        else:
            bound, unit = INITIAL_BOUNDS[key]
            value = check_range(value, source, where, -bound, bound, unit)
        out[key] = conventions.model_value(key, value, signs)
    return out


def _check_speed(value, source, where):
    """Return a forward speed [m/s] within [MIN_SPEED, MAX_SPEED]."""
    speed = check_number(value, source, where)
    if speed <= 0:
        raise ParameterError(f'{source}: {where}: must be positive (forward), got {speed!r}')
    return check_range(speed, source, where, MIN_SPEED, MAX_SPEED, 'm/s')


def check_signs(data, source):
    """Return the `signs` of a scenario mapping (REP103 or BENCHMARK); refuse a missing one."""
    if 'signs' not in data:
        raise ParameterError(
            f'{source}: signs: missing; add `signs: rep103` (positive yaw rate turns left, '
            'positive rear_wheel_rate rolls forward, as the topics), or `signs: benchmark` '
            "to read a file written in the paper's signs as it is (to convert one to "
            'rep103, negate its yaw_rate, rear_wheel_rate, steer, steer_rate, y, yaw and '
            'wheel angles; docs/driving.md)')
    signs = data['signs']
    if signs not in conventions.SIGNS:
        raise ParameterError(f'{source}: signs: expected {" or ".join(conventions.SIGNS)}, '
                             f'got {quote(signs)}')
    return signs


@dataclass
class Scenario:
    """Duration [s], initial state values by name, and steps (time, yaw rate, wheel rate)."""

    duration: float
    initial: dict
    steps: list
    source: str = '<scenario>'
    _times: list = field(default=None, init=False, repr=False, compare=False)

    def reference(self, time):
        """Return the yaw-rate and rear-wheel-rate reference [rad/s] in force at `time` [s]."""
        if self._times is None or len(self._times) != len(self.steps):
            self._times = [s[0] for s in self.steps]
        # A step at t applies from the tick at t on, despite rounding of k * dt.
        i = bisect.bisect_right(self._times, time + 1e-9) - 1
        current = self.steps[max(i, 0)]
        return current[1], current[2]

    def rep103_reference(self, time, rear_wheel_radius):
        """
        Return the reference at `time` [s] as the nodes send it: REP 103 yaw rate, speed.

        (yaw rate [rad/s], positive turns left; speed [m/s]): what the reference node
        publishes and the controller shapes (`control.references`), and what the ROS-free
        loop shapes in its place.
        """
        yaw_rate, wheel = self.reference(time)
        return (conventions.YAW_SIGN * yaw_rate,
                conventions.rear_wheel_rate_to_speed(wheel, rear_wheel_radius))

    def step_times(self):
        """Return the times [s] at which the reference changes."""
        return [s[0] for s in self.steps]


def parse(data, rear_wheel_radius, source='<scenario>'):
    """Build a Scenario from a mapping; ParameterError names the file and the key."""
    if not isinstance(data, dict):
        raise ParameterError(f'{source}: expected a mapping with duration, initial and steps')
    unknown = sorted(str(key) for key in set(data) - set(TOP_KEYS))
    if unknown:
        raise ParameterError(f'{source}: {quote_text(unknown[0], 80)}: unknown key '
                             f'(expected {", ".join(TOP_KEYS)})')
    signs = check_signs(data, source)
    if not isinstance(data.get('description', ''), str):
        raise ParameterError(f'{source}: description: expected text, got '
                             f'{quote(data["description"])}')
    if 'duration' not in data:
        raise ParameterError(f'{source}: duration: missing')
    duration = check_number(data['duration'], source, 'duration')
    if duration <= 0:
        raise ParameterError(f'{source}: duration: must be positive, got {duration!r}')
    duration = check_range(duration, source, 'duration', 0.0, MAX_DURATION, 's', low_open=True)
    initial = data.get('initial') or {}
    if not isinstance(initial, dict):
        raise ParameterError(f'{source}: initial: expected a mapping of state names')
    initial = check_initial(initial, rear_wheel_radius, source, signs=signs)
    raw_steps = data.get('steps')
    if not isinstance(raw_steps, list) or not raw_steps:
        raise ParameterError(f'{source}: steps: expected a non-empty list of steps')
    if len(raw_steps) > MAX_STEPS:
        raise ParameterError(f'{source}: steps: at most {MAX_STEPS} steps, got '
                             f'{len(raw_steps)}')
    yaw_rate = 0.0
    wheel = initial.get('rear_wheel_rate', 0.0)
    steps, last_time = [], -math.inf
    for i, step in enumerate(raw_steps):
        time, yaw_rate, wheel = _parse_step(step, f'steps[{i}]', last_time, yaw_rate, wheel,
                                            rear_wheel_radius, (source, signs))
        steps.append((time, yaw_rate, wheel))
        last_time = time
    if steps[0][0] > 0:
        steps.insert(0, (0.0, 0.0, initial.get('rear_wheel_rate', 0.0)))
    return Scenario(duration, initial, steps, source=str(source))


def _parse_step(step, where, last_time, yaw_rate, wheel, rear_wheel_radius, file):
    """Return (time, yaw rate, rear wheel rate) of one step, model signs; omitted ones hold."""
    source, signs = file
    if not isinstance(step, dict):
        raise ParameterError(f'{source}: {where}: expected a mapping')
    bad = sorted(str(k) for k in set(step) - set(STEP_KEYS))
    if bad:
        raise ParameterError(f'{source}: {where}.{quote_text(bad[0], 80)}: '
                             f'unknown key (expected {", ".join(STEP_KEYS)})')
    if 'time' not in step:
        raise ParameterError(f'{source}: {where}.time: missing')
    time = check_number(step['time'], source, f'{where}.time')
    if time < 0 or time <= last_time:
        raise ParameterError(f'{source}: {where}.time: steps must start at or after 0 s '
                             f'and increase, got {time!r} after {last_time!r}')
    time = check_range(time, source, f'{where}.time', 0.0, MAX_DURATION, 's')
    if 'speed' in step and 'rear_wheel_rate' in step:
        raise ParameterError(f'{source}: {where}: give speed or rear_wheel_rate, not both')
    if 'yaw_rate' in step:
        yaw_rate = conventions.model_value('yaw_rate', check_range(
            step['yaw_rate'], source, f'{where}.yaw_rate', -MAX_YAW_RATE, MAX_YAW_RATE,
            'rad/s'), signs)
    if 'rear_wheel_rate' in step:
        wheel = conventions.model_value('rear_wheel_rate', check_wheel_rate(
            step['rear_wheel_rate'], rear_wheel_radius, source, f'{where}.rear_wheel_rate'),
            signs)
    if 'speed' in step:
        speed = _check_speed(step['speed'], source, f'{where}.speed')
        wheel = conventions.speed_to_rear_wheel_rate(speed, rear_wheel_radius)
    return time, yaw_rate, wheel


def document(play):
    """Return the mapping of a Scenario as a `signs: rep103` file holds it (`parse` inverts)."""
    rep103 = conventions.rep103_value
    return {'signs': conventions.REP103, 'duration': play.duration,
            'initial': {name: rep103(name, value) for name, value in play.initial.items()},
            'steps': [{'time': time, 'yaw_rate': rep103('yaw_rate', yaw),
                       'rear_wheel_rate': rep103('rear_wheel_rate', wheel)}
                      for time, yaw, wheel in play.steps]}


def load(path, rear_wheel_radius):
    """Load and validate a scenario file."""
    return parse(read_yaml(path), rear_wheel_radius, source=path)
