"""
Declaring and checking the nodes' ROS parameters, and throttled warnings.

Every parameter is a `control.config.Setting` of the nodes' table (ros/declarations.py) and
is declared with a ParameterDescriptor that carries its type, description, read-only flag
and range (`floating_point_range` / `integer_range`, the closed interval [low, high]), so
that `ros2 param describe` shows them and rcl refuses a value out of range or of another
type itself, with its reason. What a range cannot say is checked by hand, at the start and
live: an open bound (`(0, 10]`: rcl takes the closed [0, 10]), the choices of a string, a
list's length. A bad value at the start is a ParameterError that names the node's
parameters, the key, the value and the range (one line, exit 2). Floats accept integers
(`rate: 100`, `ros2 param set rate 100`), as the command line does.
"""

import array
import dataclasses
import math
import time
import weakref

from bike_lean_ros.control.config import check_bounds, Setting
from bike_lean_ros.core import names
from bike_lean_ros.model.parameters import BicycleParameters, ParameterError
from bike_lean_ros.ros import declarations
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, \
    SetParametersResult
from rclpy.parameter import Parameter

TIME_MODES = names.TIME_MODES
_PREPARED = weakref.WeakSet()   # nodes whose integer values of float parameters become floats


def where(node):
    """Return how errors name a node's parameters: 'ROS parameters of /ns/node'."""
    return f'ROS parameters of {node.get_fully_qualified_name()}'


def declare(node, name, default, description, read_only=False, low=None, high=None, **more):
    """
    Declare a parameter with its descriptor (range, read-only flag) and return its value.

    `more` takes the other fields of a Setting (unit, low_open, choices). A float parameter
    also takes an integer, returned as a float; read-only ones refuse `ros2 param set`.
    """
    return declare_settings(node, [Setting(name, default, description, low=low, high=high,
                                           read_only=read_only, **more)])[name]


def declare_settings(node, settings, validate=None):
    """
    Declare `settings` and return {name: value}; ParameterError says what is wrong.

    Each value is checked on its own (type, range, choices), or all of them together by
    `validate(values)` (which returns the checked values), before the descriptors with the
    ranges are applied.
    """
    _prepare(node)
    values = {s.name: _declared_value(node, s) for s in settings}
    if validate is None:
        for s in settings:
            reason = refusal(s, values[s.name])
            if reason:
                raise ParameterError(f'{where(node)}: {reason}')
    else:
        values = validate(values)
    for s in settings:
        node.set_descriptor(s.name, descriptor(s), Parameter(
            s.name, value=values[s.name]).get_parameter_value())
    return values


def descriptor(setting):
    """Return the ParameterDescriptor of a setting: type, description, read-only, range."""
    default = setting.default
    result = ParameterDescriptor(
        type=Parameter.Type.from_parameter_value(default).value,
        description=setting.description, read_only=setting.read_only,
        additional_constraints=declarations.range_text(setting))
    # rcl has ranges for scalars only: a list's bounds are checked by hand.
    bounded = setting.low is not None and setting.high is not None \
        and not isinstance(default, (bool, list))
    if bounded and isinstance(default, float):
        result.floating_point_range = [FloatingPointRange(
            from_value=float(setting.low), to_value=float(setting.high), step=0.0)]
    elif bounded and isinstance(default, int):
        result.integer_range = [IntegerRange(from_value=int(setting.low),
                                             to_value=int(setting.high), step=1)]
    return result


def _prepare(node):
    """Once per node: an integer set on a float parameter is taken as that float."""
    if node in _PREPARED:
        return
    _PREPARED.add(node)

    def integers_as_floats(parameters):
        return [_as_declared_type(node, p) for p in parameters]
    node.add_pre_set_parameters_callback(integers_as_floats)


def _as_declared_type(node, parameter):
    """Return `parameter` with integers as floats where the node declared floats."""
    if not node.has_parameter(parameter.name):
        return parameter
    declared = Parameter.Type(node.describe_parameter(parameter.name).type)
    if declared == Parameter.Type.DOUBLE and parameter.type_ == Parameter.Type.INTEGER:
        return Parameter(parameter.name, declared, float(parameter.value))
    if declared == Parameter.Type.DOUBLE_ARRAY and \
            parameter.type_ == Parameter.Type.INTEGER_ARRAY:
        return Parameter(parameter.name, declared, [float(v) for v in parameter.value])
    return parameter


def _declared_value(node, setting):
    """Declare a setting of any type (the descriptor comes later); return its value."""
    node.declare_parameter(setting.name, setting.default,
                           ParameterDescriptor(dynamic_typing=True))
    value = node.get_parameter(setting.name).value
    if isinstance(value, array.array):
        value = list(value)
    return _of_type(setting, value, where(node))


def _of_type(setting, value, source):
    """Return `value` as the type of the setting's default (floats take integers)."""
    default, name = setting.default, setting.name
    if isinstance(default, float):
        return as_float(value, source, name)
    if isinstance(default, list):
        if not isinstance(value, list):
            raise ParameterError(f'{source}: {name}: expected a list like {default!r}, got '
                                 f'{value!r:.200}')
        return [as_float(v, source, name) if isinstance(default[0], float) else v
                for v in value]
    if isinstance(value, bool) != isinstance(default, bool) \
            or not isinstance(value, type(default)):
        kind = ('true or false' if isinstance(default, bool) else 'a whole number'
                if isinstance(default, int) else 'a string')
        raise ParameterError(f'{source}: {name}: expected {kind}, got {value!r:.200}')
    return value


def refusal(setting, value):
    """Return why `value` cannot be the setting (naming it, the value and the range), or ''."""
    if setting.choices and value not in setting.choices:
        return (f'{setting.name}: expected one of {", ".join(setting.choices)}, got '
                f'{value!r:.200}')
    if setting.low is None or isinstance(value, (bool, str)):
        return ''
    numbers = value if isinstance(value, list) else [value]
    if setting.length and len(numbers) != setting.length:
        return f'{setting.name}: expected a list of {setting.length} numbers, got {value!r:.200}'
    if not all(math.isfinite(v) for v in numbers):
        return f'{setting.name}: must be in {declarations.range_text(setting)}, got {value!r:.200}'
    try:
        check_bounds(setting, value, '')
    except ParameterError as error:
        return str(error).removeprefix(': ')
    return ''


def check_live(node, parameters, settings):
    """Refuse a live change that a range cannot refuse (an open bound, a choice, a length)."""
    by_name = {s.name: s for s in settings}
    for parameter in parameters:
        setting = by_name.get(parameter.name)
        value = parameter.value
        value = list(value) if isinstance(value, array.array) else value
        reason = refusal(setting, value) if setting else ''
        if reason:
            return SetParametersResult(successful=False, reason=f'{where(node)}: {reason}')
    return SetParametersResult(successful=True)


def as_float(value, source, name):
    """Return an int or float parameter value as a float; ParameterError otherwise."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f'{source}: {name}: expected a number, got {value!r:.200}')
    return float(value)


def declare_bicycle_parameters(node):
    """
    Declare the bicycle's parameters (read-only; defaults: config/bicycle.yaml).

    Given `bicycle` (and `rider`), a bicycle of model/catalog.py, its values are the
    defaults, and one given beside it that differs is refused (ParameterError).
    """
    choice = declare_settings(node, declarations.BICYCLE_CHOICE)
    if not (choice['bicycle'] or choice['rider']):
        return BicycleParameters(declare_settings(
            node, declarations.bicycle(),
            validate=lambda values: BicycleParameters(values, source=where(node)).values),
            source=where(node))
    from bike_lean_ros.model import catalog
    chosen = catalog.chosen_for_node(choice['bicycle'], choice['rider'], where(node))
    settings = tuple(dataclasses.replace(s, default=chosen[s.name])
                     for s in declarations.bicycle())
    values = declare_settings(node, settings, validate=lambda values: catalog.same_values(
        chosen, values, where(node)))
    return BicycleParameters(values, source=chosen.source, measured=True)


def declare_rate(node, use):
    """Declare `rate`, the control rate [Hz] of controller.yaml (read-only), and check it."""
    return declare_settings(node, [declarations.rate(use)])['rate']


def declare_time_mode(node):
    """Declare time_mode (realtime, lockstep or paced; read-only) and check it."""
    return declare_settings(node, [declarations.TIME_MODE])['time_mode']


def hold_sim_time(node):
    """Keep use_sim_time at the value the node's table says (SIM_TIME), at start and live."""
    value, why = declarations.SIM_TIME[node.NAME]
    _hold_sim_time(node, value, why)


def _hold_sim_time(node, value, why):
    """Raise ParameterError unless use_sim_time is `value`; refuse a live change with `why`."""
    words = f'use_sim_time: must be {str(value).lower()}: {why}'
    if node.get_parameter('use_sim_time').value != value:
        raise ParameterError(f'{where(node)}: {words}')

    def refuse(parameters):
        if any(p.name == 'use_sim_time' and p.value != value for p in parameters):
            return SetParametersResult(successful=False, reason=f'{where(node)}: {words}')
        return SetParametersResult(successful=True)
    node.add_on_set_parameters_callback(refuse)
    node.set_descriptor('use_sim_time', ParameterDescriptor(
        type=Parameter.Type.BOOL.value, description=f'must stay {str(value).lower()}: {why}'))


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
