"""
How the nodes run: the executor, signals, and main() of one node alone.

Every node spins on rclpy's C++ `EventsExecutor` (dispatch from the middleware's callbacks,
no wait sets rebuilt each spin: a fraction of the CPU of `SingleThreadedExecutor`), or on
`SingleThreadedExecutor` with `--executor single`. A node runs alone (`ros2 run`, `python -m
bike_lean_ros.ros.nodes.<node>`) through `run`, or with the others in one process and one
executor (bringup's default), where bringup builds the nodes with their own `cli_args`, as
an rclcpp component container does.

SIGINT and SIGTERM stop the spin between callbacks, never inside one (within STOP_POLL
seconds), so that a tick's messages all go out or none do.
"""

import argparse
import contextlib
import faulthandler
import os
import pathlib
import signal
import sys
import time
import weakref

from bike_lean_ros.core import names
from bike_lean_ros.core.errors import EXIT_BAD_INPUT
from bike_lean_ros.core.quick_exit import exit_now  # noqa: F401 (the nodes' __main__)
from bike_lean_ros.model.parameters import ParameterError

EXECUTORS = names.EXECUTORS
STOP_POLL = 0.1    # [s wall] how often the spin looks whether a signal asked it to stop
CHECK_PERIOD = 0.02   # [s wall] how often it looks whether the node is done or rclpy is down
FLUSH_TIMEOUT = 0.3   # [s wall] the longest a stop waits for subscribers to have the last messages
# [s wall] at most for rclpy to destroy a process's nodes, executor and context (`teardown`;
# milliseconds normally, under two busy processes too).
TEARDOWN_TIMEOUT = 5.0
# Fast DDS reads its XML profiles from the file these name (2.x, which Jazzy ships; 3.x).
DDS_PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')
DDS_PROFILE = pathlib.Path(__file__).with_name('fastdds_profile.xml')
# The package of the messages' type supports, and its code generator (light_type_supports).
GENERATOR_PACKAGE = 'rosidl_generator_py'
GENERATOR_MODULE = 'rosidl_generator_py.generate_py_impl'


def dds_profile(environ=os.environ):
    """
    Give the graph's processes the package's Fast DDS profile, unless one is already given.

    The profile (ros/fastdds_profile.xml) sets a reliable writer's heartbeat to 20 ms: a
    stop's `flush` then has its acknowledgements within a heartbeat, and a message lost on
    its way is repaired as soon. And a participant's announcement to 250 ms: a participant
    that starts hears of one already there (a probe, a tool) within that. Called before
    rclpy.init, in the environment the process's children inherit; a profile file the user
    named stays theirs. Another rmw ignores it.
    Returns the profile file in effect, if one is.
    """
    given = [environ[v] for v in DDS_PROFILE_VARIABLES if environ.get(v)]
    if given or not DDS_PROFILE.is_file():      # an install without the package's data
        return given[0] if given else None
    for variable in DDS_PROFILE_VARIABLES:
        environ[variable] = str(DDS_PROFILE)
    return str(DDS_PROFILE)


def light_type_supports(modules=sys.modules):
    """
    Import rosidl_generator_py, which every message's type support loads, without its generator.

    Its `__init__` imports the code generator (lark, empy, rosidl_parser: 0.03 to 0.04 s and
    59 modules) and leaves it out by design when that import fails; a node process only loads
    type supports. So the generator's module is absent while the package imports, and can be
    imported later as usual. Called before rclpy.init; a package already imported stays.
    """
    if GENERATOR_PACKAGE in modules:
        return
    blocked = modules.setdefault(GENERATOR_MODULE, None) is None
    try:
        __import__(GENERATOR_PACKAGE)
    except ImportError:         # no type supports at all: rclpy says so where it needs them
        pass
    finally:
        if blocked and modules.get(GENERATOR_MODULE, False) is None:
            del modules[GENERATOR_MODULE]


def rcl_errors():
    """Return the exceptions rclpy raises for bad ROS arguments and parameter overrides."""
    from rclpy.exceptions import InvalidNamespaceException, InvalidNodeNameException, \
        ParameterException
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    return (_rclpy.RCLError, _rclpy.RCLInvalidROSArgsError, ParameterException,
            InvalidNamespaceException, InvalidNodeNameException)


# When each context's DDS participant began discovering the graph (time.monotonic()).
_DISCOVERING = weakref.WeakKeyDictionary()


def note_discovering(context):
    """
    Note that `context`'s participant is up (it has a node) and discovers; return since when.

    A process that makes a node before its others (bringup's monitor) lets discovery of the
    graph already there run beside their construction; the plant's start gate counts its
    settle from here (ros/plant_gate.Gate).
    """
    return _DISCOVERING.setdefault(context, time.monotonic())


def discovering_node(name, context):
    """
    Return a node `name` of `context` whose participant's discovery is noted as it begins.

    rclpy makes the participant (the context's first node) and then, still in the node's
    constructor, imports the type supports of its parameter services (numpy among them: a
    tenth of a second). The first publisher the constructor makes (`/parameter_events`) comes
    right after the participant, so discovery is noted there (`note_discovering`) and runs
    beside those imports as well.
    """
    from rclpy.node import Node

    class DiscoveringNode(Node):
        def create_publisher(self, *args, **kwargs):
            note_discovering(self.context)
            return super().create_publisher(*args, **kwargs)

    node = DiscoveringNode(name, context=context)
    note_discovering(context)       # the first publisher came later (another rclpy)
    return node


def discovering_since(context):
    """Return when `note_discovering` saw `context`'s participant up, or None."""
    return _DISCOVERING.get(context)


def make_executor(kind='events', context=None):
    """Return an rclpy executor: 'events' (EventsExecutor, C++) or 'single'."""
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    if kind == 'single':
        from rclpy.executors import SingleThreadedExecutor
        return SingleThreadedExecutor(context=context)
    raise ValueError(f'executor: expected one of {", ".join(EXECUTORS)}, got {kind!r}')


def subscribe_with_info(node, cls, topic, callback, qos, **options):
    """
    Create a subscription whose `callback(message, info)` gets rmw's message info.

    `info` is a dict: 'source_timestamp' and 'received_timestamp' [wall ns], and the
    sequence numbers. rclpy 7.1.6's EventsExecutor calls a callback that takes message info
    with one argument, the pair (message, info), where the other executors pass two; rclpy
    picks the kind from the callback's signature, so this one, which takes either, is
    marked as taking the info.
    """
    from rclpy.subscription import Subscription

    def either(*arguments):
        message, info = arguments[0] if len(arguments) == 1 else arguments
        return callback(message, info)
    subscription = node.create_subscription(cls, topic, either, qos, **options)
    subscription._callback_type = Subscription.CallbackType.WithMessageInfo
    return subscription


class StopFlag:
    """SIGINT and SIGTERM set it; the spin loops look at it between callbacks."""

    def __init__(self):
        self.signals = []
        for signum in (signal.SIGINT, signal.SIGTERM):
            signal.signal(signum, lambda number, frame: self.signals.append(number))

    def __bool__(self):
        return bool(self.signals)


def spin_until(executor, stop, done=lambda: False, poll=STOP_POLL, check=CHECK_PERIOD):
    """
    Spin until `stop` (a StopFlag) is set, `done()` is true or rclpy shuts down.

    Each spin_once runs one callback; the conditions are looked at every `check` seconds
    rather than after each one (at thousands of callbacks a second that would cost more
    than some of the callbacks).
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    context = executor.context
    try:
        while not stop and not done() and rclpy.ok(context=context):
            until = time.monotonic() + check
            while time.monotonic() < until and not stop:
                executor.spin_once(timeout_sec=poll)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line, 'prog: error: ...', and exit 2."""

    def error(self, message):
        self.exit(EXIT_BAD_INPUT, f'{self.prog}: error: {message} (see --help)\n')


def ros_error_line(error):
    """Return the first line of an rcl error, without rcl's source locations."""
    line = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
    return line.split(', at /')[0][:300]


def node_argument_parser(prog, description):
    """Return the parser of a node executable's own (non-ROS) arguments."""
    parser = OneLineParser(
        prog=prog, description=description,
        epilog='ROS arguments follow --ros-args, e.g. --ros-args --params-file '
        'config/bicycle.yaml -p time_mode:=lockstep -r __ns:=/bike1')
    parser.add_argument('--executor', choices=EXECUTORS, default='events',
                        help='events: rclpy.experimental.EventsExecutor (default); single: '
                        'SingleThreadedExecutor')
    return parser


def relative_clock(args):
    """Remap rclpy's /clock to the graph's relative `clock` unless the caller remapped it."""
    if any(a.startswith('/clock:=') for a in args):
        return list(args)
    return list(args) + ['--ros-args', '-r', '/clock:=clock']


def run(node_class, args=None):
    """
    Build one node and spin it until Ctrl-C or SIGTERM, always cleaning up.

    Returns 0, or EXIT_BAD_INPUT when the node's arguments or parameters are invalid (one
    line on stderr), or the node's own `exit_status` if it stopped itself with one.
    """
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    from rclpy.utilities import remove_ros_args
    RCL_ERRORS = rcl_errors()
    args = list(sys.argv if args is None else args)
    name = node_class.NAME
    parser = node_argument_parser(name, (node_class.__doc__ or '').strip().splitlines()[0])
    stop = StopFlag()
    try:
        # --help prints help and starts nothing; an unknown option is one line, exit 2.
        options = parser.parse_args(remove_ros_args(args)[1:])
        dds_profile()
        light_type_supports()
        rclpy.init(args=relative_clock(args), signal_handler_options=SignalHandlerOptions.NO)
    except RCL_ERRORS as error:     # a params file that does not parse, a bad remap
        print(f'{name}: error: {ros_error_line(error)}', file=sys.stderr)
        return EXIT_BAD_INPUT
    node = executor = None
    status = 0
    try:
        node = node_class()
        executor = make_executor(options.executor)
        executor.add_node(node)
        spin_until(executor, stop, done=lambda: node.exit_status is not None)
        status = node.exit_status or 0
    except (ParameterError, *RCL_ERRORS) as error:
        print(f'{name}: error: {ros_error_line(error)}', file=sys.stderr)
        status = EXIT_BAD_INPUT
    except KeyboardInterrupt:
        pass
    finally:
        if node is not None:
            flush([node])
            getattr(node, 'close', lambda: None)()   # what a node keeps (a bag), before
        with teardown():
            if executor is not None:
                executor.shutdown()
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
    return status


@contextlib.contextmanager
def teardown(seconds=None):
    """
    Bound the destroy and shutdown calls of rclpy that run inside: the last of a process.

    They have no timeout and hold the GIL, so one that never returns (Fast DDS, seen once in
    some hundreds of fleet stops: a node's `destroy_when_not_in_use`) stops every Python
    thread of the process, and no Python watchdog can run. faulthandler's can: a thread of C.
    After `seconds` it prints the stack of every thread ("Timeout (0:00:05)!" and frames in
    `teardown`) and ends the process with status 1. Whatever a run gives (its summary, a
    closed bag, the last messages flushed) comes before.
    """
    faulthandler.dump_traceback_later(TEARDOWN_TIMEOUT if seconds is None else seconds,
                                      exit=True, file=sys.__stderr__)
    try:
        yield
    finally:
        faulthandler.cancel_dump_traceback_later()


def flush(nodes, seconds=FLUSH_TIMEOUT):
    """
    Wait until every subscriber has acknowledged what the nodes' reliable publishers sent.

    At the end of a run the last tick's messages may still be on their way to a subscriber
    in another process (the recorder, a probe); a reliable publisher knows when each of its
    subscribers has them (`Publisher.wait_for_all_acked`). Waits at most `seconds` in all
    (a subscriber that is gone or stuck does not hold the stop); returns whether all were
    acknowledged.
    """
    from rclpy.duration import Duration
    from rclpy.qos import ReliabilityPolicy
    deadline = time.monotonic() + seconds
    acked = True
    for node in nodes:
        for publisher in list(node.publishers):
            if publisher.qos_profile.reliability != ReliabilityPolicy.RELIABLE:
                continue
            left = max(0.0, deadline - time.monotonic())
            try:
                acked = publisher.wait_for_all_acked(Duration(seconds=left)) and acked
            except Exception:    # noqa: B902 (a publisher already destroyed: nothing to wait for)
                continue
    return acked
