"""
Read the rosbag2 bags of the recorder (rosbags, Jazzy typestore) into model-sign curves.

`read(path)` opens a bag with `rosbags.highlevel.AnyReader` and deserializes every message;
anything that is not a readable bag (a missing or corrupt metadata.yaml, a truncated
storage file, a message that does not parse) raises BagError with one line saying so.
`curves(recording, radius)` turns the graph's topics back into the paper's quantities with
`conventions`: benchmark signs (x forward, y right, z down; a positive yaw rate turns
right), except the ground path x, y, which stays in the REP 105 odom frame (y left). Works
without ROS.
"""

from dataclasses import dataclass
import math
import pathlib

from bike_lean_ros.core import conventions, reports, topics
from bike_lean_ros.core.errors import BadInput, quote_text
import numpy as np

REFERENCE_TOPICS = ('yaw_rate_ref', 'speed_ref', 'cmd_vel', 'reference')
# The message type of every topic of the graph (by base name): a bag whose topic of that
# name has another type is refused, naming the topic and both types.
EXPECTED_TYPES = topics.TYPES


class BagError(BadInput):
    """A path that is not a readable bag; the message says why."""


@dataclass
class Recording:
    """The messages of a bag: topic base name -> list of (receive time [ns], message)."""

    path: pathlib.Path
    topics: dict      # base name -> full topic name
    types: dict       # base name -> message type
    messages: dict    # base name -> [(timestamp ns, message)]
    qos: dict         # base name -> [rosbags Qos]

    def count(self, name):
        """Return the number of messages of a topic (0 if absent)."""
        return len(self.messages.get(name, ()))


def base_name(topic):
    """Return the last part of a topic name: '/ns/odom' -> 'odom'."""
    return topic.rstrip('/').rsplit('/', 1)[-1]


def read(path):
    """Read every message of the bag at `path`; BagError if it is not a readable bag."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import get_typestore, Stores
    path = pathlib.Path(path)
    if not path.exists():
        raise BagError(f'{path}: no such bag')
    if not (path / 'metadata.yaml').is_file():
        raise BagError(f'{path}: not a rosbag2 bag (no metadata.yaml)')
    try:
        with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
            topics, types, qos, messages = {}, {}, {}, {}
            for connection in reader.connections:
                name = base_name(connection.topic)
                if name in EXPECTED_TYPES:
                    _check_connection(path, name, connection, topics, types)
                topics[name], types[name] = connection.topic, connection.msgtype
                qos[name] = list(getattr(connection.ext, 'offered_qos_profiles', []))
                messages.setdefault(name, [])
            for connection, timestamp, data in reader.messages():
                messages[base_name(connection.topic)].append(
                    (timestamp, reader.deserialize(data, connection.msgtype)))
    except BagError:
        raise
    except Exception as error:   # rosbags, mcap, sqlite3, yaml, struct: all mean unreadable
        text = str(error).strip().splitlines()[0] if str(error).strip() else ''
        raise BagError(f'{path}: not a readable bag ({type(error).__name__}'
                       f'{": " + quote_text(text) if text else ""})') from None
    return Recording(path, topics, types, messages, qos)


def _check_connection(path, name, connection, topics, types):
    """Raise BagError if a topic we read has an unexpected type, or two topics share its name."""
    expected = EXPECTED_TYPES[name]
    if connection.msgtype != expected:
        raise BagError(f'{path}: topic {quote_text(connection.topic, 100)} has type '
                       f'{quote_text(connection.msgtype, 100)}, expected {expected}')
    if name in topics and topics[name] != connection.topic:
        raise BagError(f'{path}: topics {quote_text(topics[name], 100)} and '
                       f'{quote_text(connection.topic, 100)} both end in {name}: one graph '
                       'per bag')


def nanoseconds(stamp):
    """Return the nanoseconds of a builtin_interfaces/Time."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


# What the plant publishes every control period, all with the stamp of that tick
# (diagnostics go out once a wall second and on a change, not per tick).
PER_TICK_TOPICS = tuple(t.name for t in topics.CATALOGUE
                        if t.per_tick and t.publishers == ('plant',))


def gaps(recording, period_ns):
    """
    Check that a recorded run is complete: no control tick missing in the plant's topics.

    Returns {topic: [stamps [ns] of the ticks missing]} for PER_TICK_TOPICS: every tick
    from that topic's first recorded one to the last tick of the run (in any of them; all
    three go out together, so a tick in one and not in another was lost). Empty lists:
    nothing lost. Each topic's recording may start late, at its own tick: a realtime
    graph does not wait for the recorder, whose subscriptions match one by one.
    """
    stamps = {}
    for topic in PER_TICK_TOPICS:
        messages = recording.messages.get(topic, ())
        stamps[topic] = {nanoseconds(m.clock if topic == 'clock' else m.header.stamp)
                         for _, m in messages}
    union = set().union(*stamps.values())
    if not union:
        return {topic: ['no messages'] for topic in PER_TICK_TOPICS}
    last = max(union)
    missing = {}
    for topic, present in stamps.items():
        if not present:
            missing[topic] = ['no messages']
            continue
        first = min(present)
        expected = set(range(first, last + 1, period_ns)) | {t for t in union if t >= first}
        missing[topic] = sorted(expected - present)
    return missing


def lost_ticks(path, ticks):
    """
    Return {topic: messages missing} of the plant's per-tick topics in the bag at `path`.

    From the bag's metadata (no message is read): each of PER_TICK_TOPICS should hold
    `ticks` messages (tick 0 to the plant's last, each once), or as many as the fullest of
    them (the plant may have ticked on after its last report). BagError if unreadable.
    """
    from rosbags.rosbag2 import Reader
    try:
        with Reader(pathlib.Path(path)) as reader:
            counts = dict.fromkeys(PER_TICK_TOPICS, 0)
            for connection in reader.connections:
                name = base_name(connection.topic)
                if name in counts:
                    counts[name] += connection.msgcount
    except Exception as error:   # rosbags, mcap, yaml: all mean unreadable
        raise BagError(f'{path}: not a readable bag ({type(error).__name__})') from None
    expected = max(ticks, *counts.values())
    return {name: expected - count for name, count in counts.items()}


def lost_text(lost):
    """Return a recording's losses (`lost_ticks`) in words: 'none', or 'N (clock N, ...)'."""
    missing = {name: n for name, n in lost.items() if n}
    if not missing:
        return 'none'
    return (f'{sum(missing.values())} tick messages ('
            + ', '.join(f'{name} {n}' for name, n in missing.items()) + ')')


def _by_stamp(messages):
    """Return {header stamp ns: message}, the last of each stamp (re-sends are copies)."""
    return {nanoseconds(m.header.stamp): m for _, m in messages}


def _joint(msg, name, field):
    names = list(msg.name)
    values = getattr(msg, field)
    if name not in names or len(values) != len(names):
        return math.nan
    return conventions.JOINT_SIGNS[name] * float(values[names.index(name)])


def _hold(times, events):
    """Zero-order hold of events [(time ns, value)] sampled at `times` [ns] (nan before)."""
    out = np.full(len(times), math.nan)
    if not events:
        return out
    events = sorted(events, key=lambda e: e[0])
    stamps = np.array([e[0] for e in events])
    values = np.array([e[1] for e in events], dtype=float)
    index = np.searchsorted(stamps, np.asarray(times), side='right') - 1
    valid = index >= 0
    out[valid] = values[index[valid]]
    return out


def curves(recording, radius):
    """
    Return the run of a recording as arrays, model (benchmark) signs, SI units.

    Keys: time [s] of the states (joint_states and odom of one stamp); lean, steer,
    rider_lean [rad]; lean_rate, steer_rate, rider_lean_rate, rear_wheel_rate, yaw_rate
    [rad/s]; x, y [m] (REP 105 odom frame); yaw_rate_ref, rear_wheel_rate_ref [rad/s] held
    at each state's stamp (from `reference`, else yaw_rate_ref / speed_ref / cmd_vel at
    their receive times); effort_<joint> [N m] and velocity_<joint> [rad/s] of joint_states
    (the torque applied over the step before); torque_time [s] and rider_lean_torque,
    rear_wheel_torque [N m] of torque_cmd; fell (bool) and fall_time [s] from the plant's
    diagnostics (sent at once when the status changes, so a fall is in the bag even though
    diagnostics are not per tick).
    """
    stamps, out = _state_curves(recording)
    yaw_events, wheel_events = _reference_events(recording, radius)
    out['yaw_rate_ref'] = _hold(stamps, yaw_events)
    out['rear_wheel_rate_ref'] = _hold(stamps, wheel_events)
    out.update(_torque_curves(recording))
    fall_times = [plant_fall_time(report, m.header.stamp)
                  for _, m in recording.messages.get('diagnostics', ())
                  for _, report in reports.read_array(m, reports.PlantReport)
                  if report.message == 'fallen']
    out['fell'] = bool(fall_times)
    out['fall_time'] = min(fall_times) if fall_times else math.nan
    return out


_STATE_KEYS = (['lean', 'steer', 'rider_lean', 'lean_rate', 'rear_wheel_rate', 'steer_rate',
                'rider_lean_rate', 'yaw_rate', 'x', 'y']
               + [f'effort_{j}' for j in conventions.JOINTS]
               + [f'velocity_{j}' for j in conventions.JOINTS])


def _state_curves(recording):
    """Return the stamps [ns] with both joint_states and odom, and their curves (`curves`)."""
    joints = _by_stamp(recording.messages.get('joint_states', ()))
    odometry = _by_stamp(recording.messages.get('odom', ()))
    stamps = sorted(set(joints) & set(odometry))
    rows = []
    for stamp in stamps:
        js, od = joints[stamp], odometry[stamp]
        o = od.pose.pose.orientation
        _, lean, pitch = conventions.model_angles_from_quaternion((o.x, o.y, o.z, o.w))
        w = od.twist.twist.angular
        yaw_rate, lean_rate, _ = conventions.model_rates_from_body_angular_velocity(
            lean, pitch, (w.x, w.y, w.z))
        rows.append([lean, _joint(js, 'steer', 'position'), _joint(js, 'rider_lean', 'position'),
                     lean_rate, _joint(js, 'rear_wheel', 'velocity'),
                     _joint(js, 'steer', 'velocity'), _joint(js, 'rider_lean', 'velocity'),
                     yaw_rate, od.pose.pose.position.x, od.pose.pose.position.y]
                    + [_joint(js, j, 'effort') for j in conventions.JOINTS]
                    + [_joint(js, j, 'velocity') for j in conventions.JOINTS])
    table = np.array(rows, dtype=float).reshape(len(stamps), len(_STATE_KEYS))
    out = {'time': np.array(stamps, dtype=float) * 1e-9}
    out.update((key, table[:, i]) for i, key in enumerate(_STATE_KEYS))
    return stamps, out


def _reference_events(recording, radius):
    """Return the (time [ns], value) events of the yaw-rate and wheel-rate references."""
    if recording.count('reference'):
        refs = _by_stamp(recording.messages['reference'])
        yaw_events = [(s, conventions.YAW_SIGN * m.twist.angular.z) for s, m in refs.items()]
        wheel_events = [(s, conventions.speed_to_rear_wheel_rate(m.twist.linear.x, radius))
                        for s, m in refs.items()]
        return yaw_events, wheel_events
    yaw_events = [(t, conventions.YAW_SIGN * m.data)
                  for t, m in recording.messages.get('yaw_rate_ref', ())]
    wheel_events = [(t, conventions.speed_to_rear_wheel_rate(m.data, radius))
                    for t, m in recording.messages.get('speed_ref', ())]
    for t, m in recording.messages.get('cmd_vel', ()):
        yaw_events.append((t, conventions.YAW_SIGN * m.angular.z))
        wheel_events.append((t, conventions.speed_to_rear_wheel_rate(m.linear.x, radius)))
    return yaw_events, wheel_events


def _torque_curves(recording):
    """Return torque_time [s] and the commanded torques [N m] of torque_cmd."""
    torques = _by_stamp(recording.messages.get('torque_cmd', ()))
    torque_stamps = sorted(torques)
    out = {'torque_time': np.array(torque_stamps, dtype=float) * 1e-9}
    for name, joint in zip(('rider_lean_torque', 'rear_wheel_torque'),
                           conventions.TORQUE_JOINTS):
        out[name] = np.array([_joint(torques[s], joint, 'effort') for s in torque_stamps])
    return out


def plant_fall_time(report, stamp):
    """Return the fall time [s] of a fallen plant's report, else its message stamp [s]."""
    return report.fall_time if report.fall_time is not None else nanoseconds(stamp) * 1e-9
