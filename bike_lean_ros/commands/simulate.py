"""`bike-lean simulate`: the nonlinear model, free or in the closed loop, to a CSV."""

import math
import os
import signal
import sys
from typing import Callable, NamedTuple

from bike_lean_ros.commands.design import _json, load_controller_settings, load_model, \
    load_parameters
from bike_lean_ros.core import conventions, errors, limits, paths
from bike_lean_ros.core.arguments import check_output_file, open_output_file, STEER_MODES, \
    UsageError
from bike_lean_ros.core.errors import EXIT_FELL, Interrupted, quote


def parse_initial(text, radius):
    """Parse --initial (JSON, REP 103 signs) into {state name: model value}, each bounded."""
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
        self.columns = columns
        from bike_lean_ros.sim import csv_line
        self.line = csv_line    # REP 103 signs, as the header says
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
            self.out.write(self.line(row, self.columns))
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


class _Warnings:
    """Prints each kind of warning once, to stderr (a run clamps the same thing each tick)."""

    def __init__(self):
        self.kinds = set()

    def __call__(self, kind, message):
        if kind not in self.kinds:
            self.kinds.add(kind)
            print(f'bike-lean: warning: {message}', file=sys.stderr)


class _Run(NamedTuple):
    """A simulation ready to start: `start(sink)` runs it and returns its result."""

    start: Callable
    settings: dict          # the controller settings (None without a controller)
    followed: object        # the path followed (control.path.Path), or None
    columns: tuple
    header: str


class GainsCannotHold(Exception):
    """The law designed for the bicycle holds it at no speed of its speed_range (exit 3)."""


def check_options(args):
    """Refuse an option that means nothing without another (UsageError, one line)."""
    if args.force and not args.output:
        raise UsageError('--force: it replaces an existing --output file; give it with '
                         '--output')
    controlled = args.scenario or args.controller or args.path
    if controlled and args.dt is not None:
        raise UsageError('--dt: the output step of a run without a controller; a controlled '
                         'run writes a row each control period (--rate)')
    if not controlled and args.rate is not None:
        raise UsageError('--rate: the control rate; give it with --controller, --scenario '
                         'or --path')
    default_settings = os.path.realpath(paths.config_file('controller.yaml'))
    if not controlled and os.path.realpath(args.controller_config) != default_settings:
        raise UsageError('--controller-config: the controller settings; give it with '
                         '--controller, --scenario or --path')


def cmd_simulate(args):
    """Simulate the nonlinear model; write a CSV and print a one-line JSON summary."""
    check_options(args)
    if args.output:
        check_output_file(args.output, args.force)
    # Every file and option is checked before numpy, scipy and numba are imported.
    parameters = load_parameters(args)
    followed = None
    if args.path:
        if args.scenario:
            raise UsageError('--path and --scenario: give one (a path sets the references)')
        from bike_lean_ros.control import path as path_files
        followed = path_files.load(args.path)
    initial = parse_initial(args.initial, parameters['rR'])
    if args.scenario or args.controller or args.path:
        try:
            run = _controlled_run(args, parameters, initial, followed)
        except GainsCannotHold as error:
            print(f'bike-lean: the gains cannot hold this bicycle: {error}', file=sys.stderr)
            return EXIT_FELL
    else:
        run = _free_run(args, parameters, initial)
    result, sink = _execute(args, run)
    print(_json(_summary(args, run, result, sink)))
    if result.fallen:
        from bike_lean_ros import sim
        limit = math.degrees(sim.DEFAULT_LEAN_LIMIT)
        reason = result.failure or f'|lean| or |rider lean| reached {limit:.0f} deg'
        print(f'bike-lean: the bicycle fell at t = {result.fall_time:.4f} s ({reason})',
              file=sys.stderr)
        if args.fail_on_fall:
            return EXIT_FELL
    return 0


def _controlled_settings(args, parameters, initial, followed):
    """Return (controller settings, scenario) of a closed-loop run, all checked."""
    from bike_lean_ros.control import scenario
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
    return settings, play


def _controlled_run(args, parameters, initial, followed):
    """Return the `_Run` of a closed loop on a scenario or a path."""
    settings, play = _controlled_settings(args, parameters, initial, followed)
    period = 1.0 / settings['rate']
    what = '--duration' if args.duration else f'{play.source}: duration'
    _check_ticks(play.duration, period, what)
    from bike_lean_ros import sim
    from bike_lean_ros.control.lqr import DesignError
    model = load_model(args, parameters, controlled=True)
    initial_vector(model, play.initial)
    try:
        sim.check_steps(play.duration, period)
    except ValueError as error:
        raise UsageError(f'{what}: {error}') from None
    from bike_lean_ros.control import designs, references, stability
    try:
        controller, envelope = designs.designed(model, settings)
        # The controller node's shaping: references clamped into the envelope of the gains.
        shaping = references.References(settings, model.parameters['rR'], envelope)
    except DesignError as error:
        raise UsageError(str(error)) from None
    except stability.EnvelopeError as error:
        raise GainsCannotHold(str(error)) from None
    columns, header = sim.CSV_COLUMNS, sim.csv_header()
    if followed is None:
        return _Run(lambda sink: sim.closed_loop(model, controller, play, settings['rate'],
                                                 on_row=sink, keep_rows=False,
                                                 shaping=shaping, warn=_Warnings()),
                    settings, None, columns, header)
    from bike_lean_ros.control import path_following
    from bike_lean_ros.sim import path_loop

    def start(sink):
        follower = path_following.PathFollower(followed, parameters['rR'], period,
                                               settings['mode'])
        outcome = path_loop.closed_loop(model, controller, follower, settings['rate'],
                                        play.duration, on_row=sink, keep_rows=False)
        sink.path_summary = outcome.summary()
        return outcome.run
    columns += path_following.PATH_COLUMNS
    return _Run(start, settings, followed, columns,
                sim.csv_header(columns, path_following.UNITS))


def _free_run(args, parameters, initial):
    """Return the `_Run` of the torque-free bicycle from --initial."""
    if args.duration is None:
        raise UsageError('--duration is required without --scenario')
    dt = limits.FREE_RUN_STEP if args.dt is None else args.dt
    _check_ticks(args.duration, dt, '--duration')
    from bike_lean_ros import sim
    model = load_model(args, parameters)
    state = initial_vector(model, initial)
    try:
        sim.check_steps(args.duration, dt)
    except ValueError as error:
        raise UsageError(f'--duration, --dt: {error}') from None
    return _Run(lambda sink: sim.run(model, state, args.duration, dt, on_row=sink,
                                     keep_rows=False),
                None, None, sim.CSV_COLUMNS, sim.csv_header())


def _execute(args, run):
    """Run it, each row into the CSV as it comes; return (result, sink). Ctrl-C keeps rows."""
    out = None
    if args.output:
        out = open_output_file(args.output, args.force)
        out.write(run.header + '\n')
        out.flush()
    sink = _Sink(run.columns, out)
    previous = signal.signal(signal.SIGINT, lambda number, frame: sink.signals.append(number))
    try:
        result = run.start(sink)
        signal.signal(signal.SIGINT, previous)     # a caller in this process keeps its own
        return result, sink
    except KeyboardInterrupt:
        signal.signal(signal.SIGINT, signal.SIG_IGN)   # a second Ctrl-C: no traceback
        sink.close()
        reached = f' at t = {sink.value("time"):.4f} s' if sink.last is not None else ''
        kept = (f'; {args.output} keeps the {sink.rows} rows computed' if args.output
                else '')
        raise Interrupted(f'interrupted{reached}{kept}') from None
    finally:
        sink.close()


def _summary(args, run, result, sink):
    """Return the JSON summary of a run."""
    summary = {'event': 'fallen' if result.fallen else 'completed',
               'time': sink.value('time'), 'fall_time': result.fall_time}
    if result.failure:
        summary['failure'] = result.failure
    if run.settings is None:
        # Torque-free, the energy is conserved: its drift measures the integration.
        low, high, first = sink.energy
        summary['energy_drift'] = (high - low) / abs(first) if first else math.nan
        return summary
    mode = run.settings['mode']
    rep103 = conventions.rep103_value
    summary.update({
        'controller': mode, 'rate': run.settings['rate'], 'signs': conventions.REP103_NOTE,
        'final_yaw_rate_error': rep103('yaw_rate', sink.value('yaw_rate')
                                       - sink.value('yaw_rate_ref')),
        'final_rear_wheel_rate_error': rep103('rear_wheel_rate', sink.value('rear_wheel_rate')
                                              - sink.value('rear_wheel_rate_ref')),
        'peak_torques': list(sink.peaks[:3 if mode in STEER_MODES else 2])})
    if run.followed is not None:
        summary.update({'path': str(args.path), **sink.path_summary})
    return summary
