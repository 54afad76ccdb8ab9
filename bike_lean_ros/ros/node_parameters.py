"""
Declaring and checking the nodes' ROS parameters, and throttled warnings.

A bad value is a ParameterError that names the node's parameters and the key; floats
accept integers (`rate: 100`), as the command line does.
"""

import math
import time

from bike_lean_ros.core import limits, names, paths
from bike_lean_ros.model.parameters import BicycleParameters, ParameterError, read_yaml, \
    ros_parameters
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException


TIME_MODES = names.TIME_MODES


def where(node):
    """Return how errors name a node's parameters: 'ROS parameters of /ns/node'."""
    return f'ROS parameters of {node.get_fully_qualified_name()}'


def declare(node, name, default, description, read_only=False):
    """
    Declare a parameter with its description and return its value.

    A float parameter also takes an integer (`rate: 100` in a params file, `ros2 param set
    rate 100`), returned as a float; read-only ones refuse `ros2 param set` with a reason.
    """
    numeric = isinstance(default, float)
    descriptor = ParameterDescriptor(description=description, read_only=read_only,
                                     dynamic_typing=numeric)
    try:
        node.declare_parameter(name, default, descriptor)
    except InvalidParameterTypeException as error:
        raise ParameterError(f'{where(node)}: {name}: expected the type of {default!r} '
                             f'({error})') from None
    value = node.get_parameter(name).value
    if numeric:
        return as_float(value, where(node), name)
    return value


def as_float(value, source, name):
    """Return an int or float parameter value as a float; ParameterError otherwise."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f'{source}: {name}: expected a number, got {value!r:.200}')
    return float(value)


def declare_bicycle_parameters(node):
    """Declare the bicycle's parameters (read-only; defaults: config/bicycle.yaml)."""
    defaults = ros_parameters(read_yaml(paths.config_file('bicycle.yaml')), 'bicycle.yaml')
    values = {name: declare(node, name, float(value), f'bicycle parameter {name} (SI units, '
                            'Meijaard 2007 / Peterson & Hubbard 2008 Table 2)',
                            read_only=True)
              for name, value in defaults.items()}
    return BicycleParameters(values, source=where(node))


def declare_rate(node, use):
    """Declare `rate`, the control rate [Hz] of controller.yaml (read-only), and check it."""
    rate = declare(node, 'rate', 200.0, f'control rate [Hz] (from controller.yaml): {use}',
                   read_only=True)
    if not (math.isfinite(rate) and limits.MIN_RATE <= rate <= limits.MAX_RATE):
        raise ParameterError(f'{where(node)}: rate: must be a number in [{limits.MIN_RATE:g}, '
                             f'{limits.MAX_RATE:g}] Hz, got {rate!r}')
    return rate


def declare_time_mode(node):
    """Declare time_mode (realtime, lockstep or paced; read-only) and check it."""
    mode = declare(node, 'time_mode', 'realtime',
                   'realtime: paced to the wall clock, the latest command; lockstep: one '
                   'control period per command, as fast as the machine allows; paced: '
                   'lockstep paced to the wall clock', read_only=True)
    if mode not in TIME_MODES:
        raise ParameterError(f'{where(node)}: time_mode: expected one of '
                             f'{", ".join(TIME_MODES)}, got {mode!r:.200}')
    return mode


def refuse_sim_time(node, why):
    """Raise ParameterError if use_sim_time is set on a node that owns or ignores /clock."""
    if node.get_parameter('use_sim_time').value:
        raise ParameterError(f'{where(node)}: use_sim_time: must be false: {why}')


class Warnings:
    """
    Warnings throttled per kind: each kind at most once per `period` wall seconds.

    rclpy's throttling is per call site, which would hide a second kind of bad input behind
    the first; here each kind (e.g. 'speed clamped') has its own clock, and the count of
    the warnings held back is told with the next one.
    """

    def __init__(self, logger, period=1.0):
        self.logger = logger
        self.period = period
        self.last = {}
        self.held = {}

    def __call__(self, kind, message):
        now = time.monotonic()
        if now - self.last.get(kind, -math.inf) >= self.period:
            held = self.held.pop(kind, 0)
            self.logger.warning(message + (f' ({held} more like it held back)' if held else ''))
            self.last[kind] = now
        else:
            self.held[kind] = self.held.get(kind, 0) + 1
