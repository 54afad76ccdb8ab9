"""
`bike-lean sweep SPEC.yaml --out DIR`: many ROS-free closed-loop runs on dask.distributed.

A spec file (`config/sweeps/*.yaml`) names a grid and/or a seeded Monte Carlo over the
operating speed, the design speed, the controller mode, the scenario, the turn's yaw-rate
reference and the rider's parameters::

    description: lqr and lqi over speed and design speed
    duration: 8.0                       # [s] each run (default: the scenario's)
    grid:                               # every combination of these
      speed: {from: 2.0, to: 10.0, step: 1.0}   # [m/s] or a list, or one number
      design_speed: [5.0, 7.0, 9.0]     # [m/s] (not an input of `scheduled`)
      mode: [lqr, lqi, scheduled]
      scenario: [turn]                  # `turn`, or a scenario file (relative to the spec)
      yaw_rate: [0.2]                   # [rad/s] the turn's reference (benchmark signs)
    monte_carlo:                        # `samples` draws at every grid point
      samples: 20
      seed: 1
      rider_mass: 0.2                   # +-20 % (uniform) on the upper body's mass mBR
      hinge_height: 0.2                 # +-20 % on the hinge height hR
      rider_inertia: 0.2                # +-20 % on the upper body's inertia tensor
      speed: [4.0, 9.0]                 # an axis drawn uniformly instead of gridded

Every point is one `sim.closed_loop` run (the loop the ROS graph reproduces in lockstep)
whose figures are those of `control.tracking` over every tick; it gives one row of
`sweep.csv`. The `turn` scenario rides upright at the operating speed and at 1 s steps the
yaw-rate reference to `yaw_rate` at the same speed; a scenario file keeps its own steps with
every speed scaled so that it starts at the operating speed (without a speed axis, at its
own). The controller is designed on the nominal bicycle (`--params`) and the uncertainty is
the plant's: the question is how robust the design is to the rider it did not know. The
split stays physical: the mass and the inertia tensor (all entries scaled by one factor:
positive definite, triangle inequality kept) of the upper body change alone; the hinge
moves with the upper body riding on it (its mass centre keeps its height above the hinge),
so the hinge stays between the ground and that mass centre. Sample k is the same draw at
every grid point (common random numbers: cells differ by their inputs only).

dask.distributed runs the points: a LocalCluster of `--workers` processes of one thread by
default, or the scheduler at `--scheduler ADDRESS` (whose workers need this package). The
CSV is appended as rows arrive, so that a sweep interrupted (Ctrl-C: exit 130) or killed
resumes where it was: points already in DIR/sweep.csv are not run again. A point that fails
(an exception in its run, a worker that died) is a row with its error, never a crashed
sweep. At the end: heat maps of the upright fraction and of the yaw-rate error over
operating speed x design speed (upright.png, yaw_rate_error.png) and summary.md.
"""

import csv
from dataclasses import dataclass, field
import hashlib
import itertools
import json
import math
import os
import pathlib
import sys
import threading
import time

from bike_lean_ros.core import limits
from bike_lean_ros.core.errors import BadInput, Interrupted, quote, quote_text
from bike_lean_ros.model.parameters import check_number, check_range, ParameterError, \
    parse_yaml, read_text

MODES = ('lqr', 'lqi', 'scheduled')
TURN = 'turn'                       # the built-in scenario
TURN_SPEED = 7.0                    # [m/s] its speed without a speed axis (the paper's)
TURN_YAW_RATE = 0.2                 # [rad/s] its reference without a yaw_rate axis
TURN_DURATION = 8.0                 # [s] (the paper's run)
TURN_STEP_TIME = 1.0                # [s]
MAX_POINTS = 50_000                 # a sweep's points: about 1.5 h of this 2-core machine
MAX_AXIS_VALUES = 10_000            # values of one axis
CONNECT_TIMEOUT = '10s'             # to a --scheduler
WORKER_CONFIG = {'distributed.worker.profile.enabled': False}
MAX_UNCERTAINTY = 0.9               # relative: a mass or a hinge at 10 % of nominal at least
UNCERTAINTIES = ('rider_mass', 'hinge_height', 'rider_inertia')
GRID_AXES = ('speed', 'design_speed', 'mode', 'scenario', 'yaw_rate')
CSV_NAME, SPEC_NAME, SUMMARY_NAME = 'sweep.csv', 'spec.json', 'summary.md'
FIGURES = ('upright.png', 'yaw_rate_error.png')
# The columns of sweep.csv, inputs first, then the results (names.column style units).
INPUT_COLUMNS = ('point', 'speed [m/s]', 'design_speed [m/s]', 'mode', 'scenario',
                 'yaw_rate [rad/s]', 'sample', 'rider_mass [kg]', 'hinge_height [m]',
                 'rider_inertia_scale')
RESULT_COLUMNS = ('upright', 'fall_time [s]', 'yaw_rate_error_rms [rad/s]',
                  'yaw_rate_error_final [rad/s]', 'peak_rider_lean_torque [N m]',
                  'peak_rear_wheel_torque [N m]', 'ticks', 'run_time [s]', 'error')
COLUMNS = INPUT_COLUMNS + RESULT_COLUMNS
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


# -- the spec ----------------------------------------------------------------------------------
def _values(value, source, key, bounds):
    """Return the values of a numeric axis: a number, a list, or {from, to, step}."""
    low, high, unit = bounds
    if isinstance(value, dict):
        unknown = sorted(str(k) for k in set(value) - {'from', 'to', 'step'})
        if unknown:
            raise SweepError(f'{source}: {key}.{quote_text(unknown[0], 80)}: unknown key '
                             '(expected from, to, step)')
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
    items = value if isinstance(value, list) else [value]
    if not items:
        raise SweepError(f'{source}: {key}: expected at least one value')
    if len(items) > MAX_AXIS_VALUES:
        raise SweepError(f'{source}: {key}: {len(items)} values; an axis has at most '
                         f'{MAX_AXIS_VALUES}')
    return [check_range(v, source, f'{key}[{i}]', low, high, unit) for i, v in enumerate(items)]


def _choices(value, source, key, allowed=None):
    """Return the string values of a mode or scenario axis (one string or a list)."""
    items = value if isinstance(value, list) else [value]
    if not items:
        raise SweepError(f'{source}: {key}: expected at least one value')
    if len(items) > MAX_AXIS_VALUES:
        raise SweepError(f'{source}: {key}: {len(items)} values; an axis has at most '
                         f'{MAX_AXIS_VALUES}')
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
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise SweepError(f'{source}: {key}: expected a mapping, got {quote(data)}')
    unknown = sorted(str(k) for k in set(data) - set(allowed))
    if unknown:
        raise SweepError(f'{source}: {key}.{quote_text(unknown[0], 80)}: unknown key '
                         f'(expected {", ".join(allowed)})')
    return data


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
    from bike_lean_ros.control import scenario as scenarios
    source = str(path)
    text = read_text(path)
    data = parse_yaml(text, pathlib.Path(path))
    top = ('description', 'duration', 'grid', 'monte_carlo')
    if not isinstance(data, dict):
        raise SweepError(f'{source}: expected a mapping with {", ".join(top)}')
    unknown = sorted(str(k) for k in set(data) - set(top))
    if unknown:
        raise SweepError(f'{source}: {quote_text(unknown[0], 80)}: unknown key (expected '
                         f'{", ".join(top)})')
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

    axes = {}
    for key in ('speed', 'design_speed', 'yaw_rate'):
        if key in grid:
            axes[key] = _values(grid[key], source, f'grid.{key}', AXIS_BOUNDS[key])
    if 'mode' in grid:
        axes['mode'] = _choices(grid['mode'], source, 'grid.mode', MODES)
    if 'scenario' in grid:
        axes['scenario'] = _choices(grid['scenario'], source, 'grid.scenario')
    draws = {}
    for key in ('speed', 'design_speed', 'yaw_rate'):
        if key in carlo:
            draws[key] = _range(carlo[key], source, f'monte_carlo.{key}', AXIS_BOUNDS[key])
    if 'mode' in carlo:
        draws['mode'] = _choices(carlo['mode'], source, 'monte_carlo.mode', MODES)
    if 'scenario' in carlo:
        draws['scenario'] = _choices(carlo['scenario'], source, 'monte_carlo.scenario')
    uncertainties = {key: check_range(carlo[key], source, f'monte_carlo.{key}', 0.0,
                                      MAX_UNCERTAINTY) for key in UNCERTAINTIES if key in carlo}
    samples, seed = 1, 0
    if carlo:
        samples = carlo['samples']
        if isinstance(samples, bool) or not isinstance(samples, int) or not \
                1 <= samples <= MAX_POINTS:
            raise SweepError(f'{source}: monte_carlo.samples: expected a whole number in '
                             f'[1, {MAX_POINTS}], got {quote(samples)}')
        seed = carlo.get('seed', 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2 ** 63:
            raise SweepError(f'{source}: monte_carlo.seed: expected a whole number in '
                             f'[0, 2^63), got {quote(seed)}')

    # Count before building anything: a spec of 10^12 points is refused at once.
    count = samples
    for values in axes.values():
        count *= len(values)
    if count > MAX_POINTS:
        raise SweepError(f'{source}: {count:.6g} points (grid x samples); a sweep has at most '
                         f'{MAX_POINTS}')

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

    rate = settings['rate']
    longest = duration or max([TURN_DURATION] + [
        float(d['duration']) for d in scenario_files.values() if d is not None])
    if longest * rate > limits.MAX_TICKS:
        raise SweepError(f'{source}: duration: {longest:g} s at {rate:g} Hz is '
                         f'{longest * rate:.6g} periods; a run has at most {limits.MAX_TICKS}')
    if duration is not None and abs(duration * rate - round(duration * rate)) > 1e-9 * max(
            1.0, duration * rate):
        raise SweepError(f'{source}: duration: {duration:g} s is not a whole number of '
                         f'control periods of {1 / rate:g} s')

    points = _points(axes, draws, uncertainties, samples, seed, settings)
    return Spec(source, description, duration, points, scenario_files, uncertainties,
                hashlib.sha256(text.encode()).hexdigest())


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


# -- one run -----------------------------------------------------------------------------------
def perturbed(values, rider_mass=1.0, hinge_height=1.0, rider_inertia=1.0):
    """
    Return bicycle parameter values with the rider's upper body (BR) scaled.

    `rider_mass` scales mBR; `rider_inertia` every entry of BR's inertia tensor (one factor:
    it stays positive definite and within the triangle inequality); `hinge_height` scales hR
    and moves BR's mass centre by as much, the upper body riding on the hinge, so that the
    hinge stays between the ground and that mass centre. Benchmark axes: z down, so the
    mass centre's height is -zBR.
    """
    out = dict(values)
    out['mBR'] = values['mBR'] * rider_mass
    for key in ('IBRxx', 'IBRyy', 'IBRzz', 'IBRxz'):
        out[key] = values[key] * rider_inertia
    out['hR'] = values['hR'] * hinge_height
    out['zBR'] = values['zBR'] - (out['hR'] - values['hR'])
    return out


def scenario_of(point, data, rear_wheel_radius, duration=None):
    """Return the Scenario of a point: the built-in turn, or a file's scaled to its speed."""
    from bike_lean_ros.control import scenario as scenarios
    if point.scenario == TURN:
        speed = TURN_SPEED if point.speed is None else point.speed
        data = {'duration': TURN_DURATION if duration is None else duration,
                'initial': {'rear_wheel_rate': -speed / rear_wheel_radius},
                'steps': [{'time': 0.0, 'yaw_rate': 0.0, 'speed': speed},
                          {'time': TURN_STEP_TIME, 'yaw_rate': point.yaw_rate}]}
        return scenarios.parse(data, rear_wheel_radius, source=TURN)
    play = scenarios.parse(data, rear_wheel_radius, source=point.scenario)
    if duration is not None:
        play.duration = duration
    if point.speed is not None:
        start = play.initial.get('rear_wheel_rate') or play.steps[0][2]
        if not start:
            raise ValueError(f'{point.scenario}: starts at rest; no speed to scale')
        scale = -point.speed / rear_wheel_radius / start
        play.initial = dict(play.initial, rear_wheel_rate=start * scale)
        play.steps = [(t, yaw, wheel * scale) for t, yaw, wheel in play.steps]
    return play


def scenario_speed(point, data, rear_wheel_radius):
    """Return the operating speed [m/s] of a point (a file's own initial speed if none)."""
    if point.speed is not None:
        return point.speed
    if point.scenario == TURN:
        return TURN_SPEED
    play = scenario_of(point, data, rear_wheel_radius)
    return -(play.initial.get('rear_wheel_rate') or play.steps[0][2]) * rear_wheel_radius


_local = threading.local()     # per worker thread: the nominal model and its controllers


def _controller(context, point):
    """Return the controller of a point, designed once per worker thread (nominal bicycle)."""
    from bike_lean_ros.control import modes
    from bike_lean_ros.model.bicycle import Bicycle
    from bike_lean_ros.model.parameters import BicycleParameters
    cache = getattr(_local, 'cache', None)
    if cache is None or cache['id'] != context['id']:
        nominal = Bicycle(BicycleParameters(context['parameters'], source='--params'))
        cache = _local.cache = {'id': context['id'], 'nominal': nominal, 'controllers': {}}
    key = (point.mode, point.design_speed)
    if key not in cache['controllers']:
        settings = dict(context['settings'], mode=point.mode)
        if point.design_speed is not None:
            settings['design_speed'] = point.design_speed
        cache['controllers'][key] = modes.build(cache['nominal'], settings)
    return cache['controllers'][key]


def run_point(point, context):
    """
    Run one point; return its row (a dict of COLUMNS). Never raises for the run itself.

    `context`: {'id', 'parameters' (nominal values), 'settings' (controller), 'scenarios'
    (label -> file data), 'duration'}. An exception in the run is the row's error; a run
    whose integration failed is fallen and carries the integrator's message.
    """
    from bike_lean_ros import sim
    from bike_lean_ros.control.tracking import Tracking
    from bike_lean_ros.model.bicycle import Bicycle
    from bike_lean_ros.model.parameters import BicycleParameters
    values = context['parameters']
    row = inputs_row(point, values, context)
    started = time.perf_counter()
    try:
        controller = _controller(context, point)
        plant_values = perturbed(values, point.rider_mass, point.hinge_height,
                                 point.rider_inertia)
        model = Bicycle(BicycleParameters(plant_values, source=f'point {point.key}'))
        play = scenario_of(point, context['scenarios'].get(point.scenario), values['rR'],
                           context['duration'])
        tracking = Tracking()
        index = [sim.CSV_COLUMNS.index(name) for name in (
            'yaw_rate', 'rear_wheel_rate', 'yaw_rate_ref', 'rear_wheel_rate_ref',
            'rider_lean_torque', 'rear_wheel_torque')]
        iy, iw, iyr, iwr, it0, it1 = index

        def take(r):
            tracking.update(r[iy], r[iw], (r[iyr], r[iwr]), (r[it0], r[it1]))
        result = sim.closed_loop(model, controller, play, context['settings']['rate'],
                                 on_row=take, keep_rows=False)
    except Exception as error:     # a failing point is a row, never a crashed sweep
        row.update({'error': f'{type(error).__name__}: {" ".join(str(error).split())}'[:400],
                    'run_time [s]': time.perf_counter() - started})
        return row
    row.update({
        'upright': int(not result.fallen),
        'fall_time [s]': math.nan if result.fall_time is None else result.fall_time,
        'yaw_rate_error_rms [rad/s]': tracking.rms_yaw_rate_error,
        'yaw_rate_error_final [rad/s]': tracking.final_yaw_rate_error,
        'peak_rider_lean_torque [N m]': tracking.peak_rider_lean_torque,
        'peak_rear_wheel_torque [N m]': tracking.peak_rear_wheel_torque,
        'ticks': tracking.ticks,
        'run_time [s]': time.perf_counter() - started,
        'error': result.failure or '',
    })
    return row


def inputs_row(point, values, context):
    """Return the input columns of a point's row (results empty)."""
    data = context['scenarios'].get(point.scenario)
    try:
        speed = scenario_speed(point, data, values['rR'])
    except (ValueError, BadInput):
        speed = math.nan
    row = dict.fromkeys(COLUMNS, '')
    row.update({
        'point': point.key, 'speed [m/s]': speed,
        'design_speed [m/s]': '' if point.design_speed is None else point.design_speed,
        'mode': point.mode, 'scenario': point.scenario,
        'yaw_rate [rad/s]': '' if point.yaw_rate is None else point.yaw_rate,
        'sample': point.sample, 'rider_mass [kg]': values['mBR'] * point.rider_mass,
        'hinge_height [m]': values['hR'] * point.hinge_height,
        'rider_inertia_scale': point.rider_inertia,
    })
    return row


def failed_row(point, values, context, message):
    """Return the row of a point whose task failed outside the run (a worker that died)."""
    row = inputs_row(point, values, context)
    row['error'] = quote_text(' '.join(message.split()), 400)
    return row


# -- the output directory ----------------------------------------------------------------------
def _cell(value):
    if isinstance(value, float):
        return '' if math.isnan(value) else '%.12g' % value
    return str(value)


def read_rows(path):
    """Return the complete rows of a sweep.csv (dicts of strings); SweepError if foreign."""
    with open(path, newline='', encoding='utf-8') as f:
        text = f.read()
    lines = text.splitlines(keepends=True)
    if not lines:
        return []
    header = next(csv.reader([lines[0]]))
    if tuple(header) != COLUMNS:
        raise SweepError(f'--out: {path} has other columns than a sweep of this version; '
                         'give another --out')
    rows = []
    # A line without its newline was cut by a kill: it is run again.
    for fields in csv.reader([line for line in lines[1:] if line.endswith('\n')]):
        if len(fields) == len(COLUMNS):
            rows.append(dict(zip(COLUMNS, fields)))
    return rows


def _write_rows(path, rows):
    tmp = path.with_name(path.name + '.tmp')
    with open(tmp, 'w', newline='', encoding='utf-8') as f:
        writer = csv.writer(f, lineterminator='\n')
        writer.writerow(COLUMNS)
        writer.writerows([[r[c] for c in COLUMNS] for r in rows])
    os.replace(tmp, path)


def prepare_output(out, spec, identity):
    """
    Return the rows already done in `out` (resuming), after checking it is this sweep's.

    DIR/spec.json records the spec's and the settings' hashes; another sweep's directory is
    refused rather than mixed. Torn lines are dropped (rewriting the CSV without them).
    """
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    stamp, table = out / SPEC_NAME, out / CSV_NAME
    if stamp.exists():
        try:
            recorded = json.loads(stamp.read_text(encoding='utf-8'))
        except (OSError, ValueError, UnicodeDecodeError) as error:
            raise SweepError(f'--out: {stamp}: unreadable ({quote_text(error, 120)}); give '
                             'another --out') from None
        if not isinstance(recorded, dict) or recorded.get('identity') != identity:
            raise SweepError(f'--out: {out} holds another sweep (its {SPEC_NAME} records '
                             f'another spec or other settings: {recorded.get("spec")!r}); '
                             'give another --out')
    elif table.exists():
        raise SweepError(f'--out: {table} exists without {SPEC_NAME}; give another --out')
    rows = read_rows(table) if table.exists() else []
    _write_rows(table, rows)
    stamp.write_text(json.dumps({'identity': identity, 'spec': spec.source,
                                 'points': len(spec.points)}, indent=1) + '\n',
                     encoding='utf-8')
    return rows


# -- running -----------------------------------------------------------------------------------
def _quiet_dask():
    import logging
    for name in ('distributed', 'tornado', 'asyncio'):
        logging.getLogger(name).setLevel(logging.CRITICAL)
    return logging.CRITICAL


def connect(workers=None, scheduler=None):
    """
    Return (client, cluster or None) to run the points on.

    A LocalCluster of `workers` one-thread processes, or a client of the scheduler at
    `scheduler`; SweepError if it cannot be had.
    """
    import signal

    import dask
    from distributed import Client, LocalCluster
    level = _quiet_dask()
    if scheduler:
        try:
            with dask.config.set({'distributed.comm.timeouts.connect': CONNECT_TIMEOUT}):
                return Client(scheduler, timeout=CONNECT_TIMEOUT, set_as_default=False), None
        except (OSError, TimeoutError, ValueError) as error:
            raise SweepError(f'--scheduler: cannot connect to {quote_text(scheduler, 120)}: '
                             f'{quote_text(" ".join(str(error).split()), 200)}') from None
    # The workers' statistical profiler samples every thread's stack each 10 ms, under the
    # GIL: it costs a run that is mostly Python calls between numba kernels. The spawned
    # workers take this process's dask config (a worker restarted later too).
    dask.config.set(WORKER_CONFIG)
    # The worker processes ignore SIGINT (inherited): a Ctrl-C is the sweep's to handle,
    # and a worker that took it would print its own traceback.
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1,
                               threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=level)
    finally:
        signal.signal(signal.SIGINT, previous)
    return Client(cluster, set_as_default=False), cluster


def close(client, cluster):
    """Close the client and the cluster it started, quietly."""
    import contextlib
    with contextlib.suppress(Exception):
        client.close(timeout=10)
    if cluster is not None:
        with contextlib.suppress(Exception):
            cluster.close(timeout=20)


def _progress(total, initial):
    from tqdm import tqdm
    return tqdm(total=total, initial=initial, unit='run', desc='sweep', file=sys.stderr,
                mininterval=0.5, dynamic_ncols=True, leave=True)


def run_sweep(spec, out, context, workers=None, scheduler=None, progress=True):
    """
    Run every point of `spec` not yet in `out`; return (all rows, rows run now, seconds).

    Rows go to DIR/sweep.csv as they arrive (flushed each); a KeyboardInterrupt leaves the
    rows done so far in it and propagates.
    """
    from distributed import as_completed
    out = pathlib.Path(out)
    rows = prepare_output(out, spec, context['id'])
    done = {r['point'] for r in rows}
    todo = [p for p in spec.points if p.key not in done]
    bar = _progress(len(spec.points), len(spec.points) - len(todo)) if progress else None
    started = time.perf_counter()
    new = []
    client = cluster = None
    try:
        with open(out / CSV_NAME, 'a', newline='', encoding='utf-8') as f:
            writer = csv.writer(f, lineterminator='\n')
            if todo:
                client, cluster = connect(workers, scheduler)
                shared = client.scatter(context, broadcast=True, hash=False)
                futures = client.map(run_point, todo, context=shared, pure=False)
                by_key = {future.key: point for future, point in zip(futures, todo)}
                for future in as_completed(futures, loop=client.loop):
                    point = by_key[future.key]
                    if future.status == 'finished':
                        row = future.result()
                    else:
                        error = future.exception()
                        row = failed_row(point, context['parameters'], context,
                                         f'{type(error).__name__}: {error}')
                    future.release()
                    writer.writerow([_cell(row[c]) for c in COLUMNS])
                    f.flush()
                    new.append(row)
                    if bar is not None:
                        bar.update(1)
    finally:
        if bar is not None:
            bar.close()
        if client is not None:
            close(client, cluster)
    seconds = time.perf_counter() - started
    return read_rows(out / CSV_NAME), new, seconds


# -- figures and the summary -------------------------------------------------------------------
def _number(text):
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def table(rows, keys):
    """Return the rows of this spec's points as arrays by column (numbers as floats)."""
    import numpy as np
    rows = [r for r in rows if r['point'] in keys]
    out = {}
    for column in COLUMNS:
        values = [r[column] for r in rows]
        if column in ('point', 'mode', 'scenario', 'error'):
            out[column] = np.array(values, dtype=object)
        else:
            out[column] = np.array([_number(v) for v in values], dtype=float)
    return out


def _groups(data):
    """Return the (mode, scenario) panels of a table, in the order modes are listed."""
    pairs = sorted(set(zip(data['mode'], data['scenario'])),
                   key=lambda p: (MODES.index(p[0]) if p[0] in MODES else 9, p[1]))
    return pairs


def _axis(values, bins=16):
    """Return (centres, index of each value): unique values, or bins if there are many."""
    import numpy as np
    finite = values[np.isfinite(values)]
    unique = np.unique(finite)
    if len(unique) <= 40:
        lookup = {v: i for i, v in enumerate(unique)}
        return unique, np.array([lookup.get(v, -1) for v in values])
    edges = np.linspace(unique[0], unique[-1], bins + 1)
    index = np.clip(np.searchsorted(edges, values, side='right') - 1, 0, bins - 1)
    index[~np.isfinite(values)] = -1
    return 0.5 * (edges[1:] + edges[:-1]), index


def cells(data, mask, value):
    """
    Aggregate a table's rows under `mask` over operating speed x design speed.

    `value(rows) -> float` of the row indices of one cell. Returns (speeds, design speeds,
    grid [design speed, speed], counts); scheduled rows (no design speed) are one row.
    """
    import numpy as np
    speeds, si = _axis(data['speed [m/s]'])
    design = data['design_speed [m/s]']
    if np.isfinite(design[mask]).any():
        designs, di = _axis(design)
    else:
        designs, di = np.array([math.nan]), np.zeros(len(design), dtype=int)
    grid = np.full((len(designs), len(speeds)), math.nan)
    counts = np.zeros(grid.shape, dtype=int)
    for d in range(len(designs)):
        for s in range(len(speeds)):
            rows = np.flatnonzero(mask & (si == s) & (di == d))
            counts[d, s] = len(rows)
            if len(rows):
                grid[d, s] = value(rows)
    return speeds, designs, grid, counts


def _edges(centres):
    """Return the cell edges around sorted cell centres (midpoints; ends half a gap out)."""
    import numpy as np
    if len(centres) == 1:
        return np.array([centres[0] - 0.5, centres[0] + 0.5])
    middle = 0.5 * (centres[1:] + centres[:-1])
    return np.concatenate([[2 * centres[0] - middle[0]], middle, [2 * centres[-1] - middle[-1]]])


def _heat_maps(plt, data, path, title, value, colour, label, fmt, vmin=None, vmax=None,
               norm=None):
    import numpy as np
    groups = _groups(data)
    columns = min(3, len(groups))
    rows_n = math.ceil(len(groups) / columns)
    fig, axes = plt.subplots(rows_n, columns, figsize=(4.6 * columns + 1.2, 3.9 * rows_n),
                             squeeze=False, constrained_layout=True)
    image = None
    for ax in axes.flat[len(groups):]:
        ax.set_visible(False)
    for ax, (mode, scenario) in zip(axes.flat, groups):
        mask = (data['mode'] == mode) & (data['scenario'] == scenario)
        speeds, designs, grid, counts = cells(data, mask, value)
        cmap = plt.get_cmap(colour).copy()
        cmap.set_bad('0.85')
        scheduled = not np.isfinite(designs).all()
        y = np.zeros(1) if scheduled else designs
        # Cells from midway to midway between the values: a grid need not be even.
        image = ax.pcolormesh(_edges(speeds), _edges(y), np.ma.masked_invalid(grid),
                              cmap=cmap, vmin=None if norm else vmin,
                              vmax=None if norm else vmax, norm=norm)
        if grid.size <= 150:
            for (d, s), v in np.ndenumerate(grid):
                if counts[d, s] and np.isfinite(v):
                    # Dark text on light cells, white on dark ones (luminance of the cell).
                    r, g, b, _ = cmap(image.norm(v))
                    light = 0.299 * r + 0.587 * g + 0.114 * b > 0.5
                    ax.text(speeds[s], y[d], fmt(v), ha='center', va='center', fontsize=7,
                            color='black' if light else 'white')
        ax.set_xlabel('operating speed [m/s]')
        if scheduled:
            ax.set_yticks([0.0], ['schedule'])
            ax.set_ylabel('gains')
        else:
            ax.set_ylabel('design speed [m/s]')
        samples = int(counts.max()) if counts.size else 0
        runs = f' ({samples} runs a cell)' if samples > 1 else ''
        ax.set_title(f'{mode}, {scenario}{runs}', fontsize=10)
    if image is not None:
        fig.colorbar(image, ax=axes, label=label, shrink=0.9)
    fig.suptitle(title, fontsize=11)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_figures(data, out, title):
    """Write upright.png and yaw_rate_error.png of a sweep's table into `out`."""
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib.colors import LogNorm
    import matplotlib.pyplot as plt
    import numpy as np
    upright = data['upright']
    rms = data['yaw_rate_error_rms [rad/s]']
    known = np.isfinite(upright)
    out = pathlib.Path(out)
    _heat_maps(plt, data, out / FIGURES[0], f'upright fraction: {title}',
               lambda rows: np.mean(upright[rows][known[rows]]) if known[rows].any()
               else math.nan, 'RdYlGn', 'upright fraction (runs that did not fall)',
               lambda v: f'{v:.2g}', 0.0, 1.0)
    good = known & (upright == 1) & np.isfinite(rms) & (rms > 0)
    finite = rms[good]
    norm = (LogNorm(max(finite.min(), 1e-6), max(finite.max(), finite.min() * 10))
            if finite.size else None)
    _heat_maps(plt, data, out / FIGURES[1], f'yaw-rate error RMS of the runs upright: {title}',
               lambda rows: float(np.median(rms[rows][good[rows]])) if good[rows].any()
               else math.nan, 'viridis', 'median yaw-rate error RMS [rad/s] (grey: none '
               'upright)', lambda v: f'{v:.2g}', norm=norm)
    return [out / name for name in FIGURES]


def _fraction(values):
    import numpy as np
    known = values[np.isfinite(values)]
    return (float(known.mean()), len(known)) if len(known) else (math.nan, 0)


def summary_markdown(spec, data, new, seconds, workers_text, settings):
    """Return summary.md: what ran, upright fractions, the upright speed bands, failures."""
    import numpy as np
    lines = [f'# Sweep: {spec.source}', '']
    if spec.description:
        lines += [' '.join(spec.description.split()), '']
    total = len(data['point'])
    errors = [e for e in data['error'] if e]
    exceptions = int(np.sum(~np.isfinite(data['upright'])))
    run_times = data['run_time [s]'][np.isfinite(data['run_time [s]'])]
    lines += [
        f'- points: {len(spec.points)} in the spec, {total} rows here; {len(new)} run in this '
        f'invocation ({workers_text}) in {seconds:.1f} s'
        + (f', {len(new) / seconds:.2f} runs/s' if new and seconds > 0 else ''),
        f'- each run: `sim.closed_loop` at {settings["rate"]:g} Hz, '
        + ("the scenario's duration" if spec.duration is None else f'{spec.duration:g} s')
        + '; controller designed on the nominal bicycle, uncertainty in the plant only'
        + (f'; run time median {np.median(run_times):.3f} s' if len(run_times) else ''),
        '- uncertainty (uniform, relative): '
        + (', '.join(f'{k} +-{100 * v:g} %' for k, v in spec.uncertainties.items())
           or 'none'),
        f'- failed points (an exception, no result): {exceptions}; rows with an error '
        f'string (including integration failures, counted as falls): {len(errors)}',
        '', '## Upright fraction', '',
        '| mode | scenario | runs | upright | fraction | yaw-rate error RMS, median of '
        'upright [rad/s] | peak rider lean torque, max of upright [N m] |',
        '| --- | --- | --- | --- | --- | --- | --- |']
    upright = data['upright']
    rms = data['yaw_rate_error_rms [rad/s]']
    peak = data['peak_rider_lean_torque [N m]']
    for mode, scenario in _groups(data):
        mask = (data['mode'] == mode) & (data['scenario'] == scenario)
        fraction, n = _fraction(upright[mask])
        ok = mask & (upright == 1)
        lines.append(f'| {mode} | {scenario} | {n} | {int(np.sum(ok))} | {fraction:.3f} | '
                     + (f'{np.median(rms[ok]):.4g} | {np.max(peak[ok]):.4g} |' if ok.any()
                        else '- | - |'))
    lines += ['', '## Where every run stayed upright', '',
              "Operating speeds (of the sweep's values) at which every run of a design "
              'stayed upright, lowest to highest; "gaps" lists the speeds inside that '
              'band where one fell.', '',
              '| mode | scenario | design speed [m/s] | upright speeds [m/s] | gaps |',
              '| --- | --- | --- | --- | --- |']
    for mode, scenario in _groups(data):
        mask = (data['mode'] == mode) & (data['scenario'] == scenario)
        speeds, designs, grid, counts = cells(data, mask, lambda rows: float(
            np.all(upright[rows] == 1)))
        for d, design in enumerate(designs):
            good = [s for s in range(len(speeds)) if counts[d, s] and grid[d, s] == 1.0]
            if not counts[d].any():
                continue
            design_text = 'schedule' if not np.isfinite(design) else f'{design:g}'
            if not good:
                lines.append(f'| {mode} | {scenario} | {design_text} | none | |')
                continue
            gaps = [f'{speeds[s]:g}' for s in range(good[0], good[-1] + 1)
                    if counts[d, s] and grid[d, s] != 1.0]
            lines.append(f'| {mode} | {scenario} | {design_text} | {speeds[good[0]]:g} .. '
                         f'{speeds[good[-1]]:g} | {", ".join(gaps)} |')
    if errors:
        lines += ['', '## Errors (first 10)', '']
        shown = {}
        for key, error in zip(data['point'], data['error']):
            if error and len(shown) < 10:
                shown[key] = error
        lines += [f'- point {k}: {e}' for k, e in shown.items()]
    lines += ['', '## Figures', '', f'![upright fraction]({FIGURES[0]})', '',
              f'![yaw-rate error]({FIGURES[1]})', '',
              f'Rows: [{CSV_NAME}]({CSV_NAME}) (one a point; the inputs, upright 1/0, fall '
              "time, tracking figures, peak torques, the run's own wall time, the error).",
              '']
    return '\n'.join(lines)


# -- the command -------------------------------------------------------------------------------
def _identity(spec, parameters, settings):
    text = json.dumps({'spec': spec.sha256, 'parameters': parameters,
                       'settings': settings, 'version': 1}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def cmd_sweep(args):
    """Run `bike-lean sweep`; print where the outputs are and one line of totals."""
    from bike_lean_ros.control import config
    from bike_lean_ros.model.parameters import BicycleParameters
    parameters = BicycleParameters.from_yaml(args.params)
    settings = config.load(args.controller_config)
    spec = load_spec(args.spec, settings, parameters['rR'])
    scheduler = args.scheduler
    if scheduler is not None and args.workers is not None:
        raise SweepError("--workers: a scheduler's workers are its own; give --workers or "
                         '--scheduler, not both')
    identity = _identity(spec, parameters.values, settings)
    context = {'id': identity, 'parameters': dict(parameters.values), 'settings': settings,
               'scenarios': spec.scenarios, 'duration': spec.duration}
    workers = args.workers or (os.cpu_count() or 1)
    where = f'scheduler {scheduler}' if scheduler else f'LocalCluster, {workers} workers'
    try:
        rows, new, seconds = run_sweep(spec, args.out, context, None if scheduler else workers,
                                       scheduler, progress=not args.quiet)
    except KeyboardInterrupt:
        kept = len(read_rows(pathlib.Path(args.out) / CSV_NAME))
        raise Interrupted(f'interrupted; {pathlib.Path(args.out) / CSV_NAME} keeps the {kept} '
                          f'rows done of {len(spec.points)} (run again to resume)') from None
    keys = {p.key for p in spec.points}
    data = table(rows, keys)
    title = pathlib.Path(spec.source).name
    files = write_figures(data, args.out, title) if len(data['point']) else []
    summary = pathlib.Path(args.out) / SUMMARY_NAME
    summary.write_text(summary_markdown(spec, data, new, seconds, where, settings),
                       encoding='utf-8')
    import numpy as np
    fraction, n = _fraction(data['upright'])
    print(f'{len(data["point"])} points ({len(new)} run now, {seconds:.1f} s, {where}); '
          f'upright {fraction:.3f} of {n}; failed '
          f'{int(np.sum(~np.isfinite(data["upright"])))}')
    for path in [pathlib.Path(args.out) / CSV_NAME, *files, summary]:
        print(path)
    return 0
