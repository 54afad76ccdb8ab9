"""
`bike-lean animate` (issue 13) and the geometry it draws (`model.geometry`).

The geometry is checked against the model's own constraints: the wheel centres at their
radii above the ground and a wheelbase apart at rest, both contact points on the ground in
a leaned, steered turn (the pitch from `Bicycle.pitch`), the rider's roll relative to the
frame equal to the rider lean. The animation is checked as a user meets it: a GIF whose
frames show the bicycle moving, from a CSV and from a bag of the same run.
"""

import math
import os
import subprocess
import sys

from bike_lean_ros import sim
from bike_lean_ros.analysis import animation
from bike_lean_ros.core import conventions, names
from bike_lean_ros.model import geometry
from conftest import ROOT
import numpy as np
import pytest

S = names.FULL_STATE_INDEX
TIMEOUT = 300


def bike_lean(*args, **kwargs):
    return subprocess.run([sys.executable, '-m', 'bike_lean_ros', *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=TIMEOUT, **kwargs)


def state(**values):
    out = np.zeros(len(names.FULL_STATES))
    for name, value in values.items():
        out[S[name]] = value
    return out


# -- geometry ----------------------------------------------------------------------------------
def test_at_rest_the_wheel_centres_are_at_their_radii_a_wheelbase_apart(parameters, free):
    at = geometry.pose(parameters, state(), free.pitch(0.0, 0.0))
    # z down: a centre at height r is at z = -r.
    assert at.rear_centre == pytest.approx([0.0, 0.0, -parameters['rR']], abs=1e-12)
    assert at.front_centre == pytest.approx([parameters['w'], 0.0, -parameters['rF']],
                                            abs=1e-12)
    assert at.front_contact - at.rear_contact == pytest.approx([parameters['w'], 0, 0],
                                                               abs=1e-12)


@pytest.mark.parametrize('lean, steer, rider, yaw', [(0.3, 0.2, -0.1, 1.0),
                                                     (-0.5, -0.6, 0.4, -2.5),
                                                     (0.15, 0.03, -0.05, 0.3)])
def test_in_a_leaned_turn_both_contact_points_are_on_the_ground(parameters, free, lean, steer,
                                                                rider, yaw):
    pitch = free.pitch(lean, steer)
    at = geometry.pose(parameters, state(lean=lean, steer=steer, rider_lean=rider, yaw=yaw,
                                         x=3.0, y=-2.0), pitch)
    assert abs(at.front_contact[2]) < 1e-3       # the bound: 1 mm
    assert abs(at.front_contact[2]) < 1e-12      # and in fact to rounding
    assert at.rear_contact == pytest.approx([3.0, -2.0, 0.0], abs=1e-15)
    # Each rim's lowest point is its contact point: on the ground, nothing below it.
    parts = geometry.outline(parameters, state(lean=lean, steer=steer, yaw=yaw), pitch)
    for rim in ('rear_wheel', 'front_wheel'):
        assert parts[rim][:, 2].max() == pytest.approx(0.0, abs=2e-3)   # 48 rim points
        assert parts[rim][:, 2].max() <= 1e-12
    # The rear wheel's plane holds the frame's lean: its axle tilts by the lean.
    assert math.asin(at.rear_frame[2, 1]) == pytest.approx(lean, abs=1e-12)


@pytest.mark.parametrize('rider', [-0.4, 0.0, 0.25])
def test_the_riders_roll_relative_to_the_frame_is_the_rider_lean(parameters, free, rider):
    lean, steer = 0.2, 0.1
    at = geometry.pose(parameters, state(lean=lean, steer=steer, rider_lean=rider, yaw=0.7),
                       free.pitch(lean, steer))
    relative = at.rear_frame.T @ at.rider
    # A rotation about the frame's x axis by the rider lean, nothing else.
    assert relative == pytest.approx(geometry.rotation('x', rider), abs=1e-14)
    assert math.atan2(relative[2, 1], relative[1, 1]) == pytest.approx(rider, abs=1e-14)
    # The hinge is at hR above the ground in the frame's plane (upright, pitch ~ 0).
    upright = geometry.pose(parameters, state(rider_lean=rider), free.pitch(0.0, 0.0))
    assert -upright.hinge[2] == pytest.approx(parameters['hR'], abs=1e-12)


# -- markers (REP 103) -------------------------------------------------------------------------
def _rotation(q):
    return np.array(conventions.rotation_from_quaternion(q))


def _lowest_rim_point(marker):
    """Return the lowest point of a wheel cylinder's mid-plane circle, in odom (z up)."""
    axle = _rotation(marker.orientation)[:, 2]
    down = np.cross(axle, np.cross([0.0, 0.0, -1.0], axle))
    return np.array(marker.position) + 0.5 * marker.scale[0] * down / np.linalg.norm(down)


def test_at_rest_the_wheel_markers_stand_at_their_radii_a_wheelbase_apart(parameters, free):
    rear, front, *_ = geometry.markers(parameters, state(), free.pitch(0.0, 0.0))
    assert (rear.ns, rear.number, front.ns, front.number) == ('wheels', 0, 'wheels', 1)
    assert rear.position == pytest.approx((0.0, 0.0, parameters['rR']), abs=1e-12)
    expected = (parameters['w'], 0.0, parameters['rF'])
    assert front.position == pytest.approx(expected, abs=1e-12)
    assert rear.scale[0] == 2 * parameters['rR'] and front.scale[0] == 2 * parameters['rF']
    for wheel in (rear, front):     # the cylinders' axes are the axles: along y
        assert abs(_rotation(wheel.orientation)[1, 2]) == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize('lean, steer, rider', [(0.3, 0.2, -0.1), (-0.5, -0.6, 0.4)])
def test_in_a_leaned_turn_the_wheel_markers_touch_the_ground(
        parameters, free, lean, steer, rider):
    turning = state(lean=lean, steer=steer, rider_lean=rider, yaw=1.2, x=2.0, y=1.0)
    marks = geometry.markers(parameters, turning, free.pitch(lean, steer))
    for wheel in marks[:2]:
        assert abs(_lowest_rim_point(wheel)[2]) < 1e-3     # the 1 mm
    # REP 103: the rear contact point at (x, -y) of the model's (x, y).
    assert _lowest_rim_point(marks[0]) == pytest.approx([2.0, -1.0, 0.0], abs=1e-12)


@pytest.mark.parametrize('rider', [-0.4, 0.1, 0.5])
def test_the_rider_markers_roll_relative_to_the_frame_is_the_rider_lean(
        parameters, free, rider):
    marks = geometry.markers(parameters, state(lean=0.2, steer=0.1, rider_lean=rider, yaw=0.5),
                             free.pitch(0.2, 0.1))
    by = {(m.ns, m.number): m for m in marks}
    # The rear wheel's cylinder is the frame turned by -90 deg about x (z onto the axle).
    frame = _rotation(by['wheels', 0].orientation) @ geometry.rotation('x', math.pi / 2)
    relative = frame.T @ _rotation(by['rider', 0].orientation)
    assert relative == pytest.approx(geometry.rotation('x', rider), abs=1e-12)
    assert math.atan2(relative[2, 1], relative[1, 1]) == pytest.approx(rider, abs=1e-12)
    assert {(m.ns, m.number) for m in marks} == {
        ('wheels', 0), ('wheels', 1), ('frame', 0), ('fork', 0), ('handlebar', 0), ('rider', 0)}


# -- the animation -----------------------------------------------------------------------------
@pytest.fixture(scope='module')
def short_run(free, tmp_path_factory):
    """Return the paper's closed loop for 1.5 s (the turn starts at 1 s) and its CSV."""
    from bike_lean_ros.core import paths
    from bike_lean_ros.control import config, modes, scenario
    settings = config.load(paths.config_file('controller.yaml'))
    play = scenario.load(paths.config_file('scenarios/paper.yaml'), free.parameters['rR'])
    play.duration = 1.5
    run = sim.closed_loop(free, modes.build(free, settings), play, settings['rate'])
    path = tmp_path_factory.mktemp('animate') / 'run.csv'
    run.write_csv(path)
    return run, path


def _frames(path):
    from PIL import Image
    image = Image.open(path)
    frames = []
    for k in range(image.n_frames):
        image.seek(k)
        frames.append(np.asarray(image.convert('RGB'), dtype=float))
    return frames


def test_animate_a_csv_writes_a_gif_whose_frames_show_the_bicycle_moving(short_run, tmp_path):
    _, csv_path = short_run
    out = tmp_path / 'run.gif'
    result = bike_lean('animate', csv_path, '--out', out, '--fps', 10)
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.strip() == f'{out} (16 frames at 10 fps)'
    frames = _frames(out)
    assert len(frames) == 16
    assert frames[0].shape == (480, 576, 3)
    # The picture changes from frame to frame (the bicycle, the track, the time cursor)...
    changes = [np.mean(np.abs(b - a)) for a, b in zip(frames, frames[1:])]
    assert min(changes) > 0.05
    # ...and is no blank page.
    assert frames[0].std() > 20


def _bag_of(run, path, radius):
    """Write odom and joint_states of a ROS-free run as the plant publishes them."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    t = store.types
    column = {name: run.column(name) for name in sim.CSV_COLUMNS}
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        odom = writer.add_connection('/odom', 'nav_msgs/msg/Odometry', typestore=store)
        joints = writer.add_connection('/joint_states', 'sensor_msgs/msg/JointState',
                                       typestore=store)
        for k, time in enumerate(column['time']):
            ns = int(round(time * 1e9))
            header = t['std_msgs/msg/Header'](
                stamp=t['builtin_interfaces/msg/Time'](sec=ns // 10 ** 9, nanosec=ns % 10 ** 9),
                frame_id='odom')
            q = conventions.quaternion_from_model(column['yaw'][k], column['lean'][k],
                                                  column['pitch'][k])
            zero = t['geometry_msgs/msg/Vector3'](x=0.0, y=0.0, z=0.0)
            message = t['nav_msgs/msg/Odometry'](
                header=header, child_frame_id='base_link',
                pose=t['geometry_msgs/msg/PoseWithCovariance'](
                    pose=t['geometry_msgs/msg/Pose'](
                        position=t['geometry_msgs/msg/Point'](
                            x=column['x'][k], y=conventions.YAW_SIGN * column['y'][k], z=0.0),
                        orientation=t['geometry_msgs/msg/Quaternion'](
                            x=q[0], y=q[1], z=q[2], w=q[3])),
                    covariance=np.zeros(36)),
                twist=t['geometry_msgs/msg/TwistWithCovariance'](
                    twist=t['geometry_msgs/msg/Twist'](linear=zero, angular=zero),
                    covariance=np.zeros(36)))
            writer.write(odom, ns, bytes(store.serialize_cdr(message, 'nav_msgs/msg/Odometry')))
            angles = {'steer': column['steer'][k], 'rider_lean': column['rider_lean'][k],
                      'rear_wheel': column['rear_wheel_angle'][k],
                      'front_wheel': column['front_wheel_angle'][k]}
            efforts = {'rider_lean': column['rider_lean_torque'][k],
                       'rear_wheel': column['rear_wheel_torque'][k]}
            message = t['sensor_msgs/msg/JointState'](
                header=header, name=list(conventions.JOINTS),
                position=np.array([conventions.JOINT_SIGNS[j] * angles[j]
                                   for j in conventions.JOINTS]),
                velocity=np.zeros(4),
                effort=np.array([conventions.JOINT_SIGNS[j] * efforts.get(j, 0.0)
                                 for j in conventions.JOINTS]))
            writer.write(joints, ns,
                         bytes(store.serialize_cdr(message, 'sensor_msgs/msg/JointState')))


def test_a_bag_gives_the_same_run_as_the_csv_in_model_signs(short_run, free, tmp_path):
    run, csv_path = short_run
    bag = tmp_path / 'run_bag'
    _bag_of(run, bag, free.parameters['rR'])
    from_bag = animation.load(bag, free)
    from_csv = animation.load(csv_path, free)
    for name in ('time', 'x', 'y', 'yaw', 'lean', 'steer', 'rider_lean', 'pitch',
                 'rider_lean_torque', 'rear_wheel_torque'):
        np.testing.assert_allclose(from_bag[name], from_csv[name], atol=1e-9, rtol=0,
                                   err_msg=name)
    out = tmp_path / 'bag.gif'
    result = bike_lean('animate', bag, '--out', out, '--fps', 4)
    assert result.returncode == 0, result.stderr[-2000:]
    assert len(_frames(out)) == 7


def test_mp4_without_ffmpeg_is_one_line_and_exit_2(short_run, tmp_path):
    _, csv_path = short_run
    # A PATH with this Python and nothing else: no ffmpeg to find.
    env = dict(os.environ, PATH=os.path.dirname(sys.executable))
    result = bike_lean('animate', csv_path, '--out', tmp_path / 'run.mp4', env=env)
    assert result.returncode == 2
    assert result.stderr.splitlines() == [
        f'bike-lean: error: --out: {tmp_path / "run.mp4"}: writing .mp4 needs ffmpeg, which '
        'is not on PATH; give a .gif name (Pillow) or install ffmpeg']
    assert not (tmp_path / 'run.mp4').exists()


@pytest.mark.parametrize('kind, content, words', [
    ('missing', None, 'no such bag or CSV'),
    ('binary', b'time [s]\n\x00\x01', 'a binary file'),
    ('latin1', 'time [s],caf\xe9\n'.encode('latin-1'), 'not UTF-8'),
    ('no_column', 'time [s],lean [rad]\n0,0\n', "no column 'x [m] (REP 103)'"),
    ('empty', '', 'empty'),
])
def test_a_bad_input_gets_one_line_and_exit_2(tmp_path, kind, content, words):
    path = tmp_path / f'{kind}.csv'
    if isinstance(content, bytes):
        path.write_bytes(content)
    elif content is not None:
        path.write_text(content)
    result = bike_lean('animate', path, '--out', tmp_path / 'run.gif')
    assert result.returncode == 2, result.stderr[-2000:]
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith('bike-lean: error: ') and words in lines[0]
    assert 'Traceback' not in result.stderr
    assert not (tmp_path / 'run.gif').exists()


@pytest.mark.parametrize('name, words', [('run.avi', 'expected a .gif or .mp4 file name'),
                                         ('exists.gif', 'exists already')])
def test_a_bad_output_gets_one_line_and_exit_2(short_run, tmp_path, name, words):
    _, csv_path = short_run
    (tmp_path / 'exists.gif').write_text('keep me')
    result = bike_lean('animate', csv_path, '--out', tmp_path / name)
    assert result.returncode == 2 and words in result.stderr
    assert len(result.stderr.splitlines()) == 1
    assert (tmp_path / 'exists.gif').read_text() == 'keep me'
