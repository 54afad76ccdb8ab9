"""
The ROS parameters of every node: one ROS-free table, which the nodes declare from.

Each parameter is a `control.config.Setting` (name, default, description, bounds, unit,
read-only, choices); `ros/node_parameters.py` declares it with its range in the
ParameterDescriptor, so that `ros2 param describe` shows it and rcl refuses a value out of
range. The controller's settings are `control.config.SETTINGS`; the bicycle's parameters,
which every node but the recorder declares read-only, are `bicycle()`. `use_sim_time` is
fixed on every node (`SIM_TIME`). This module imports no ROS: `python -m
bike_lean_ros.ros.declarations --markdown` writes docs/parameters.md from it.
"""

import functools
import math
import sys

from bike_lean_ros import sim
from bike_lean_ros.control import config
from bike_lean_ros.core import graph, limits, names, paths
from bike_lean_ros.model import visual
from bike_lean_ros.model.parameters import bounds, PASSIVE_HINGE_DESCRIPTIONS, read_yaml, \
    ros_parameters

Setting = config.Setting
MAX_SUBSCRIBERS = 1000     # a start gate waits for at most this many subscribers
MAX_WAIT = 1e9             # [s] end_time and start_timeout (0: never)
MAX_PERIOD = 3600.0        # [s wall] of the plant's re-sends and diagnostics

TIME_MODE = Setting(
    'time_mode', 'realtime', 'realtime: paced to the wall clock, the latest command; '
    'lockstep: one control period per command, as fast as the machine allows; paced: '
    'lockstep paced to the wall clock', read_only=True, choices=names.TIME_MODES)


def rate(use):
    """Return the `rate` setting of a node other than the controller: what it is used for."""
    return Setting('rate', 200.0, f'control rate [Hz] (from controller.yaml): {use}',
                   low=limits.MIN_RATE, high=limits.MAX_RATE, unit='Hz', read_only=True)


# The bicycle by name or file (model/catalog.py), read-only; empty: the numbers below.
BICYCLE_CHOICE = (
    Setting('bicycle', '', 'a bicycle of `bike-lean bicycles` (a name or a file; with '
            '`rider`); its values become the parameters below (empty: they are given)',
            read_only=True),
    Setting('rider', '', 'a rider of `bike-lean bicycles` on `bicycle` (empty: none, or the '
            "Benchmark's own)", read_only=True),
)


@functools.cache       # the package's own file: read once for the nodes of a process
def bicycle():
    """Return the bicycle's parameters as read-only settings (defaults: config/bicycle.yaml)."""
    defaults = ros_parameters(read_yaml(paths.config_file('bicycle.yaml')), 'bicycle.yaml')
    return tuple(Setting(name, float(value), PASSIVE_HINGE_DESCRIPTIONS.get(
                         name, f'bicycle parameter {name} (SI units, Meijaard 2007 / '
                         'Peterson & Hubbard 2008 Table 2)'), low=bounds(name)[0],
                         high=bounds(name)[1], read_only=True)
                 for name, value in defaults.items())


PLANT_RATE = rate('the plant steps once a control period')
# The plant's own settings (time_mode and rate come first, declared on their own).
PLANT_SETTINGS = (
    Setting('real_time_factor', 1.0, 'realtime and paced: simulated seconds per wall second '
            '(live)', low=1e-3, high=1e3),
    Setting('lean_limit', sim.DEFAULT_LEAN_LIMIT, '|lean| [rad] at which the bicycle has '
            'fallen (live)', low=1e-3, high=math.pi, unit='rad'),
    Setting('rider_lean_limit', sim.DEFAULT_RIDER_LEAN_LIMIT, '|rider lean| [rad] relative '
            'to the frame at which the rider has fallen (live)', low=1e-3, high=math.pi,
            unit='rad'),
    Setting('watchdog_ticks', 3, 'realtime: ticks without a fresh command before the plant '
            'applies zero torque (live)', low=1, high=limits.MAX_TICKS),
    Setting('scenario', '', 'scenario file whose initial state starts the run (empty: '
            'config/scenarios/paper.yaml)', read_only=True),
    Setting('path', '', 'path file (config/paths) whose first point starts the run, upright '
            "at its speed, in place of the scenario's initial state (empty: none)",
            read_only=True),
    Setting('end_time', 0.0, 'simulated time [s] at which the plant stops advancing (0: '
            'never; live: a time already past ends the run at the current tick)', low=0.0,
            high=MAX_WAIT, unit='s'),
    Setting('start_subscribers', 1, 'joint_states and odom subscribers to wait for before the '
            'first tick', low=1, high=MAX_SUBSCRIBERS, read_only=True),
    Setting('start_odom_subscribers', 0, 'odom subscribers to wait for before the first tick '
            '(a path follower too)', low=0, high=MAX_SUBSCRIBERS, read_only=True),
    Setting('start_clock_subscribers', 0, 'clock subscribers to wait for before the first '
            'tick', low=0, high=MAX_SUBSCRIBERS, read_only=True),
    Setting('start_timeout', 60.0, 'wall seconds to wait for the controller and subscribers '
            'before giving up (0: forever)', low=0.0, high=MAX_WAIT, unit='s', read_only=True),
    Setting('resend_period', 1.0, 'lockstep and paced: wall seconds before an unanswered '
            'state is published again (live)', low=1e-3, high=MAX_PERIOD, unit='s'),
    Setting('diagnostics_period', 1.0, 'wall seconds between diagnostics (also sent at once '
            'on a change; live)', low=1e-3, high=MAX_PERIOD, unit='s'),
)

SCENARIO = Setting('scenario', '', 'scenario file (empty: config/scenarios/paper.yaml)',
                   read_only=True)
REFERENCE_RATE = rate('lockstep sends the stamped reference of each tick one tick ahead')

FOLLOWER_RATE = rate('the follower integrates its cross-track error once a control period')
FOLLOWER_SETTINGS = (
    Setting('mode', 'lean_steer', "the inner loop's controller mode (controller.yaml), which "
            'the outer loop is tuned for', read_only=True, choices=names.CONTROLLER_MODES),
    Setting('speed', 5.0, 'speed [m/s] to ride the path at (a nav_msgs/Path carries none; '
            'live)', low=limits.MIN_SPEED, high=limits.MAX_SPEED, unit='m/s'),
)

MARKERS_SETTINGS = (
    Setting('marker_rate', visual.DEFAULT_RATE, 'markers per second of simulated time [Hz] '
            '(live)', low=0.0, high=visual.MAX_MARKER_RATE, low_open=True, unit='Hz'),
    Setting('track_points', visual.DEFAULT_TRACK_POINTS, 'most points of the ground track '
            '(live)', low=visual.MIN_TRACK_POINTS, high=visual.MAX_TRACK_POINTS),
)

RECORDER_SETTINGS = (
    Setting('path', '', 'bag directory to create (must not exist)', read_only=True),
    Setting('storage', 'mcap', 'storage plugin', read_only=True, choices=('mcap', 'sqlite3')),
    Setting('wait_for', '', 'comma-separated topics whose publishers must be seen before '
            'joint_states and odom are subscribed (the lockstep start of the plant waits for '
            'those subscribers; empty: subscribe at once)', read_only=True),
    Setting('announce', True, 'say out of band that it records (core/announcements.py), '
            'so that a plant started after it waits for it from tick 0; bringup gives its '
            'own recorder false: the run counts it', read_only=True),
)

VIEWER_SETTINGS = (
    Setting('namespaces', [''], "the graphs' namespaces ('' for this node's own)",
            read_only=True),
    Setting('view_host', '127.0.0.1', 'address the web viewer listens on', read_only=True),
    Setting('view_port', 0, 'port of the web viewer (0: a free one)', read_only=True),
)

# Every node's parameters in the order it declares them, after the bicycle's (BICYCLE_NODES).
NODES = {
    'plant': (TIME_MODE, PLANT_RATE, *PLANT_SETTINGS),
    'controller': (TIME_MODE, *config.SETTINGS),
    'reference': (TIME_MODE, SCENARIO, REFERENCE_RATE),
    'path_follower': (TIME_MODE, FOLLOWER_RATE, *FOLLOWER_SETTINGS),
    'markers': MARKERS_SETTINGS,
    'recorder': RECORDER_SETTINGS,
    'viewer': VIEWER_SETTINGS,
}
BICYCLE_NODES = ('plant', 'controller', 'reference', 'path_follower', 'markers', 'viewer')
# The value use_sim_time must keep on each node, and why: refused otherwise, at the start
# and live (the graph's table, core/graph.py). Only the recorder runs on /clock; the others
# take simulation time from the stamps of the messages, and their timers are wall-clock.
SIM_TIME = {name: node.sim_time for name, node in graph.NODES.items()}


def range_text(setting):
    """Return the accepted values of a setting in words ('' when any value of its type)."""
    if setting.choices:
        return 'one of ' + ', '.join(setting.choices)
    if setting.low is None:
        return ''
    text = config.bounds_text(setting)
    return f'a list of {setting.length}, each in {text}' if setting.length else text


def type_name(default):
    """Return the ROS parameter type of a default value ('double', 'string', ...)."""
    if isinstance(default, bool):
        return 'bool'
    if isinstance(default, list):
        return f'{type_name(default[0])}[]'
    return {int: 'integer', float: 'double', str: 'string'}[type(default)]


def _cell(value):
    """Return a value as a markdown table cell."""
    if isinstance(value, bool):
        value = str(value).lower()
    elif isinstance(value, float):
        value = f'{value:.10g}'
    elif isinstance(value, list):
        value = '[' + ', '.join(_cell(v) for v in value) + ']'
    elif isinstance(value, str):
        value = f'`{value}`' if value else '""'
    return str(value).replace('|', '\\|')


def _rows(settings):
    yield '| name | type | default | range | set | description |'
    yield '|---|---|---|---|---|---|'
    for s in settings:
        yield (f'| `{s.name}` | {type_name(s.default)} | {_cell(s.default)} | '
               f'{range_text(s)} | {"at start" if s.read_only else "live"} | '
               f'{s.description.replace("|", chr(92) + "|")} |')


def markdown():
    """Return docs/parameters.md: every node's parameters, from these tables."""
    lines = ['<!-- Generated by `python -m bike_lean_ros.ros.declarations --markdown > '
             'docs/parameters.md` from bike_lean_ros/ros/declarations.py; do not edit. -->',
             '', '# Parameters', '',
             "Every node's ROS parameters, as `ros2 param describe` shows them: the range is "
             "the ParameterDescriptor's (rcl refuses a value outside it, with its reason; an "
             'open bound such as `(0, 10]` is refused by the node as well); `live` ones '
             'may be set while the node runs (`ros2 param set`), the read-only ones `at '
             'start` only (`--ros-args -p name:=value` or `--params-file`). A value that is out '
             'of range at the start stops the node with one line naming the node, the '
             'parameter, the value and the range (exit 2).', '']
    for node, settings in NODES.items():
        value, why = SIM_TIME[node]
        lines += [f'## {node}', '',
                  f'`use_sim_time` must stay {str(value).lower()}: {why}.', '']
        if node in BICYCLE_NODES:
            lines += ["And the bicycle's parameters (below), read-only.", '']
        lines += [*_rows(settings), '']
    lines += ['## The bicycle', '',
              'Every node but the recorder declares these, read-only, with the defaults of '
              'config/bicycle.yaml; the node checks them together as well (positive '
              'definite inertias, the triangle inequality, the steer axis inside (-pi/2, '
              "pi/2)). Given `bicycle` (and `rider`), the values are that bicycle's, and "
              'one given beside it that differs is refused.', '',
              *_rows(BICYCLE_CHOICE + bicycle()), '']
    return '\n'.join(lines)


if __name__ == '__main__':
    if sys.argv[1:] != ['--markdown']:
        sys.exit('usage: python -m bike_lean_ros.ros.declarations --markdown')
    sys.stdout.write(markdown())
