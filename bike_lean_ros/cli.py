"""
`bike-lean`: the ROS-free command line (linearize, simulate, ...).

Bad input (a parameter file, an option) exits with status 2 and one line naming what is
wrong; no traceback. Ctrl-C exits with 130 and one line (simulate keeps the CSV rows made
so far). Signs and units are the benchmark's (x forward, y right, z down).

Fast: building the parser imports only argparse and the light modules `errors`, `limits`
and `paths`; each subcommand imports what it needs (numpy, scipy, control, numba,
matplotlib, rclpy, rosbags) when it runs, so that --help and argument errors cost little
more than starting Python.
"""

import argparse
import importlib
import math
import os
import re
import signal
import sys

from bike_lean_ros.core import blas, errors, limits, paths
from bike_lean_ros.core.errors import BadInput, EXIT_BAD_INPUT, EXIT_FAILURE, EXIT_FELL, \
    EXIT_INTERRUPTED, Interrupted, quote

blas.single_threaded()     # before a subcommand loads numpy
TRACEBACK_VARIABLE = 'BIKE_LEAN_TRACEBACK'   # set to 1: show a traceback of internal errors


class UsageError(BadInput):
    """An option value that cannot be used; reported as 'bike-lean: error: ...', exit 2."""


class Parser(argparse.ArgumentParser):
    """argparse with errors on one line (no usage block): 'prog: error: ...', exit 2."""

    def error(self, message):
        # Cut any long quoted value argparse echoes (an invalid choice, unknown arguments).
        message = re.sub(r"'([^']{%d,})'" % errors.QUOTE_LIMIT,
                         lambda m: quote(m.group(1)), errors.one_line(message, 10 ** 6))
        message = re.sub(r'[^\s\']{%d,}' % errors.QUOTE_LIMIT,
                         lambda m: errors.quote_text(m.group(0)), message)
        self.exit(EXIT_BAD_INPUT, f'{self.prog}: error: {errors.one_line(message)}\n')


def number(low, high, unit='', low_open=False, what='a number'):
    """Return an argparse type: a finite float in [low, high] ((low, high] with `low_open`)."""
    bracket = '(' if low_open else '['
    bounds = f'{bracket}{low:g}, {high:g}]' + (f' {unit}' if unit else '')

    def parse(text):
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f'expected {what}, got {quote(text)}') from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f'expected a finite number in {bounds}, got '
                                             f'{quote(text)}')
        if not ((low < value if low_open else low <= value) and value <= high):
            raise argparse.ArgumentTypeError(f'must be in {bounds}, got {quote(text)}')
        return value
    parse.bounds = bounds
    return parse


# The controller modes (control/config.py MODES; here without importing it, for --help).
CONTROLLER_MODES = ('lqr', 'lqi', 'scheduled', 'lean_steer', 'steer')
STEER_MODES = ('lean_steer', 'steer')     # their peak_torques add the steer torque
SPEED = number(-limits.MAX_SPEED, limits.MAX_SPEED, 'm/s')
DESIGN_SPEED = number(limits.MIN_DESIGN_SPEED, limits.MAX_SPEED, 'm/s')
DURATION = number(0.0, limits.MAX_DURATION, 's', low_open=True)
STEP = number(limits.MIN_STEP, limits.MAX_STEP, 's')
RATE = number(limits.MIN_RATE, limits.MAX_RATE, 'Hz')
MAX_WORKERS = 64


def whole(low, high):
    """Return an argparse type: a whole number in [low, high]."""
    def parse(text):
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f'expected a whole number, got {quote(text)}') \
                from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f'must be in [{low}, {high}], got {value}')
        return value
    parse.bounds = f'[{low}, {high}]'
    return parse


WORKERS = whole(1, MAX_WORKERS)
SUBSCRIBERS = whole(1, 100)
FPS = number(1.0, 60.0, 'Hz')
NAMESPACE = re.compile(r'^/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*$')


def namespace(text):
    """Check a ROS namespace for argparse ('' for none) and return it."""
    if text and not NAMESPACE.match(text):
        raise argparse.ArgumentTypeError(f'not a valid ROS namespace (letters, digits, _ '
                                         f'and /), got {quote(text)}')
    return text


# -- outputs: checked before anything runs ---------------------------------------------------
def check_output_dir(path, option='--out'):
    """Create the output directory if missing; BadInput if it cannot be one."""
    if os.path.lexists(path) and not os.path.isdir(path):
        raise UsageError(f'{option}: {path} exists and is not a directory')
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as error:
        raise UsageError(f'{option}: cannot create the directory {path}: '
                         f'{error.strerror or error}') from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise UsageError(f'{option}: {path}: the directory is not writable')


def check_output_file(path, force, option='--output'):
    """Refuse an output file that exists (without `force`) or whose directory does not."""
    if os.path.isdir(path):
        raise UsageError(f'{option}: {path} is a directory; give a file name')
    if os.path.lexists(path) and not force:
        raise UsageError(f'{option}: {path} exists already; not overwriting it (add --force '
                         'to replace it)')
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise UsageError(f'{option}: {path}: the directory {os.path.dirname(path) or parent} '
                         'does not exist')
    if not os.access(parent, os.W_OK | os.X_OK):
        raise UsageError(f'{option}: {path}: the directory {parent} is not writable')


def open_output_file(path, force, option='--output'):
    """Open an output file for text, created exclusively unless `force`."""
    try:
        return open(path, 'w' if force else 'x', encoding='utf-8')
    except FileExistsError:
        raise UsageError(f'{option}: {path} exists already; not overwriting it (add --force '
                         'to replace it)') from None
    except OSError as error:
        raise UsageError(f'{option}: cannot write {path}: {error.strerror or error}') from None


# -- the subcommands -------------------------------------------------------------------------
def load_parameters(args):
    """Load and check --params (numpy-free: a bad file is answered fast)."""
    from bike_lean_ros.model.parameters import BicycleParameters
    return BicycleParameters.from_yaml(args.params)


def load_model(args, parameters=None):
    """Build the bicycle model of --params (and --rigid-rider)."""
    parameters = load_parameters(args) if parameters is None else parameters
    from bike_lean_ros.model.bicycle import Bicycle
    return Bicycle(parameters, rigid_rider=getattr(args, 'rigid_rider', False))


def _matrix(m):
    import numpy as np
    return np.asarray(m, dtype=float).tolist()


def _json(value):
    """JSON text of a result, with null for nan and inf (which JSON does not have)."""
    import json

    def clean(v):
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        if isinstance(v, float) and not math.isfinite(v):
            return None
        return v
    return json.dumps(clean(value))


def cmd_linearize(args):
    """Print A, B, G and the eigenvalues (and with --rigid-rider M, C1, K0, K2)."""
    import json

    from bike_lean_ros.model import linear
    import numpy as np
    model = load_model(args)
    result = linear.linearize(model, args.speed, steer_torque=args.steer_torque).as_dict()
    if model.rigid_rider:
        result.update({k: _matrix(v) for k, v in linear.canonical_form(model).items()})
    if args.json:
        print(json.dumps(result, indent=1))
        return 0
    np.set_printoptions(precision=6, suppress=True, linewidth=120)
    print(f'speed {args.speed} m/s, states {", ".join(result["states"])}; inputs '
          f'{", ".join(result["inputs"])}')
    for key in ('A', 'B', 'G', 'M', 'C1', 'K0', 'K2'):
        if key in result:
            print(f'{key} =\n{np.array(result[key])}')
    print('eigenvalues [1/s]:')
    for re_, im in result['eigenvalues']:
        print(f'  {re_: .10f} {im:+.10f}j')
    return 0


def load_controller_settings(args):
    """Load --controller-config, with --controller overriding its mode (and --rate)."""
    from bike_lean_ros.control import config
    settings = config.load(args.controller_config)
    if getattr(args, 'controller', None):
        settings['mode'] = args.controller
    if getattr(args, 'rate', None) is not None:
        settings = config.validate(dict(settings, rate=args.rate), source='--rate')
    return settings


def cmd_design(args):
    """Print K, N, F, the weights and the closed-loop eigenvalues of the LQR design."""
    import json
    parameters = load_parameters(args)
    settings = load_controller_settings(args)
    from bike_lean_ros.control.lqr import design_lqr, DesignError
    from bike_lean_ros.model import linear
    import numpy as np
    model = load_model(args, parameters)
    speed = settings['design_speed'] if args.speed is None else args.speed
    try:
        gains = design_lqr(linear.linearize(model, speed), settings['output_weights'],
                           settings['input_weights'])
    except DesignError as error:
        raise UsageError(str(error)) from None
    result = gains.as_dict()
    if args.json:
        print(json.dumps(result, indent=1))
        return 0
    np.set_printoptions(precision=4, suppress=True, linewidth=120)
    print(f'LQR at {speed} m/s; states {", ".join(result["states"])}')
    for key in ('Q', 'R', 'K', 'N', 'F'):
        print(f'{key} =\n{np.array(result[key])}')
    print('closed-loop eigenvalues [1/s]:')
    for re_, im in result['closed_loop_eigenvalues']:
        print(f'  {re_: .6f} {im:+.6f}j')
    return 0


def cmd_envelope(args):
    """Print the speed interval where the closed loop of the gains is stable, and yaw limits."""
    import json
    parameters = load_parameters(args)
    settings = load_controller_settings(args)
    from bike_lean_ros.control import modes, references
    from bike_lean_ros.control.lqr import DesignError
    model = load_model(args, parameters)
    try:
        controller = modes.build(model, settings)
        envelope = references.envelope(model, controller, settings)
    except (DesignError, references.EnvelopeError) as error:
        raise UsageError(str(error)) from None
    result = envelope.as_dict()
    if args.json:
        print(json.dumps(result, indent=1))
        return 0
    print(f'{settings["mode"]} at {settings["rate"]:g} Hz: stable (slowest mode decaying at '
          f'least {envelope.decay_margin:g} /s) over {envelope.speed_low:.4f}..'
          f'{envelope.speed_high:.4f} m/s of speed_range {settings["speed_range"]}')
    print(f'yaw rate limit min({envelope.yaw_rate_limit:g} rad/s, '
          f'{envelope.max_lateral_acceleration:g} m/s^2 / speed): '
          f'{envelope.yaw_rate_bound(envelope.speed_low):.4f} rad/s at '
          f'{envelope.speed_low:.4f} m/s, {envelope.yaw_rate_bound(envelope.speed_high):.4f} '
          f'rad/s at {envelope.speed_high:.4f} m/s')
    print(f'computed in {envelope.seconds * 1000:.0f} ms over {envelope.points} speeds')
    return 0


def parse_initial(text, radius):
    """Parse the --initial JSON object into {state name: value}, each within its bound."""
    import json

    from bike_lean_ros.control import scenario
    try:
        values = json.loads(text) if text else {}
    except json.JSONDecodeError as error:
        raise UsageError(f'--initial: not valid JSON: {error}') from None
    except (ValueError, RecursionError) as error:   # a number of 5000 digits, deep nesting
        raise UsageError(f'--initial: not usable JSON: {errors.one_line(error, 200)}') \
            from None
    if not isinstance(values, dict):
        raise UsageError('--initial: expected a JSON object keyed by state names')
    for key, value in values.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(
                value):
            raise UsageError(f'--initial: {errors.quote_text(key, 80)}: expected a finite '
                             f'number, got {quote(value)}')
    return scenario.check_initial(values, radius, '--initial', prefix='')


def initial_vector(model, values):
    """Return the full state vector of {state name: value} (UsageError if not possible)."""
    from bike_lean_ros import sim
    try:
        return sim.initial_state(model, values)
    except (KeyError, ValueError) as error:
        raise UsageError(f'--initial: {error.args[0]}') from None


class _Sink:
    """Takes each row of a run: writes it to the CSV (flushed in chunks), keeps a summary."""

    FLUSH_ROWS = 100

    def __init__(self, columns, out=None):
        import numpy as np
        self.np = np
        self.out = out
        self.rows = 0
        self.last = None
        self.index = {name: i for i, name in enumerate(columns)}
        self.energy = [math.inf, -math.inf, None]      # min, max, first
        self.peaks = [0.0, 0.0, 0.0]
        self.signals = []       # SIGINT sets it; the next row ends the run
        self.path_summary = {}  # --path: RMS and maximum cross-track error, completion

    def __call__(self, row):
        if self.signals:
            # Raised here, between ticks: raised by the signal itself, a KeyboardInterrupt
            # can land inside a compiled numba call, which then fails with a SystemError.
            raise KeyboardInterrupt
        if self.out is not None:
            self.out.write(','.join('%.17g' % v for v in row) + '\n')
            if (self.rows + 1) % self.FLUSH_ROWS == 0:
                self.out.flush()
        self.rows += 1
        self.last = row
        energy = row[self.index['energy']]
        if self.energy[2] is None:
            self.energy[2] = energy
        self.energy[0] = min(self.energy[0], energy)
        self.energy[1] = max(self.energy[1], energy)
        for i, name in enumerate(('rider_lean_torque', 'rear_wheel_torque', 'steer_torque')):
            self.peaks[i] = max(self.peaks[i], abs(float(row[self.index[name]])))

    def value(self, name):
        """Return the last row's value of a column."""
        return float(self.last[self.index[name]])

    def close(self):
        """Flush and close the CSV (all rows so far are in it)."""
        if self.out is not None:
            self.out.flush()
            self.out.close()
            self.out = None


def _check_ticks(duration, period, what):
    if duration / period > limits.MAX_TICKS * (1 + 1e-12):
        raise UsageError(f'{what}: {duration:g} s is {duration / period:.6g} periods of '
                         f'{period:g} s; a run has at most {limits.MAX_TICKS} periods')


def cmd_simulate(args):
    """Simulate the nonlinear model; write a CSV and print a one-line JSON summary."""
    from bike_lean_ros.control import scenario
    if args.output:
        check_output_file(args.output, args.force)
    # Every file and option is checked before numpy, scipy and numba are imported.
    parameters = load_parameters(args)
    controlled = bool(args.scenario or args.controller or args.path)
    followed = None
    if args.path:
        if args.scenario:
            raise UsageError('--path and --scenario: give one (a path sets the references)')
        from bike_lean_ros.control import path as path_files
        followed = path_files.load(args.path)
    initial = parse_initial(args.initial, parameters['rR'])
    if controlled:
        if args.rigid_rider:
            raise UsageError('--controller needs the leaning rider (drop --rigid-rider)')
        settings = load_controller_settings(args)
        if followed is not None and not args.controller:
            settings['mode'] = 'lean_steer'
        play = scenario.load(args.scenario or paths.config_file('scenarios/paper.yaml'),
                             parameters['rR'])
        if args.duration is not None:
            play.duration = args.duration
        if args.initial:
            play.initial = {name: value for name, value in initial.items() if value != 0.0}
        period = 1.0 / settings['rate']
        if followed is not None:
            if args.initial:
                raise UsageError('--initial: a path starts on its first point (drop --initial)')
            # The inner loop is designed at the path's speed; lean_steer takes the follower's
            # references directly (control/path_following.py says why).
            from bike_lean_ros.control import config
            settings = config.validate(dict(settings, design_speed=followed.speed,
                                            reference_model=False), source='--path')
            play.duration = args.duration or round(
                (followed.length / followed.speed + 5.0) * settings['rate']) / settings['rate']
        what = '--duration' if args.duration else f'{play.source}: duration'
        _check_ticks(play.duration, period, what)
        from bike_lean_ros import sim
        from bike_lean_ros.control import modes
        from bike_lean_ros.control.lqr import DesignError
        model = load_model(args, parameters)
        initial_vector(model, play.initial)
        try:
            sim.check_steps(play.duration, period)
        except ValueError as error:
            raise UsageError(f'{what}: {error}') from None
        try:
            controller = modes.build(model, settings)
        except DesignError as error:
            raise UsageError(str(error)) from None

        def start(sink):
            if followed is not None:
                from bike_lean_ros.control import path_following
                follower = path_following.PathFollower(followed, parameters['rR'], period,
                                                       settings['mode'])
                from bike_lean_ros.sim import path_loop
                outcome = path_loop.closed_loop(model, controller, follower, settings['rate'],
                                                play.duration, on_row=sink, keep_rows=False)
                sink.path_summary = outcome.summary()
                return outcome.run
            return sim.closed_loop(model, controller, play, settings['rate'], on_row=sink,
                                   keep_rows=False)
    else:
        if args.duration is None:
            raise UsageError('--duration is required without --scenario')
        _check_ticks(args.duration, args.dt, '--duration')
        from bike_lean_ros import sim
        model = load_model(args, parameters)
        state = initial_vector(model, initial)
        try:
            sim.check_steps(args.duration, args.dt)
        except ValueError as error:
            raise UsageError(f'--duration, --dt: {error}') from None

        def start(sink):
            return sim.run(model, state, args.duration, args.dt, on_row=sink,
                           keep_rows=False)
    out = None
    columns, header = sim.CSV_COLUMNS, sim.csv_header()
    if followed is not None:
        from bike_lean_ros.control import path_following
        columns = columns + path_following.PATH_COLUMNS
        header += ''.join(f',{name} [{path_following.UNITS[name]}]'
                          for name in path_following.PATH_COLUMNS)
    if args.output:
        out = open_output_file(args.output, args.force)
        out.write(header + '\n')
        out.flush()
    sink = _Sink(columns, out)
    signal.signal(signal.SIGINT, lambda number, frame: sink.signals.append(number))
    try:
        result = start(sink)
    except KeyboardInterrupt:
        signal.signal(signal.SIGINT, signal.SIG_IGN)   # a second Ctrl-C: no traceback
        sink.close()
        reached = f' at t = {sink.value("time"):.4f} s' if sink.last is not None else ''
        kept = (f'; {args.output} keeps the {sink.rows} rows computed' if args.output
                else '')
        raise Interrupted(f'interrupted{reached}{kept}') from None
    finally:
        sink.close()
    summary = {'event': 'fallen' if result.fallen else 'completed',
               'time': sink.value('time'), 'fall_time': result.fall_time}
    if result.failure:
        summary['failure'] = result.failure
    if not controlled:
        # Torque-free, the energy is conserved: its drift measures the integration.
        low, high, first = sink.energy
        summary['energy_drift'] = (high - low) / abs(first) if first else math.nan
    else:
        summary.update({
            'controller': settings['mode'], 'rate': settings['rate'],
            'final_yaw_rate_error': sink.value('yaw_rate') - sink.value('yaw_rate_ref'),
            'final_rear_wheel_rate_error': (sink.value('rear_wheel_rate')
                                            - sink.value('rear_wheel_rate_ref')),
            'peak_torques': list(sink.peaks[:3 if settings['mode'] in STEER_MODES else 2])})
        if followed is not None:
            summary.update({'path': str(args.path), **sink.path_summary})
    print(_json(summary))
    if result.fallen:
        limit = math.degrees(sim.DEFAULT_LEAN_LIMIT)
        reason = result.failure or f'|lean| or |rider lean| reached {limit:.0f} deg'
        print(f'bike-lean: the bicycle fell at t = {result.fall_time:.4f} s ({reason})',
              file=sys.stderr)
        if args.fail_on_fall:
            return EXIT_FELL
    return 0


def build_parser():
    """Return the argument parser of bike-lean (imports nothing heavy)."""
    default_params = str(paths.config_file('bicycle.yaml'))
    default_controller = str(paths.config_file('controller.yaml'))
    parser = Parser(prog='bike-lean', description=__doc__.splitlines()[1])
    sub = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')

    def command(name, handler, help_text):
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(handler=handler)
        return p

    def with_params(p, what='bicycle parameter file'):
        p.add_argument('--params', default=default_params,
                       help=f'{what} (default {default_params})')
        return p

    def with_controller(p):
        p.add_argument('--controller-config', default=default_controller,
                       help=f'controller settings (default {default_controller})')
        return p

    p = with_params(command('linearize', 'bike_lean_ros.cli:cmd_linearize',
                            'linearize about the upright state'))
    p.add_argument('--speed', type=SPEED, required=True,
                   help=f'forward speed, {SPEED.bounds}')
    p.add_argument('--rigid-rider', action='store_true',
                   help='lock the rider lean (the Whipple bicycle); adds M, C1, K0, K2')
    p.add_argument('--steer-torque', action='store_true',
                   help='add the steer torque input: B gets the columns rider_lean_torque, '
                   'rear_wheel_torque, steer_torque')
    p.add_argument('--json', action='store_true', help='print one JSON object')

    p = with_controller(with_params(command('design', 'bike_lean_ros.cli:cmd_design',
                                            'design the LQR and print K, N, F')))
    p.add_argument('--speed', type=DESIGN_SPEED, default=None,
                   help=f'linearization speed, {DESIGN_SPEED.bounds} (default: design_speed '
                   'of the settings)')
    p.add_argument('--json', action='store_true', help='print one JSON object')

    p = with_controller(with_params(command(
        'envelope', 'bike_lean_ros.cli:cmd_envelope',
        'the speeds at which the closed loop of the controller is stable, and its yaw-rate '
        'limit there')))
    p.add_argument('--controller', choices=CONTROLLER_MODES,
                   help='controller mode (default: mode of the settings)')
    p.add_argument('--rate', type=RATE, default=None,
                   help=f'control rate, {RATE.bounds} (default: rate of the settings)')
    p.add_argument('--json', action='store_true', help='print one JSON object')

    p = with_controller(with_params(command(
        'simulate', 'bike_lean_ros.cli:cmd_simulate',
        'simulate the nonlinear model, free or under a controller')))
    p.add_argument('--duration', type=DURATION, default=None,
                   help=f"simulated time, {DURATION.bounds} (default: the scenario's)")
    p.add_argument('--dt', type=STEP, default=0.005,
                   help=f'output step without a controller, {STEP.bounds} (default 0.005)')
    p.add_argument('--initial', default='',
                   help='JSON object of initial states by name (missing states are zero)')
    p.add_argument('--output', help='CSV file to write as the run goes (a header names '
                   'columns and units); an existing file is refused without --force')
    p.add_argument('--force', action='store_true', help='replace an existing --output file')
    p.add_argument('--rigid-rider', action='store_true', help='lock the rider lean')
    p.add_argument('--controller', choices=CONTROLLER_MODES,
                   help='close the loop with this controller mode (lean_steer, steer: with '
                   'the steer torque)')
    p.add_argument('--scenario', help='scenario file of reference steps '
                   '(default with --controller: config/scenarios/paper.yaml)')
    p.add_argument('--path', help='follow this path file (config/paths/*.yaml) in place of '
                   'a scenario; adds the columns cross_track_error [m], heading_error [rad] '
                   'and to the summary RMS and maximum cross-track error and completion time '
                   '(default controller: lean_steer)')
    p.add_argument('--rate', type=RATE, default=None,
                   help=f'control rate, {RATE.bounds} (default: rate of the settings, 200)')
    p.add_argument('--fail-on-fall', action='store_true',
                   help=f'exit {EXIT_FELL} if the bicycle falls')

    p = with_controller(with_params(command(
        'figures', 'bike_lean_ros.analysis.figures:cmd_figures',
        "write the paper's Figures 3-7, two extra figures and summary.md")))
    p.add_argument('--out', required=True, help='output directory (created if missing)')
    p.add_argument('--rate', type=RATE, default=200.0,
                   help=f'control and sampling rate, {RATE.bounds} (default 200)')

    p = with_controller(with_params(command(
        'steer-report', 'bike_lean_ros.analysis.steer_report:cmd_steer_report',
        'the steer torque (issue 12): zeros to yaw rate of each input set over speed, and '
        "lqr, lean_steer and steer on the paper's scenario (PNG and Markdown)")))
    p.add_argument('--out', required=True, help='output directory (created if missing)')
    p.add_argument('--paths', action='store_true',
                   help='also follow every path of config/paths under each mode (about a '
                   'minute): the ground tracks and the cross-track table')

    p = command('bench', 'bike_lean_ros.bench.report:cmd_bench',
                'measure speed, timing and memory; print one Markdown table')
    p.add_argument('--quick', action='store_true',
                   help='short versions of every measurement (a smoke test, a few minutes)')
    p.add_argument('--out', metavar='DIR',
                   help='also write DIR/bench.md, bench.json and bench_growth.png')
    p.add_argument('--soak', action='store_true',
                   help='also run the 10-minute realtime soak (random cmd_vel, memory growth, '
                   'nodes that died)')
    p.add_argument('--graph-seconds', type=DURATION, metavar='S', default=None,
                   help='simulated seconds of the long graph runs (lockstep, paced, realtime, '
                   'the timer reference, per-node; default 60, 60, 60, 30, 20; the 8 s '
                   'lockstep run of `bash scripts/main` stays 8 s)')

    p = command('replay', 'bike_lean_ros.ros.replay:cmd_replay',
                'publish the reference topics of a bag into a live graph, on /clock')
    p.add_argument('bag', help='rosbag2 bag directory (as bringup --record writes)')
    p.add_argument('--namespace', type=namespace, default='',
                   help='ROS namespace of the graph')
    p.add_argument('--subscribers', type=SUBSCRIBERS, default=1,
                   help='play once every reference topic has this many subscribers '
                   f'(the controller; 2 with a recorder), {SUBSCRIBERS.bounds}')

    bag_params = 'bicycle parameter file, for the rear wheel radius of the speed references'
    p = with_params(command('plot', 'bike_lean_ros.analysis.plots:cmd_plot',
                            "the paper's Figures 3 and 4 and the ground path from a bag "
                            '(PNG)'), bag_params)
    p.add_argument('bag', help='rosbag2 bag directory (as bringup --record writes)')
    p.add_argument('--out', required=True, help='output directory (created if missing)')
    p = with_params(command('compare', 'bike_lean_ros.analysis.plots:cmd_compare',
                            'one Markdown table of tracking, torque, energy and falls per '
                            'bag'), bag_params)
    p.add_argument('bags', nargs='+', help='rosbag2 bag directories')
    p.add_argument('--out', default='', help='also write overlay PNGs into this directory')

    p = with_controller(with_params(command(
        'sweep', 'bike_lean_ros.analysis.sweep:cmd_sweep',
        'many ROS-free closed-loop runs on dask.distributed (grid and Monte Carlo): CSV, '
        'heat maps, summary.md'), 'nominal bicycle parameter file'))
    p.add_argument('spec', help='sweep spec file (YAML; see config/sweeps/)')
    p.add_argument('--out', required=True, help='output directory (created if missing; '
                   "a sweep's own directory is resumed: points already in its sweep.csv are "
                   'skipped)')
    p.add_argument('--workers', type=WORKERS, default=None,
                   help=f'LocalCluster worker processes, {WORKERS.bounds} (default: the '
                   'number of cores)')
    p.add_argument('--scheduler', metavar='ADDRESS', default=None,
                   help='address of a running dask scheduler (e.g. tcp://127.0.0.1:8786) '
                   'instead of a LocalCluster')
    p.add_argument('--quiet', action='store_true', help='no progress bar')

    p = with_params(command('animate', 'bike_lean_ros.analysis.animation:cmd_animate',
                            'an animation of a run (3D view, ground track, torques) from a '
                            'bag or a simulate CSV: .gif, or .mp4 where ffmpeg is'))
    p.add_argument('input', help='rosbag2 bag directory or CSV of bike-lean simulate --output')
    # dest output: --out of the other subcommands is a directory, created before they run.
    p.add_argument('--out', dest='output', required=True, metavar='FILE',
                   help='animation file to write: .gif (Pillow) or .mp4 (needs ffmpeg)')
    p.add_argument('--fps', type=FPS, default=20.0, help=f'frames per second, {FPS.bounds} '
                   '(default 20)')
    p.add_argument('--force', action='store_true', help='replace an existing --out file')
    return parser


def resolve(args):
    """Return the function that runs the parsed subcommand (importing its module)."""
    module, _, name = args.handler.partition(':')
    return getattr(importlib.import_module(module), name)


def _stdout_closed():
    """Say once, without a traceback, that stdout went away (`bike-lean ... | head`)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass
    print('bike-lean: error: standard output closed', file=sys.stderr)
    return EXIT_FAILURE


class _Interrupts:
    """
    SIGINT as Python's default handler takes it (a KeyboardInterrupt), remembered.

    A Ctrl-C that lands while an extension module loads does not always come out as a
    KeyboardInterrupt: numpy's PyCapsule_Import turns it into an ImportError, with no
    interrupt in the chain. Whatever fails after a SIGINT is the user's Ctrl-C.
    """

    def __init__(self):
        self.count = 0

    def __call__(self, number, frame):
        self.count += 1
        raise KeyboardInterrupt


def _say_interrupted(error):
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    print(f'bike-lean: {error if isinstance(error, Interrupted) else "interrupted"}',
          file=sys.stderr)
    return EXIT_INTERRUPTED


def main(argv=None):
    """Entry point of bike-lean; returns the exit status."""
    interrupts = _Interrupts()
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, interrupts)
    try:
        args = build_parser().parse_args(argv)
        if getattr(args, 'out', None):
            check_output_dir(args.out)          # before anything long runs
        return resolve(args)(args)
    except BadInput as error:
        print(f'bike-lean: error: {errors.one_line(error)}', file=sys.stderr)
        return EXIT_BAD_INPUT
    except (KeyboardInterrupt, Interrupted) as error:
        return _say_interrupted(error)
    except BrokenPipeError:
        return _stdout_closed()
    except Exception as error:     # a bug, not bad input: still one line, unless asked
        if interrupts.count:
            return _say_interrupted(error)
        if os.environ.get(TRACEBACK_VARIABLE):
            raise
        print(f'bike-lean: internal error: {type(error).__name__}: '
              f'{errors.one_line(error, 400)} (set {TRACEBACK_VARIABLE}=1 for the traceback)',
              file=sys.stderr)
        return EXIT_FAILURE
    finally:
        if signal.getsignal(signal.SIGINT) is interrupts:
            signal.signal(signal.SIGINT, signal.default_int_handler)


if __name__ == '__main__':
    sys.exit(main())
