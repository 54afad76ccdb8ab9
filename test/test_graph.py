"""The ROS graph, driven from outside as a user would with ros2 topic pub and echo."""

import contextlib
import math
import os
import pathlib
import signal
import subprocess
import sys
import time

from bike_lean_ros import conventions, names, sim
from bike_lean_ros.control import config, modes, scenario
from bike_lean_ros.nodes import common
from conftest import ROOT
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist
from graph_util import Graph
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

pytestmark = pytest.mark.graph


class Recorder:
    """Collects joint_states and odom by stamp, and the last diagnostics, on the probe."""

    def __init__(self, graph, namespace=''):
        prefix = f'{namespace}/' if namespace else ''
        self.joint_states, self.odometry, self.diagnostics = {}, {}, []
        self.torques = []
        node = graph.node
        node.create_subscription(JointState, prefix + 'joint_states', self.on_joint, 1000)
        node.create_subscription(Odometry, prefix + 'odom', self.on_odom, 1000)
        node.create_subscription(DiagnosticArray, prefix + 'diagnostics', self.on_diag, 1000)
        node.create_subscription(JointState, prefix + 'torque_cmd', self.torques.append, 1000)

    def on_joint(self, msg):
        self.joint_states[common.nanoseconds_of(msg.header.stamp)] = msg

    def on_odom(self, msg):
        self.odometry[common.nanoseconds_of(msg.header.stamp)] = msg

    def on_diag(self, msg):
        self.diagnostics.append(msg.status[0])

    def latest_odom(self):
        return self.odometry[max(self.odometry)] if self.odometry else None

    def status(self):
        return self.diagnostics[-1].message if self.diagnostics else None

    def value(self, key):
        return {v.key: v.value for v in self.diagnostics[-1].values}[key]

    def full_state(self, stamp):
        """Rebuild the model's full state vector from the messages of one stamp."""
        js, od = self.joint_states[stamp], self.odometry[stamp]
        x7, _ = common.model_state_from_messages(js, od)
        o = od.pose.pose.orientation
        yaw, _, _ = conventions.model_angles_from_quaternion((o.x, o.y, o.z, o.w))
        joint = dict(zip(js.name, js.position))
        signs = conventions.JOINT_SIGNS
        extra = {'x': od.pose.pose.position.x,
                 'y': conventions.YAW_SIGN * od.pose.pose.position.y, 'yaw': yaw,
                 'rear_wheel_angle': signs['rear_wheel'] * joint['rear_wheel'],
                 'front_wheel_angle': signs['front_wheel'] * joint['front_wheel']}
        return np.concatenate([x7, [extra[n] for n in names.KINEMATIC_STATES]])


def yaw_of(odom):
    o = odom.pose.pose.orientation
    return conventions.YAW_SIGN * conventions.model_angles_from_quaternion(
        (o.x, o.y, o.z, o.w))[0]


def test_lockstep_run_matches_the_ros_free_loop_within_1e_9_at_every_tick(graph, free):
    recorder = Recorder(graph)
    duration = 8.0
    graph.start_node('plant', '-p', 'time_mode:=lockstep', '-p', 'lockstep_subscribers:=2',
                     '-p', f'end_time:={duration}')
    graph.start_node('controller', '-p', 'time_mode:=lockstep')
    graph.start_node('reference', '-p', 'time_mode:=lockstep')
    last = round(duration * 1e9)
    assert graph.spin(120, until=lambda: last in recorder.joint_states
                      and last in recorder.odometry), graph.log('plant')

    settings = config.load(ROOT / 'config' / 'controller.yaml')
    play = scenario.load(ROOT / 'config' / 'scenarios' / 'paper.yaml', free.parameters['rR'])
    expected = sim.closed_loop(free, modes.build(free, settings), play, settings['rate']).table
    dt_ns = round(1e9 / settings['rate'])
    ticks = range(round(duration * settings['rate']) + 1)
    missing = [k for k in ticks if k * dt_ns not in recorder.joint_states]
    assert not missing, f'ticks never published: {missing[:5]}...'
    worst = 0.0
    for k in ticks:
        ours = recorder.full_state(k * dt_ns)
        worst = max(worst, np.abs(ours - expected[k, 1:1 + len(names.FULL_STATES)]).max())
    assert worst < 1e-9, worst


def test_positive_angular_z_turns_left_and_graphs_under_namespaces_do_not_cross_talk(graph):
    bikes = {'/bike1': 0.2, '/bike2': -0.2}   # REP 103: positive turns left
    recorders = {}
    for ns in bikes:
        recorders[ns] = Recorder(graph, ns)
        # Half real time: two graphs on a small machine keep up with their clocks.
        graph.start_node('plant', '-p', 'real_time_factor:=0.5', namespace=ns)
        graph.start_node('controller', namespace=ns)
    publishers = {ns: graph.node.create_publisher(Twist, f'{ns}/cmd_vel', 10) for ns in bikes}

    def publish():
        for ns, yaw_rate in bikes.items():
            msg = Twist()
            msg.linear.x = 6.0
            msg.angular.z = yaw_rate
            publishers[ns].publish(msg)
    graph.node.create_timer(0.1, publish)

    def well_into_the_turn(r):
        # A heading change of 0.3 rad (1.5 s of the turn): past the first move the wrong
        # way (the RHP zeros), however long discovery kept cmd_vel from the controller.
        return r.odometry and max(r.odometry) > 4e9 and abs(yaw_of(r.latest_odom())) > 0.3
    assert graph.spin(120, until=lambda: all(
        well_into_the_turn(r) for r in recorders.values())), graph.log('plant_bike1')
    for ns, yaw_rate in bikes.items():
        odom = recorders[ns].latest_odom()
        yaw = yaw_of(odom)
        assert np.sign(yaw) == np.sign(yaw_rate), (ns, yaw)
        assert np.sign(odom.pose.pose.position.y) == np.sign(yaw_rate), ns
        assert abs(odom.twist.twist.angular.z) > 0.05
        assert recorders[ns].status() != 'fallen'


def test_bad_references_are_rejected_or_clamped_and_the_controller_lives_on(graph):
    recorder = Recorder(graph)
    # Half real time, so that a loaded machine does not starve the controller.
    graph.start_node('plant', '-p', 'real_time_factor:=0.5')
    controller = graph.start_node('controller')
    yaw = graph.node.create_publisher(Float64, 'yaw_rate_ref', 10)
    speed = graph.node.create_publisher(Float64, 'speed_ref', 10)
    cmd = graph.node.create_publisher(Twist, 'cmd_vel', 10)
    assert graph.spin(30, until=lambda: len(recorder.torques) > 50)
    bad = [(yaw, math.nan), (yaw, math.inf), (yaw, 50.0), (speed, -math.inf),
           (speed, -3.0), (speed, 1e9)]
    for publisher, value in bad:
        publisher.publish(Float64(data=value))
        graph.spin(0.3)
    graph.spin(1.2)   # warnings are throttled per kind, once a second
    twist = Twist()
    twist.linear.x = math.nan
    twist.angular.z = 0.1
    cmd.publish(twist)
    graph.spin(2.0)
    log = graph.log('controller')
    assert 'yaw rate reference nan rejected: not finite' in log
    assert 'yaw rate reference 50.0 rad/s clamped to 0.469484 rad/s' in log   # 3 / 6.39
    assert 'speed reference 1000000000.0 m/s clamped to 12 m/s' in log
    assert 'speed reference -inf rejected: not finite' in log
    assert 'speed reference nan rejected' in log     # from cmd_vel
    assert 'speed reference -3.0 m/s rejected: not positive' in log
    assert controller.poll() is None
    # The clamped references (12 m/s, 0.25 rad/s) are ones the bicycle can follow.
    graph.spin(3.0)
    assert recorder.status() != 'fallen'


def test_bad_torque_commands_are_ignored_and_stale_commands_give_zero_torque(graph):
    recorder = Recorder(graph)
    graph.start_node('plant')
    assert graph.spin(20, until=lambda: recorder.status() == 'stale command'
                      and recorder.odometry)
    publisher = graph.node.create_publisher(JointState, 'torque_cmd', 10)

    def command(names_, efforts):
        stamp = max(recorder.odometry)
        msg = JointState(name=names_, effort=efforts)
        msg.header.stamp = common.stamp_from_nanoseconds(stamp)
        publisher.publish(msg)
    for names_, efforts in ((['rider_lean', 'wheel'], [1.0, 2.0]),
                            (['rider_lean', 'rear_wheel'], [1.0]),
                            (['rider_lean', 'rear_wheel'], [math.nan, 0.0]),
                            (['rider_lean', 'rear_wheel', 'steer'], [0.0, 0.0, 0.0])):
        command(names_, efforts)
        graph.spin(0.2)
    graph.spin(0.5)
    assert int(recorder.value('rejected commands')) == 4
    assert recorder.status() in ('stale command', 'fallen')
    log = graph.log('plant')
    assert "torque_cmd ignored: joint names ['rider_lean', 'wheel']" in log
    for stamp in sorted(recorder.joint_states)[-3:]:
        assert recorder.joint_states[stamp].effort[1] == 0.0   # zero torque applied

    # Commands return: the plant resumes them and reports OK.
    timer = graph.node.create_timer(0.002, lambda: command(['rear_wheel', 'rider_lean'],
                                                           [0.0, 0.0]))
    assert graph.spin(10, until=lambda: recorder.status() in ('OK', 'fallen'))
    graph.node.destroy_timer(timer)


def test_a_fallen_bicycle_freezes_and_reset_recovers_it(graph):
    recorder = Recorder(graph)
    start = graph.tmp_path / 'perturbed.yaml'
    start.write_text('duration: 5.0\ninitial: {rear_wheel_rate: -20.0, rider_lean: 0.05}\n'
                     'steps: [{time: 0.0}]\n')
    # No controller: from a small rider lean, the leaning rider falls within seconds.
    graph.start_node('plant', '-p', f'scenario:={start}')
    assert graph.spin(60, until=lambda: recorder.status() == 'fallen'), graph.log('plant')
    lean_at_fall = recorder.value('lean [rad]')
    graph.spin(0.5)
    assert recorder.value('lean [rad]') == lean_at_fall      # frozen
    times = sorted(recorder.odometry)
    assert times[-1] > times[-10]                              # still publishing
    client = graph.node.create_client(Trigger, 'plant/reset')
    assert client.wait_for_service(timeout_sec=10)
    future = client.call_async(Trigger.Request())
    assert graph.spin(10, until=future.done)
    assert future.result().success
    graph.spin(0.3)
    assert recorder.status() != 'fallen'
    assert recorder.value('resets') == '1'
    assert abs(float(recorder.value('lean [rad]'))) < 0.01    # upright again, moving on


def test_killed_nodes_rejoin_the_running_graph(graph):
    recorder = Recorder(graph)
    graph.start_node('plant')
    graph.start_node('controller')
    refs = []
    graph.node.create_subscription(Float64, 'speed_ref', refs.append, 10)
    graph.start_node('reference')
    assert graph.spin(30, until=lambda: len(recorder.torques) > 100 and refs
                      and recorder.odometry and max(recorder.odometry) > 3e9)
    for name in ('controller', 'reference'):
        graph.kill(name)
        graph.start_node(name)
        count_torques, count_refs = len(recorder.torques), len(refs)
        assert graph.spin(30, until=lambda: len(recorder.torques) > count_torques + 50
                          and len(refs) > count_refs), name
    # The plant too: the controller follows the new clock, which starts again at zero.
    before = max(recorder.odometry)
    graph.kill('plant')
    count = len(recorder.torques)
    graph.start_node('plant')
    assert graph.spin(30, until=lambda: any(
        common.nanoseconds_of(m.header.stamp) < before - 1e9 for m in recorder.torques[count:]))
    assert 'simulation time went back: controller state reset' in graph.log('controller')


def _bringup(tmp_path, *args):
    g = Graph(tmp_path)   # for its environment (domain, discovery range)
    g.stop()
    log = open(tmp_path / 'bringup.log', 'w')
    process = subprocess.Popen([sys.executable, '-m', 'bike_lean_ros.bringup', '--quiet',
                                *args], cwd=ROOT, env=g.env, stdout=log,
                               stderr=subprocess.STDOUT, start_new_session=True)
    return process, tmp_path / 'bringup.log'


def _children(pid):
    out = subprocess.run(['ps', '-o', 'pid=', '--ppid', str(pid)], capture_output=True,
                         text=True).stdout
    return [int(p) for p in out.split()]


def _alive(pid):
    return subprocess.run(['ps', '-p', str(pid)], capture_output=True).returncode == 0


@contextlib.contextmanager
def _running_bringup(tmp_path):
    """Start bringup, wait for its three nodes; at the end stop whatever is left by pid."""
    process, log = _bringup(tmp_path)
    children = []
    try:
        deadline = time.monotonic() + 30
        while len(_children(process.pid)) < 3 and time.monotonic() < deadline:
            time.sleep(0.2)
        children = _children(process.pid)
        assert len(children) == 3, log.read_text()
        yield process, log, children
    finally:
        for pid in [process.pid] + children:
            if _alive(pid):
                subprocess.run(['kill', '-KILL', str(pid)])
        process.wait(10)


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_bringup_stops_every_child_on_a_signal_and_exits_0(tmp_path, sig):
    with _running_bringup(tmp_path) as (process, log, children):
        time.sleep(3.0)
        process.send_signal(sig)
        assert process.wait(30) == 0, log.read_text()
        assert not [c for c in children if _alive(c)]
        assert 'bike_lean_ros run summary' in log.read_text()


def test_bringup_exits_nonzero_naming_a_child_that_died(tmp_path):
    with _running_bringup(tmp_path) as (process, log, children):
        plant = [c for c in children if 'nodes.plant' in open(f'/proc/{c}/cmdline').read()]
        time.sleep(2.0)
        subprocess.run(['kill', '-KILL', str(plant[0])])
        assert process.wait(30) == 1
        assert 'node plant exited with status -9' in log.read_text()
        assert not [c for c in children if _alive(c)]


def test_bad_parameters_stop_a_node_with_exit_2_naming_the_key(tmp_path):
    g = Graph(tmp_path)
    try:
        process = g.start_node('plant', '-p', 'mR:=-2.0')
        assert process.wait(30) == 2
        assert 'mR: must be positive' in g.log('plant')
        process = g.start_node('controller', '-p', 'mode:=pid')
        assert process.wait(30) == 2
        assert 'mode: expected one of lqr, lqi, scheduled' in g.log('controller')
    finally:
        g.stop()
    bad = tmp_path / 'params'
    bad.mkdir()
    (bad / 'bicycle.yaml').write_text('w: 1.0\n')
    result = subprocess.run([sys.executable, '-m', 'bike_lean_ros.bringup', '--params',
                             str(bad)], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert 'missing parameter' in result.stderr and 'Traceback' not in result.stderr


@pytest.mark.parametrize('node', ['plant', 'controller', 'reference'])
def test_ros2_run_lookup_finds_each_node_and_starts_it(tmp_path, node):
    # ros2 run: get_package_prefix, then the executable <prefix>/lib/<package>/<name>. The
    # test suite runs in the .venv that scripts/test installs the package into.
    from ament_index_python.packages import get_package_prefix
    executable = pathlib.Path(get_package_prefix('bike_lean_ros')) / 'lib' / 'bike_lean_ros' \
        / node
    assert os.access(executable, os.X_OK), executable
    g = Graph(tmp_path)
    g.stop()
    result = subprocess.run([str(executable), '--ros-args', '-p', 'mR:=-2.0'], env=g.env,
                            capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert result.returncode == 2, result.stderr    # the node ran and checked its parameters
    assert 'mR: must be positive' in result.stderr
