"""
What the nodes tell each other and their users: one typed definition of each report.

The plant, the controller and the path follower each report what they do as one of the
frozen dataclasses below; the ROS shells publish them as `diagnostic_msgs` (the ROS
convention for status that people and aggregators read: `ros/diagnostics.py` converts),
and every reader (the nodes that follow the plant, bringup's monitor, the bag reader, the
bench) reads them back through `from_pairs`. No other module spells a diagnostics key: each
field's key and format are its metadata here.

A report's status name is `<node's fully qualified name>: <subject>` (`/bike1/plant:
bicycle`); `REPORTS` maps each subject to its class. Signs follow REP 103, units SI.
"""

from dataclasses import dataclass, field, fields
import math
import typing

# diagnostic_msgs/DiagnosticStatus levels.
OK, WARN, ERROR = 0, 1, 2


def _key(key, fmt='{}', default=None):
    """Return a field of a report: its diagnostics key, its text format and its default."""
    return field(default=default, metadata={'key': key, 'format': fmt})


@dataclass(frozen=True)
class PlantReport:
    """The plant: simulation time, the bicycle's state, what the ticker counted."""

    SUBJECT: typing.ClassVar[str] = 'bicycle'
    level: int = OK
    message: str = ''
    time_mode: str = _key('time_mode', default='')
    time: float = _key('time [s]', '{:.6f}', 0.0)
    stamp: int = _key('stamp [ns]', default=0)          # of the current tick
    ticks: int = _key('ticks', default=0)
    finished: bool = _key('finished', default=False)
    achieved_factor: float = _key('achieved real time factor', '{:.4f}', math.nan)
    startup: float = _key('start-up [s wall]', '{:.4f}', math.nan)
    ticking: float = _key('ticking [s wall]', '{:.4f}', 0.0)
    lean: float = _key('lean [rad]', '{:.6f}', math.nan)
    rider_lean: float = _key('rider_lean [rad]', '{:.6f}', math.nan)
    speed: float = _key('speed [m/s]', '{:.6f}', math.nan)
    fall_time: typing.Optional[float] = _key('fall_time [s]', '{:.6f}')
    resets: int = _key('resets', default=0)
    rejected: int = _key('rejected commands', default=0)
    ignored: int = _key('ignored commands', default=0)
    doubled: int = _key('doubled commands', default=0)   # second answers: another graph
    zero_torque: int = _key('zero-torque ticks', default=0)
    late: int = _key('late ticks', default=0)
    resent: int = _key('re-sent states', default=0)
    held: int = _key('steps held for the recorder', default=0)
    failure: str = _key('integration failure', default='')
    conflict: str = _key('another graph', default='')    # why the plant stopped: exit 1

    @property
    def fallen(self):
        """Return whether the bicycle fell (it is then frozen until a reset)."""
        return self.fall_time is not None

    def ticking_factor(self):
        """Return simulated seconds per wall second from tick 0 to the last step."""
        return self.time / self.ticking if self.ticking > 0 else math.nan


@dataclass(frozen=True)
class ControllerReport:
    """The controller: its law and the tracking figures over every tick it answered."""

    SUBJECT: typing.ClassVar[str] = 'tracking'
    level: int = OK
    message: str = ''
    mode: str = _key('mode', default='')
    design_speed: float = _key('design_speed [m/s]', '{:g}', math.nan)
    last_stamp: typing.Optional[int] = _key('last stamp [ns]')
    ticks: int = _key('ticks answered', default=0)
    time_went_back: int = _key('time went back', default=0)   # plant restarts seen
    yaw_rate: float = _key('yaw_rate [rad/s]', '{:.9f}', math.nan)
    yaw_rate_ref: float = _key('yaw_rate_ref [rad/s]', '{:.9f}', math.nan)
    speed: float = _key('speed [m/s]', '{:.9f}', math.nan)
    final_yaw_rate_error: float = _key('final yaw-rate error [rad/s]', '{:.9f}', math.nan)
    rms_yaw_rate_error: float = _key('RMS yaw-rate error [rad/s]', '{:.9f}', math.nan)
    peak_rider_lean_torque: float = _key('peak rider lean torque [N m]', '{:.6f}', math.nan)
    peak_rear_wheel_torque: float = _key('peak rear wheel torque [N m]', '{:.6f}', math.nan)
    peak_steer_torque: float = _key('peak steer torque [N m]', '{:.6f}', math.nan)


@dataclass(frozen=True)
class FollowerReport:
    """The path follower: its path and the cross-track figures (REP 103: positive left)."""

    SUBJECT: typing.ClassVar[str] = 'path'
    level: int = OK
    message: str = ''
    points: int = _key('points', default=0)
    length: float = _key('length [m]', '{:.6f}', math.nan)
    speed: float = _key('speed [m/s]', '{:g}', math.nan)
    last_stamp: typing.Optional[int] = _key('last stamp [ns]')
    ticks: int = _key('ticks', default=0)
    cross_track_error: float = _key('cross-track error [m]', '{:.9f}', math.nan)
    heading_error: float = _key('heading error [rad]', '{:.9f}', math.nan)
    rms_cross_track_error: float = _key('RMS cross-track error [m]', '{:.9f}', math.nan)
    max_cross_track_error: float = _key('max cross-track error [m]', '{:.9f}', math.nan)
    completion_time: typing.Optional[float] = _key('completion time [s]', '{:.6f}')
    rejected_paths: int = _key('rejected paths', default=0)


REPORTS = {cls.SUBJECT: cls for cls in (PlantReport, ControllerReport, FollowerReport)}


def status_name(node_name, report_class):
    """Return the status name of a node's report: '/ns/plant: bicycle'."""
    return f'{node_name}: {report_class.SUBJECT}'


def parse_name(name):
    """Return (node's fully qualified name, report class) of a status name, or None."""
    node, _, subject = name.rpartition(': ')
    cls = REPORTS.get(subject)
    return (node, cls) if node and cls else None


def _keyed(cls):
    return [f for f in fields(cls) if 'key' in f.metadata]


def _text(value, fmt):
    if value is None:
        return ''
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return fmt.format(value)


def to_pairs(report):
    """Return the (key, text) pairs of a report's values, in the order of its fields."""
    return [(f.metadata['key'], _text(getattr(report, f.name), f.metadata['format']))
            for f in _keyed(type(report))]


def _value(text, f):
    kind = f.type
    optional = typing.get_origin(kind) is typing.Union
    if optional:
        kind = next(a for a in typing.get_args(kind) if a is not type(None))
    if optional and text == '':
        return None
    try:
        if kind is bool:
            return {'true': True, 'false': False}[text]
        if kind is int:
            return int(text)
        if kind is float:
            return float(text)
    except (KeyError, ValueError):
        return f.default          # a value this reader cannot read: as if it were not there
    return text


def from_pairs(report_class, values, level=OK, message=''):
    """Return the report of `values` ({key: text}); a missing or unreadable key: its default."""
    known = {f.name: _value(values[f.metadata['key']], f)
             for f in _keyed(report_class) if f.metadata['key'] in values}
    return report_class(level=level, message=message, **known)


def read_status(status):
    """
    Return (node's name, report) of a DiagnosticStatus, or None if it is not a report.

    Duck-typed: an rclpy message (`level` a byte) and a rosbags one (`level` an int) alike.
    """
    parsed = parse_name(status.name)
    if parsed is None:
        return None
    node, cls = parsed
    level = status.level
    level = level[0] if isinstance(level, (bytes, bytearray)) else int(level)
    values = {v.key: v.value for v in status.values}
    return node, from_pairs(cls, values, level, status.message)


def read_array(array, report_class=None):
    """Return [(node's name, report)] of a DiagnosticArray (only `report_class`'s, if given)."""
    found = (read_status(status) for status in array.status)
    return [r for r in found if r is not None
            and (report_class is None or isinstance(r[1], report_class))]
