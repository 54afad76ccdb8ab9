"""
`bike-lean`: the ROS-free command line (linearize, simulate, ...).

Bad input (a parameter file, an option) exits with status 2 and one line naming what is
wrong; no traceback. Signs and units are the benchmark's (x forward, y right, z down).
"""

import argparse
import json
import math
import sys

from bike_lean_ros import names, paths
from bike_lean_ros.model.parameters import BicycleParameters, ParameterError
import numpy as np

EXIT_BAD_INPUT = 2
EXIT_FELL = 3


class UsageError(Exception):
    """An option value that cannot be used; reported as 'bike-lean: error: ...', exit 2."""


def load_model(args):
    """Build the bicycle model of --params (and --rigid-rider)."""
    from bike_lean_ros.model.bicycle import Bicycle
    parameters = BicycleParameters.from_yaml(args.params)
    return Bicycle(parameters, rigid_rider=getattr(args, 'rigid_rider', False))


def _matrix(m):
    return np.asarray(m, dtype=float).tolist()


def cmd_linearize(args):
    """Print A, B, G and the eigenvalues (and with --rigid-rider M, C1, K0, K2)."""
    from bike_lean_ros.model import linear
    model = load_model(args)
    result = linear.linearize(model, args.speed).as_dict()
    if model.rigid_rider:
        result.update({k: _matrix(v) for k, v in linear.canonical_form(model).items()})
    if args.json:
        print(json.dumps(result, indent=1))
        return 0
    np.set_printoptions(precision=6, suppress=True, linewidth=120)
    print(f'speed {args.speed} m/s, states {", ".join(result["states"])}')
    for key in ('A', 'B', 'G', 'M', 'C1', 'K0', 'K2'):
        if key in result:
            print(f'{key} =\n{np.array(result[key])}')
    print('eigenvalues [1/s]:')
    for re, im in result['eigenvalues']:
        print(f'  {re: .10f} {im:+.10f}j')
    return 0


def load_controller_settings(args):
    """Load --controller-config, with --controller overriding its mode."""
    from bike_lean_ros.control import config
    settings = config.load(args.controller_config)
    if getattr(args, 'controller', None):
        settings['mode'] = args.controller
    if getattr(args, 'rate', None) is not None:
        settings = config.validate(dict(settings, rate=args.rate), source='--rate')
    return settings


def cmd_design(args):
    """Print K, N, F, the weights and the closed-loop eigenvalues of the LQR design."""
    from bike_lean_ros.control.lqr import design_lqr, DesignError
    from bike_lean_ros.model import linear
    model = load_model(args)
    settings = load_controller_settings(args)
    speed = settings['design_speed'] if args.speed is None else args.speed
    if not speed > 0:
        raise UsageError(f'--speed: must be positive, got {speed!r}')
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
    for re, im in result['closed_loop_eigenvalues']:
        print(f'  {re: .6f} {im:+.6f}j')
    return 0


def parse_initial(text, model):
    """Parse the --initial JSON object, keyed by state names, into a state vector."""
    from bike_lean_ros import sim
    try:
        values = json.loads(text) if text else {}
    except json.JSONDecodeError as error:
        raise UsageError(f'--initial: not valid JSON: {error}') from None
    if not isinstance(values, dict):
        raise UsageError('--initial: expected a JSON object keyed by state names')
    for key, value in values.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(
                value):
            raise UsageError(f'--initial: {key}: expected a finite number, got {value!r}')
    try:
        return sim.initial_state(model, values)
    except (KeyError, ValueError) as error:
        raise UsageError(f'--initial: {error.args[0]}') from None


def cmd_simulate(args):
    """Simulate the nonlinear model; write a CSV and print a one-line JSON summary."""
    from bike_lean_ros import sim
    from bike_lean_ros.control import modes, scenario
    from bike_lean_ros.control.lqr import DesignError
    model = load_model(args)
    if args.scenario or args.controller:
        if model.rigid_rider:
            raise UsageError('--controller needs the leaning rider (drop --rigid-rider)')
        settings = load_controller_settings(args)
        play = scenario.load(args.scenario or paths.config_file('scenarios/paper.yaml'),
                             model.parameters['rR'])
        if args.duration is not None:
            play.duration = args.duration
        if args.initial:
            play.initial = {name: value for name, value in zip(
                names.FULL_STATES, parse_initial(args.initial, model)) if value != 0.0}
        try:
            controller = modes.build(model, settings)
        except DesignError as error:
            raise UsageError(str(error)) from None
        try:
            result = sim.closed_loop(model, controller, play, settings['rate'])
        except ValueError as error:
            raise UsageError(str(error)) from None
    else:
        if args.duration is None:
            raise UsageError('--duration is required without --scenario')
        state = parse_initial(args.initial, model)
        if not args.duration > 0 or not args.dt > 0:
            raise UsageError('--duration and --dt must be positive')
        try:
            result = sim.run(model, state, args.duration, args.dt)
        except ValueError as error:
            raise UsageError(str(error)) from None
    if args.output:
        result.write_csv(args.output)
    final = result.rows[-1]
    energy = result.column('energy')
    summary = {'event': 'fallen' if result.fallen else 'completed',
               'time': final[0], 'fall_time': result.fall_time}
    if result.failure:
        summary['failure'] = result.failure
    if not (args.scenario or args.controller):
        # Torque-free, the energy is conserved: its drift measures the integration.
        summary['energy_drift'] = float(np.ptp(energy) / abs(energy[0]))
    else:
        summary.update({
            'controller': settings['mode'], 'rate': settings['rate'],
            'final_yaw_rate_error': float(result.column('yaw_rate')[-1]
                                          - result.column('yaw_rate_ref')[-1]),
            'final_rear_wheel_rate_error': float(result.column('rear_wheel_rate')[-1]
                                                 - result.column('rear_wheel_rate_ref')[-1]),
            'peak_torques': [float(np.abs(result.column(n)).max()) for n in names.INPUTS]})
    print(json.dumps(summary))
    if result.fallen:
        limit = math.degrees(sim.DEFAULT_LEAN_LIMIT)
        reason = result.failure or f'|lean| or |rider lean| reached {limit:.0f} deg'
        print(f'bike-lean: the bicycle fell at t = {result.fall_time:.4f} s ({reason})',
              file=sys.stderr)
        if args.fail_on_fall:
            return EXIT_FELL
    return 0


def cmd_demo(args):
    """Print the paper's linear analysis (critical speeds, RHP zeros) without ROS."""
    from bike_lean_ros.model import linear
    from bike_lean_ros.model.bicycle import Bicycle
    parameters = BicycleParameters.from_yaml(args.params)
    rigid = Bicycle(parameters, rigid_rider=True)
    free = Bicycle(parameters)
    speeds_rigid = linear.critical_speeds(rigid)
    speeds_free = linear.critical_speeds(free)
    print(f'parameters: {args.params}')
    print(f'rigid rider (Whipple): weave {speeds_rigid["weave"]:.10f} m/s, '
          f'capsize {speeds_rigid["capsize"]:.10f} m/s')
    print(f'leaning rider:         weave {speeds_free["weave"]:.4f} m/s, '
          f'capsize {speeds_free["capsize"]:.4f} m/s (paper: 4.53, 6.4 as printed)')
    tf = linear.lean_torque_to_yaw_rate(free, 7.0)
    print('tau_phi_r -> yaw rate at 7 m/s: zeros '
          + ', '.join(f'{z.real:.4f}' if abs(z.imag) < 1e-9 else f'{z:.4f}'
                      for z in tf['zeros']))
    return 0


def build_parser():
    """Return the argument parser of bike-lean."""
    default_params = str(paths.config_file('bicycle.yaml'))
    parser = argparse.ArgumentParser(prog='bike-lean', description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest='command', required=True)

    def with_params(p):
        p.add_argument('--params', default=default_params,
                       help=f'bicycle parameter file (default {default_params})')
        return p

    p = with_params(sub.add_parser('linearize', help='linearize about the upright state'))
    p.add_argument('--speed', type=float, required=True, help='forward speed [m/s]')
    p.add_argument('--rigid-rider', action='store_true',
                   help='lock the rider lean (the Whipple bicycle); adds M, C1, K0, K2')
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.set_defaults(func=cmd_linearize)

    default_controller = str(paths.config_file('controller.yaml'))

    def with_controller(p):
        p.add_argument('--controller-config', default=default_controller,
                       help=f'controller settings (default {default_controller})')
        return p

    p = with_controller(with_params(sub.add_parser(
        'design', help='design the LQR and print K, N, F')))
    p.add_argument('--speed', type=float, default=None,
                   help='linearization speed [m/s] (default: design_speed of the settings)')
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.set_defaults(func=cmd_design)

    p = with_controller(with_params(sub.add_parser(
        'simulate', help='simulate the nonlinear model, free or under a controller')))
    p.add_argument('--duration', type=float, default=None,
                   help="simulated time [s] (default: the scenario's)")
    p.add_argument('--dt', type=float, default=0.005,
                   help='output step without a controller [s] (default 0.005)')
    p.add_argument('--initial', default='',
                   help='JSON object of initial states by name (missing states are zero)')
    p.add_argument('--output', help='CSV file to write (a header names columns and units)')
    p.add_argument('--rigid-rider', action='store_true', help='lock the rider lean')
    p.add_argument('--controller', choices=('lqr', 'lqi', 'scheduled'),
                   help='close the loop with this controller mode')
    p.add_argument('--scenario', help='scenario file of reference steps '
                   '(default with --controller: config/scenarios/paper.yaml)')
    p.add_argument('--rate', type=float, default=None,
                   help='control rate [Hz] (default: rate of the settings, 200)')
    p.add_argument('--fail-on-fall', action='store_true',
                   help=f'exit {EXIT_FELL} if the bicycle falls')
    p.set_defaults(func=cmd_simulate)

    p = with_params(sub.add_parser('demo', help='the ROS-free demonstration'))
    p.set_defaults(func=cmd_demo)

    from bike_lean_ros import bagplot, figures, replay
    figures.add_parser(sub)
    from bike_lean_ros import bench
    bench.add_parser(sub)
    replay.add_parser(sub)
    bagplot.add_parser(sub)
    return parser


def main(argv=None):
    """Entry point of bike-lean; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ParameterError, UsageError) as error:
        print(f'bike-lean: error: {error}', file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == '__main__':
    sys.exit(main())
