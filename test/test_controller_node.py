"""
The controller node follows the answering rules (sim/answering.py) on messages it is handed.

The node runs in this process, in a ROS domain of its own, with no graph around it: the
tests call its callbacks with the plant's messages of a tick and keep what it publishes.
"""

from types import SimpleNamespace

from bike_lean_ros import sim
from bike_lean_ros.core import reports
from bike_lean_ros.ros import messages
import domains
from geometry_msgs.msg import TwistStamped
import pytest

pytestmark = pytest.mark.graph
MS = 1_000_000    # [ns]


@pytest.fixture
def controller(free):
    """Return (a lockstep ControllerNode, the (stamp, efforts) it published, its reports)."""
    import rclpy
    from bike_lean_ros.ros.nodes.controller import ControllerNode
    from rclpy.parameter import Parameter
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domains.of_this_test())
    node = ControllerNode(context=context, parameter_overrides=[
        Parameter('time_mode', Parameter.Type.STRING, 'lockstep')])
    sent, said = [], []
    node.torque_pub = SimpleNamespace(publish=lambda m: sent.append(
        (messages.nanoseconds_of(m.header.stamp), list(m.effort))))
    node.diag_pub = SimpleNamespace(publish=lambda m: said.extend(
        r for _, r in reports.read_array(m, reports.ControllerReport)))
    try:
        yield node, sent, said
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def tick(free, stamp):
    """Return the plant's joint_states and odom of the paper's initial state at `stamp`."""
    plant = sim.Plant(free, sim.initial_state(free, {'rear_wheel_rate': -21.3, 'lean': 0.01}))
    q, rates = plant.kinematics()
    at = messages.stamp_from_nanoseconds(stamp)
    return (messages.fill_joint_state(messages.new_joint_state(), at, plant.state, rates,
                                      (0.0, 0.0)),
            messages.fill_odometry(messages.new_odometry(), at, q, rates))


def reference(stamp, speed=6.0):
    msg = TwistStamped()
    messages.set_stamp(msg.header.stamp, stamp)
    msg.twist.linear.x = speed
    return msg


def send_state(node, free, stamp):
    joints, odom = tick(free, stamp)
    node.on_joint_state(joints)
    node.on_odometry(odom)


def test_a_tick_is_answered_once_its_state_and_reference_came_and_again_when_resent(
        controller, free):
    node, sent, _ = controller
    send_state(node, free, 0)
    assert sent == []                               # lockstep: waits for the reference
    node.on_stamped_reference(reference(0))
    assert [s for s, _ in sent] == [0]
    send_state(node, free, 0)                       # the plant sent it again
    assert len(sent) == 2 and sent[1] == sent[0]
    node.on_stamped_reference(reference(5 * MS))    # sent a tick ahead
    send_state(node, free, 5 * MS)
    assert [s for s, _ in sent] == [0, 0, 5 * MS]


def test_time_that_went_back_is_counted_reported_and_said_at_most_once_a_second(
        controller, free, capfd):
    node, sent, said = controller
    runs = 5
    for _ in range(runs):         # a plant restarted again and again, within a second
        for stamp in (0, 5 * MS):
            node.on_stamped_reference(reference(stamp))
            send_state(node, free, stamp)
    assert [s for s, _ in sent] == [0, 5 * MS] * runs
    assert node.answering.went_back_count == runs - 1
    node.publish_diagnostics(force=True)
    assert said[-1].time_went_back == runs - 1 and said[-1].ticks == 2
    lines = [line for line in capfd.readouterr().err.splitlines()
             if 'simulation time went back: controller state reset' in line]
    assert 1 <= len(lines) < runs - 1, lines          # throttled (each run takes ~ms)
    assert lines[0].endswith('controller state reset (count 1)'), lines
