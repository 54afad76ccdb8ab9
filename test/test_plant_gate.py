"""When the plant publishes tick 0 (ros/plant_gate.Gate), without ROS and with a fake clock."""

from bike_lean_ros.ros.plant_gate import Gate


class FakeClock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def gate():
    clock = FakeClock()
    return Gate(settle=0.3, grace=2.0, clock=clock), clock


GRAPH = (('/plant', '/controller'), ((1, 1),))
WITH_RECORDER = (('/plant', '/controller', '/recorder'), ((2, 1),))
RECORDER_MATCHED = (('/plant', '/controller', '/recorder'), ((2, 2),))


def test_it_waits_for_what_the_run_needs_however_long():
    g, clock = gate()
    for _ in range(100):
        clock.now += 0.1
        assert g.check('the controller (a torque_cmd publisher)', GRAPH, []) == 'wait'


def test_it_opens_once_the_graph_it_sees_stays_the_same_for_the_settle_time():
    g, clock = gate()
    assert g.check('', GRAPH, []) == 'wait'        # not settle seconds since the start
    clock.now += 0.29
    assert g.check('', GRAPH, []) == 'wait'
    clock.now += 0.02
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
    clock.now += 0.31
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
