"""
`ros/external.answer_ticks`: a user's law answers the plant's ticks by the package's rules.

The node is a stand-in that keeps the publisher and the subscriptions the helper makes; the
tests hand its callbacks the plant's messages of a tick (no ROS graph, no rclpy.init).
"""

from bike_lean_ros import sim
from bike_lean_ros.core import conventions
from bike_lean_ros.ros import external, messages
from geometry_msgs.msg import TwistStamped
import numpy as np
import pytest
from std_msgs.msg import Float64

MS = 1_000_000
RADIUS = 0.3


class FakeNode:
    """Keeps what answer_ticks creates; `lockstep` says whether `reference` has a publisher."""

    def __init__(self, lockstep=False):
        self.lockstep = lockstep
        self.callbacks, self.sent, self.warned = {}, [], []

    def create_publisher(self, message_class, topic, depth):
        assert topic == 'torque_cmd'
        return type('Publisher', (), {'publish': lambda _, m: self.sent.append(
            (messages.nanoseconds_of(m.header.stamp), list(m.name), list(m.effort)))})()

    def create_subscription(self, message_class, topic, callback, depth):
        self.callbacks[topic] = callback

    def count_publishers(self, topic):
        return int(self.lockstep and topic == 'reference')

    def get_logger(self):
        return type('Logger', (), {'warning': lambda _, text: self.warned.append(text)})()


def tick(free, stamp, wheel_rate=-21.3):
    plant = sim.Plant(free, sim.initial_state(free, {'rear_wheel_rate': wheel_rate}))
    q, rates = plant.kinematics()
    at = messages.stamp_from_nanoseconds(stamp)
    return (messages.fill_joint_state(messages.new_joint_state(), at, plant.state, rates,
                                      (0.0, 0.0)),
            messages.fill_odometry(messages.new_odometry(), at, q, rates))


def send(node, free, stamp, **kwargs):
    joints, odom = tick(free, stamp, **kwargs)
    node.callbacks['joint_states'](joints)
    node.callbacks['odom'](odom)


@pytest.fixture
def seen():
    return []


def law(seen):
    def answer(x, z, r):
        seen.append(tuple(r))
        return np.array([1.0, -2.0])
    return answer


def test_each_tick_is_answered_once_stamped_and_signed_and_again_when_resent(free, seen):
    node = FakeNode()
    external.answer_ticks(node, law(seen), radius=RADIUS)
    send(node, free, 0)
    send(node, free, 0)                 # the plant sent it again: the same answer
    send(node, free, 5 * MS)
    signs = [conventions.JOINT_SIGNS[j] for j in ('rider_lean', 'rear_wheel')]
    answer = (['rider_lean', 'rear_wheel'], [signs[0] * 1.0, signs[1] * -2.0])
    assert node.sent == [(0, *answer), (0, *answer), (5 * MS, *answer)]
    assert len(seen) == 2               # the law ran once per tick


def test_not_in_lockstep_the_first_speed_is_held_until_a_speed_ref_comes(free, seen):
    node = FakeNode()
    external.answer_ticks(node, law(seen), radius=RADIUS)
    send(node, free, 0, wheel_rate=-20.0)
    send(node, free, 5 * MS, wheel_rate=-25.0)      # still the first state's rate
    node.callbacks['speed_ref'](Float64(data=6.0))
    node.callbacks['yaw_rate_ref'](Float64(data=0.1))
    send(node, free, 10 * MS)
    wheel = conventions.speed_to_rear_wheel_rate(6.0, RADIUS)
    assert seen[0] == pytest.approx((0.0, -20.0)) and seen[1] == seen[0]
    assert seen[2] == pytest.approx((conventions.YAW_SIGN * 0.1, wheel))


def test_in_lockstep_a_tick_waits_for_its_reference(free, seen):
    node = FakeNode(lockstep=True)
    external.answer_ticks(node, law(seen), radius=RADIUS)
    send(node, free, 0)
    assert node.sent == []
    stamped = TwistStamped()
    messages.set_stamp(stamped.header.stamp, 0)
    stamped.twist.linear.x, stamped.twist.angular.z = 7.0, 0.2
    node.callbacks['reference'](stamped)
    assert [s for s, _, _ in node.sent] == [0]
    assert seen == [pytest.approx(external.reference(0.2, 7.0, RADIUS))]


def test_a_state_that_cannot_be_read_is_warned_of_and_not_answered(free, seen):
    node = FakeNode()
    external.answer_ticks(node, law(seen), radius=RADIUS)
    joints, odom = tick(free, 0)
    joints.position[0] = float('nan')
    node.callbacks['joint_states'](joints)
    node.callbacks['odom'](odom)
    assert node.sent == [] and seen == [] and node.warned[0].startswith('state ignored')
