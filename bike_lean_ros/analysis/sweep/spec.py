"""
A sweep's spec file: its grid and Monte Carlo axes, checked, and the points they give.

A spec file (`config/sweeps/*.yaml`) names a grid and/or a seeded Monte Carlo over the
operating speed, the design speed, the controller mode, the scenario, the turn's yaw-rate
reference and the rider's parameters (the format: the package's docstring). Every bad key
or value is one SweepError naming the file and the key (exit 2); a spec's points are
counted before any is built. Sample k is the same draw at every grid point (common random
numbers: cells differ by their inputs only).
"""

from dataclasses import dataclass, field
import hashlib
import itertools
import json
import math
import pathlib

from bike_lean_ros.core import limits
from bike_lean_ros.core.errors import BadInput, quote, quote_text
from bike_lean_ros.model.parameters import check_number, check_range, ParameterError, \
    parse_yaml, read_text

MODES = ('lqr', 'lqi', 'scheduled')
TURN = 'turn'                       # the built-in scenario
TURN_SPEED = 7.0                    # [m/s] its speed without a speed axis (the paper's)
TURN_YAW_RATE = -0.2                # [rad/s] its reference without a yaw_rate axis (REP
#                                     103: the paper's right-hand turn)
TURN_DURATION = 8.0                 # [s] (the paper's run)
TURN_STEP_TIME = 1.0                # [s]
MAX_POINTS = 50_000                 # a sweep's points: about 1.5 h of this 2-core machine
MAX_AXIS_VALUES = 10_000            # values of one axis
MAX_UNCERTAINTY = 0.9               # relative: a mass or a hinge at 10 % of nominal at least
UNCERTAINTIES = ('rider_mass', 'hinge_height', 'rider_inertia')
GRID_AXES = ('speed', 'design_speed', 'mode', 'scenario', 'yaw_rate')
NUMERIC_AXES = ('speed', 'design_speed', 'yaw_rate')
TOP_KEYS = ('description', 'duration', 'grid', 'monte_carlo')
# Bounds of each numeric axis (a grid value or a Monte Carlo range): the project's limits.
AXIS_BOUNDS = {
    'speed': (limits.MIN_SPEED, limits.MAX_SPEED, 'm/s'),
    'design_speed': (limits.MIN_DESIGN_SPEED, limits.MAX_SPEED, 'm/s'),
    'yaw_rate': (-limits.MAX_YAW_RATE, limits.MAX_YAW_RATE, 'rad/s'),
}


class SweepError(BadInput):
    """A spec, an option or an output directory that cannot be used; exit 2."""


@dataclass(frozen=True)
class Point:
    """The inputs of one run (None: not an input of this run, e.g. scheduled's design speed)."""

    speed: float
    design_speed: float
    mode: str
    scenario: str
    yaw_rate: float
    sample: int = 0
    rider_mass: float = 1.0         # scale factors of the nominal values
    hinge_height: float = 1.0
    rider_inertia: float = 1.0

    @property
    def key(self):
        """Return a stable id of the inputs (12 hex digits), the same in every sweep."""
        text = json.dumps([repr(v) for v in self.__dict__.values()])
        return hashlib.sha1(text.encode()).hexdigest()[:12]


@dataclass
class Spec:
    """A checked sweep spec: its points and what every run shares."""

    source: str
    description: str
    duration: float                 # [s] None: each scenario's own
    points: list
    scenarios: dict                 # label -> scenario data (a mapping, scenario.parse's)
    uncertainties: dict = field(default_factory=dict)
    sha256: str = ''


def _values(value, source, key, bounds):
    """Return the values of a numeric axis: a number, a list, or {from, to, step}."""
    low, high, unit = bounds
    if isinstance(value, dict):
        return _stepped(value, source, key, bounds)
    items = _items(value, source, key)
    return [check_range(v, source, f'{key}[{i}]', low, high, unit) for i, v in enumerate(items)]


def _stepped(value, source, key, bounds):
    """Return the values of a numeric axis given as {from, to, step}."""
    low, high, unit = bounds
    _mapping(value, source, key, ('from', 'to', 'step'))
    for part in ('from', 'to', 'step'):
        if part not in value:
            raise SweepError(f'{source}: {key}.{part}: missing')
    first = check_range(value['from'], source, f'{key}.from', low, high, unit)
    last = check_range(value['to'], source, f'{key}.to', low, high, unit)
    step = check_number(value['step'], source, f'{key}.step')
    if step <= 0:
        raise SweepError(f'{source}: {key}.step: must be positive, got {step:g}')
    if last < first:
        raise SweepError(f'{source}: {key}: to ({last:g}) is below from ({first:g})')
    count = math.floor((last - first) / step * (1 + 1e-12) + 1e-9) + 1
    if count > MAX_AXIS_VALUES:
        raise SweepError(f'{source}: {key}: {count:.6g} values; an axis has at most '
                         f'{MAX_AXIS_VALUES}')
    return [round(first + i * step, 12) for i in range(count)]


def _items(value, source, key):
    """Return the entries of an axis given as one value or a list (1..MAX_AXIS_VALUES)."""
    items = value if isinstance(value, list) else [value]
    if not items:
        raise SweepError(f'{source}: {key}: expected at least one value')
    if len(items) > MAX_AXIS_VALUES:
        raise SweepError(f'{source}: {key}: {len(items)} values; an axis has at most '
                         f'{MAX_AXIS_VALUES}')
    return items


def _choices(value, source, key, allowed=None):
    """Return the string values of a mode or scenario axis (one string or a list)."""
    items = _items(value, source, key)
    for i, item in enumerate(items):
        if not isinstance(item, str) or not item:
            raise SweepError(f'{source}: {key}[{i}]: expected a name, got {quote(item)}')
        if allowed is not None and item not in allowed:
            raise SweepError(f'{source}: {key}[{i}]: expected one of {", ".join(allowed)}, '
                             f'got {quote(item)}')
    return list(dict.fromkeys(items))


def _range(value, source, key, bounds):
    """Return a Monte Carlo range [low, high] of a numeric axis."""
    low, high, unit = bounds
    if not isinstance(value, list) or len(value) != 2:
        raise SweepError(f'{source}: {key}: expected a range [low, high], got {quote(value)}')
    first = check_range(value[0], source, f'{key}[0]', low, high, unit)
    last = check_range(value[1], source, f'{key}[1]', low, high, unit)
    if last < first:
        raise SweepError(f'{source}: {key}: {last:g} is below {first:g}')
    return first, last


def _mapping(data, source, key, allowed):
    """Return a section's mapping ({} if absent); SweepError if not one or a key unknown."""
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise SweepError(f'{source}: {key}: expected a mapping, got {quote(data)}')
    _refuse_unknown(data, allowed, source, f'{key}.')
    return data


def _refuse_unknown(data, allowed, source, prefix=''):
    """Raise SweepError naming the first key of `data` not `allowed` (`prefix`: its path)."""
    unknown = sorted(str(k) for k in set(data) - set(allowed))
    if unknown:
        raise SweepError(f'{source}: {prefix}{quote_text(unknown[0], 80)}: unknown key '
                         f'(expected {", ".join(allowed)})')


def _scenario_data(label, spec_dir, source, key):
    """Return (label, the scenario file's mapping) of a scenario axis entry."""
    if label == TURN:
        return label, None
    path = pathlib.Path(label)
    if not path.is_absolute():
        path = spec_dir / path
    try:
        data = parse_yaml(read_text(path), path)
    except ParameterError as error:
        raise SweepError(f'{source}: {key}: {error}') from None
    return label, data


def load_spec(path, settings, rear_wheel_radius):
    """
    Read and check a spec file; return its Spec with every point (SweepError if unusable).

    `settings`: the validated controller settings (the defaults of mode and design speed,
    the rate that bounds the ticks of a run); `rear_wheel_radius` [m] checks the scenarios.
    """
    source = str(path)
    text = read_text(path)
    description, duration, grid, carlo = _sections(parse_yaml(text, pathlib.Path(path)),
                                                   source)
    axes = _axes(grid, source, 'grid', _values)
    draws = _axes(carlo, source, 'monte_carlo', _range)
    uncertainties = {key: check_range(carlo[key], source, f'monte_carlo.{key}', 0.0,
                                      MAX_UNCERTAINTY) for key in UNCERTAINTIES if key in carlo}
    samples, seed = _samples_and_seed(carlo, source)
    # Count before building anything: a spec of 10^12 points is refused at once.
    count = samples
    for values in axes.values():
        count *= len(values)
    if count > MAX_POINTS:
        raise SweepError(f'{source}: {count:.6g} points (grid x samples); a sweep has at most '
                         f'{MAX_POINTS}')
    scenario_files = _scenario_files(path, axes, draws, source, rear_wheel_radius)
    _check_duration(duration, scenario_files, settings['rate'], source)
    points = _points(axes, draws, uncertainties, samples, seed, settings)
    return Spec(source, description, duration, points, scenario_files, uncertainties,
                hashlib.sha256(text.encode()).hexdigest())


def _sections(data, source):
    """Return (description, duration, grid, monte_carlo) of a spec file's mapping."""
    if not isinstance(data, dict):
        raise SweepError(f'{source}: expected a mapping with {", ".join(TOP_KEYS)}')
    _refuse_unknown(data, TOP_KEYS, source)
    if 'grid' not in data and 'monte_carlo' not in data:
        raise SweepError(f'{source}: grid: missing (a spec needs a grid, a monte_carlo or '
                         'both)')
    description = data.get('description', '')
    if not isinstance(description, str):
        raise SweepError(f'{source}: description: expected text, got {quote(description)}')
    duration = None
    if 'duration' in data:
        duration = check_range(data['duration'], source, 'duration', 0.0,
                               limits.MAX_DURATION, 's', low_open=True)
    grid = _mapping(data.get('grid'), source, 'grid', GRID_AXES)
    carlo = _mapping(data.get('monte_carlo'), source, 'monte_carlo',
                     ('samples', 'seed') + UNCERTAINTIES + GRID_AXES)
    if 'monte_carlo' in data and 'samples' not in carlo:
        raise SweepError(f'{source}: monte_carlo.samples: missing')
    both = [k for k in GRID_AXES if k in grid and k in carlo]
    if both:
        raise SweepError(f'{source}: monte_carlo.{both[0]}: also in grid; an axis is either '
                         'gridded or drawn')
    return description, duration, grid, carlo


def _axes(section, source, name, numeric):
    """
    Return the axes of a grid or a monte_carlo section (axis -> its values or its range).

    `numeric(value, source, key, bounds)` reads a numeric axis: `_values` for a grid,
    `_range` for a draw; a mode or a scenario axis is a list of names in both.
    """
    axes = {}
    for key in NUMERIC_AXES:
        if key in section:
            axes[key] = numeric(section[key], source, f'{name}.{key}', AXIS_BOUNDS[key])
    for key, allowed in (('mode', MODES), ('scenario', None)):
        if key in section:
            axes[key] = _choices(section[key], source, f'{name}.{key}', allowed)
    return axes


def _samples_and_seed(carlo, source):
    """Return (samples, seed) of a monte_carlo section; (1, 0) without one."""
    if not carlo:
        return 1, 0
    samples = carlo['samples']
    if isinstance(samples, bool) or not isinstance(samples, int) or not \
            1 <= samples <= MAX_POINTS:
        raise SweepError(f'{source}: monte_carlo.samples: expected a whole number in '
                         f'[1, {MAX_POINTS}], got {quote(samples)}')
    seed = carlo.get('seed', 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2 ** 63:
        raise SweepError(f'{source}: monte_carlo.seed: expected a whole number in '
                         f'[0, 2^63), got {quote(seed)}')
    return samples, seed


def _scenario_files(path, axes, draws, source, rear_wheel_radius):
    """Return label -> scenario file data (None: the built-in turn) of every scenario named."""
    from bike_lean_ros.control import scenario as scenarios
    spec_dir = pathlib.Path(path).resolve().parent
    labels = set(axes.get('scenario', [])) | set(draws.get('scenario', []))
    scenario_files = {}
    for label in sorted(labels or {TURN}):
        where = 'grid.scenario' if label in axes.get('scenario', []) else 'monte_carlo.scenario'
        name, scenario_data = _scenario_data(label, spec_dir, source, where)
        if scenario_data is not None:
            # Checked here, once, with the scenario module's own bounds.
            try:
                scenarios.parse(scenario_data, rear_wheel_radius, source=label)
            except ParameterError as error:
                raise SweepError(f'{source}: {where}: {error}') from None
        scenario_files[name] = scenario_data
    return scenario_files


def _check_duration(duration, scenario_files, rate, source):
    """Refuse a run longer than limits.MAX_TICKS, or a duration of a part of a period."""
    longest = duration or max([TURN_DURATION] + [
        float(d['duration']) for d in scenario_files.values() if d is not None])
    if longest * rate > limits.MAX_TICKS:
        raise SweepError(f'{source}: duration: {longest:g} s at {rate:g} Hz is '
                         f'{longest * rate:.6g} periods; a run has at most {limits.MAX_TICKS}')
    if duration is not None and abs(duration * rate - round(duration * rate)) > 1e-9 * max(
            1.0, duration * rate):
        raise SweepError(f'{source}: duration: {duration:g} s is not a whole number of '
                         f'control periods of {1 / rate:g} s')


def _points(axes, draws, uncertainties, samples, seed, settings):
    """Every point of the grid times the samples, without duplicates, in a stable order."""
    import numpy as np
    defaults = {'speed': [None], 'design_speed': [settings['design_speed']],
                'mode': [settings['mode']], 'scenario': [TURN], 'yaw_rate': [TURN_YAW_RATE]}
    grid = [axes.get(k, defaults[k]) for k in GRID_AXES]
    draws_of_sample = []
    for k in range(samples):
        # One generator per sample: sample k is the same draw at every grid point.
        rng = np.random.default_rng([seed, k])
        drawn = {}
        for key in GRID_AXES:
            if key in draws:
                options = draws[key]
                drawn[key] = (float(rng.uniform(*options)) if key in AXIS_BOUNDS
                              else options[int(rng.integers(len(options)))])
        for key in UNCERTAINTIES:
            # Always drawn, in one order: adding an uncertainty leaves the others' draws.
            u = float(rng.uniform(-1.0, 1.0))
            drawn[key] = 1.0 + u * uncertainties.get(key, 0.0)
        draws_of_sample.append(drawn)
    seen, points = set(), []
    for values in itertools.product(*grid):
        for k, drawn in enumerate(draws_of_sample):
            inputs = dict(zip(GRID_AXES, values))
            inputs.update({key: drawn[key] for key in GRID_AXES if key in drawn})
            if inputs['mode'] == 'scheduled':
                inputs['design_speed'] = None       # its gains come from the schedule
            if inputs['scenario'] != TURN:
                inputs['yaw_rate'] = None           # the file's own references
            point = Point(sample=k if samples > 1 else 0,
                          **{key: drawn[key] for key in UNCERTAINTIES}, **inputs)
            if point not in seen:
                seen.add(point)
                points.append(point)
    return points
