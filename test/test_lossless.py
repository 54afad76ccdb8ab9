"""
Nothing lost in a bag: every tick of every bicycle on every per-tick topic, at any load.

A lockstep plant waits for its recorder (`sim.ticker`: unit tests in test_ticker.py); here
a recorded fleet beside two busy processes holds every tick, and bringup's summary counts
what a bag lacks; a recorder started alone before the graph records from tick 0 (it says it
records: core/announcements.py, unit tests in test_announcements.py).
"""

import re
import signal

from bike_lean_ros.analysis import bags
from bike_lean_ros.bench.processes import busy_processes
from bike_lean_ros.core import topics
from conftest import ROOT
import pytest

RATE = 200.0
PERIOD_NS = round(1e9 / RATE)
RUN_TIMEOUT = 600.0    # [s wall] a fleet's lockstep run on a loaded machine


def tick_stamps(recording, topic):
    """Return the sorted stamps [ns] of a per-tick topic (each message's first field)."""
    return sorted(bags.nanoseconds(m.clock if topic == 'clock' else m.header.stamp)
                  for _, m in recording.messages.get(topic, ()))


def assert_every_tick(recording, ticks, where):
    """Assert each plant tick 0 .. ticks-1 is in the bag once on every per-tick topic."""
    every = [k * PERIOD_NS for k in range(ticks)]
    for topic in topics.PER_TICK:
        stamps = tick_stamps(recording, topic)
        if topic == 'reference':        # sent a tick ahead: the one after the last, too
            stamps = [s for s in stamps if s < ticks * PERIOD_NS]
        assert stamps == every, (where, topic, len(stamps), ticks,
                                 sorted(set(every) - set(stamps))[:5])


def write_bag(path, counts):
    """Write a bag of `counts[topic]` messages of each topic (bytes never read here)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        for topic, count in counts.items():
            msgtype = topics.TYPES[topic]
            connection = writer.add_connection(f'/bike0/{topic}', msgtype, typestore=store)
            for k in range(count):
                writer.write(connection, k, b'\x00\x01\x00\x00')


def test_the_summary_counts_the_tick_messages_a_bag_lacks(tmp_path):
    write_bag(tmp_path / 'bag', {'clock': 5, 'joint_states': 3, 'odom': 5, 'torque_cmd': 1})
    lost = bags.lost_ticks(tmp_path / 'bag', 4)       # the plant ticked on after its report
    assert lost == {'clock': 0, 'joint_states': 2, 'odom': 0}
    assert bags.lost_text(lost) == '2 tick messages (joint_states 2)'
    assert bags.lost_text(bags.lost_ticks(tmp_path / 'bag', 0)) == \
        '2 tick messages (joint_states 2)'
    write_bag(tmp_path / 'whole', {'clock': 2, 'joint_states': 2, 'odom': 2})
    assert bags.lost_text(bags.lost_ticks(tmp_path / 'whole', 2)) == 'none'
    assert bags.lost_ticks(tmp_path / 'whole', 3) == dict.fromkeys(bags.PER_TICK_TOPICS, 1)
    with pytest.raises(bags.BagError, match='not a readable bag'):
        bags.lost_ticks(tmp_path, 2)


@pytest.mark.graph
def test_a_recorded_lockstep_fleet_beside_two_busy_processes_holds_every_tick(graph):
    duration = 2.0
    ticks = round(duration * RATE) + 1
    record = graph.tmp_path / 'bags'
    with busy_processes(2) as busy:
        fleet = graph.start('fleet', 'bike_lean_ros.bringup', args=(
            '--fleet', str(ROOT / 'config' / 'fleets' / 'three.yaml'), '--mode', 'lockstep',
            '--duration', str(duration), '--record', str(record), '--no-markers'))
        assert fleet.wait(RUN_TIMEOUT) == 0, graph.log('fleet')[-3000:]
        assert all(b.poll() is None for b in busy)     # they were busy all along
    log = graph.log('fleet')
    lines = [line for line in log.splitlines() if re.match(r'/bike\d: t ', line)]
    assert len(lines) == 3 and all('recorded ticks lost none' in x for x in lines), log
    for k in range(3):
        assert_every_tick(bags.read(record / f'bike{k}'), ticks, f'bike{k}')


@pytest.mark.graph
def test_a_recorder_started_alone_before_the_graph_holds_every_tick_from_tick_0(graph):
    duration = 2.0
    ticks = round(duration * RATE) + 1
    bag = graph.tmp_path / 'alone'
    # It subscribes the states only SETTLE after it has seen the controller: a plant that
    # did not wait for it would be ticking by then (it fails so with announce:=false).
    recorder = graph.start_node('recorder', '-p', f'path:={bag}', '-p', 'wait_for:=torque_cmd')
    # As a user does: the recorder says it records, then the graph starts.
    assert graph.spin(120, until=lambda: 'recording' in graph.log('recorder')), \
        graph.log('recorder')
    run = graph.start('bringup', 'bike_lean_ros.bringup', args=(
        '--mode', 'lockstep', '--duration', str(duration), '--no-markers'))
    assert run.wait(RUN_TIMEOUT) == 0, graph.log('bringup')[-3000:]
    recorder.send_signal(signal.SIGINT)
    assert recorder.wait(60) == 0, graph.log('recorder')[-3000:]
    assert_every_tick(bags.read(bag), ticks, 'a recorder started alone')
