"""The view's layout (ROS-free) and its bad input: `bringup --view` and `bike-lean view BAG`."""

import math
import os
import signal
import socket
import subprocess
import sys
import time

from bike_lean_ros.core import names
from bike_lean_ros.view import layout, live
from cli_util import run, write_bag
from conftest import ROOT
import domains
import numpy as np
import pytest

UPRIGHT = np.zeros(len(names.FULL_STATES))


def test_the_upright_bicycle_stands_on_its_wheels(parameters):
    # Meijaard et al. 2007, Table 1: wheel base 1.02 m, wheel radii 0.3 and 0.35 m.
    parts = {s.part: s for s in layout.shapes(parameters, UPRIGHT, 0.0)}
    rear, front = parts['rear_wheel'], parts['front_wheel']
    assert rear.centre == pytest.approx((0.0, 0.0, 0.3), abs=1e-9)
    assert front.centre == pytest.approx((1.02, 0.0, 0.35), abs=1e-9)
    assert (rear.radius, front.radius) == pytest.approx((0.3, 0.35))
    # Discs about their axles: the cylinder's own z (the axle) along the ground's y.
    for wheel in (rear, front):
        x, y, z, w = wheel.quaternion
        axle_z = (2 * (y * z - w * x), 1 - 2 * (x * x + y * y))   # rotated z's (y, z)
        assert abs(axle_z[0]) == pytest.approx(1.0, abs=1e-9)
    assert parts['rider'].centre[2] > parts['rear_wheel'].centre[2] + 0.5
    assert parts['head'].centre[2] > parts['rider'].centre[2]
    assert parts['contact'].points == ((0.0, 0.0, 0.0),)
    assert {'frame', 'fork', 'handlebar'} <= set(parts)


def test_a_lean_to_the_right_tilts_the_rider_to_the_right(parameters):
    # The model's lean is positive to the right (y right); REP 103's y is left.
    state = UPRIGHT.copy()
    state[names.FULL_STATE_INDEX['lean']] = 0.3
    parts = {s.part: s for s in layout.shapes(parameters, state, 0.0)}
    assert parts['head'].centre[1] < -0.3


def test_the_plots_use_the_topics_signs():
    values = layout.plot_values({'yaw_rate': 0.2, 'steer': 0.1, 'lean': 0.05, 'speed': 5.0,
                                 'rear_wheel_torque': 3.0})
    assert values['yaw_rate'] == pytest.approx(-0.2)     # REP 103: positive turns left
    assert values['steer'] == pytest.approx(-0.1)
    assert values['lean'] == pytest.approx(0.05)
    assert values['rear_wheel_torque'] == pytest.approx(3.0)
    assert 'speed_ref' not in values
    keys = {s.key for p in layout.PLOTS for s in p.series}
    assert {'yaw_rate', 'yaw_rate_ref', 'speed', 'speed_ref', 'lean', 'steer', 'rider_lean',
            'rider_lean_torque', 'rear_wheel_torque', 'steer_torque'} == keys


def test_a_long_track_is_thinned_and_keeps_its_newest_points():
    points = [(float(i), 0.0, 0.0) for i in range(10_000)]
    thin = layout.thin_track(points)
    assert len(thin) <= layout.TRACK_POINTS
    assert thin[0] == points[0] and thin[-layout.TRACK_POINTS // 2:] == points[-250:]
    assert layout.thin_track(points[:10]) == points[:10]


def test_entity_names_of_graphs():
    assert layout.bike_name('') == 'bike'
    assert layout.bike_name('/fleet/bike2') == 'fleet_bike2'
    assert layout.follow_entity(['bike0', 'bike1']) == 'world/bike0/follow'


def bringup(*args, env=None, timeout=120):
    return subprocess.run([sys.executable, '-m', 'bike_lean_ros.bringup', '--mode', 'lockstep',
                           '--duration', '1', '--quiet', *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout, env=env or domains.ros_env())


def one_error_line(result, *words):
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and 'Traceback' not in result.stderr, result.stderr
    for word in words:
        assert word in lines[0], lines[0]
    return lines[0]


@pytest.mark.parametrize('port', ['99999', '-1', 'http', 'nan', '80.5'])
def test_a_bad_view_port_is_one_line(port):
    one_error_line(bringup('--view', '--view-port', port), '--view-port')


def test_a_view_port_in_use_is_one_line():
    with socket.socket() as taken:
        taken.bind(('127.0.0.1', 0))
        taken.listen()
        port = taken.getsockname()[1]
        one_error_line(bringup('--view', '--view-port', str(port)), '--view-port', str(port))


def test_a_view_host_not_of_this_machine_is_one_line():
    one_error_line(bringup('--view', '--view-host', '203.0.113.7'), '--view-host')


NO_RERUN = ('import sys; sys.modules["rerun"] = None; from bike_lean_ros.{module} import main; '
            'sys.exit(main({argv!r}))')


def state_bag(path, stamps=(0.0, 0.005)):
    """Write a bag of a few joint_states and odom pairs (an upright bicycle at 5 m/s)."""
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    t = store.types
    topics = []
    for stamp in stamps:
        header = t['std_msgs/msg/Header'](stamp=t['builtin_interfaces/msg/Time'](
            sec=int(stamp), nanosec=round(stamp % 1 * 1e9)), frame_id='odom')
        joints = ['steer', 'rider_lean', 'rear_wheel', 'front_wheel']
        topics.append(('/joint_states', 'sensor_msgs/msg/JointState', t[
            'sensor_msgs/msg/JointState'](header=header, name=joints, position=np.zeros(4),
                                          velocity=np.array([0.0, 0.0, 5 / 0.3, 5 / 0.35]),
                                          effort=np.zeros(4))))
        pose = t['geometry_msgs/msg/PoseWithCovariance'](pose=t['geometry_msgs/msg/Pose'](
            position=t['geometry_msgs/msg/Point'](x=5 * stamp, y=0.0, z=0.0),
            orientation=t['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0)),
            covariance=np.zeros(36))
        vector = t['geometry_msgs/msg/Vector3']
        twist = t['geometry_msgs/msg/TwistWithCovariance'](twist=t['geometry_msgs/msg/Twist'](
            linear=vector(x=5.0, y=0.0, z=0.0), angular=vector(x=0.0, y=0.0, z=0.0)),
            covariance=np.zeros(36))
        topics.append(('/odom', 'nav_msgs/msg/Odometry', t['nav_msgs/msg/Odometry'](
            header=header, child_frame_id='base_link', pose=pose, twist=twist)))
    from rosbags.rosbag2 import StoragePlugin, Writer
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connections = {}
        for i, (topic, msgtype, message) in enumerate(topics):
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=store)
            writer.write(connections[topic], 1000 + i,
                         bytes(store.serialize_cdr(message, msgtype)))
    return path


def test_without_rerun_view_says_how_to_install_it(tmp_path):
    argv = ['--mode', 'lockstep', '--duration', '1', '--quiet', '--view']
    for module, args, env in (('bringup.main', argv, domains.ros_env()),
                              ('cli', ['view', str(state_bag(tmp_path / 'bag'))], None)):
        result = subprocess.run([sys.executable, '-c', NO_RERUN.format(module=module,
                                                                       argv=args)],
                                cwd=ROOT, capture_output=True, text=True, timeout=120,
                                env=env)
        one_error_line(result, 'rerun-sdk', "pip install 'bike_lean_ros[view]'")


def test_without_rerun_a_bad_view_port_is_still_named():
    argv = ['--mode', 'lockstep', '--duration', '1', '--quiet', '--view', '--view-port', 'http']
    command = NO_RERUN.format(module='bringup.main', argv=argv)
    result = subprocess.run([sys.executable, '-c', command],
                            cwd=ROOT, capture_output=True, text=True, timeout=120,
                            env=domains.ros_env())
    assert 'rerun-sdk' not in one_error_line(result, '--view-port', 'http')


def test_bags_without_the_states_are_one_line(tmp_path):
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    clock = store.types['rosgraph_msgs/msg/Clock']
    time = store.types['builtin_interfaces/msg/Time']
    write_bag(tmp_path / 'clock_only', [('/clock', 'rosgraph_msgs/msg/Clock',
                                         clock(clock=time(sec=1, nanosec=0)))])
    (tmp_path / 'file').write_bytes(b'\0\1binary')
    for path, words in ((tmp_path / 'clock_only', ('no joint_states', 'odom')),
                        (tmp_path / 'nothing', ('no such bag',)),
                        (tmp_path / 'file', ('not a bag',)),
                        (ROOT / 'config', ('not a rosbag2 bag',))):
        result = run(['view', path])
        assert result.returncode == 2, result.stderr
        line, = result.stderr.strip().splitlines()
        assert 'Traceback' not in line and all(w in line for w in words), line


def test_view_options_are_checked_before_the_bag_is_read(tmp_path):
    result = run(['view', tmp_path / 'nothing', '--view-port', '70000'])
    assert result.returncode == 2 and '--view-port' in result.stderr, result.stderr


def test_the_view_extra_is_pinned_where_setup_reads_it():
    pins = (ROOT / 'requirements-view.txt').read_text()
    assert 'rerun-sdk==0.41.' in pins
    assert "'view'" in (ROOT / 'setup.py').read_text()
    assert math.isfinite(layout.FRAME_RATE) and layout.FRAME_RATE >= 20


def test_a_killed_viewers_settings_are_removed_by_the_next_viewer(tmp_path, monkeypatch):
    monkeypatch.setattr(live.tempfile, 'tempdir', str(tmp_path))
    gone = subprocess.Popen([sys.executable, '-c', ''])
    gone.wait()
    prefix = live.SETTINGS_PREFIX
    orphan = tmp_path / f'{prefix}{gone.pid}_x'
    living = tmp_path / f'{prefix}{os.getppid()}_y'      # pytest's parent: alive
    unnamed = tmp_path / f'{prefix}abc_z'                 # not ours to judge
    for path in (orphan, living, unnamed):
        (path / 'rerun').mkdir(parents=True)
    home = live.settings_home()
    assert not orphan.exists()
    assert living.is_dir() and unnamed.is_dir()
    assert home.parent == tmp_path and home.name.startswith(f'{prefix}{os.getpid()}_')
    assert (home / 'rerun' / 'analytics.json').is_file()


def test_ctrl_c_of_bike_lean_view_exits_130_with_one_line(tmp_path):
    if live.available():
        pytest.skip(live.available())
    bag = state_bag(tmp_path / 'bag')
    log = tmp_path / 'view.log'
    with open(log, 'w') as out:
        view = subprocess.Popen([sys.executable, '-m', 'bike_lean_ros', 'view', str(bag)],
                                cwd=ROOT, stdout=out, stderr=subprocess.PIPE, text=True,
                                start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while 'open http' not in log.read_text() and time.monotonic() < deadline:
            assert view.poll() is None, view.stderr.read()
            time.sleep(0.1)
        view.send_signal(signal.SIGINT)
        assert view.wait(60) == 130
        said = view.stderr.read().splitlines()
        assert said == [f'bike-lean: interrupted; the view of {bag} is closed'], said
    finally:
        if view.poll() is None:
            view.kill()
            view.wait()
