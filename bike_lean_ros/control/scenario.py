"""
Scenarios: an initial state and timed reference steps in yaw rate and speed.

A scenario file (`config/scenarios/*.yaml`) in the paper's (benchmark) signs::

    duration: 8.0                      # [s]
    initial: {rear_wheel_rate: -21.3}  # states by name, missing ones zero
    steps:                             # each holds until the next; missing values carry on
      - {time: 0.0, yaw_rate: 0.0, rear_wheel_rate: -21.3}
      - {time: 1.0, yaw_rate: 0.2, speed: 7.0}

`yaw_rate` is in rad/s (positive turns right); each step gives the wheel either as
`rear_wheel_rate` [rad/s] (negative forward) or as `speed` [m/s], converted with
rear_wheel_rate = -speed / rR.
"""

from dataclasses import dataclass
import math

from bike_lean_ros import names
from bike_lean_ros.model.parameters import check_number, ParameterError, read_yaml

STEP_KEYS = ('time', 'yaw_rate', 'rear_wheel_rate', 'speed')


@dataclass
class Scenario:
    """Duration [s], initial state values by name, and steps (time, yaw rate, wheel rate)."""

    duration: float
    initial: dict
    steps: list
    source: str = '<scenario>'

    def reference(self, time):
        """Return the yaw-rate and rear-wheel-rate reference [rad/s] in force at `time` [s]."""
        current = self.steps[0]
        for step in self.steps:
            # A step at t applies from the tick at t on, despite rounding of k * dt.
            if step[0] <= time + 1e-9:
                current = step
            else:
                break
        return current[1], current[2]

    def step_times(self):
        """Return the times [s] at which the reference changes."""
        return [s[0] for s in self.steps]


def parse(data, rear_wheel_radius, source='<scenario>'):
    """Build a Scenario from a mapping; ParameterError names the file and the key."""
    if not isinstance(data, dict):
        raise ParameterError(f'{source}: expected a mapping with duration, initial and steps')
    unknown = sorted(set(data) - {'duration', 'initial', 'steps', 'description'})
    if unknown:
        raise ParameterError(f'{source}: {unknown[0]}: unknown key (expected duration, '
                             'initial, steps, description)')
    if 'duration' not in data:
        raise ParameterError(f'{source}: duration: missing')
    duration = check_number(data['duration'], source, 'duration')
    if duration <= 0:
        raise ParameterError(f'{source}: duration: must be positive, got {duration!r}')
    initial = data.get('initial') or {}
    if not isinstance(initial, dict):
        raise ParameterError(f'{source}: initial: expected a mapping of state names')
    for key, value in initial.items():
        if key not in names.FULL_STATE_INDEX:
            raise ParameterError(f'{source}: initial.{key}: unknown state (expected one of '
                                 f'{", ".join(names.FULL_STATES)})')
        initial[key] = check_number(value, source, f'initial.{key}')
    raw_steps = data.get('steps')
    if not isinstance(raw_steps, list) or not raw_steps:
        raise ParameterError(f'{source}: steps: expected a non-empty list of steps')
    yaw_rate = 0.0
    wheel = initial.get('rear_wheel_rate', 0.0)
    steps, last_time = [], -math.inf
    for i, step in enumerate(raw_steps):
        where = f'steps[{i}]'
        if not isinstance(step, dict):
            raise ParameterError(f'{source}: {where}: expected a mapping')
        bad = sorted(set(step) - set(STEP_KEYS))
        if bad:
            raise ParameterError(f'{source}: {where}.{bad[0]}: unknown key (expected '
                                 f'{", ".join(STEP_KEYS)})')
        if 'time' not in step:
            raise ParameterError(f'{source}: {where}.time: missing')
        time = check_number(step['time'], source, f'{where}.time')
        if time < 0 or time <= last_time:
            raise ParameterError(f'{source}: {where}.time: steps must start at or after 0 s '
                                 f'and increase, got {time!r} after {last_time!r}')
        if 'speed' in step and 'rear_wheel_rate' in step:
            raise ParameterError(f'{source}: {where}: give speed or rear_wheel_rate, not both')
        if 'yaw_rate' in step:
            yaw_rate = check_number(step['yaw_rate'], source, f'{where}.yaw_rate')
        if 'rear_wheel_rate' in step:
            wheel = check_number(step['rear_wheel_rate'], source, f'{where}.rear_wheel_rate')
        if 'speed' in step:
            speed = check_number(step['speed'], source, f'{where}.speed')
            if speed <= 0:
                raise ParameterError(f'{source}: {where}.speed: must be positive (forward), '
                                     f'got {speed!r}')
            wheel = -speed / rear_wheel_radius
        steps.append((time, yaw_rate, wheel))
        last_time = time
    if steps[0][0] > 0:
        steps.insert(0, (0.0, 0.0, initial.get('rear_wheel_rate', 0.0)))
    return Scenario(duration, initial, steps, source=str(source))


def load(path, rear_wheel_radius):
    """Load and validate a scenario file."""
    return parse(read_yaml(path), rear_wheel_radius, source=path)
