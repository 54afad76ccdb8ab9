"""
The package's Fast DDS profile: prompt acknowledgements and discovery, nothing else changed.

A reliable writer's subscribers acknowledge what they have only when a heartbeat comes
(Fast DDS: every 3 s by default); the graph's processes take ros/fastdds_profile.xml
(runtime.dds_profile), whose heartbeat comes every 20 ms, so that a stop's flush has its
acknowledgements at once and a lost message is repaired as soon. A participant that starts
hears of one already there at that one's next announcement (3 s by default, 250 ms under
the profile).
"""

import subprocess
import sys
import xml.etree.ElementTree as ElementTree

from bike_lean_ros.ros import runtime
import domains
import pytest

NAMESPACE = '{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}'

# A writer in one process, a reader in another: the writer publishes one message once the
# reader has matched (and its discovery heartbeats are long over), then prints whether the
# reader acknowledged it within ACK_WAIT seconds.
WRITER = """
import subprocess, sys, time
from bike_lean_ros.ros import runtime
if sys.argv[1] == 'profile':
    runtime.dds_profile()
import rclpy
from rclpy.duration import Duration
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node('writer')
publisher = node.create_publisher(String, 'acked', 10)
reader = subprocess.Popen([sys.executable, '-c', sys.argv[2]])
try:
    deadline = time.monotonic() + 120.0
    while publisher.get_subscription_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.01)
    assert publisher.get_subscription_count() == 1, 'the reader never matched'
    time.sleep(0.5)
    publisher.publish(String(data='last'))
    print(publisher.wait_for_all_acked(Duration(seconds=float(sys.argv[3]))))
finally:
    reader.kill()
    reader.wait()
"""
READER = """
import rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node('reader')
node.create_subscription(String, 'acked', lambda message: None, 10)
rclpy.spin(node)
"""
ACK_WAIT = 2.0      # [s wall] less than Fast DDS's default heartbeat period (3 s)

# Two participants in one process: `old` starts, `new` 1 s later (old's first announcements
# are over by then), then `new` looks for `old` for up to FIND_WAIT seconds and prints
# whether it found it. Without an announcement of its own, `old` is next heard of at its
# periodic announcement: after 3 s under Fast DDS's defaults, 250 ms under the profile.
LATECOMER = """
import sys, time
from bike_lean_ros.ros import runtime
if sys.argv[1] == 'profile':
    runtime.dds_profile()
import rclpy
contexts = []
def participant(name):
    context = rclpy.Context()
    rclpy.init(context=context)
    contexts.append(context)
    return rclpy.create_node(name, context=context)
old = participant('old')
time.sleep(1.0)
new = participant('new')
deadline = time.monotonic() + float(sys.argv[2])
found = False
while not found and time.monotonic() < deadline:
    found = 'old' in new.get_node_names()
    time.sleep(0.01)
print(found)
"""
FIND_WAIT = 1.0     # [s wall] less than 3 s - 1 s, more than 250 ms


def seconds(period):
    return int(period.find(f'{NAMESPACE}sec').text) + \
        int(period.find(f'{NAMESPACE}nanosec').text) * 1e-9


def test_the_profile_sets_only_the_heartbeat_and_the_announcement_periods():
    root = ElementTree.parse(runtime.DDS_PROFILE).getroot()
    assert [child.tag for child in root] == [f'{NAMESPACE}data_writer',
                                             f'{NAMESPACE}participant']
    writer, participant = root
    assert writer.get('is_default_profile') == participant.get('is_default_profile') == 'true'
    assert seconds(writer.find(f'{NAMESPACE}times/{NAMESPACE}heartbeatPeriod')) == \
        pytest.approx(0.020)
    assert len(list(writer.iter())) == 5      # data_writer, times, heartbeatPeriod, sec, nanosec
    path = '/'.join(f'{NAMESPACE}{tag}' for tag in (
        'rtps', 'builtin', 'discovery_config', 'leaseAnnouncement'))
    assert seconds(participant.find(path)) == pytest.approx(0.250)
    assert len(list(participant.iter())) == 7   # participant, 4 levels, sec, nanosec


def test_the_graphs_processes_take_it_unless_a_profile_is_given():
    environ = {}
    assert runtime.dds_profile(environ) == str(runtime.DDS_PROFILE)
    assert environ == {v: str(runtime.DDS_PROFILE) for v in runtime.DDS_PROFILE_VARIABLES}
    for variable in runtime.DDS_PROFILE_VARIABLES:
        mine = {variable: '/home/me/my_profile.xml'}
        assert runtime.dds_profile(mine) == '/home/me/my_profile.xml'
        assert mine == {variable: '/home/me/my_profile.xml'}


@pytest.mark.graph
@pytest.mark.parametrize('profile, acked', [('profile', 'True'), ('none', 'False')])
def test_a_subscriber_in_another_process_acknowledges_within_a_heartbeat(profile, acked):
    # Without the profile (the control): no acknowledgement before Fast DDS's own 3 s
    # heartbeat, which is what the profile is there for.
    env = domains.ros_env()
    for variable in runtime.DDS_PROFILE_VARIABLES:
        env.pop(variable, None)
    result = subprocess.run([sys.executable, '-c', WRITER, profile, READER, str(ACK_WAIT)],
                            env=env, capture_output=True, text=True, timeout=240)
    assert result.returncode == 0, result.stderr[-3000:]
    assert result.stdout.split() == [acked], result.stdout + result.stderr[-3000:]


@pytest.mark.graph
def test_a_participant_hears_at_once_of_one_that_was_there_before_it():
    # Without the profile, on a quiet machine, `new` does not find `old` within FIND_WAIT
    # (measured: twice of two). There is no control run here: beside busy processes Fast
    # DDS sometimes answers a newcomer's first announcements at once (2 of 3 runs), so
    # without the profile this finds `old` in time now and then.
    env = domains.ros_env()
    for variable in runtime.DDS_PROFILE_VARIABLES:
        env.pop(variable, None)
    result = subprocess.run([sys.executable, '-c', LATECOMER, 'profile', str(FIND_WAIT)],
                            env=env, capture_output=True, text=True, timeout=240)
    assert result.returncode == 0, result.stderr[-3000:]
    assert result.stdout.split() == ['True'], result.stdout + result.stderr[-3000:]
