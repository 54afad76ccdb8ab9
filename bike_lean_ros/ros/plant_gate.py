"""
The plant's parameters for a run that bringup describes: its start gate, its start, its end.

The plant holds simulation time at 0 until the controller (a torque_cmd publisher) and the
subscribers of its state and clock that the run's other nodes need from tick 0 are matched
(`start_*` parameters; see `ros/nodes/plant.py`). Which they are follows from the run
(`bike_lean_ros.bringup.arguments`); the plant's own rules are here, so that bringup
passes the run and never counts another node's subscriptions. `missing` and `unmatched`
check the gate on the plant node (its graph queries, duck-typed) and `Gate` says when it
opens. Light and without rclpy:
bringup imports it before any node.
"""

from bike_lean_ros.core import graph

# The subscriptions each of the run's other nodes holds on the plant's topics, from the
# graph's table. The controller is bringup's or, with --controller external, yours: one
# joint_states and odom subscription either way (docs/your-controller.md).
_OTHERS = [name for name in graph.NODES if name != 'plant']
STATE_SUBSCRIBERS = {name: min(graph.subscriptions(name, 'joint_states'),    # both topics
                               graph.subscriptions(name, 'odom')) for name in _OTHERS}
ODOM_SUBSCRIBERS = {name: graph.subscriptions(name, 'odom') - STATE_SUBSCRIBERS[name]
                    for name in _OTHERS}                                   # odom alone
# The recorder follows /clock twice: its own subscription and its use_sim_time's.
CLOCK_SUBSCRIBERS = {name: graph.subscriptions(name, 'clock') for name in _OTHERS}


def initial_values(settings, rear_wheel_radius):
    """Return the state the plant starts from: its path's start, or its scenario's initial."""
    if settings['path']:
        from bike_lean_ros.control import path, path_following
        return path_following.start_state(path.load(settings['path']), rear_wheel_radius)
    from bike_lean_ros.control import scenario
    from bike_lean_ros.core import paths
    return scenario.load(settings['scenario'] or paths.config_file('scenarios/paper.yaml'),
                         rear_wheel_radius).initial


def missing(node, settings, recorders=0, own_clock_subscriptions=0):
    """
    Return what the plant's start still waits for, in words ('' when nothing).

    `recorders`: how many recorders besides the run's own say they record this plant's
    graph (`core/announcements.py`); each is waited for as the run's recorder is.
    `own_clock_subscriptions`: the plant's own on `clock` (until tick 0), not counted.
    """
    found = []
    if node.count_publishers('torque_cmd') < 1:
        found.append('the controller (a torque_cmd publisher)')
    besides = f' with {recorders} recorder{"s" * (recorders > 1)} announced' if recorders \
        else ''
    state = recorders * STATE_SUBSCRIBERS['recorder']
    want = settings['start_subscribers'] + state
    have = min(node.count_subscribers('joint_states'), node.count_subscribers('odom'))
    if have < want:
        found.append(f'{want} joint_states and odom subscribers ({have} so far){besides}')
    want = settings['start_odom_subscribers'] + (state if settings['start_odom_subscribers']
                                                 else 0)
    have = node.count_subscribers('odom')
    if have < want:
        found.append(f'{want} odom subscribers ({have} so far)')
    want = settings['start_clock_subscribers'] + recorders * CLOCK_SUBSCRIBERS['recorder']
    have = node.count_subscribers('clock') - own_clock_subscriptions
    if have < want:
        found.append(f'{want} clock subscribers ({have} so far){besides}')
    return ', '.join(found)


def conflict_line(node, what):
    """
    Return the one line of a plant whose namespace and domain another graph shares too.

    Two graphs under one namespace on one ROS domain take each other's states, references
    and commands: every figure of both runs is spoiled, so the plant stops (exit 1).
    """
    return (f'another graph runs in namespace {node.get_namespace()} on ROS_DOMAIN_ID '
            f'{node.context.get_domain_id()} ({what}): the two graphs take '
            "each other's messages; stopping. Give each graph its own namespace "
            '(bringup --namespace) or ROS_DOMAIN_ID')


def awaited_answer(node, time_mode, time):
    """Return what a plant whose state nobody answered waits for, in words."""
    words = (f'waiting for a torque_cmd stamped {time:.3f} s (torque_cmd publishers: '
             f'{node.count_publishers("torque_cmd")})')
    if time_mode == 'lockstep':
        words += (f'; a lockstep controller answers once the stamped reference of that tick '
                  f'has come (reference publishers: {node.count_publishers("reference")}: '
                  'the reference node, a path follower or bike-lean replay)')
    return words


def unmatched(node, publishers):
    """Return the topics of (topic, publisher) with a subscriber discovered but not matched."""
    return [topic for topic, publisher in publishers
            if publisher.get_subscription_count() < node.count_subscribers(topic)]


def seen(node, publishers):
    """Return what the plant sees of the graph: nodes, and subscribers discovered, matched."""
    return (tuple(sorted(node.get_node_names_and_namespaces())),
            tuple((node.count_subscribers(topic), publisher.get_subscription_count())
                  for topic, publisher in publishers))


class Gate:
    """
    When the plant may publish tick 0, once what the run needs is there (`missing`).

    Every subscriber already in the graph gets tick 0 (a recorder started before the graph,
    a probe): discovery shows it in stages (its node, then its subscriptions, then the
    match). The participant learns of every participant already there within a round of
    announcements (the package's Fast DDS profile: 250 ms) of its own start, and of their
    endpoints within milliseconds after. So the gate opens once the participant has
    discovered for `settle` seconds (since `discovering_since`, else the plant's own start),
    what the plant sees of the graph (`seen`) has stayed the same for `quiet` seconds, and
    every discovered subscriber is matched; at the latest `grace` seconds after the run's
    members were all there (an incompatible QoS never matches). `clock()` gives wall
    seconds.
    """

    def __init__(self, settle, quiet, grace, clock, discovering_since=None):
        self.settle = settle
        self.quiet = quiet
        self.grace = grace
        self.clock = clock
        self.created = clock() if discovering_since is None else discovering_since
        self.ready = None          # wall time at which nothing the run needs was missing
        self.seen = None
        self.since = None          # wall time since which `seen` has not changed

    def check(self, missing, now_seen, unmatched_topics):
        """Return 'wait', 'open' or 'late' (open, with subscribers that did not match)."""
        now = self.clock()
        if now_seen != self.seen:
            self.seen, self.since = now_seen, now
        if missing:
            self.ready = None
            return 'wait'
        if self.ready is None:
            self.ready = now
        settled = now - self.since >= self.quiet and now - self.created >= self.settle
        if settled and not unmatched_topics:
            return 'open'
        return 'late' if now - self.ready >= self.grace else 'wait'
