"""
What one bringup run is: its options, checked once into an immutable description.

`describe(args)` checks every option and file before any node starts (a ParameterError
names the bad one) and returns a frozen `RunDescription`; nothing changes the parsed
options afterwards, and every part of bringup (the graph, the fleet, the path run, the
nodes' own parameter rules such as the plant's start gate in `ros/plant_gate.py`) reads
the description.
"""

import dataclasses
import math
import pathlib

from bike_lean_ros.core import arguments, limits, names
from bike_lean_ros.model.parameters import ParameterError, read_yaml, ros_parameters


@dataclasses.dataclass(frozen=True)
class RunDescription:
    """One checked bringup run (paths resolved; the namespace with its leading '/')."""

    mode: str
    duration: float = None          # [s] simulated; None: until Ctrl-C
    scenario: str = ''              # the scenario file, resolved ('' : the package's)
    namespace: str = ''
    params: pathlib.Path = None     # the directory of the parameter files
    processes: str = 'one'
    executor: str = 'events'
    record: str = ''                # the bag to write, resolved ('' : none)
    controller: str = ''            # the controller's mode ('' : controller.yaml's)
    path: str = ''                  # the path file, resolved ('' : none)
    path_data: object = None        # the checked path (control.path.Path)
    no_reference: bool = False
    no_markers: bool = False
    fail_on_fall: bool = False
    fail_on_stall: bool = False
    stall_timeout: float = 2.0      # [s wall]
    quiet: bool = False
    bicycles: int = None
    fleet: str = ''
    fleet_bicycles: tuple = ()      # the fleet's bicycles (control.fleet), if a fleet
    summary_line: bool = False
    view: bool = False              # bringup --view (ros/view_run.py checks the rest)
    view_port: object = '0'         # checked: the port number (0: a free one)
    view_host: str = '127.0.0.1'
    rate: float = 200.0             # [Hz] the control rate of controller.yaml

    @property
    def external(self):
        """Return whether the controller is the user's own (--controller external)."""
        return self.controller == names.EXTERNAL_CONTROLLER

    @property
    def references(self):
        """Return whether a node of the graph follows the plant's clock for the references."""
        return not self.path and (not self.no_reference or self.mode == 'lockstep')


def describe(args):
    """Check the parsed options once; return their RunDescription (ParameterError if bad)."""
    values = {f.name: getattr(args, f.name) for f in dataclasses.fields(RunDescription)
              if hasattr(args, f.name)}
    params = pathlib.Path(args.params)
    if not params.is_dir():
        raise ParameterError(f'--params: {str(params)[:200]}: not a directory')
    from bike_lean_ros.ros import bicycle_choice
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
        from bike_lean_ros.ros import path_run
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
    from bike_lean_ros.ros import view_run
    values.update(view_run.check(args))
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
    from bike_lean_ros.ros import fleet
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
