"""
What one bringup run is: its options, and the run they describe, checked once.

`build_parser()` is bringup's command line. `RunDescription` is made from it: a frozen
dataclass with a field for each of its options (same name, same default), and the few that
checking adds (`CHECKED`); an option added to the parser is in the description, nothing
restates it. `describe(args)` checks every option and file before any node starts (a
ParameterError names the bad one) and returns the description; nothing changes it
afterwards, and every part of bringup reads it.
"""

import argparse
import dataclasses
import math
import pathlib

from bike_lean_ros.bringup import bicycle_choice, live_view
from bike_lean_ros.bringup.monitor import DEFAULT_STALL_TIMEOUT
from bike_lean_ros.core import arguments, limits, names, paths
from bike_lean_ros.core.arguments import Parser
from bike_lean_ros.core.errors import EXIT_FELL, EXIT_STALLED
from bike_lean_ros.model.parameters import ParameterError, read_yaml, ros_parameters

DESCRIPTION = 'Start the whole graph (plant, controller, reference) and follow it to a summary.'


def build_parser():
    """Return the argument parser of bringup."""
    parser = Parser(prog='bringup', description=DESCRIPTION)   # one-line errors
    parser.add_argument('--mode', choices=names.TIME_MODES, default='paced',
                        help='paced: lockstep paced to the wall clock (default); lockstep: '
                        'deterministic, as fast as the machine allows; realtime: wall-clock '
                        'ticks with the latest command (late commands give zero torque)')
    parser.add_argument('--duration', type=float, default=None,
                        help='stop after this simulated time [s] (default: the end of --scenario, '
                        'else run until Ctrl-C)')
    parser.add_argument('--scenario', default='',
                        help='scenario file for the reference node and the initial state '
                        '(default config/scenarios/paper.yaml)')
    parser.add_argument('--namespace', default='', help='ROS namespace of the graph')
    parser.add_argument('--params', default=str(paths.config_dir()),
                        help='directory of bicycle.yaml, controller.yaml, plant.yaml, '
                        'reference.yaml (default: the package config)')
    parser.add_argument('--processes', choices=names.PROCESS_LAYOUTS, default='one',
                        help='one: every node in this process on one executor (default); '
                        'per-node: a process per node')
    parser.add_argument('--executor', choices=names.EXECUTORS, default='events',
                        help='events: rclpy EventsExecutor (default); single: '
                        'SingleThreadedExecutor')
    parser.add_argument('--record', metavar='PATH', default='',
                        help='also record every topic into a rosbag2 bag (MCAP) at PATH, '
                        'which must not exist')
    parser.add_argument('--controller', metavar='MODE', default='',
                        help='controller mode: lqr, lqi, scheduled, lean_steer or steer '
                        "(default: controller.yaml's; lean_steer with --path); external: "
                        'no controller node, your own publishes torque_cmd')
    parser.add_argument('--path', metavar='FILE', default='',
                        help='follow this path file (config/paths/*.yaml): the path_follower '
                        'node in place of the reference node, the path published on `path`')
    parser.add_argument('--no-reference', action='store_true',
                        help='do not start the reference node (e.g. for bike-lean replay)')
    parser.add_argument('--no-markers', action='store_true',
                        help='do not start the markers node (visualization_msgs/MarkerArray '
                        'on markers, for RViz and Foxglove)')
    parser.add_argument('--fail-on-fall', action='store_true',
                        help=f'exit {EXIT_FELL} if the bicycle fell')
    parser.add_argument('--stall-timeout', metavar='S', type=float,
                        default=DEFAULT_STALL_TIMEOUT,
                        help='wall seconds of simulation time standing still (neither paused '
                        f'nor finished) that count as a stall (default {DEFAULT_STALL_TIMEOUT:g})')
    parser.add_argument('--fail-on-stall', action='store_true',
                        help=f'exit {EXIT_STALLED} if the plant stalled')
    parser.add_argument('--quiet', action='store_true', help='no progress line')
    parser.add_argument('--bicycles', metavar='N', default=None,
                        help='a fleet: N graphs under the namespaces bike0 ... bike{N-1}, '
                        'a process each (default with --fleet: every bicycle of the file)')
    parser.add_argument('--fleet', metavar='FILE', default='',
                        help="the fleet's bicycles: scenario and initial state of each "
                        '(YAML, e.g. config/fleets/three.yaml)')
    parser.add_argument('--summary-line', action='store_true', help=argparse.SUPPRESS)
    bicycle_choice.add_arguments(parser)
    live_view.add_arguments(parser)
    return parser


# What checking adds to the options: (name, default, what it is).
CHECKED = (
    ('path_data', None, 'the checked path (control.path.Path) of --path'),
    ('fleet_bicycles', (), "the fleet's bicycles (control.fleet), if a fleet"),
    ('rate', 200.0, '[Hz] the control rate of controller.yaml'),
)


def _external(run):
    """Return whether the controller is the user's own (--controller external)."""
    return run.controller == names.EXTERNAL_CONTROLLER


def _references(run):
    """Return whether a node of the graph follows the plant's clock for the references."""
    return not run.path and (not run.no_reference or run.mode == 'lockstep')


def _description_class():
    """Return RunDescription: a field per option of build_parser, then CHECKED's."""
    fields = [(action.dest, object, dataclasses.field(default=action.default))
              for action in build_parser()._actions if action.dest != 'help']
    fields += [(name, object, dataclasses.field(default=default))
               for name, default, _ in CHECKED]
    return dataclasses.make_dataclass(
        'RunDescription', fields, frozen=True, namespace={
            '__doc__': 'One checked bringup run: a field per option (paths resolved, the '
                       "namespace with its leading '/', params a pathlib.Path), and CHECKED.",
            'external': property(_external), 'references': property(_references)})


RunDescription = _description_class()


def describe(args):
    """Check the parsed options once; return their RunDescription (ParameterError if bad)."""
    values = {f.name: getattr(args, f.name) for f in dataclasses.fields(RunDescription)
              if hasattr(args, f.name)}
    params = pathlib.Path(args.params)
    if not params.is_dir():
        raise ParameterError(f'--params: {str(params)[:200]}: not a directory')
    params = bicycle_choice.params_dir(params, getattr(args, 'bicycle', None),
                                       getattr(args, 'rider', None))
    from bike_lean_ros.control import config
    from bike_lean_ros.model import catalog
    bicycle = catalog.read_params_file(params / 'bicycle.yaml')
    rate = config.defaults()['rate']
    if (params / 'controller.yaml').is_file():
        rate = config.load(params / 'controller.yaml')['rate']
    for node in ('plant', 'reference', 'markers'):
        path = params / f'{node}.yaml'
        if path.is_file():       # the node checks its values; here, that the file reads
            ros_parameters(read_yaml(path), path)
    values.update(params=params, rate=rate)
    if args.scenario:
        from bike_lean_ros.control import scenario
        play = scenario.load(args.scenario, bicycle['rR'])
        values['scenario'] = str(pathlib.Path(args.scenario).resolve())
        if args.duration is None and not args.no_reference:
            values['duration'] = play.duration   # its end, as simulate's (--duration: another)
    accepted = names.CONTROLLER_MODES + (names.EXTERNAL_CONTROLLER,)
    if args.controller and args.controller not in accepted:
        raise ParameterError(f'--controller: expected one of {", ".join(accepted)}, got '
                             f'{args.controller[:200]!r}')
    if args.controller == names.EXTERNAL_CONTROLLER:
        check_external(args)
    if args.path:
        from bike_lean_ros.bringup import path_run
        values.update(path_run.check(args, rate))
    if not (math.isfinite(args.stall_timeout) and 0 < args.stall_timeout <= 1e6):
        raise ParameterError(f'--stall-timeout: expected a number of seconds in (0, 1e6], '
                             f'got {args.stall_timeout}')
    duration = values['duration']
    if duration is not None and not (0 < duration <= limits.MAX_DURATION):
        raise ParameterError(f'--duration: expected a number of seconds in (0, '
                             f'{limits.MAX_DURATION:g}], got {duration}')
    if args.record:
        values['record'] = check_record(args.record)
    if args.namespace:
        values['namespace'] = check_namespace(args.namespace)
    values.update(live_view.check(args))
    run = RunDescription(**values)
    if args.fleet or args.bicycles is not None:
        run = check_fleet(run, bicycle)
    return run


def check_external(args):
    """Refuse what --controller external does not go with (ParameterError)."""
    for option, given in (('--path', args.path), ('--fleet', args.fleet),
                          ('--bicycles', args.bicycles is not None)):
        if given:
            raise ParameterError(f'--controller external: not with {option} (one graph, '
                                 'its references from the reference node or from you)')


def check_record(record):
    """Return the resolved bag path of --record: a new path in a writable directory."""
    path = pathlib.Path(record)
    if path.exists():
        raise ParameterError(f'--record: {record[:200]} exists already; not overwriting it')
    parent = path.resolve().parent
    if not parent.is_dir():
        raise ParameterError(f'--record: {str(parent)[:200]}: no such directory')
    try:
        arguments.try_writing(parent)      # by trying: os.access says yes to root
    except OSError as error:
        raise ParameterError(f'--record: {str(parent)[:200]}: cannot write there: '
                             f'{error.strerror or error}') from None
    return str(path.resolve())


def check_namespace(namespace):
    """Return --namespace with its leading '/', checked as ROS checks one."""
    from rclpy.exceptions import InvalidNamespaceException
    from rclpy.validate_namespace import validate_namespace
    absolute = namespace if namespace.startswith('/') else '/' + namespace
    try:
        validate_namespace(absolute)
    except InvalidNamespaceException as error:
        reason = str(error).splitlines()[0].rstrip(':').strip()
        raise ParameterError(f'--namespace: {namespace[:200]!r}: {reason}') from None
    problem = arguments.namespace_problem(absolute)
    if problem:
        raise ParameterError(f'--namespace: {namespace[:200]!r}: {problem}')
    return absolute


def check_fleet(run, bicycle):
    """Return the run with its fleet's bicycles (--bicycles, --fleet); ParameterError if bad."""
    from bike_lean_ros.control.fleet import MAX_BICYCLES
    from bike_lean_ros.bringup import fleet
    bicycles = run.bicycles
    if bicycles is not None:
        text = str(bicycles).strip()
        if not text.isdigit() or not 1 <= int(text) <= MAX_BICYCLES:
            raise ParameterError(f'--bicycles: expected an integer in [1, {MAX_BICYCLES}], '
                                 f'got {text[:50]!r}')
        bicycles = int(text)
    if run.fleet and run.scenario:
        raise ParameterError('--scenario: not with --fleet (the fleet file names the '
                             'scenario of each bicycle)')
    run = dataclasses.replace(run, bicycles=bicycles)
    return dataclasses.replace(run, fleet_bicycles=tuple(fleet.bicycles_of(run, bicycle)))
