"""When the plant publishes tick 0 (ros/plant_gate.Gate), without ROS and with a fake clock."""

from bike_lean_ros.ros.plant_gate import awaited_answer, conflict_line, Gate, missing


class FakeClock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def gate(discovering_since=None):
    clock = FakeClock()
    return Gate(settle=0.3, quiet=0.1, grace=2.0, clock=clock,
                discovering_since=discovering_since), clock


GRAPH = (('/plant', '/controller'), ((1, 1),))
WITH_RECORDER = (('/plant', '/controller', '/recorder'), ((2, 1),))
RECORDER_MATCHED = (('/plant', '/controller', '/recorder'), ((2, 2),))


def test_it_waits_for_what_the_run_needs_however_long():
    g, clock = gate()
    for _ in range(100):
        clock.now += 0.1
        assert g.check('the controller (a torque_cmd publisher)', GRAPH, []) == 'wait'


def test_it_opens_settle_seconds_after_the_plants_start_with_the_graph_the_same():
    g, clock = gate()
    assert g.check('', GRAPH, []) == 'wait'        # not settle seconds since the start
    clock.now += 0.29
    assert g.check('', GRAPH, []) == 'wait'
    clock.now += 0.02
    assert g.check('', GRAPH, []) == 'open'


def test_a_participant_discovering_since_before_the_plant_counts_the_settle_from_then():
    g, clock = gate(discovering_since=100.0 - 0.5)   # bringup's monitor, 0.5 s before
    assert g.check('', GRAPH, []) == 'wait'          # the graph changed just now (first look)
    clock.now += 0.09
    assert g.check('', GRAPH, []) == 'wait'
    clock.now += 0.02
    assert g.check('', GRAPH, []) == 'open'          # quiet for 0.1 s, 0.61 s of discovery


def test_a_participant_discovering_since_just_now_still_waits_the_whole_settle():
    g, clock = gate(discovering_since=100.0 - 0.05)
    clock.now += 0.2
    assert g.check('', GRAPH, []) == 'wait'
    clock.now += 0.04
    assert g.check('', GRAPH, []) == 'wait'          # quiet 0.04 s, 0.29 s of discovery
    clock.now += 0.07
    assert g.check('', GRAPH, []) == 'open'


def test_a_subscriber_being_discovered_holds_tick_0_until_it_matched():
    # A recorder started before the graph: its node, then its subscription, then the match.
    g, clock = gate()
    clock.now += 0.5
    assert g.check('', GRAPH, []) == 'wait'         # the graph changed just now (first look)
    clock.now += 0.2
    assert g.check('', WITH_RECORDER, ['joint_states']) == 'wait'
    clock.now += 0.5
    assert g.check('', WITH_RECORDER, ['joint_states']) == 'wait'   # discovered, unmatched
    clock.now += 0.1
    assert g.check('', RECORDER_MATCHED, []) == 'wait'              # matched just now
    clock.now += 0.09
    assert g.check('', RECORDER_MATCHED, []) == 'wait'
    clock.now += 0.02
    assert g.check('', RECORDER_MATCHED, []) == 'open'


def test_a_subscriber_that_never_matches_holds_tick_0_for_the_grace_only():
    g, clock = gate()
    clock.now += 1.0
    assert g.check('', WITH_RECORDER, ['joint_states']) == 'wait'
    clock.now += 1.99
    assert g.check('', WITH_RECORDER, ['joint_states']) == 'wait'
    clock.now += 0.02
    assert g.check('', WITH_RECORDER, ['joint_states']) == 'late'


def test_the_grace_counts_from_when_nothing_was_missing():
    g, clock = gate()
    clock.now += 5.0
    assert g.check('the controller', GRAPH, []) == 'wait'
    clock.now += 0.1
    assert g.check('', WITH_RECORDER, ['odom']) == 'wait'   # 5 s in, but grace starts now
    clock.now += 1.5
    assert g.check('', WITH_RECORDER, ['odom']) == 'wait'
    clock.now += 0.6
    assert g.check('', WITH_RECORDER, ['odom']) == 'late'


class FakeGraph:
    """The plant node's graph queries that `missing` makes, with counts given."""

    def __init__(self, publishers=1, **subscribers):
        self.publishers = publishers
        self.subscribers = subscribers

    def count_publishers(self, topic):
        return self.publishers

    def count_subscribers(self, topic):
        return self.subscribers.get(topic, 0)


SETTINGS = {'start_subscribers': 1, 'start_odom_subscribers': 0, 'start_clock_subscribers': 0}


def test_an_announced_recorder_is_waited_for_as_the_runs_own():
    controller_only = FakeGraph(joint_states=1, odom=1, clock=0)
    assert missing(controller_only, SETTINGS) == ''
    said = missing(controller_only, SETTINGS, recorders=1)
    assert said == ('2 joint_states and odom subscribers (1 so far) with 1 recorder announced, '
                    '2 clock subscribers (0 so far) with 1 recorder announced')
    with_recorder = FakeGraph(joint_states=2, odom=2, clock=2)
    assert missing(with_recorder, SETTINGS, recorders=1) == ''
    assert 'with 2 recorders announced' in missing(with_recorder, SETTINGS, recorders=2)


def test_with_a_path_an_announced_recorder_counts_among_the_odom_subscribers():
    settings = dict(SETTINGS, start_odom_subscribers=2)     # the controller, the follower
    graph = FakeGraph(joint_states=2, odom=2, clock=2)
    assert missing(graph, settings, recorders=1) == '3 odom subscribers (2 so far)'
    assert missing(FakeGraph(joint_states=2, odom=3, clock=2), settings, recorders=1) == ''


def test_the_plants_own_clock_subscription_until_tick_0_is_not_a_subscriber():
    # The plant listens on clock until tick 0 for another plant's (another graph's).
    settings = dict(SETTINGS, start_clock_subscribers=1)
    graph = FakeGraph(joint_states=1, odom=1, clock=1)      # only its own
    assert missing(graph, settings, own_clock_subscriptions=1) == '1 clock subscribers (0 so far)'
    assert missing(FakeGraph(joint_states=1, odom=1, clock=2), settings,
                   own_clock_subscriptions=1) == ''


def test_an_unanswered_state_names_what_it_waits_for():
    said = awaited_answer(FakeGraph(publishers=0), 'lockstep', 8.01)
    assert said.startswith('waiting for a torque_cmd stamped 8.010 s (torque_cmd publishers: 0)')
    assert 'stamped reference of that tick' in said and '(reference publishers: 0:' in said
    assert 'reference' not in awaited_answer(FakeGraph(), 'paced', 1.0)


class FakeNode:
    """What conflict_line reads of a node: its namespace and its domain."""

    context = type('Context', (), {'get_domain_id': lambda self: 42})()

    def get_namespace(self):
        return '/bike3'


def test_the_conflict_line_names_the_namespace_the_domain_and_both_ways_out():
    line = conflict_line(FakeNode(), 'its plant publishes clock')
    assert line.startswith('another graph runs in namespace /bike3 on ROS_DOMAIN_ID 42 '
                           '(its plant publishes clock)')
    assert line.endswith('its own namespace (bringup --namespace) or ROS_DOMAIN_ID')
    assert '\n' not in line
