"""The steer torque and path following in the ROS graph: lockstep against the ROS-free loops."""

import math
import re
import subprocess
import sys

from bike_lean_ros import sim
from bike_lean_ros.control import config, modes, path, path_following, scenario
from bike_lean_ros.core import conventions, names, reports
from bike_lean_ros.ros import messages, path_messages
from bike_lean_ros.sim import path_loop
from conftest import ROOT
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from graph_util import Graph
from nav_msgs.msg import Odometry, Path
import numpy as np
import pids
import pytest
from std_msgs.msg import Float64
from test_graph import assert_states_match, Recorder, StandIn

pytestmark = pytest.mark.graph
CIRCLE = ROOT / 'config' / 'paths' / 'circle.yaml'
TIMEOUT = 300.0   # [s] for a lockstep run on a loaded 2-core machine


def settings_of(**changes):
    return config.validate(dict(config.load(ROOT / 'config' / 'controller.yaml'), **changes))


def steer_effort(msg):
    return dict(zip(msg.name, msg.effort))['steer']


def test_lockstep_lean_steer_matches_the_ros_free_loop_within_1e_9_at_every_tick(graph, free):
    recorder = Recorder(graph, holds=True)
    duration = 8.0
    graph.start_node('plant', '-p', 'time_mode:=lockstep', '-p', 'start_subscribers:=2',
                     '-p', 'start_clock_subscribers:=1', '-p', f'end_time:={duration}')
    graph.start_node('controller', '-p', 'time_mode:=lockstep', '-p', 'mode:=lean_steer')
    graph.start_node('reference', '-p', 'time_mode:=lockstep')
    last = round(duration * 1e9)
    assert graph.spin(TIMEOUT, until=lambda: last in recorder.joint_states
                      and last in recorder.odometry), graph.log('plant')
    settings = settings_of(mode='lean_steer')
    play = scenario.load(ROOT / 'config' / 'scenarios' / 'paper.yaml', free.parameters['rR'])
    run = sim.closed_loop(free, modes.build(free, settings), play, settings['rate'])
    assert_states_match(recorder, run, settings['rate'], duration)
    # torque_cmd names the three torques; joint_states' steer effort is the steer torque
    # applied over the period that ended at its stamp (REP 103 sign: conventions).
    assert all(sorted(m.name) == ['rear_wheel', 'rider_lean', 'steer'] for m in recorder.torques)
    dt_ns = round(1e9 / settings['rate'])
    applied = run.column('steer_torque')
    worst = max(abs(steer_effort(recorder.joint_states[k * dt_ns])
                    - conventions.JOINT_SIGNS['steer'] * applied[k - 1])
                for k in range(1, len(applied)))
    assert worst < 1e-9, worst
    assert np.abs(applied).max() > 0.1     # the steer torque did act


def test_the_plant_takes_two_or_three_efforts_and_rejects_others(graph):
    recorder = Recorder(graph)
    stand_in = StandIn(graph, recorder)
    stand_in.answering = False
    plant = graph.start_node('plant')
    assert graph.spin(60, until=lambda: 0 in recorder.odometry), graph.log('plant')
    for names_, efforts in ((['steer'], [1.0]),
                            (['rider_lean', 'rear_wheel', 'steer', 'front_wheel'], [0.0] * 4),
                            (['rider_lean', 'steer'], [0.0, 1.0]),
                            (['rear_wheel', 'steer'], [0.0, math.inf])):
        stand_in.send(names_, efforts, 0)
    assert graph.spin(30, until=lambda: recorder.diagnostics
                      and recorder.report().rejected == 4), graph.log('plant')
    assert max(recorder.odometry) == 0, 'the plant stepped without a valid command'
    # The steer mode's two (the rider's hinge passive), then all three: the plant steps on
    # them, and joint_states' steer effort is the steer torque applied (topic signs both).
    command = {}
    graph.node.create_subscription(Odometry, 'odom', lambda msg: stand_in.send(
        *command['sent'], messages.nanoseconds_of(msg.header.stamp)), 1000)
    for joints, efforts in ((['rear_wheel', 'steer'], [0.0, 0.5]),
                            (['rider_lean', 'rear_wheel', 'steer'], [0.0, 0.0, -0.25])):
        command['sent'] = (joints, efforts)
        stand_in.send(joints, efforts, max(recorder.odometry))
        assert graph.spin(60, until=lambda: steer_effort(
            recorder.joint_states[max(recorder.joint_states)]) == efforts[-1]), \
            graph.log('plant')
    assert plant.poll() is None
    assert "torque_cmd ignored: joint names ['steer']" in graph.log('plant')


def path_run_ros_free(model, followed, mode='lean_steer'):
    """Return (PathRun, rate) of `bike-lean simulate --path` on a checked path."""
    settings = settings_of(mode=mode, design_speed=followed.speed, reference_model=False)
    follower = path_following.PathFollower(followed, model.parameters['rR'],
                                           1.0 / settings['rate'], mode)
    return path_loop.closed_loop(model, modes.build(model, settings), follower,
                                 settings['rate']), settings['rate']


def assert_path_states_match(recorder, run, rate, duration):
    """As test_graph.assert_states_match, yaw compared modulo a turn (odom's is in (-pi, pi])."""
    expected = run.table
    dt_ns = round(1e9 / rate)
    ticks = range(round(duration * rate) + 1)
    missing = [k for k in ticks if k * dt_ns not in recorder.joint_states]
    assert not missing, f'ticks never published: {missing[:5]}...'
    yaw = names.FULL_STATE_INDEX['yaw']
    worst = 0.0
    for k in ticks:
        difference = recorder.full_state(k * dt_ns) - expected[k, 1:1 + len(names.FULL_STATES)]
        difference[yaw] = math.remainder(difference[yaw], 2.0 * math.pi)
        worst = max(worst, np.abs(difference).max())
    assert worst < 1e-9, worst


def follower_diagnostics(graph):
    seen = []

    def on_diag(msg):
        seen.extend(r for _, r in reports.read_array(msg, reports.FollowerReport))
    graph.node.create_subscription(DiagnosticArray, 'diagnostics', on_diag, 100)
    return seen


def test_lockstep_path_following_matches_simulate_path_within_1e_9(graph, free):
    followed = path.load(CIRCLE)
    recorder = Recorder(graph, holds=True)
    diagnostics = follower_diagnostics(graph)
    latched = graph.node.create_publisher(Path, 'path', path_messages.LATCHED)
    latched.publish(path_messages.path_message(followed))
    run, rate = path_run_ros_free(free, followed)
    duration = run.run.rows[-1][0]
    # Subscribers of odom: the controller, the follower and this probe.
    graph.start_node('plant', '-p', 'time_mode:=lockstep', '-p', 'start_subscribers:=2',
                     '-p', 'start_odom_subscribers:=3', '-p', f'path:={CIRCLE}',
                     '-p', f'end_time:={duration}')
    graph.start_node('controller', '-p', 'time_mode:=lockstep', '-p', 'mode:=lean_steer',
                     '-p', f'design_speed:={followed.speed}', '-p', 'reference_model:=false')
    graph.start_node('path_follower', '-p', 'time_mode:=lockstep', '-p', 'mode:=lean_steer',
                     '-p', f'speed:={followed.speed}')
    last = round(duration * 1e9)
    assert graph.spin(TIMEOUT, until=lambda: last in recorder.joint_states
                      and last in recorder.odometry), graph.log('path_follower')
    assert_path_states_match(recorder, run.run, rate, duration)
    summary = run.summary()
    assert summary['completion_time'] is not None and summary['rms_cross_track_error'] < 0.1
    assert graph.spin(30, until=lambda: diagnostics and diagnostics[-1].message
                      == 'completed' and diagnostics[-1].ticks
                      == round(summary['completion_time'] * rate) + 1)
    figures = diagnostics[-1]
    assert abs(figures.rms_cross_track_error - summary['rms_cross_track_error']) < 1e-9
    assert abs(figures.max_cross_track_error - summary['max_cross_track_error']) < 1e-9
    assert abs(figures.completion_time - summary['completion_time']) < 1e-6


def bad_paths(good):
    """Yield (what, nav_msgs/Path) of every fault a path message is refused for."""
    def message(xs, ys, frame='odom'):
        msg = Path()
        msg.header.frame_id = frame
        for x, y in zip(xs, ys):
            pose = PoseStamped()
            pose.pose.position.x, pose.pose.position.y = float(x), float(y)
            msg.poses.append(pose)
        return msg
    x, y = list(good.x), [conventions.YAW_SIGN * v for v in good.y]
    yield 'at least 3', message([], [])
    yield 'not a finite number', message(x[:5] + [math.nan] + x[6:], y)
    yield "frame 'map'", message(x, y, frame='map')
    yield 'a zero-length segment', message(x[:5] + [x[4]] + x[6:], y[:5] + [y[4]] + y[6:])
    tight = np.linspace(0.0, math.pi, 40)      # a half circle of 2 m: too tight at 5 m/s
    yield 'too tight', message(2.0 * np.sin(tight), 2.0 - 2.0 * np.cos(tight))


def test_bad_path_messages_are_rejected_and_the_last_good_path_stays(graph):
    good = path.load(CIRCLE)
    diagnostics = follower_diagnostics(graph)
    references = []
    graph.node.create_subscription(Float64, 'yaw_rate_ref', references.append, 100)
    follower = graph.start_node('path_follower', '-p', 'speed:=5.0')
    latched = graph.node.create_publisher(Path, 'path', path_messages.LATCHED)
    latched.publish(path_messages.path_message(good))
    assert graph.spin(120, until=lambda: 'following a path of' in graph.log(
        'path_follower')), graph.log('path_follower')
    faults = list(bad_paths(good))
    for _, msg in faults:
        latched.publish(msg)
        graph.spin(1.1)   # one warning line a kind a second: let each be heard
    assert graph.spin(30, until=lambda: diagnostics and diagnostics[-1].rejected_paths
                      == len(faults)), graph.log('path_follower')
    log = graph.log('path_follower')
    for what, _ in faults:
        assert any(what in line and 'path ignored' in line and 'the last good path stays'
                   in line for line in log.splitlines()), (what, log)
    assert diagnostics[-1].points == len(good.s)
    # It still follows the good path: on its start, heading along it, it asks for a yaw
    # rate near zero (the straight lead-in), REP 103.
    odom = messages.new_odometry()
    odom.pose.pose.position.x = float(good.x[0])
    odom.pose.pose.position.y = conventions.YAW_SIGN * float(good.y[0])
    q = conventions.quaternion_from_model(float(good.heading[0]), 0.0, 0.0)
    o = odom.pose.pose.orientation
    o.x, o.y, o.z, o.w = q
    publisher = graph.node.create_publisher(Odometry, 'odom', 10)
    assert graph.spin(60, until=lambda: publisher.get_subscription_count() > 0)
    publisher.publish(odom)
    assert graph.spin(60, until=lambda: references), graph.log('path_follower')
    assert abs(references[-1].data) < 0.05
    assert follower.poll() is None


@pytest.mark.parametrize('content, what', [
    (None, 'No such file'),
    (b'', 'empty path file'),
    (b'\x00\x01\x02\xff\xfe', 'binary'),
    (b'speed: 5.0\npoints:\n  - [0.0, 0.0, 0.0]\n  - [.nan, 1.0, 0.0]\n  - [2.0, 2.0, 0.0]\n',
     'points[1]: not a finite number'),
    (b'speed: 5.0\npoints:\n  - [0.0, 0.0, 0.0]\n  - [1.0, 1.0, 0.0]\n  - [0.5, 2.0, 0.0]\n',
     'does not increase'),
    (b'speed: 5.0\npoints:\n  - [0.0, 0.0, 0.0]\n  - [1.0, 1.0, 0.0]\n  - [2.414214, 2.0, 1.0]\n',
     'too tight'),
])
def test_bringup_path_refuses_bad_files_with_one_line_and_exit_2(tmp_path, content, what):
    file = tmp_path / 'path.yaml'
    if content is not None:
        file.write_bytes(content)
    result = subprocess.run([sys.executable, '-m', 'bike_lean_ros.bringup', '--path',
                             str(file)], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, result
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('bringup: error: --path: '), result.stderr
    assert what in lines[0] and str(file) in lines[0], lines[0]
    assert result.stdout == ''


def test_names_say_which_torques_a_command_carries():
    # The torque_cmd of each mode names its torques with their joints (conventions).
    stamp = messages.stamp_from_nanoseconds(0)
    for mode, inputs in modes.MODE_INPUTS.items():
        torques = np.array([1.0, 2.0, 3.0])[:len(names.INPUTS) if inputs == names.INPUTS
                                            else 3]
        msg = messages.torque_message(stamp, torques, inputs)
        back = messages.torques_from_message(msg)
        for name in inputs:
            i = names.INPUT_INDEX[name]
            assert back[i] == torques[i], (mode, name)
        assert dict(zip(msg.name, msg.effort)).get('steer', 0.0) == (
            conventions.JOINT_SIGNS['steer'] * 3.0 if 'steer_torque' in inputs else 0.0)


def test_bringup_path_runs_the_follower_and_its_figures_equal_simulate_path(tmp_path, free):
    g = Graph(tmp_path)       # for its environment: a leased domain, localhost discovery
    g.stop()
    process = subprocess.Popen([sys.executable, '-m', 'bike_lean_ros.bringup', '--quiet',
                                '--mode', 'lockstep', '--path', str(CIRCLE)], cwd=ROOT,
                               env=g.env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               text=True, start_new_session=True)
    try:
        out, _ = process.communicate(timeout=TIMEOUT)    # it ends when the run is done
    finally:
        pids.stop(process)
    assert process.returncode == 0, out
    match = re.search(r'path +RMS cross-track ([0-9.]+) m, max ([0-9.]+) m, completed at '
                      r't = ([0-9.]+) s', out)
    assert match, out
    summary = path_run_ros_free(free, path.load(CIRCLE))[0].summary()
    # Printed with 9 decimals (6 for the time): equal to the ROS-free figures to that.
    assert abs(float(match.group(1)) - summary['rms_cross_track_error']) <= 5e-10 + 1e-12
    assert abs(float(match.group(2)) - summary['max_cross_track_error']) <= 5e-10 + 1e-12
    assert abs(float(match.group(3)) - summary['completion_time']) <= 5e-7
    assert 'fell                no' in out and 'peak steer torque' in out


@pytest.mark.parametrize('name', ['circle', 'figure_eight', 'double_lane_change'])
def test_a_path_file_and_its_path_message_are_one_path(name):
    # What bringup publishes is what the follower rides: the same points, arc length and
    # speed, bit for bit (REP 103 y flips sign exactly), so the ROS run can equal simulate.
    followed = path.load(ROOT / 'config' / 'paths' / f'{name}.yaml')
    back = path_messages.path_from_message(path_messages.path_message(followed),
                                           followed.speed)
    for field in ('s', 'x', 'y', 'heading', 'curvature'):
        assert np.array_equal(getattr(back, field), getattr(followed, field)), field
    assert back.speed == followed.speed
