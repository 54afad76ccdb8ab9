"""
A recorder's receive time of a message without a stamp (core/receive_clock.py).

Such a message is received at the simulation time of the last /clock sent at or before it
arrived, by wall time; the recorder takes the wall times from rmw's message info, which
runtime.subscribe_with_info gives under every executor.
"""

import subprocess
import sys

from bike_lean_ros.core.receive_clock import ReceiveClock
import domains
import pytest

MS = 1_000_000   # [ns]


class FakeClock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


@pytest.fixture
def wall():
    return FakeClock()


@pytest.fixture
def receive(wall):
    return ReceiveClock(hold=0.5, clock=wall)


def test_a_message_is_received_on_the_last_clock_sent_before_it_arrived(receive):
    assert receive.take_clock(sent=100 * MS, simulation=2_645 * MS) == []
    assert receive.take_clock(sent=110 * MS, simulation=3_000 * MS) == []
    assert receive.take_clock(sent=130 * MS, simulation=3_005 * MS) == []
    # Taken after every one of them, but it arrived between the second and the third.
    assert receive.take_message(120 * MS, 2_645 * MS, 'ref') == [(3_000 * MS, 'ref')]
    assert receive.held == []


def test_a_message_waits_for_a_clock_sent_after_it_arrived(receive):
    receive.take_clock(sent=100 * MS, simulation=2_645 * MS)
    # The recorder is behind: the /clock messages sent before this one arrived are not in.
    assert receive.take_message(120 * MS, 2_645 * MS, 'ref') == []
    assert receive.take_clock(sent=110 * MS, simulation=3_000 * MS) == []
    assert receive.take_clock(sent=120 * MS, simulation=3_005 * MS) == []
    assert receive.take_clock(sent=125 * MS, simulation=3_010 * MS) == [(3_005 * MS, 'ref')]
    assert receive.held == []


def test_held_messages_come_out_in_the_order_they_arrived(receive):
    receive.take_clock(sent=100 * MS, simulation=1_000 * MS)
    for arrived, name in ((101, 'a'), (103, 'b'), (107, 'c')):
        assert receive.take_message(arrived * MS, 0, name) == []
    assert receive.take_clock(sent=104 * MS, simulation=1_005 * MS) == \
        [(1_000 * MS, 'a'), (1_000 * MS, 'b')]
    assert receive.take_clock(sent=108 * MS, simulation=1_010 * MS) == [(1_005 * MS, 'c')]


def test_a_held_message_gets_the_last_clock_after_the_hold(receive, wall):
    receive.take_clock(sent=100 * MS, simulation=1_000 * MS)
    assert receive.take_message(150 * MS, 0, 'paused') == []
    wall.now = 0.49
    assert receive.due() == []
    wall.now = 0.5
    assert receive.due() == [(1_000 * MS, 'paused')]
    assert receive.due() == [] and receive.held == []


def test_a_close_writes_every_held_message(receive):
    assert receive.take_message(50 * MS, 7, 'before any clock') == []
    receive.take_clock(sent=40 * MS, simulation=1_000 * MS)
    assert receive.take_message(60 * MS, 0, 'last') == []
    assert receive.flush() == [(1_000 * MS, 'before any clock'), (1_000 * MS, 'last')]
    assert receive.flush() == []


def test_never_before_the_floor(receive):
    # Wall clocks of two hosts differ: the plant's says its /clock came before; the
    # recorder's own clock (the floor) is later still.
    receive.take_clock(sent=100 * MS, simulation=1_000 * MS)
    receive.take_clock(sent=200 * MS, simulation=1_005 * MS)
    assert receive.take_message(150 * MS, 1_500 * MS, 'x') == [(1_500 * MS, 'x')]
    # Arrived before every /clock remembered: the floor.
    assert receive.take_message(10 * MS, 3, 'y') == [(3, 'y')]


def test_only_the_newest_clocks_are_kept():
    receive = ReceiveClock(keep=3, clock=FakeClock())
    for k in range(5):
        receive.take_clock(sent=k * MS, simulation=k * 5 * MS)
    assert list(receive.clocks) == [(2 * MS, 10 * MS), (3 * MS, 15 * MS), (4 * MS, 20 * MS)]


# A node that publishes to itself and prints the message info its callback gets.
INFO = """
import sys
import rclpy
from bike_lean_ros.ros import runtime
from std_msgs.msg import Float64
rclpy.init()
node = rclpy.create_node('info')
got = []
runtime.subscribe_with_info(node, Float64, 'x', lambda m, i: got.append((m.data, i)), 10)
publisher = node.create_publisher(Float64, 'x', 10)
node.create_timer(0.05, lambda: publisher.publish(Float64(data=2.5)))
executor = runtime.make_executor(sys.argv[1])
executor.add_node(node)
while not got:
    executor.spin_once(timeout_sec=0.1)
data, info = got[0]
print(data, info['source_timestamp'] > 0, info['received_timestamp'] >= info['source_timestamp'])
"""


@pytest.mark.graph
@pytest.mark.parametrize('executor', ['events', 'single'])
def test_a_subscription_gets_the_message_and_its_wall_times_on_every_executor(executor):
    result = subprocess.run([sys.executable, '-c', INFO, executor], env=domains.ros_env(),
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-3000:]
    assert result.stdout.split() == ['2.5', 'True', 'True'], result.stderr[-3000:]
