"""
`bike-lean replay BAG`: publish the reference topics of a recorded bag into a live graph.

The topics yaw_rate_ref, speed_ref, cmd_vel and (if recorded) the stamped `reference` are
played with their recorded timing in simulation time: the node follows /clock and publishes
each message once the clock reaches its recorded time (the header stamp of `reference`, the
receive time of the others). Against a lockstep graph without its reference node
(`bringup --mode lockstep --no-reference`) this reruns the recorded run tick for tick: the
controller waits for the stamped reference of each tick; like the reference node, the
replay sends the stamped reference of a tick again whenever that tick's /clock comes again
(the plant re-sends a state nobody answered, e.g. while the graph starts), so that a
controller that joined late still gets it. The bytes published are the bag's, as rosbags
serializes them.

The run it drives ends where the replay does: once the graph is there, the plant's live
`end_time` is set to the last stamped reference replayed (else the last message's time; with
`--duration`, that), unless the plant ends sooner; the graph then finishes on that tick
(bringup ends with its summary). It says when it has sent the last message and exits a
second later, or on Ctrl-C; without a graph it gives up after `--timeout` wall seconds with
one line saying what it waited for (exit 1).
"""

import signal
import sys
import time

from bike_lean_ros.analysis import bags
from bike_lean_ros.core.errors import EXIT_BAD_INPUT, EXIT_FAILURE, EXIT_INTERRUPTED
LINGER = 1.0     # [s wall] after the last message, so that it is delivered before exiting
QUEUE = 1000
PARAMETER_WAIT = 5.0   # [s wall] for the plant's parameter services, once the graph is there


class NoGraph(Exception):
    """No graph came within the timeout: the message says what the replay waited for."""


def schedule(recording):
    """Return [(time ns, topic, msgtype, message)] of the reference topics, in playing order."""
    events = []
    for topic in bags.REFERENCE_TOPICS:
        for order, (timestamp, message) in enumerate(recording.messages.get(topic, ())):
            when = (bags.nanoseconds(message.header.stamp) if hasattr(message, 'header')
                    else timestamp)
            events.append((when, bags.REFERENCE_TOPICS.index(topic), order, topic,
                           recording.types[topic], message))
    events.sort(key=lambda e: e[:3])
    return [(e[0], e[3], e[4], e[5]) for e in events]


def end_of(events, duration=None):
    """
    Return the simulation time [s] at which a replay of `events` ends the run it drives.

    The last stamped reference (a lockstep controller answers that tick, and no later one),
    else the last message's time; with `duration` [s], that. `events` as `schedule` gives.
    """
    if duration is not None:
        return float(duration)
    stamped = [when for when, topic, _, _ in events if topic == 'reference']
    return max(stamped or [events[-1][0]]) * 1e-9


def end_the_run(node, end, spin):
    """
    Set the plant's end_time to `end` [s] unless it ends sooner; return a line saying so.

    `spin(seconds, until)` spins the node. The plant is the one in the replay's namespace.
    """
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    client = AsyncParameterClient(node, 'plant')
    if not spin(PARAMETER_WAIT, client.services_are_ready):
        return ("the plant's parameter services did not answer: the run goes on after the "
                'replay')
    future = client.get_parameters(['end_time'])
    if not spin(PARAMETER_WAIT, future.done) or not future.result().values:
        return "the plant's end_time could not be read: the run goes on after the replay"
    current = future.result().values[0].double_value
    if 0 < current <= end:
        return f'the run ends at its own end_time, t = {current:.3f} s'
    future = client.set_parameters([Parameter('end_time', Parameter.Type.DOUBLE, end)])
    if not spin(PARAMETER_WAIT, future.done) or not future.result().results[0].successful:
        return 'the plant refused the end_time: the run goes on after the replay'
    return f'the run ends with the replay, at t = {end:.3f} s'


def message_class(msgtype):
    """Return the rclpy class of a Jazzy type name such as 'std_msgs/msg/Float64'."""
    import importlib
    package, _, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


def play(events, namespace='', state=None, subscribers=1, end=None, timeout=0.0):
    """
    Publish `events` on /clock time in a ROS graph; return the number published.

    Waits until every reference topic has `subscribers` subscriptions before it follows
    /clock (a lockstep plant waits for that subscription): a reference sent before a
    recorder has matched would be missing from its bag; NoGraph after `timeout` wall
    seconds (0: never). Then the run ends at `end` [s] (`end_the_run`; None: not set).
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions
    from bike_lean_ros.ros.runtime import dds_profile, StopFlag
    # SIGINT sets a flag the loop looks at: rclpy's handler would shut the context down
    # under the node (rcl then prints about its logger), Python's raise anywhere.
    stop = StopFlag()
    dds_profile()
    rclpy.init(args=['--ros-args'] + (['-r', f'__ns:={namespace}'] if namespace else []),
               signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('replay')
    state = {} if state is None else state      # the caller's, to read after a Ctrl-C
    state.update({'next': 0, 'done': None, 'clock': None, 'interrupted': False})
    player = _Player(node, events, state)

    def spin(seconds, until):
        """Spin until `until()` or `seconds` wall seconds (0: forever); Ctrl-C raises."""
        deadline = time.monotonic() + seconds if seconds else float('inf')
        while not until():
            if stop:
                raise KeyboardInterrupt
            if time.monotonic() > deadline:
                return False
            rclpy.spin_once(node, timeout_sec=0.05)
        return True
    try:
        waited = (f'{subscribers} subscriber(s) of {", ".join(sorted(player.publishers))} '
                  f'in namespace {node.get_namespace()} on ROS_DOMAIN_ID '
                  f'{node.context.get_domain_id()}')
        node.get_logger().info(f'waiting for {waited} (a graph started with bike-lean-bringup '
                               '--mode lockstep --no-reference)')
        if not spin(timeout, lambda: all(p.get_subscription_count() >= subscribers
                                         for p in player.publishers.values())):
            raise NoGraph(f'no graph after {timeout:g} s: waited for {waited}')
        if end is not None:
            node.get_logger().info(end_the_run(node, end, spin))
        player.follow_clock()
        node.get_logger().info(f'replaying {len(events)} messages on /clock time')
        while state['done'] is None or time.monotonic() - state['done'] < LINGER:
            if stop:
                state['interrupted'] = True
                break
            rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        state['interrupted'] = True
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    if state['interrupted']:
        raise KeyboardInterrupt
    return state['next']


class _Player:
    """Publishes each event once /clock reaches its time; re-sends a tick's reference."""

    def __init__(self, node, events, state):
        from rosbags.typesys import get_typestore, Stores
        self.node, self.events, self.state = node, events, state
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self.publishers = {}
        for _, topic, msgtype, _ in events:
            if topic not in self.publishers:
                self.publishers[topic] = node.create_publisher(message_class(msgtype), topic,
                                                               QUEUE)
        self.stamped = {}    # stamp ns -> serialized `reference` of that tick, once published

    def follow_clock(self):
        """Start publishing on /clock."""
        from rosgraph_msgs.msg import Clock
        self.node.create_subscription(Clock, 'clock', self.on_clock, QUEUE)

    def on_clock(self, msg):
        """Publish every event due by this /clock."""
        from bike_lean_ros.ros import messages
        state, events = self.state, self.events
        now = messages.nanoseconds_of(msg.clock)
        if now == state['clock'] and now in self.stamped:
            self.publishers['reference'].publish(self.stamped[now])   # a re-sent tick
        state['clock'] = now
        while state['next'] < len(events) and events[state['next']][0] <= now:
            when, topic, msgtype, message = events[state['next']]
            data = bytes(self.typestore.serialize_cdr(message, msgtype))
            self.publishers[topic].publish(data)
            if topic == 'reference':
                self.stamped[when] = data
            state['next'] += 1
        if state['next'] == len(events) and state['done'] is None:
            state['done'] = time.monotonic()
            self.node.get_logger().info(f'sent the last message (t = {now * 1e-9:.3f} s)')


def cmd_replay(args):
    """Replay the reference topics of a bag; exit 2 if it is not a readable bag."""
    try:
        recording = bags.read(args.bag)
    except bags.BagError as error:
        print(f'bike-lean: error: {error}', file=sys.stderr)
        return EXIT_BAD_INPUT
    events = schedule(recording)
    if args.duration is not None:
        events = [e for e in events if e[0] <= round(args.duration * 1e9)]
    if not events:
        print(f'bike-lean: error: {args.bag}: no reference topics '
              f'({", ".join(bags.REFERENCE_TOPICS)}) to replay', file=sys.stderr)
        return EXIT_BAD_INPUT
    namespace = args.namespace
    if namespace and not namespace.startswith('/'):
        namespace = '/' + namespace
    progress = {}
    try:
        sent = play(events, namespace, progress, args.subscribers,
                    end_of(events, args.duration), args.timeout)
    except NoGraph as error:
        print(f'bike-lean: error: replay: {error}', file=sys.stderr)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        # However many Ctrl-C came, and wherever they landed, say how far it got.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        print(f'bike-lean: replay interrupted ({progress.get("next", 0)} of {len(events)} '
              'messages replayed)', file=sys.stderr)
        return EXIT_INTERRUPTED
    print(f'replayed {sent} of {len(events)} messages of {args.bag}')
    return 0
