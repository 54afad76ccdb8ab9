"""
The controller's rules of the handshake (sim/answering.py) on a fake message stream.

Each rule is one test: the stamps and contents stand for the plant's joint_states and odom
of a tick and the reference node's stamped reference; no ROS.
"""

from bike_lean_ros.sim.answering import Answer, Answering, Resend, StampPairs
import pytest

MS = 1_000_000      # [ns] a millisecond, to write stamps of a 200 Hz plant: 0, 5 MS, ...


def answered(rules, action, command=None):
    """Take an Answer as a controller does: send `command` and tell the rules."""
    assert isinstance(action, Answer), action
    rules.answered(action.stamp, command if command is not None else f'u({action.stamp})')
    return action


# -- pairing the two messages of a tick by stamp -------------------------------------------
def test_a_tick_is_complete_when_both_messages_of_its_stamp_have_come_in_either_order():
    pairs = StampPairs()
    assert pairs.first(0, 'joints 0') is None
    assert pairs.second(0, 'odom 0') == ('joints 0', 'odom 0')
    assert pairs.second(5 * MS, 'odom 5') is None       # odom first this time
    assert pairs.first(5 * MS, 'joints 5') == ('joints 5', 'odom 5')


def test_messages_of_other_stamps_do_not_pair():
    pairs = StampPairs()
    assert pairs.first(0, 'joints 0') is None
    assert pairs.second(5 * MS, 'odom 5') is None
    assert pairs.first(10 * MS, 'joints 10') is None
    assert pairs.second(0, 'odom 0') == ('joints 0', 'odom 0')


def test_a_message_waits_among_the_last_keep_of_its_topic_only():
    pairs = StampPairs(keep=2)
    for k in range(3):                       # odom of tick 0 lost: joints 0 goes first
        assert pairs.first(k, f'joints {k}') is None
    assert pairs.second(0, 'odom 0') is None
    assert pairs.second(1, 'odom 1') == ('joints 1', 'odom 1')


def test_keep_one_pairs_the_latest_of_each_topic_as_the_controller_does():
    pairs = StampPairs(keep=1)
    assert pairs.first(0, 'joints 0') is None
    assert pairs.first(5, 'joints 5') is None     # its odom 0 never came: dropped
    assert pairs.second(0, 'odom 0') is None
    assert pairs.second(5, 'odom 5') == ('joints 5', 'odom 5')


def test_a_message_sent_again_pairs_as_its_newest_copy():
    pairs = StampPairs()
    pairs.first(0, 'joints 0')
    pairs.first(0, 'joints 0 again')
    assert pairs.second(0, 'odom 0') == ('joints 0 again', 'odom 0')
    pairs.first(5, 'joints 5')
    pairs.clear()
    assert pairs.second(5, 'odom 5') is None


# -- when to answer -------------------------------------------------------------------------
def test_not_in_lockstep_each_new_state_is_answered_at_once_with_the_latest_reference():
    rules = Answering(lockstep=False)
    action = answered(rules, rules.state(0, 'x0'))
    assert (action.stamp, action.state, action.reference, action.went_back) == \
        (0, 'x0', None, False)
    assert answered(rules, rules.state(5 * MS, 'x5')).state == 'x5'


def test_in_lockstep_a_state_waits_for_the_reference_of_its_tick():
    rules = Answering(lockstep=True)
    assert rules.state(0, 'x0') is None
    assert rules.reference(5 * MS, 'r5') is None     # another tick's: still waiting
    action = answered(rules, rules.reference(0, 'r0'))
    assert (action.stamp, action.state, action.reference) == (0, 'x0', 'r0')


def test_in_lockstep_a_reference_sent_ahead_is_used_when_its_state_comes():
    rules = Answering(lockstep=True)
    assert rules.reference(0, 'r0') is None
    assert rules.reference(5 * MS, 'r5') is None
    assert answered(rules, rules.state(0, 'x0')).reference == 'r0'
    assert answered(rules, rules.state(5 * MS, 'x5')).reference == 'r5'


def test_each_state_is_answered_once():
    rules = Answering(lockstep=True)
    rules.reference(0, 'r0')
    answered(rules, rules.state(0, 'x0'))
    assert rules.reference(0, 'r0 late copy') is None    # no second answer
    assert isinstance(rules.state(0, 'x0'), Resend)      # its state again: no new answer
    assert rules.state(5 * MS, 'x5') is None             # the next waits for its r5


def test_a_state_sent_again_gets_the_same_answer_again_unchanged():
    rules = Answering(lockstep=True)
    rules.reference(0, 'r0')
    answered(rules, rules.state(0, 'x0'), command='torque_cmd 0')
    for _ in range(2):              # the plant re-sends it while nobody answers it
        assert rules.state(0, 'x0') == Resend(0, 'torque_cmd 0')
    assert rules.went_back_count == 0


def test_a_state_not_answered_yet_is_not_resent():
    rules = Answering(lockstep=True)
    assert rules.state(0, 'x0') is None
    assert rules.state(0, 'x0 again') is None              # waits, as the first did
    assert answered(rules, rules.reference(0, 'r0')).state == 'x0 again'


def test_a_stamp_below_the_last_answered_is_time_that_went_back_and_is_counted():
    rules = Answering(lockstep=False)
    for stamp in (0, 5 * MS, 10 * MS):
        assert not answered(rules, rules.state(stamp, f'x{stamp}')).went_back
    action = answered(rules, rules.state(0, 'new run x0'))     # the plant restarted
    assert action.went_back and action.state == 'new run x0'
    assert not answered(rules, rules.state(5 * MS, 'new run x5')).went_back
    assert answered(rules, rules.state(0, 'third run x0')).went_back
    assert rules.went_back_count == 2


def test_after_time_went_back_the_old_runs_references_are_not_used():
    rules = Answering(lockstep=True)
    for stamp in (0, 5 * MS, 10 * MS, 15 * MS):
        rules.reference(stamp, f'old r{stamp}')
    for stamp in (0, 5 * MS):
        answered(rules, rules.state(stamp, f'x{stamp}'))
    # The old run's references of 10 and 15 ms, never used, wait. The new run's first:
    rules.reference(0, 'new r0')
    assert answered(rules, rules.state(0, 'new x0')).reference == 'new r0'
    assert rules.state(5 * MS, 'new x5') is None       # not the old run's 5 ms reference
    assert rules.state(10 * MS, 'new x10') is None     # nor its 10 ms one: dropped
    assert answered(rules, rules.reference(10 * MS, 'new r10')).reference == 'new r10'


def test_references_kept_waiting_are_at_most_keep_the_oldest_go():
    rules = Answering(lockstep=True, keep=3)
    for k in range(5):
        rules.reference(k, f'r{k}')
    assert sorted(rules.references) == [2, 3, 4]
    assert rules.state(1, 'x1') is None


def test_lockstep_may_change_between_ticks():
    # An external controller is in lockstep while the stamped reference has a publisher.
    rules = Answering(lockstep=False)
    answered(rules, rules.state(0, 'x0'))
    rules.lockstep = True
    assert rules.state(5 * MS, 'x5') is None
    assert answered(rules, rules.reference(5 * MS, 'r5')).state == 'x5'


@pytest.mark.parametrize('lockstep', [False, True])
def test_a_whole_run_is_answered_once_a_tick_in_order(lockstep):
    rules = Answering(lockstep=lockstep)
    stamps = [k * 5 * MS for k in range(400)]
    answers = []
    for stamp in stamps:
        first = rules.state(stamp, stamp)
        second = rules.reference(stamp, -stamp)
        actions = [a for a in (first, second) if a is not None]
        assert len(actions) == 1
        answers.append(answered(rules, actions[0]))
    assert [a.stamp for a in answers] == stamps
    assert all(a.reference == (-a.stamp if lockstep else None) for a in answers)
