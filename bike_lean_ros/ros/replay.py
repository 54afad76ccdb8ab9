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
serializes them. Exits when everything is published, or on Ctrl-C.
"""

import signal
import sys
import time

from bike_lean_ros.analysis import bags
from bike_lean_ros.core.errors import EXIT_BAD_INPUT, EXIT_INTERRUPTED
LINGER = 1.0     # [s wall] after the last message, so that it is delivered before exiting
QUEUE = 1000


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


def message_class(msgtype):
    """Return the rclpy class of a Jazzy type name such as 'std_msgs/msg/Float64'."""
    import importlib
    package, _, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


def play(events, namespace='', state=None, subscribers=1):
    """
    Publish `events` on /clock time in a ROS graph; return the number published.

    Waits until every reference topic has `subscribers` subscriptions before it follows
    /clock (a lockstep plant waits for that subscription): a reference sent before a
    recorder has matched would be missing from its bag.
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
    try:
        node.get_logger().info(f'waiting for {subscribers} subscriber(s) of '
                               f'{", ".join(sorted(player.publishers))}')
        while not all(p.get_subscription_count() >= subscribers
                      for p in player.publishers.values()):
            if stop:
                raise KeyboardInterrupt
            rclpy.spin_once(node, timeout_sec=0.05)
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


def cmd_replay(args):
    """Replay the reference topics of a bag; exit 2 if it is not a readable bag."""
    try:
        recording = bags.read(args.bag)
    except bags.BagError as error:
        print(f'bike-lean: error: {error}', file=sys.stderr)
        return EXIT_BAD_INPUT
    events = schedule(recording)
    if not events:
        print(f'bike-lean: error: {args.bag}: no reference topics '
              f'({", ".join(bags.REFERENCE_TOPICS)}) to replay', file=sys.stderr)
        return EXIT_BAD_INPUT
    namespace = args.namespace
    if namespace and not namespace.startswith('/'):
        namespace = '/' + namespace
    progress = {}
    try:
        sent = play(events, namespace, progress, args.subscribers)
    except KeyboardInterrupt:
        # However many Ctrl-C came, and wherever they landed, say how far it got.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        print(f'bike-lean: replay interrupted ({progress.get("next", 0)} of {len(events)} '
              'messages replayed)', file=sys.stderr)
        return EXIT_INTERRUPTED
    print(f'replayed {sent} of {len(events)} messages of {args.bag}')
    return 0
