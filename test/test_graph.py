"""The ROS graph, driven from outside as a user would with ros2 topic pub and echo."""

import math
import os
import pathlib
import subprocess
import sys

from bike_lean_ros import sim
from bike_lean_ros.control import config, modes, references, scenario
from bike_lean_ros.core import conventions, names, reports, topics
from bike_lean_ros.ros import messages
from builtin_interfaces.msg import Time
from conftest import ROOT
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist
from graph_util import Graph
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import SetBool, Trigger

pytestmark = pytest.mark.graph


class Recorder:
    """
    Collects joint_states and odom by stamp, and the last diagnostics, on the probe.

    With `holds`, it also publishes `recorder/progress` as the recorder node does (the last
    stamp it has of both topics): a lockstep plant then waits for it as for a recorder, so
    a probe on a loaded machine never falls behind by more than the publishers' history.
    """

    def __init__(self, graph, namespace='', holds=False):
        prefix = f'{namespace}/' if namespace else ''
        self.joint_states, self.odometry, self.diagnostics = {}, {}, []
        self.torques = []
        node = graph.node
        self.progress = node.create_publisher(Time, prefix + topics.PROGRESS, 10) \
            if holds else None
        self.last = {'joint_states': -1, 'odom': -1}
        node.create_subscription(JointState, prefix + 'joint_states', self.on_joint, 1000)
        node.create_subscription(Odometry, prefix + 'odom', self.on_odom, 1000)
        node.create_subscription(DiagnosticArray, prefix + 'diagnostics', self.on_diag, 1000)
        node.create_subscription(JointState, prefix + 'torque_cmd', self.torques.append, 1000)

    def on_joint(self, msg):
        self.joint_states[self.took('joint_states', msg)] = msg

    def on_odom(self, msg):
        self.odometry[self.took('odom', msg)] = msg

    def took(self, topic, msg):
        """Note a message's stamp [ns]; publish the progress if it moved; return the stamp."""
        stamp = messages.nanoseconds_of(msg.header.stamp)
        before = min(self.last.values())
        self.last[topic] = max(self.last[topic], stamp)
        written = min(self.last.values())
        if self.progress is not None and written > before:
            self.progress.publish(Time(sec=written // 1_000_000_000,
                                       nanosec=written % 1_000_000_000))
        return stamp

    def on_diag(self, msg):
        # The plant's reports (the controller reports its own on the same topic).
        self.diagnostics += [r for _, r in reports.read_array(msg, reports.PlantReport)]

    def latest_odom(self):
        return self.odometry[max(self.odometry)] if self.odometry else None

    def status(self):
        return self.diagnostics[-1].message if self.diagnostics else None

    def report(self):
        """Return the plant's latest PlantReport (core.reports)."""
        return self.diagnostics[-1]

    def full_state(self, stamp):
        """Rebuild the model's full state vector from the messages of one stamp."""
        js, od = self.joint_states[stamp], self.odometry[stamp]
        x7, _ = messages.model_state_from_messages(js, od)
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


SCENARIOS = ROOT / 'config' / 'scenarios'
# A step to 1.2 m/s in a turn, below the paper's gains' envelope (4.42 m/s): both clamp it.
SLOW_TURN = """signs: benchmark
duration: 4.0
initial: {rear_wheel_rate: -21.3}
steps:
  - {time: 0.0, yaw_rate: 0.0, rear_wheel_rate: -21.3}
  - {time: 1.0, yaw_rate: 0.2, speed: 1.2}
"""


def ros_free_run(model, path=SCENARIOS / 'paper.yaml'):
    """
    Return the ROS-free closed loop of a scenario as the graph runs it, and the rate [Hz].

    The scenario's references are shaped as the controller node shapes them (clamped into
    the envelope of its gains, the same function).
    """
    settings = config.load(ROOT / 'config' / 'controller.yaml')
    play = scenario.load(path, model.parameters['rR'])
    controller = modes.build(model, settings)
    shaping = references.References.of_controller(model, controller, settings)
    return sim.closed_loop(model, controller, play, settings['rate'], shaping=shaping), \
        settings['rate']


def assert_states_match(recorder, run, rate, duration):
    """Every tick's state on the topics equals the ROS-free run's within 1e-9."""
    expected = run.table
    dt_ns = round(1e9 / rate)
    ticks = range(round(duration * rate) + 1)
    missing = [k for k in ticks if k * dt_ns not in recorder.joint_states]
    assert not missing, f'ticks never published: {missing[:5]}...'
    worst = 0.0
    for k in ticks:
        ours = recorder.full_state(k * dt_ns)
        worst = max(worst, np.abs(ours - expected[k, 1:1 + len(names.FULL_STATES)]).max())
    assert worst < 1e-9, worst


RESTART_TIMEOUT = 120.0   # [s] for a restarted node to answer again


@pytest.mark.parametrize('executor, scenario_file', [
    ('events', 'paper.yaml'), ('single', 'paper.yaml'), ('events', 'speed_change.yaml'),
    ('events', 'slow_turn.yaml')])
def test_lockstep_run_matches_the_ros_free_loop_within_1e_9_at_every_tick(
        graph, free, tmp_path, executor, scenario_file):
    path = SCENARIOS / scenario_file
    if scenario_file == 'slow_turn.yaml':
        path = tmp_path / scenario_file
        path.write_text(SLOW_TURN)
    run, rate = ros_free_run(free, path)
    assert not run.fallen
    duration = scenario.load(path, free.parameters['rR']).duration
    recorder = Recorder(graph, holds=True)
    # The probe listens too: the plant starts once both subscribers are matched.
    graph.start_node('plant', '-p', 'time_mode:=lockstep', '-p', 'start_subscribers:=2',
                     '-p', 'start_clock_subscribers:=1', '-p', f'end_time:={duration}',
                     '-p', f'scenario:={path}', executor=executor)
    graph.start_node('controller', '-p', 'time_mode:=lockstep', executor=executor)
    graph.start_node('reference', '-p', 'time_mode:=lockstep', '-p', f'scenario:={path}',
                     executor=executor)
    last = round(duration * 1e9)
    assert graph.spin(120, until=lambda: last in recorder.joint_states
                      and last in recorder.odometry), graph.log('plant')
    assert_states_match(recorder, run, rate, duration)
    # The torques applied too (joint_states' efforts at t_k+1: those of tick k), and so the
    # references they track (the same shaping): within 1e-9 N m at every tick, not bit for
    # bit, as the lean reaches the controller through odom's quaternion and body rates.
    dt_ns = round(1e9 / rate)
    signs = conventions.JOINT_SIGNS
    expected = run.table[:, [sim.CSV_COLUMNS.index(n) for n in names.INPUTS]]
    worst = 0.0
    for k in range(len(expected) - 1):
        joint = recorder.joint_states[(k + 1) * dt_ns]
        effort = dict(zip(joint.name, joint.effort))
        applied = [signs[j] * effort[j] for j in conventions.TORQUE_JOINTS]
        worst = max(worst, np.abs(np.subtract(applied, expected[k])).max())
    assert worst < 1e-9, worst
    # No reference is clamped but the scenario's own (speed_change starts below the
    # envelope, slow_turn steps below it): no first-tick clamp of a default speed.
    clamped = [line for line in graph.log('controller').splitlines()
               if '[WARN]' in line and 'clamped' in line]
    if scenario_file == 'paper.yaml':
        assert not clamped, clamped
    else:
        assert clamped and all('speed reference 1.0 m/s' not in line for line in clamped)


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
        # Running and upright ('fallen' holds until a reset; realtime may say 'stale command'
        # for a moment on a loaded machine).
        assert graph.spin(10, until=lambda: recorders[ns].status() == 'OK'), (
            ns, recorders[ns].status())


def test_bad_references_are_rejected_or_clamped_and_the_controller_lives_on(graph):
    recorder = Recorder(graph)
    # Half real time, so that a loaded machine does not starve the controller.
    graph.start_node('plant', '-p', 'real_time_factor:=0.5')
    controller = graph.start_node('controller')
    yaw = graph.node.create_publisher(Float64, 'yaw_rate_ref', 10)
    speed = graph.node.create_publisher(Float64, 'speed_ref', 10)
    cmd = graph.node.create_publisher(Twist, 'cmd_vel', 10)
    assert graph.spin(30, until=lambda: len(recorder.torques) > 50)
    assert graph.wait_matched(yaw, speed, cmd)   # volatile: nothing sent before is kept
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
    # Running and upright ('fallen' holds until a reset).
    assert graph.spin(10, until=lambda: recorder.status() == 'OK'), recorder.status()


class StandIn:
    """A controller on the probe: answers each new state on odom with fixed torques."""

    def __init__(self, graph, recorder, efforts=(0.0, 0.0)):
        self.recorder = recorder
        self.efforts = list(efforts)
        self.answering = True
        self.publisher = graph.node.create_publisher(JointState, 'torque_cmd', 10)
        graph.node.create_subscription(Odometry, 'odom', self.on_odom, 1000)

    def send(self, names_, efforts, stamp):
        msg = JointState(name=names_, effort=efforts)
        msg.header.stamp = messages.stamp_from_nanoseconds(stamp)
        self.publisher.publish(msg)

    def on_odom(self, msg):
        if self.answering:
            self.send(['rider_lean', 'rear_wheel'], self.efforts,
                      messages.nanoseconds_of(msg.header.stamp))


def test_bad_torque_commands_are_ignored_and_stale_commands_give_zero_torque(graph):
    recorder = Recorder(graph)
    stand_in = StandIn(graph, recorder)
    stand_in.answering = False
    graph.start_node('plant')
    # Started (the probe is a torque_cmd publisher and listens), tick 0 out; no command yet:
    # realtime holds time at 0 rather than step with zero torque.
    assert graph.spin(30, until=lambda: 0 in recorder.odometry), graph.log('plant')
    for names_, efforts in ((['rider_lean', 'wheel'], [1.0, 2.0]),
                            (['rider_lean', 'rear_wheel'], [1.0]),
                            (['rider_lean', 'rear_wheel'], [math.nan, 0.0]),
                            (['rider_lean', 'steer'], [0.0, 0.0])):   # no mode's set
        stand_in.send(names_, efforts, 0)
    assert graph.spin(10, until=lambda: recorder.diagnostics
                      and recorder.report().rejected == 4), graph.log('plant')
    assert max(recorder.odometry) == 0, 'the plant stepped without a valid command'
    log = graph.log('plant')
    assert "torque_cmd ignored: joint names ['rider_lean', 'wheel']" in log
    # Tick 0 unanswered: sent again each resend_period, and said (a lost answer shows).
    resent = ('state at t = 0.000 s sent again: no torque_cmd answered it for 1 s; waiting '
              'for a torque_cmd stamped 0.000 s (torque_cmd publishers: 1)')
    assert graph.spin(10, until=lambda: resent in graph.log('plant')), graph.log('plant')

    # Commands come: the plant runs and reports OK.
    stand_in.answering = True
    stand_in.send(['rider_lean', 'rear_wheel'], [0.0, 0.0], 0)
    assert graph.spin(20, until=lambda: max(recorder.odometry) > 0.5e9
                      and recorder.status() == 'OK'), graph.log('plant')
    # They stop: after watchdog_ticks the plant applies zero torque, counts and says so.
    stand_in.efforts = [0.0, 5.0]        # rear wheel torque, so that zero is visible
    assert graph.spin(10, until=lambda: recorder.joint_states[max(recorder.joint_states)]
                      .effort[2] == 5.0)    # applied as commanded (topic signs both)
    before = recorder.report().zero_torque   # a probe under load can be late
    stand_in.answering = False
    assert graph.spin(10, until=lambda: recorder.status() == 'stale command'), \
        graph.log('plant')
    assert graph.spin(10, until=lambda: recorder.report().zero_torque > before)
    # Zero torque applied, once the answers still in the probe's queue are through.
    assert graph.spin(10, until=lambda: all(recorder.joint_states[t].effort[2] == 0.0
                                            for t in sorted(recorder.joint_states)[-3:]))
    assert 'no fresh torque_cmd' in graph.log('plant')


def test_a_fallen_bicycle_freezes_is_logged_once_and_reset_recovers_it(graph):
    recorder = Recorder(graph)
    StandIn(graph, recorder)       # zero torque: no control
    start = graph.tmp_path / 'perturbed.yaml'
    start.write_text('signs: benchmark\nduration: 5.0\n'
                     'initial: {rear_wheel_rate: -20.0, rider_lean: 0.05}\nsteps: [{time: 0.0}]\n')
    client = graph.node.create_client(Trigger, 'plant/reset')
    # From a small rider lean, the uncontrolled leaning rider falls within seconds.
    graph.start_node('plant', '-p', f'scenario:={start}')
    assert graph.spin(60, until=lambda: recorder.status() == 'fallen'), graph.log('plant')
    lean_at_fall = recorder.report().lean
    fall_time = recorder.report().fall_time
    assert 0.0 < fall_time < 10.0
    ticks = len(recorder.odometry)
    assert graph.spin(10, until=lambda: len(recorder.odometry) > ticks + 20)
    assert recorder.report().lean == lean_at_fall      # frozen
    times = sorted(recorder.odometry)
    assert times[-1] > times[-10]                              # still publishing
    log = graph.log('plant')
    assert log.count('the bicycle fell at t =') == 1, log     # logged once
    assert f'the bicycle fell at t = {fall_time:.4f} s' in log
    assert client.wait_for_service(timeout_sec=10)   # made before the plant: see Graph.call
    future = client.call_async(Trigger.Request())
    assert graph.spin(10, until=future.done)
    assert future.result().success
    assert graph.spin(10, until=lambda: recorder.status() == 'OK'), recorder.status()
    assert recorder.report().resets == 1
    assert abs(recorder.report().lean) < 0.01    # upright again, moving on


def test_killed_nodes_rejoin_the_running_graph(graph):
    # Bounded waits on conditions: a node restarted on a loaded machine takes its time to
    # import, start and match (the reference node's first answer can go out before the
    # probe matches it; its 1 Hz heartbeat follows).
    recorder = Recorder(graph)
    # A scenario that lasts the whole test: the reference node repeats its references once
    # a simulated second while its scenario plays (after it, only for 3 s after its own
    # start), so a restarted one is heard however long it took to start.
    long_scenario = graph.tmp_path / 'long.yaml'
    long_scenario.write_text('signs: benchmark\nduration: 3600.0\ninitial: {rear_wheel_rate: '
                             '-21.3}\nsteps: [{time: 0.0, rear_wheel_rate: -21.3}]\n')
    scenario = ('-p', f'scenario:={long_scenario}')
    graph.start_node('plant', *scenario)
    graph.start_node('controller')
    refs = []
    graph.node.create_subscription(Float64, 'speed_ref', refs.append, 10)
    graph.start_node('reference', *scenario)
    assert graph.spin(RESTART_TIMEOUT, until=lambda: len(recorder.torques) > 100 and refs
                      and recorder.odometry and max(recorder.odometry) > 3e9)
    for name in ('controller', 'reference'):
        graph.kill(name)
        graph.start_node(name, *(scenario if name == 'reference' else ()))
        count_torques, count_refs = len(recorder.torques), len(refs)
        assert graph.spin(RESTART_TIMEOUT,
                          until=lambda: len(recorder.torques) > count_torques + 50
                          and len(refs) > count_refs), name
    # The plant too: the controller follows the new clock, which starts again at zero.
    assert max(recorder.odometry) > 3e9
    graph.kill('plant')
    graph.start_node('plant', *scenario)
    # Answers to the new plant's first second (a probe that lags behind may still take
    # answers to the old plant's last second: those are > 2 s).
    reset_line = 'simulation time went back: controller state reset'
    assert graph.spin(RESTART_TIMEOUT, until=lambda: reset_line in graph.log('controller'))
    assert graph.spin(RESTART_TIMEOUT, until=lambda: any(
        messages.nanoseconds_of(m.header.stamp) < 1e9 for m in recorder.torques[-100:]))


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


def test_the_plant_holds_time_at_zero_until_the_controller_is_there_then_gives_up(graph):
    clocks = []
    graph.node.create_subscription(Clock, 'clock', clocks.append, 100)
    recorder = Recorder(graph)
    # Long enough for discovery between the probe and the plant on a loaded machine (a lost
    # first announcement costs the probe's next one, 250 ms later under the graph's DDS
    # profile, which the tests take): the probe must hear the waiting.
    plant = graph.start_node('plant', '-p', 'start_timeout:=5.0', '-p',
                             'diagnostics_period:=0.2')
    # No controller: diagnostics say what the plant waits for; no clock, no tick.
    assert graph.spin(30, until=lambda: recorder.diagnostics), graph.log('plant')
    assert recorder.status().startswith('waiting for the controller (a torque_cmd publisher)')
    assert graph.spin(30, until=lambda: plant.poll() is not None)
    assert plant.returncode == 1
    assert 'gave up after 5 s waiting for the controller' in graph.log('plant')
    assert not clocks and not recorder.odometry


@pytest.mark.parametrize('executor', ['events', 'single'])
def test_diagnostics_keep_coming_while_paused(graph, executor):
    recorder = Recorder(graph)
    StandIn(graph, recorder)
    graph.start_node('plant', '-p', 'diagnostics_period:=0.2', executor=executor)
    assert graph.spin(30, until=lambda: recorder.odometry and max(recorder.odometry) > 0.2e9)
    assert graph.call(SetBool, 'plant/pause', SetBool.Request(data=True)).success
    assert graph.spin(10, until=lambda: recorder.status() == 'paused')
    count, ticks = len(recorder.diagnostics), recorder.report().ticks
    assert graph.spin(10, until=lambda: len(recorder.diagnostics) >= count + 3)
    assert recorder.status() == 'paused' and recorder.report().ticks == ticks   # no step
    assert graph.call(SetBool, 'plant/pause', SetBool.Request(data=False)).success
    assert graph.spin(10, until=lambda: recorder.report().ticks != ticks
                      and recorder.status() == 'OK')


def test_ros2_param_set_acts_or_is_refused_with_a_reason(graph):
    recorder = Recorder(graph)
    graph.start_node('plant')
    graph.start_node('controller')
    assert graph.spin(30, until=lambda: len(recorder.torques) > 20), graph.log('plant')
    refused = [
        # Out of the descriptor's range: rcl refuses it, naming the range.
        ('controller', 'design_speed', -5.0, 'design_speed out of range Min: 0.5, Max: 30'),
        ('controller', 'mode', 'bogus', 'mode: expected one of lqr, lqi, scheduled'),
        ('controller', 'input_weights', [0.0, 1.0], 'input_weights: must be positive'),
        ('controller', 'rate', 100.0, 'read-only'),
        ('controller', 'mR', 10.0, 'read-only'),
        ('plant', 'lean_limit', -1.0, 'lean_limit out of range Min: 0.001'),
        ('plant', 'real_time_factor', math.nan, 'real_time_factor out of range'),
        ('plant', 'time_mode', 'lockstep', 'read-only'),
    ]
    for node, name, value, reason in refused:
        result = graph.set_parameter(node, name, value)
        assert not result.successful and reason in result.reason, (name, result.reason)
    assert graph.get_parameter('controller', 'design_speed') == 7.0   # old value kept
    result = graph.set_parameter('controller', 'design_speed', 6)    # an int is a number
    assert result.successful, result.reason
    assert graph.spin(10, until=lambda: 're-designed: lqr at design speed 6 m/s'
                      in graph.log('controller'))
    assert graph.get_parameter('controller', 'design_speed') == 6
    result = graph.set_parameter('controller', 'mode', 'lqi')
    assert result.successful, result.reason
    assert graph.spin(10, until=lambda: 're-designed: lqi' in graph.log('controller'))
    assert graph.set_parameter('plant', 'real_time_factor', 0.5).successful
    assert graph.get_parameter('plant', 'real_time_factor') == 0.5
    # The graph ran on through all of it.
    count = len(recorder.torques)
    assert graph.spin(30, until=lambda: len(recorder.torques) > count + 50)
    # Running and upright ('fallen' holds until a reset).
    assert graph.spin(10, until=lambda: recorder.status() == 'OK'), recorder.status()
