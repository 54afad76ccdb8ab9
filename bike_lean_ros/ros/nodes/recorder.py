"""
The recorder node: writes every topic of the graph into a rosbag2 bag with `rosbags`.

The bag is version 9, MCAP storage (`storage` sqlite3 on request), with the message types
of ROS 2 Jazzy; each message's log time is the simulation time at which it was sent, in
nanoseconds: a per-tick message's stamp (clock, joint_states, odom, torque_cmd, the stamped
reference), and for a message without a stamp of its own (a reference, diagnostics,
markers) the time of the last /clock sent before it, by the wall times the middleware
gives both (`core/receive_clock.py`; never before the run's first /clock). A viewer that
plots by log time shows the run as sent, whenever the recorder took it. Each connection carries
the QoS profiles its publishers offered, read from the graph when the topic's first
message arrives.

rclpy's raw bytes are not always what rosbags accepts: rosbags requires plain CDR
(encapsulation 00 00 or 00 01) and at most 3 bytes after the last field, while rclpy's own
serializer (`serialize_message`, and anything published from it) leaves up to 8 bytes of
uninitialized memory after the message and in the alignment padding. So every message is
parsed with the Jazzy typestore and written re-serialized by rosbags: byte for byte
what rosbags would write, padding zeroed, and the same values.

Messages are written as they arrive (one without a stamp once a /clock sent after it
is in, or after ReceiveClock's hold). SIGINT or SIGTERM first drains what is still queued
(`core/drain.py`: until nothing has arrived for a while, sooner once every publisher has
gone, at most DRAIN seconds; a second signal stops at once), then closes the bag
(metadata.yaml) with everything received, and logs the counts per topic. A `path` that
exists already is refused (exit 2), never overwritten. A state the plant sent again (to a
controller that restarted) and the answer to it are recorded once: on the per-tick topics
a message with the stamp of the one before it is not written again.

The recorder tells the graph how far it has written (`recorder/progress`,
builtin_interfaces/Time): the last stamp written of every per-tick topic it has seen, once
every PROGRESS_EVERY per-tick messages and, if it moved since, on a PROGRESS_PERIOD wall
timer. A lockstep or paced plant holds its step while it is too far ahead of that
(`sim.ticker`), so that the publishers' history never drops a tick the bag has not got.
"""

import collections
import pathlib
import signal
import struct
import sys
import time

from bike_lean_ros.core import announcements, drain, topics
from bike_lean_ros.core.drain import Drain
from bike_lean_ros.core.receive_clock import ReceiveClock
from bike_lean_ros.model.parameters import ParameterError
from bike_lean_ros.ros import node_parameters, preamble, runtime, wiring
from bike_lean_ros.ros.replay import message_class
from builtin_interfaces.msg import Time
from rclpy.clock import Clock as SteadyClock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, \
    QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores

# Every recorded topic of the graph: (relative name, rclpy class, Jazzy type name).
TOPICS = tuple((name, message_class(topics.TYPES[name]), topics.TYPES[name])
               for name in topics.RECORDED)
# The topics the plant's lockstep start counts subscribers of: subscribed last (see wait_for).
GATED = ('joint_states', 'odom')
# Topics with one message a tick, each stamped first thing (Clock.clock, or Header.stamp):
# the CDR bytes 4..12 after the encapsulation header are the stamp.
STAMPED_PER_TICK = topics.PER_TICK
STAMP_BYTES = slice(4, 12)
RECENT = 16   # stamps remembered per topic (a re-send repeats the last one or two)
STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
BAG_VERSION = 9
SETTLE = 0.5   # [s wall] after every awaited publisher is seen, before subscribing GATED
DRAIN = 10.0   # [s wall] at most between SIGINT / SIGTERM and closing the bag (a recorder
#                behind a fast lockstep run on a busy machine takes seconds to catch up)
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
PROGRESS_EVERY = 16     # per-tick messages written between two progress messages (3 ticks)
PROGRESS_PERIOD = 0.02  # [s wall] a progress that moved goes out at least this often

# Bags still open, closed by main()'s finally whatever happened to the node.
_OPEN = []


def canonical_cdr(raw, msgtype, typestore=TYPESTORE):
    """
    Return `raw` CDR bytes of `msgtype` as rosbags serializes them; ValueError if unreadable.

    rosbags' deserialize_cdr accepts only encapsulation 00 00 / 00 01 and at most 3 bytes
    after the message; the generated parser itself reads what it needs and ignores the
    rest, so parse with it, then serialize again (same byte order, zeroed padding).
    """
    raw = bytes(raw)
    if len(raw) < 4 or raw[:2] not in (b'\x00\x00', b'\x00\x01'):
        raise ValueError(f'not plain CDR (encapsulation {raw[:4].hex()})')
    msgdef = typestore.get_msgdef(msgtype)
    little = raw[1] == 1
    parse = msgdef.deserialize_cdr_le if little else msgdef.deserialize_cdr_be
    try:
        message, _ = parse(raw[4:], 0, msgdef.cls, typestore)
    except Exception as error:   # struct.error, UnicodeDecodeError, SerdeError, ...
        raise ValueError(f'cannot parse {msgtype}: {error}') from None
    return bytes(typestore.serialize_cdr(message, msgtype, little_endian=little))


def stamp_nanoseconds(data):
    """Return the stamp [ns] of a per-tick message's plain CDR bytes (its first field)."""
    seconds, nanoseconds = struct.unpack('<iI' if data[1] == 1 else '>iI', data[STAMP_BYTES])
    return seconds * 1_000_000_000 + nanoseconds


def _time(duration):
    seconds, nanoseconds = divmod(int(duration.nanoseconds), 1_000_000_000)
    return QosTime(seconds, nanoseconds)


def rosbags_qos(profile):
    """Return the rosbags Qos of an rclpy QoSProfile (as get_publishers_info_by_topic gives)."""
    def policy(enum, value):
        return enum.__members__.get(value.name, enum.UNKNOWN)
    return Qos(policy(QosHistory, profile.history), int(profile.depth),
               policy(QosReliability, profile.reliability),
               policy(QosDurability, profile.durability),
               _time(profile.deadline), _time(profile.lifespan),
               policy(QosLiveliness, profile.liveliness),
               _time(profile.liveliness_lease_duration),
               bool(profile.avoid_ros_namespace_conventions))


class Bag:
    """A rosbags Writer with one connection per topic, created at the topic's first message."""

    def __init__(self, path, storage):
        self.path = pathlib.Path(path)
        self.writer = Writer(self.path, version=BAG_VERSION, storage_plugin=STORAGES[storage])
        self.writer.open()
        self.connections = {}
        self.counts = {}
        _OPEN.append(self)

    def connection(self, topic, msgtype, qos):
        """Return the connection of `topic`, adding it with the offered `qos` profiles."""
        if topic not in self.connections:
            self.connections[topic] = self.writer.add_connection(
                topic, msgtype, typestore=TYPESTORE, offered_qos_profiles=qos)
            self.counts[topic] = 0
        return self.connections[topic]

    def write(self, connection, timestamp, data):
        self.writer.write(connection, int(timestamp), data)
        self.counts[connection.topic] += 1

    def close(self):
        """Close the bag (writes metadata.yaml); return the counts line, or None if closed."""
        if self not in _OPEN:
            return None
        _OPEN.remove(self)
        self.writer.close()
        counts = ', '.join(f'{topic} {count}' for topic, count in self.counts.items())
        return f'closed {self.path}: {sum(self.counts.values())} messages ({counts})'


class RecorderNode(Node):
    """Subscribes to every topic of the graph, raw, and writes the bytes into a bag."""

    NAME = 'recorder'

    def __init__(self, **node_options):
        overrides = [Parameter('use_sim_time', Parameter.Type.BOOL, True),
                     *node_options.pop('parameter_overrides', ())]
        super().__init__(self.NAME, parameter_overrides=overrides, **node_options)
        _, values = preamble.begin(self)
        self.closed = False
        path, storage, wait_for = values['path'], values['storage'], values['wait_for']
        where = node_parameters.where(self)
        if not path:
            raise ParameterError(f'{where}: path: the bag directory is required')
        if pathlib.Path(path).exists():
            raise ParameterError(f'{where}: path: {path} exists already; not overwriting it')
        self.wait_for = [t.strip() for t in wait_for.split(',') if t.strip()]
        unknown = sorted(set(self.wait_for) - {t for t, _, _ in TOPICS})
        if unknown:
            raise ParameterError(f'{where}: wait_for: unknown topics {", ".join(unknown)}')
        self.bag = Bag(path, storage)
        self.types = {topic: msgtype for topic, _, msgtype in TOPICS}
        self.topic_names = {}          # relative name -> resolved name
        self.first_clock = None        # [ns] of the first /clock, once it came
        self.early = []                # (topic, data) received before the first /clock
        self.rejected = 0
        self.duplicates = 0
        self.recent = {topic: collections.deque(maxlen=RECENT) for topic in STAMPED_PER_TICK}
        self.all_seen = None
        self.drain = Drain(DRAIN)
        self.receive_clock = ReceiveClock()
        # First, so that whoever discovers the recorder's subscriptions finds it too.
        self.progress_pub = wiring.publisher(self, Time, topics.PROGRESS)
        self.written = {}              # per-tick topic -> last stamp [ns] written
        self.progress = (None, 0)      # (stamp [ns] published last, written since)
        for topic, cls, _ in TOPICS:
            if topic not in GATED or not self.wait_for:
                self._subscribe(topic, cls)
        steady = SteadyClock(clock_type=ClockType.STEADY_TIME)
        if self.wait_for:
            self.gate_timer = self.create_timer(0.05, self.open_gate, clock=steady)
        # Our own handlers instead of rclpy's, which would end the spin at once and lose
        # what is still queued; the wall timer wakes the executor so that they run.
        signal.signal(signal.SIGINT, self.on_signal)
        signal.signal(signal.SIGTERM, self.on_signal)
        self.create_timer(drain.CHECK, self.stop_when_drained, clock=steady)
        self.create_timer(PROGRESS_PERIOD, self.publish_progress, clock=steady)
        # Last: a plant that reads it waits for the subscriptions above.
        self.announcement = self.announce() if values['announce'] else None
        self.get_logger().info(f'recording {len(TOPICS)} topics into {path} ({storage})')

    def announce(self):
        """Say that this recorder records (core/announcements.py); return its entry or None."""
        try:
            return announcements.announce(self.context.get_domain_id(), self.get_namespace())
        except OSError as error:
            self.get_logger().warning(f'announce: not announced ({error}): a plant that '
                                      'starts later may not wait for this recorder')
            return None

    def _subscribe(self, topic, cls):
        if topic in STAMPED_PER_TICK and topic != 'clock':
            subscription = wiring.subscription(
                self, cls, topic, lambda data, t=topic: self.on_message(t, data), raw=True)
        else:      # /clock and the unstamped topics: their wall times (core/receive_clock.py)
            subscription = wiring.subscription(
                self, cls, topic, lambda data, info, t=topic: self.on_message(t, data, info),
                raw=True, info=True)
        self.topic_names[topic] = subscription.topic_name

    def open_gate(self):
        """Subscribe joint_states and odom once a publisher of every wait_for topic is seen."""
        if any(self.count_publishers(t) == 0 for t in self.wait_for):
            return
        now = time.monotonic()
        if self.all_seen is None:
            self.all_seen = now
        if now - self.all_seen < SETTLE:
            return
        self.gate_timer.cancel()
        self.destroy_timer(self.gate_timer)
        for topic, cls, _ in TOPICS:
            if topic in GATED:
                self._subscribe(topic, cls)

    def on_signal(self, signum, frame):
        """First SIGINT / SIGTERM: drain and stop; a second one: stop now."""
        if not self.drain.request():
            raise KeyboardInterrupt

    def stop_when_drained(self):
        """Write what waited its hold for a /clock; after a stop request, end when drained."""
        self._write_settled(self.receive_clock.due())
        if self.drain.done(sum(self.count_publishers(name)
                               for name in self.topic_names.values())):
            self.context.try_shutdown()

    def offered_qos(self, topic, quiet=False):
        """Return the QoS profiles the publishers of `topic` offer (empty if none is known)."""
        try:
            infos = self.get_publishers_info_by_topic(self.topic_names[topic])
        except Exception as error:   # graph query failures must not lose the message
            if not quiet:
                self.get_logger().warning(f'QoS of {topic} unknown: {error}')
            return []
        return [rosbags_qos(info.qos_profile) for info in infos]

    def on_message(self, topic, raw, info=None):
        """Write one received message (raw CDR) with its receive time (`info`: rmw's)."""
        self.drain.took_message()
        msgtype = self.types[topic]
        try:
            data = canonical_cdr(raw, msgtype)
        except ValueError as error:
            self.rejected += 1
            self.get_logger().warning(f'{topic}: message not recorded: {error}',
                                      throttle_duration_sec=1.0)
            return
        if topic in STAMPED_PER_TICK:
            stamp, recent = data[STAMP_BYTES], self.recent[topic]
            if stamp in recent:
                self.duplicates += 1      # a re-sent tick: in the bag once
                return
            recent.append(stamp)
            self.written[topic] = stamp_nanoseconds(data)
        if topic == 'clock':
            now = self.written[topic]
            self._write_settled(self.receive_clock.take_clock(info['source_timestamp'], now))
            if self.first_clock is None:
                self.first_clock = now
                for early_topic, early_data in self.early:
                    self._write(early_topic, self.log_time(early_topic, early_data),
                                early_data)
                self.early = []
        elif self.first_clock is None:
            self.early.append((topic, data))
            return
        elif topic not in STAMPED_PER_TICK:
            self._write_settled(self.receive_clock.take_message(
                info['source_timestamp'], self.first_clock, (topic, data)))
            return
        else:
            now = stamp_nanoseconds(data)
        self._write(topic, now, data)
        if topic in STAMPED_PER_TICK:
            published, since = self.progress
            self.progress = (published, since + 1)
            if since + 1 >= PROGRESS_EVERY:
                self.publish_progress()

    def log_time(self, topic, data):
        """Return the log time [ns] of a message that came before the first /clock."""
        return stamp_nanoseconds(data) if topic in STAMPED_PER_TICK else self.first_clock

    def publish_progress(self):
        """Publish the last stamp written of every per-tick topic seen, if it moved."""
        if not self.written:
            return
        stamp = min(self.written.values())
        if stamp != self.progress[0]:
            self.progress_pub.publish(Time(sec=stamp // 1_000_000_000,
                                           nanosec=stamp % 1_000_000_000))
        self.progress = (stamp, 0)

    def _write_settled(self, settled):
        for timestamp, (topic, data) in settled:
            self._write(topic, timestamp, data)

    def _write(self, topic, timestamp, data):
        name = self.topic_names[topic]
        connection = self.bag.connections.get(name)
        if connection is None:   # the graph query for the QoS once a topic, not a message
            connection = self.bag.connection(name, self.types[topic], self.offered_qos(topic))
        self.bag.write(connection, timestamp, data)

    def close(self):
        """Write what is still held, add the silent topics' connections and close the bag."""
        if self.closed:
            return
        self.closed = True
        if self.announcement is not None:
            announcements.withdraw(self.announcement)
            self.announcement = None
        self._write_settled(self.receive_clock.flush())
        for topic, data in self.early:
            self._write(topic, 0, data)
        self.early = []
        for topic, _, msgtype in TOPICS:
            if topic in self.topic_names and self.topic_names[topic] not in self.bag.connections:
                self.bag.connection(self.topic_names[topic], msgtype,
                                    self.offered_qos(topic, quiet=True))
        line = self.bag.close()
        if line:
            if self.rejected:
                line += f'; {self.rejected} unreadable messages not recorded'
            if self.duplicates:
                line += f'; {self.duplicates} re-sent ticks recorded once'
            self.get_logger().info(line)

    def destroy_node(self):
        self.close()
        super().destroy_node()


def main(args=None):
    """Run the recorder node; the bag is closed whatever ends the run."""
    try:
        return runtime.run(RecorderNode, args)
    finally:
        for bag in list(_OPEN):
            line = bag.close()
            if line:
                print(f'recorder: {line}', file=sys.stderr)


if __name__ == '__main__':
    runtime.exit_now(main())
