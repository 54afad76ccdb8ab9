"""
Recording (recorder node, bringup --record), replay, plot and compare of rosbag2 bags.

Graph processes run with their own ROS_DOMAIN_ID (leased: test/domains.py) on localhost and
are stopped by process id in a finally. Exact counts: the plant publishes tick 0 only once
the controller and every state subscriber (with --record, the recorder's, which it opens
after it has seen the graph's publishers) are matched, and the recorder writes each stamp of
the per-tick topics once (a state the plant re-sends after resend_period, and the answer to
it, are dropped). Every per-tick topic then has exactly one message per tick, 1601 for 8 s
at 200 Hz (the stamped reference one more: it goes out a tick ahead), the references as many
as the reference node's rule gives (computed below) and diagnostics, which go out once a
wall second and on a change, only a handful.
"""

import math
import pathlib
import shutil
import subprocess
import time

from bag_util import assert_each_tick_once, bike_lean, bringup, DURATION, graph_env, \
    PER_TICK, PERIOD_NS, Processes, processes, RATE, ros_free_run, run_to_end, TICKS, \
    TOLERANCE
from bike_lean_ros.analysis import bags
from bike_lean_ros.control import scenario
from bike_lean_ros.core import conventions, names, paths, reports
from bike_lean_ros.model.parameters import BicycleParameters
import domains
import numpy as np
import pytest

__all__ = ['processes', 'ros_free_run']     # the fixtures, for pytest
JAZZY_TYPES = {
    'clock': 'rosgraph_msgs/msg/Clock',
    'joint_states': 'sensor_msgs/msg/JointState',
    'odom': 'nav_msgs/msg/Odometry',
    'diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
    'torque_cmd': 'sensor_msgs/msg/JointState',
    'yaw_rate_ref': 'std_msgs/msg/Float64',
    'speed_ref': 'std_msgs/msg/Float64',
    'cmd_vel': 'geometry_msgs/msg/Twist',
    'reference': 'geometry_msgs/msg/TwistStamped',
    'markers': 'visualization_msgs/msg/MarkerArray',
}


@pytest.fixture(scope='module')
def paper_run(tmp_path_factory):
    """Record the paper scenario with `bringup --mode lockstep --duration 8 --record`."""
    path = tmp_path_factory.mktemp('paper') / 'paper_bag'
    started = Processes()
    try:
        process = started.start(bringup('--mode', 'lockstep', '--duration', str(DURATION),
                                        '--record', str(path)), graph_env())
        begin = time.monotonic()
        _, err = run_to_end(process)
        wall = time.monotonic() - begin
    finally:
        started.stop()
    return path, wall, err


@pytest.fixture(scope='module')
def paper_bag(paper_run):
    return paper_run[0]


@pytest.fixture(scope='module')
def recording(paper_bag):
    return bags.read(paper_bag)


def expected_reference_times():
    """Return the simulation times [ns] at which the reference node publishes yaw_rate_ref."""
    radius = BicycleParameters.from_yaml(paths.config_file('bicycle.yaml'))['rR']
    play = scenario.load(paths.config_file('scenarios/paper.yaml'), radius)
    last, last_heartbeat, times = None, None, []
    for tick in range(TICKS):
        nanoseconds = tick * round(1e9 / RATE)
        value = play.reference(nanoseconds * 1e-9)
        # Heartbeats while the scenario lasts, and in the node's first 3 s (reference.py).
        playing = nanoseconds <= round(play.duration * 1e9) or nanoseconds < 3_000_000_000
        if value != last or (playing and nanoseconds // 1_000_000_000 != last_heartbeat):
            times.append(nanoseconds)
            last, last_heartbeat = value, nanoseconds // 1_000_000_000
    return times


def expected_reference_count():
    """Count the yaw_rate_ref (= speed_ref) the reference node publishes over the ticks."""
    return len(expected_reference_times())


# --- the bag of a lockstep run --------------------------------------------------------------

@pytest.mark.graph
def test_lockstep_bag_is_rosbag2_version_9_mcap_with_every_topic_and_its_jazzy_type(
        paper_bag, recording):
    import yaml
    info = yaml.safe_load((paper_bag / 'metadata.yaml').read_text())
    info = info['rosbag2_bagfile_information']
    assert info['version'] == 9
    assert info['storage_identifier'] == 'mcap'
    assert recording.types == JAZZY_TYPES
    assert all(topic == '/' + name for name, topic in recording.topics.items())


@pytest.mark.graph
def test_the_bag_has_the_markers_of_the_run_at_30_hz_of_simulated_time(
        recording, ros_free_run):
    """Each markers frame of the bag: its stamp at 30 Hz, the wheel where the run had it."""
    from bike_lean_ros.model import visual
    run, _ = ros_free_run
    clock = visual.MarkerClock(30.0)
    expected = [k * PERIOD_NS for k in range(TICKS) if clock.due(k * PERIOD_NS)]
    frames = [message for _, message in recording.messages['markers']]
    stamps = [m.markers[0].header.stamp.sec * 10**9 + m.markers[0].header.stamp.nanosec
              for m in frames]
    assert stamps == expected, (f'missing {sorted(set(expected) - set(stamps))[:20]}, '
                                f'unexpected {sorted(set(stamps) - set(expected))[:20]}')
    xs, ys = run.column('x'), run.column('y')
    for stamp, frame in zip(stamps[::40], frames[::40]):
        by = {(m.ns, m.id): m for m in frame.markers}
        assert all(m.header.frame_id == 'odom' for m in frame.markers)
        track = by['track', 0].points[-1] if ('track', 0) in by else None
        tick = stamp // PERIOD_NS
        # The ground track ends at the rear contact point: the run's (x, y), REP 103.
        if track is not None:
            assert (track.x, track.y) == pytest.approx((xs[tick], -ys[tick]), abs=1e-9)
        # The rear wheel's centre above it (within the lean's sideways shift).
        centre = by['wheels', 0].pose.position
        assert math.hypot(centre.x - xs[tick], centre.y + ys[tick]) < 0.05


@pytest.mark.graph
def test_each_connection_carries_the_qos_its_publisher_offered(recording):
    from rosbags.interfaces import QosDurability, QosReliability
    for name in JAZZY_TYPES:
        if name == 'cmd_vel':
            assert recording.qos[name] == []     # nobody published it
            continue
        # diagnostics: the plant's and the controller's publishers.
        assert len(recording.qos[name]) == (2 if name == 'diagnostics' else 1), name
        for qos in recording.qos[name]:
            assert qos.reliability == QosReliability.RELIABLE, name
            assert qos.durability == QosDurability.VOLATILE, name


@pytest.mark.graph
def test_every_recorded_message_deserializes_with_anyreader_and_the_jazzy_typestore(
        paper_bag):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import get_typestore, Stores
    typestore = get_typestore(Stores.ROS2_JAZZY)
    seen = set()
    with AnyReader([paper_bag], default_typestore=typestore) as reader:
        for connection, _, data in reader.messages():
            reader.deserialize(data, connection.msgtype)
            typestore.deserialize_cdr(data, connection.msgtype)   # the strict check
            seen.add(connection.msgtype)
    assert seen == set(JAZZY_TYPES.values()) - {'geometry_msgs/msg/Twist'}


@pytest.mark.graph
def test_count_of_each_topic_equals_the_count_published(recording, paper_run):
    counts = {name: recording.count(name) for name in JAZZY_TYPES}
    expected = dict.fromkeys(PER_TICK, TICKS)
    # The stamped reference goes out a tick ahead: also that of the tick after the last.
    expected.update(yaw_rate_ref=expected_reference_count(),
                    speed_ref=expected_reference_count(), cmd_vel=0, reference=TICKS + 1,
                    markers=241)      # 30 Hz of simulated time over 8 s: 0, 35 ms, ... 8 s
    assert expected['yaw_rate_ref'] == 9     # t = 0, 1 (the step), 2, ..., 8 s
    diagnostics = counts.pop('diagnostics')
    assert counts == expected
    assert_each_tick_once(recording, TICKS)
    # Diagnostics are not per tick: the plant's and the controller's, once a wall second
    # each and on a change of the plant's status (waiting, OK, finished), a handful.
    _, wall, _ = paper_run
    assert 2 <= diagnostics <= 2 * math.ceil(wall) + 8, (diagnostics, wall)


def _reports(recording, report_class):
    """Return every recorded report of `report_class` (core.reports), in order."""
    return [r for _, m in recording.messages['diagnostics']
            for _, r in reports.read_array(m, report_class)]


@pytest.mark.graph
def test_the_last_diagnostics_report_the_finished_run_and_its_tracking_figures(
        recording, ros_free_run):
    from bike_lean_ros.control import tracking
    plant = _reports(recording, reports.PlantReport)
    controller = _reports(recording, reports.ControllerReport)
    assert plant and controller
    last = plant[-1]
    assert last.message == 'finished' and last.finished, last
    assert last.ticks == TICKS - 1 and last.stamp == round(DURATION * 1e9)
    assert last.time == DURATION
    assert last.fall_time is None and last.zero_torque == 0
    assert last.rejected == 0 and last.ignored == 0
    # The controller's last report covers every tick it answered: 0 .. 8 s.
    final = controller[-1]
    assert final.ticks == TICKS
    assert final.last_stamp == round(DURATION * 1e9)
    run, _ = ros_free_run
    expected = tracking.of_run(run)
    assert expected.ticks == TICKS
    assert final.rms_yaw_rate_error == pytest.approx(
        expected.rms_yaw_rate_error, abs=TOLERANCE)
    sign = conventions.YAW_SIGN
    assert final.final_yaw_rate_error == pytest.approx(
        sign * expected.final_yaw_rate_error, abs=TOLERANCE)
    assert final.peak_rider_lean_torque == pytest.approx(
        expected.peak_rider_lean_torque, abs=1e-6)
    assert final.peak_rear_wheel_torque == pytest.approx(
        expected.peak_rear_wheel_torque, abs=1e-6)


@pytest.mark.graph
def test_log_times_are_the_simulation_times_the_messages_were_sent_at(recording):
    # A viewer that plots by log time (Foxglove's default) shows the run as it was sent.
    end = round(DURATION * 1e9)
    for name in PER_TICK:
        # Per tick: the log time is the stamp (the stamped reference's: the tick it is for).
        stamps = [bags.nanoseconds(m.clock if name == 'clock' else m.header.stamp)
                  for _, m in recording.messages[name]]
        assert [t for t, _ in recording.messages[name]] == stamps, name
    # Diagnostics: within the run, in order.
    received = [t for t, _ in recording.messages['diagnostics']]
    assert received == sorted(received) and 0 <= received[0] <= received[-1] <= end
    # yaw_rate_ref has no stamp: the time of the last /clock sent before it (wall times),
    # whenever the recorder took it. The reference node sends it on the /clock of its tick,
    # before the next tick's stamped reference, without which the plant cannot step twice:
    # so that tick, or the next one if the plant stepped first (never more, at any load).
    sent = expected_reference_times()
    received = [t for t, _ in recording.messages['yaw_rate_ref']]
    assert len(received) == len(sent)
    for this, timestamp in zip(sent, received):
        assert this <= timestamp <= this + 5_000_000, (this, timestamp)
    radius = BicycleParameters.from_yaml(paths.config_file('bicycle.yaml'))['rR']
    play = scenario.load(paths.config_file('scenarios/paper.yaml'), radius)
    values = [m.data for _, m in recording.messages['yaw_rate_ref']]
    assert values == [conventions.YAW_SIGN * play.reference(t * 1e-9)[0] for t in sent]


@pytest.mark.graph
def test_bag_curves_equal_the_ros_free_closed_loop_within_1e9(recording, ros_free_run):
    run, radius = ros_free_run
    curves = bags.curves(recording, radius)
    assert np.max(np.abs(curves['time'] - run.column('time'))) < 1e-12
    for name in ('lean', 'steer', 'rider_lean', 'lean_rate', 'rear_wheel_rate', 'steer_rate',
                 'rider_lean_rate', 'yaw_rate', 'yaw_rate_ref', 'rear_wheel_rate_ref', 'x'):
        assert np.max(np.abs(curves[name] - run.column(name))) < TOLERANCE, name
    assert np.max(np.abs(curves['y'] - conventions.YAW_SIGN * run.column('y'))) < TOLERANCE
    assert np.max(np.abs(curves['torque_time'] - run.column('time'))) < 1e-12
    for name in names.INPUTS:
        assert np.max(np.abs(curves[name] - run.column(name))) < TOLERANCE, name
    assert not curves['fell']


# --- what rosbags accepts of rclpy's bytes --------------------------------------------------

def test_rosbags_rejects_rclpy_serialized_bytes_that_the_recorder_makes_canonical():
    from bike_lean_ros.ros.nodes import recorder
    from rclpy.serialization import serialize_message
    from rosbags.serde import SerdeError
    from sensor_msgs.msg import JointState
    typestore = recorder.TYPESTORE
    msgtype = 'sensor_msgs/msg/JointState'
    raw = serialize_message(JointState())   # 8 bytes of junk after the last field
    with pytest.raises(SerdeError, match='size mismatch'):
        typestore.deserialize_cdr(raw, msgtype)
    data = recorder.canonical_cdr(raw, msgtype)
    assert len(data) == len(raw) - 8
    assert list(typestore.deserialize_cdr(data, msgtype).name) == []
    raw = serialize_message(JointState(name=['rider_lean', 'rear_wheel'], effort=[1.5, -2.0]))
    message = typestore.deserialize_cdr(recorder.canonical_cdr(raw, msgtype), msgtype)
    assert list(message.name) == ['rider_lean', 'rear_wheel']
    assert list(message.effort) == [1.5, -2.0]
    with pytest.raises(ValueError, match='not plain CDR'):
        recorder.canonical_cdr(b'\x00\x07\x00\x00' + raw[4:], msgtype)


# --- bad bags -------------------------------------------------------------------------------

def _first_mcap_chunk(data):
    """Return (offset, length) of the first Chunk record's body in MCAP bytes."""
    import struct
    position = 8    # after the magic
    while position + 9 <= len(data):
        opcode = data[position]
        length = struct.unpack_from('<Q', data, position + 1)[0]
        if opcode == 0x06:
            assert length > 8000, length
            return position + 9, length
        position += 9 + length
    raise AssertionError('no chunk in the bag')


def _damaged(kind, paper_bag, directory):
    path = directory / kind
    if kind == 'not_a_bag':
        path.mkdir()
        (path / 'notes.txt').write_text('hello')
    elif kind == 'plain_file':
        path.write_text('hello')
    elif kind == 'truncated':
        shutil.copytree(paper_bag, path)
        storage = next(path.glob('*.mcap'))
        storage.write_bytes(storage.read_bytes()[:storage.stat().st_size // 2])
    elif kind == 'corrupt_metadata':
        shutil.copytree(paper_bag, path)
        (path / 'metadata.yaml').write_text('rosbag2_bagfile_information: [1, 2\n')
    elif kind == 'corrupt_storage':
        shutil.copytree(paper_bag, path)
        storage = next(path.glob('*.mcap'))
        data = bytearray(storage.read_bytes())
        # Inside the first chunk (the messages), not in an index that a reader may skip:
        # the middle of the file can fall on a message index.
        start, length = _first_mcap_chunk(data)
        middle = start + length // 2
        data[middle:middle + 4000] = b'\xff' * 4000
        storage.write_bytes(bytes(data))
    return path


@pytest.mark.graph
@pytest.mark.parametrize('kind', ['not_a_bag', 'plain_file', 'truncated', 'corrupt_metadata',
                                  'corrupt_storage'])
@pytest.mark.parametrize('command', ['plot', 'compare', 'replay'])
def test_bad_bag_gives_one_line_error_and_exit_2(command, kind, paper_bag, tmp_path):
    path = _damaged(kind, paper_bag, tmp_path)
    args = {'plot': ['plot', str(path), '--out', str(tmp_path / 'out')],
            'compare': ['compare', str(paper_bag), str(path)],
            'replay': ['replay', str(path)]}[command]
    env = domains.ros_env()
    result = subprocess.run(bike_lean(*args), capture_output=True, text=True, timeout=60,
                            env=env)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('bike-lean: error: '), result.stderr
    assert str(path) in lines[0]


# --- plot, compare --------------------------------------------------------------------------

@pytest.mark.graph
def test_plot_writes_figures_3_and_4_and_the_path(paper_bag, tmp_path):
    result = subprocess.run(bike_lean('plot', str(paper_bag), '--out', str(tmp_path)),
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    for name in ('fig3_yaw_rate_and_wheel_rate.png', 'fig4_torques_and_angles.png',
                 'path.png'):
        assert (tmp_path / name).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


@pytest.mark.graph
def test_compare_prints_one_markdown_row_per_bag_with_the_numbers_of_the_run(
        paper_bag, tmp_path, ros_free_run):
    other = tmp_path / 'other'
    shutil.copytree(paper_bag, other)
    result = subprocess.run(bike_lean('compare', str(paper_bag), str(other), '--out',
                                      str(tmp_path / 'overlays')),
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.strip().splitlines()
    assert len(lines) == 4 and lines[0].startswith('| bag | yaw-rate RMS error')
    cells = [c.strip() for c in lines[2].strip('|').split('|')]
    run, _ = ros_free_run
    t, yaw, ref = run.column('time'), run.column('yaw_rate'), run.column('yaw_rate_ref')
    assert float(cells[1]) == pytest.approx(math.sqrt(np.mean((yaw - ref) ** 2)), abs=1e-4)
    last = t >= t[-1] - 1.0
    # REP 103, as simulate's and bringup's summaries: the model's error negated.
    assert float(cells[2]) == pytest.approx(-np.mean(yaw[last] - ref[last]), abs=1e-4)
    assert float(cells[4]) == pytest.approx(np.abs(run.column('rider_lean_torque')).max(),
                                            abs=1e-3)
    assert float(cells[5]) == pytest.approx(np.abs(run.column('rear_wheel_torque')).max(),
                                            abs=1e-3)
    assert float(cells[6]) > 0 and cells[7] == 'no'
    assert lines[3].replace(str(other), 'X').split('|')[2:] == \
        lines[2].replace(str(paper_bag), 'X').split('|')[2:]
    for name in ('compare_yaw_rate.png', 'compare_torques.png', 'compare_path.png'):
        assert (tmp_path / 'overlays' / name).is_file()


# --- replay ---------------------------------------------------------------------------------

@pytest.mark.graph
def test_replay_in_lockstep_reproduces_the_recorded_states(paper_bag, recording, tmp_path,
                                                           processes):
    duration = 3.0
    path = tmp_path / 'replayed'
    env = graph_env()
    graph = processes.start(bringup('--mode', 'lockstep', '--no-reference', '--duration',
                                    str(duration), '--record', str(path)), env)
    # The controller and the recorder: the first reference is in the new bag too.
    processes.start(bike_lean('replay', str(paper_bag), '--subscribers', '2'), env)
    run_to_end(graph)
    replayed = bags.read(path)
    radius = BicycleParameters.from_yaml(paths.config_file('bicycle.yaml'))['rR']
    original, again = bags.curves(recording, radius), bags.curves(replayed, radius)
    ticks = round(duration * RATE) + 1
    assert np.array_equal(again['time'], original['time'][:ticks])
    for name in ('lean', 'steer', 'rider_lean', 'rear_wheel_rate', 'yaw_rate', 'x', 'y',
                 'yaw_rate_ref', 'rider_lean_torque', 'rear_wheel_torque'):
        assert np.max(np.abs(again[name] - original[name][:ticks])) < TOLERANCE, name


# --- completeness of a recorded run -------------------------------------------------------

def _fake_recording(ticks_by_topic):
    from types import SimpleNamespace

    def stamp(ns):
        return SimpleNamespace(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
    messages = {}
    for topic, ticks in ticks_by_topic.items():
        made = [SimpleNamespace(clock=stamp(t)) if topic == 'clock'
                else SimpleNamespace(header=SimpleNamespace(stamp=stamp(t))) for t in ticks]
        messages[topic] = [(t, m) for t, m in zip(ticks, made)]
    return bags.Recording(pathlib.Path('fake'), {}, {}, messages, {})


def test_gaps_finds_a_lost_tick_and_accepts_topics_that_start_late():
    period = 5_000_000
    run = [k * period for k in range(10, 100)]
    assert bags.PER_TICK_TOPICS == ('clock', 'joint_states', 'odom')  # not diagnostics
    complete = _fake_recording({'clock': run, 'joint_states': run[3:], 'odom': run[1:],
                                'diagnostics': run[::200]})
    assert all(not m for m in bags.gaps(complete, period).values())
    lost = _fake_recording({'clock': run, 'joint_states': run[:40] + run[41:],
                            'odom': run[:-1]})
    missing = bags.gaps(lost, period)
    assert missing['joint_states'] == [run[40]]
    assert missing['odom'] == [run[-1]]     # the last tick went out in the others
    assert missing['clock'] == []
    assert 'diagnostics' not in missing
    assert bags.gaps(_fake_recording({'clock': run}), period)['odom'] == ['no messages']
