"""
The plant node: integrates the nonlinear bicycle and owns simulation time.

Every control period it advances `sim.Plant` by one step with the torques held and
publishes, with one stamp, clock, joint_states and odom; diagnostics go out once a
`diagnostics_period` (wall) and at once when the status changes (the diagnostic_updater
convention). Time modes (`time_mode`, read-only):

- lockstep: the plant steps when the command stamped for the current tick arrives, as fast
  as the machine allows (deterministic);
- paced: the same, but a tick goes out no earlier than its wall time at real_time_factor;
  when the graph cannot keep up, simulation time falls behind (the achieved factor is in
  diagnostics), the bicycle never gets a late or zero torque;
- realtime: a wall timer steps with the latest command; after watchdog_ticks without a fresh
  one, zero torque (counted in diagnostics as zero-torque ticks).

In every mode simulation time holds at 0 until the controller (a torque_cmd publisher) and
`start_subscribers` state subscribers are matched, and the first step waits for the first
command; after `start_timeout` wall seconds of waiting the node gives up (exit 1). In
lockstep and paced, a state nobody answered for `resend_period` is published again (for a
controller that restarted); subscribers take each stamp once. Services: ~/reset (back to
the initial state, time runs on) and ~/pause.
"""

import math
import time

from bike_lean_ros import sim
from bike_lean_ros.control import scenario
from bike_lean_ros.core import conventions, names, paths
from bike_lean_ros.core.errors import EXIT_FAILURE
from bike_lean_ros.model.bicycle import Bicycle, PitchError
from bike_lean_ros.model.layout import COORDINATE_INDEX
from bike_lean_ros.ros import declarations, messages, node_parameters, runtime
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger

HOUSEKEEPING = 0.05   # [s wall] period of the start check, re-sends and diagnostics
# Parameters that may change while the plant runs, and how each is checked.
LIVE_POSITIVE = ('real_time_factor', 'lean_limit', 'rider_lean_limit', 'resend_period',
                 'diagnostics_period')


class PlantNode(Node):
    """ROS shell around `sim.Plant`: integrates the bicycle and owns simulation time."""

    NAME = 'plant'

    def __init__(self, **node_options):
        super().__init__(self.NAME, **node_options)
        node_parameters.refuse_sim_time(self, 'the plant publishes the clock; it cannot run '
                                        'on one')
        self.exit_status = None
        parameters = node_parameters.declare_bicycle_parameters(self)
        self.time_mode = node_parameters.declare_time_mode(self)
        rate = node_parameters.declare_rate(self, 'the plant steps once a control period')
        self.settings = self._declare_settings()
        self.model = Bicycle(parameters)
        self.warn = node_parameters.Warnings(self.get_logger())
        start = sim.initial_state(self.model, self._initial(parameters))
        self.plant = sim.Plant(self.model, start,
                               lean_limit=self.settings['lean_limit'],
                               rider_lean_limit=self.settings['rider_lean_limit'])
        self.kinematics = None       # (q, rates) of the last state whose pitch was found
        self.dt = 1.0 / rate
        self.dt_ns = round(1e9 / rate)
        self.end_ns = round(self.settings['end_time'] * 1e9)
        self.tick = 0
        self.applied = np.zeros(2)   # the torques of the last step (2, or 3 with steer)
        self.command = None          # (stamp ns, torques) of the latest valid command
        self.started = False         # the controller and the subscribers are there
        self.commanded = False       # a command has arrived since the start
        self.due = False             # paced: the current tick's wall time has come
        self.stale = False
        self.paused = False
        self.counts = {'resets': 0, 'rejected': 0, 'zero_torque': 0, 'late': 0, 'resends': 0}
        self.fall_reported = False
        self.waiting_since = time.monotonic()
        self.last_publish = -math.inf
        self.last_diagnostics = (-math.inf, None)   # (wall time, what it said)
        self.factor = (time.monotonic(), 0, math.nan)  # (wall, tick, achieved factor)

        self.clock_msg, self.joint_msg = Clock(), messages.new_joint_state()
        self.odom_msg = messages.new_odometry()
        self.clock_pub = messages.quiet_publisher(self, Clock, 'clock')
        self.joint_pub = messages.quiet_publisher(self, JointState, 'joint_states')
        self.odom_pub = messages.quiet_publisher(self, Odometry, 'odom')
        self.diag_pub = messages.quiet_publisher(self, DiagnosticArray, 'diagnostics', 100)
        # Deep: the controller's 200 Hz answers and anyone else's commands share the one
        # reader history; none may be dropped unseen (each bad one is counted).
        self.create_subscription(JointState, 'torque_cmd', self.on_command, 100)
        self.create_service(Trigger, '~/reset', self.on_reset)
        self.create_service(SetBool, '~/pause', self.on_pause)
        self.tick_timer = None
        self.create_timer(HOUSEKEEPING, self.housekeeping)
        self.add_on_set_parameters_callback(self.check_parameters)
        self.add_post_set_parameters_callback(self.apply_parameters)
        self.get_logger().info(f'{self.time_mode} at {rate:g} Hz; waiting for '
                               f'{self.waiting_for() or "nothing"}')
        if self.plant.check_start():     # past a limit, or no pitch grounds the front wheel
            self.report_fall()

    def _initial(self, parameters):
        """Return the initial state values: a path's start, or the scenario's initial state."""
        if self.settings['path']:
            from bike_lean_ros.control import path, path_following
            return path_following.start_state(path.load(self.settings['path']),
                                              parameters['rR'])
        return scenario.load(self.settings['scenario']
                             or paths.config_file('scenarios/paper.yaml'),
                             parameters['rR']).initial

    def _declare_settings(self):
        """Declare the plant's settings (declarations.PLANT_SETTINGS) with their ranges."""
        return node_parameters.declare_settings(self, declarations.PLANT_SETTINGS)

    # -- parameters at run time ---------------------------------------------------------------
    def check_parameters(self, parameters):
        """Refuse what a range cannot; rcl refuses read-only, out-of-range and mistyped ones."""
        return node_parameters.check_live(self, parameters, declarations.PLANT_SETTINGS)

    def apply_parameters(self, parameters):
        """Apply live changes: limits and the watchdog at once, a new rate on the timer."""
        live = {s.name for s in declarations.PLANT_SETTINGS if not s.read_only}
        for parameter in parameters:
            if parameter.name in live:
                self.settings[parameter.name] = parameter.value
        self.plant.lean_limit = self.settings['lean_limit']
        self.plant.rider_lean_limit = self.settings['rider_lean_limit']
        if any(p.name == 'real_time_factor' for p in parameters) and self.tick_timer:
            self.destroy_timer(self.tick_timer)
            self.tick_timer = None
            self.start_ticking()

    # -- start ----------------------------------------------------------------------------------
    def waiting_for(self):
        """Return what the start still waits for, in words ('' when nothing)."""
        missing = []
        if self.count_publishers('torque_cmd') < 1:
            missing.append('the controller (a torque_cmd publisher)')
        want = self.settings['start_subscribers']
        have = min(self.count_subscribers('joint_states'), self.count_subscribers('odom'))
        if have < want:
            missing.append(f'{want} joint_states and odom subscribers ({have} so far)')
        want, have = self.settings['start_odom_subscribers'], self.count_subscribers('odom')
        if have < want:
            missing.append(f'{want} odom subscribers ({have} so far)')
        want = self.settings['start_clock_subscribers']
        have = self.count_subscribers('clock')
        if have < want:
            missing.append(f'{want} clock subscribers ({have} so far)')
        return ', '.join(missing)

    def try_start(self):
        """Publish tick 0 once everything the start waits for is there; give up on timeout."""
        missing = self.waiting_for()
        if not missing:
            self.started = True
            self.get_logger().info('started: publishing tick 0')
            self.publish()
            self.start_ticking()
            return
        timeout = self.settings['start_timeout']
        if timeout and time.monotonic() - self.waiting_since > timeout:
            self.get_logger().error(f'gave up after {timeout:g} s waiting for {missing}')
            self.exit_status = EXIT_FAILURE

    def start_ticking(self):
        """Realtime and paced: the wall timer of the control period at real_time_factor."""
        if self.time_mode != 'lockstep':
            self.tick_timer = self.create_timer(self.dt / self.settings['real_time_factor'],
                                                self.on_timer)

    # -- time -----------------------------------------------------------------------------------
    @property
    def now_ns(self):
        """Return the simulation time [ns] of the current state."""
        return self.tick * self.dt_ns

    def at_end(self):
        """Return whether simulation time has reached end_time (never if it is 0)."""
        return bool(self.end_ns) and self.now_ns >= self.end_ns

    def finished(self):
        """Return whether the run is over: at end_time, and the last tick was answered."""
        return self.at_end() and self.fresh_command() is not None

    def advance(self, torques):
        """Advance one control period with `torques` (model signs) held, and publish."""
        if self.at_end() or self.paused:
            return
        self.applied = np.asarray(torques, dtype=float)
        self.plant.step(self.applied, self.dt)
        self.tick += 1
        self.due = False
        if self.plant.fallen and not self.fall_reported:
            self.report_fall()
        self.publish()

    def report_fall(self):
        """Log the fall once, at error level, with its time and angles."""
        self.fall_reported = True
        state = self.plant.state
        lean = state[names.FULL_STATE_INDEX['lean']]
        rider = state[names.FULL_STATE_INDEX['rider_lean']]
        why = self.plant.failure or (
            f'lean {lean:+.4f} rad ({math.degrees(lean):+.1f} deg), rider lean '
            f'{rider:+.4f} rad ({math.degrees(rider):+.1f} deg); limits '
            f'{self.plant.lean_limit:.4f} and {self.plant.rider_lean_limit:.4f} rad')
        self.get_logger().error(f'the bicycle fell at t = {self.plant.fall_time:.4f} s: '
                                f'{why}; frozen until ~/reset')

    def fresh_command(self):
        """Return the torques of the command for the current tick, or None."""
        if self.command is not None and self.command[0] == self.now_ns:
            return self.command[1]
        return None

    def on_timer(self):
        """Realtime and paced tick of the wall timer."""
        if self.paused or self.at_end():
            return
        if self.time_mode == 'paced':
            torques = self.fresh_command()
            if torques is None:
                if not self.due:
                    self.counts['late'] += 1
                self.due = True          # step as soon as the command arrives
            else:
                self.advance(torques)
            return
        if not self.commanded:
            return                       # the first step waits for the first command
        age = self.now_ns - self.command[0]
        fresh = age < self.settings['watchdog_ticks'] * self.dt_ns
        if not fresh:
            self.counts['zero_torque'] += 1
            self.warn('stale', f'no fresh torque_cmd for {age * 1e-9:.3f} s of simulated '
                      'time: applying zero torque')
        self.stale = not fresh
        self.advance(self.command[1] if fresh else np.zeros(2))

    def on_command(self, msg):
        """Check a torque_cmd; in lockstep (and paced, when due) it advances time."""
        try:
            torques = messages.torques_from_message(msg)
        except messages.BadMessage as error:
            self.counts['rejected'] += 1
            self.warn(error.kind, f'torque_cmd ignored: {error}')
            return
        stamp = messages.nanoseconds_of(msg.header.stamp)
        if self.command is not None and stamp < self.command[0] and self.commanded:
            return    # an answer to an older state (a re-send, or a controller restarting)
        self.command = (stamp, torques)
        if not self.started:
            return
        if self.at_end():
            self.publish_diagnostics()    # the last tick is answered: finished
        self.commanded = True
        if stamp != self.now_ns or self.paused:
            return
        if self.time_mode == 'lockstep' or (self.time_mode == 'paced' and self.due):
            self.advance(torques)

    def housekeeping(self):
        """Start check, re-send of an unanswered state, diagnostics at their period."""
        if self.exit_status is not None:
            return
        if not self.started:
            self.try_start()
        elif (self.time_mode != 'realtime' or not self.commanded) and not self.at_end() \
                and time.monotonic() - self.last_publish >= self.settings['resend_period'] \
                and not self.paused and self.fresh_command() is None:
            self.counts['resends'] += 1
            self.publish()
        self.publish_diagnostics()

    # -- services -------------------------------------------------------------------------------
    def on_reset(self, request, response):
        """Back to the initial state; simulation time keeps running forward."""
        self.plant.restore_initial_state()
        self.applied = np.zeros(2)
        self.counts['resets'] += 1
        self.fall_reported = False
        if self.plant.check_start():
            self.report_fall()
        if self.started:
            self.publish()
        response.success = True
        response.message = f'reset to the initial state at t = {self.now_ns * 1e-9:.3f} s'
        return response

    def on_pause(self, request, response):
        """Pause (true) or resume (false) the integration; diagnostics go on."""
        self.paused = bool(request.data)
        if not self.paused and self.time_mode == 'lockstep' and self.started \
                and self.fresh_command() is not None:
            self.advance(self.fresh_command())     # the command that came while paused
        self.publish_diagnostics()
        response.success = True
        response.message = 'paused' if self.paused else 'running'
        return response

    # -- output ---------------------------------------------------------------------------------
    def publish(self):
        """Publish clock, joint_states and odom of the current state, with one stamp."""
        stamp = messages.stamp_from_nanoseconds(self.now_ns)
        q, rates = self.state_kinematics()
        self.clock_msg.clock = stamp
        self.clock_pub.publish(self.clock_msg)
        self.joint_pub.publish(messages.fill_joint_state(self.joint_msg, stamp,
                                                         self.plant.state, rates, self.applied))
        self.odom_pub.publish(messages.fill_odometry(self.odom_msg, stamp, q, rates))
        self.last_publish = time.monotonic()
        self.publish_diagnostics()

    def state_kinematics(self):
        """
        Return (q, rates) of the current state for odom and joint_states.

        A state where no pitch grounds the front wheel (a start that cannot be, or a frozen
        failed integration) has none: the last state's that had one, else the state's own
        coordinates with pitch and every rate zero.
        """
        try:
            self.kinematics = self.model.rates(self.plant.state)
        except PitchError:
            if self.kinematics is None:
                q = np.zeros(len(COORDINATE_INDEX))
                for name, i in COORDINATE_INDEX.items():
                    if name in names.FULL_STATE_INDEX:
                        q[i] = self.plant.state[names.FULL_STATE_INDEX[name]]
                self.kinematics = (q, np.zeros(len(COORDINATE_INDEX)))
        return self.kinematics

    def status(self):
        """Return (level, message) of the bicycle now."""
        if self.plant.fallen:
            return DiagnosticStatus.ERROR, 'fallen'
        if not self.started:
            return DiagnosticStatus.WARN, 'waiting'
        if self.paused:
            return DiagnosticStatus.OK, 'paused'
        if self.stale:
            return DiagnosticStatus.WARN, 'stale command'
        if self.finished():
            return DiagnosticStatus.OK, 'finished'
        return DiagnosticStatus.OK, 'OK'

    def publish_diagnostics(self):
        """Publish diagnostics at diagnostics_period, and at once when the status changed."""
        now = time.monotonic()
        said = (self.status(), self.counts['resets'], self.counts['rejected'])
        last_time, last_said = self.last_diagnostics
        if said == last_said and now - last_time < self.settings['diagnostics_period']:
            return
        wall, tick, factor = self.factor
        if now - wall >= self.settings['diagnostics_period'] or not math.isfinite(factor):
            if now > wall:
                factor = (self.tick - tick) * self.dt / (now - wall)
            self.factor = (now, self.tick, factor)
        self.last_diagnostics = (now, said)
        stamp = messages.stamp_from_nanoseconds(self.now_ns)
        msg = DiagnosticArray(status=[self.diagnostic_status(factor)])
        msg.header.stamp = stamp
        self.diag_pub.publish(msg)

    def diagnostic_status(self, factor):
        """Return the DiagnosticStatus of the bicycle: what it does, its counts."""
        (level, message) = self.status()
        if message == 'waiting':
            message = f'waiting for {self.waiting_for() or "the first command"}'
        status = DiagnosticStatus(name=f'{self.get_fully_qualified_name()}: bicycle',
                                  hardware_id='bike_lean_ros', level=level, message=message)
        state = self.plant.state
        speed = conventions.rear_wheel_rate_to_speed(
            state[names.FULL_STATE_INDEX['rear_wheel_rate']], self.model.parameters['rR'])
        status.values = [KeyValue(key=k, value=v) for k, v in (
            ('time_mode', self.time_mode),
            ('time [s]', f'{self.now_ns * 1e-9:.6f}'),
            ('ticks', str(self.tick)),
            ('finished', str(self.finished()).lower()),
            ('achieved real time factor', f'{factor:.4f}'),
            ('lean [rad]', f'{state[names.FULL_STATE_INDEX["lean"]]:.6f}'),
            ('rider_lean [rad]', f'{state[names.FULL_STATE_INDEX["rider_lean"]]:.6f}'),
            ('speed [m/s]', f'{speed:.6f}'),
            ('fall_time [s]', '' if self.plant.fall_time is None
             else f'{self.plant.fall_time:.6f}'),
            ('resets', str(self.counts['resets'])),
            ('rejected commands', str(self.counts['rejected'])),
            ('zero-torque ticks', str(self.counts['zero_torque'])),
            ('late ticks', str(self.counts['late'])),
            ('re-sent states', str(self.counts['resends'])),
            ('integration failure', self.plant.failure or ''))]
        return status


def main(args=None):
    """Run the plant node."""
    return runtime.run(PlantNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
