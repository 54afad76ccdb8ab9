"""
The plant node: integrates the nonlinear bicycle and owns simulation time.

Every control period it advances `sim.Plant` by one step with the torques held and
publishes, with one stamp: clock, joint_states, odom and diagnostics. In `realtime` it
ticks on a wall timer (paced by real_time_factor) with the latest command; in `lockstep` it
advances only when the command stamped for the current tick arrives, re-sending the current
state until it does. Services: ~/reset (back to the initial state, time runs on) and
~/pause.
"""

import math
import time

from bike_lean_ros import sim
from bike_lean_ros.control import scenario
from bike_lean_ros.model.bicycle import Bicycle
from bike_lean_ros.model.parameters import ParameterError
from bike_lean_ros.nodes import common
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
import numpy as np
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger


class PlantNode(Node):
    """ROS shell around `sim.Plant`."""

    def __init__(self):
        super().__init__('plant')
        parameters = common.declare_bicycle_parameters(self)
        self.time_mode = common.declare_time_mode(self)
        rate = common.declare_rate(self, 'the plant steps once a control period')
        self.real_time_factor = common.declare(
            self, 'real_time_factor', 1.0, 'realtime: simulated seconds per wall second')
        lean_limit = common.declare(self, 'lean_limit', sim.DEFAULT_LEAN_LIMIT,
                                    '|lean| [rad] at which the bicycle has fallen')
        rider_lean_limit = common.declare(
            self, 'rider_lean_limit', sim.DEFAULT_RIDER_LEAN_LIMIT,
            '|rider lean| [rad] relative to the frame at which the rider has fallen')
        self.watchdog_ticks = common.declare(
            self, 'watchdog_ticks', 3, 'realtime: ticks without a fresh command before the '
            'plant applies zero torque')
        scenario_file = common.declare(
            self, 'scenario', '', 'scenario file whose initial state starts the run '
            '(empty: config/scenarios/paper.yaml)')
        self.end_time = common.declare(
            self, 'end_time', 0.0, 'simulated time [s] at which the plant stops advancing '
            '(0: never)')
        self.subscribers = common.declare(
            self, 'lockstep_subscribers', 1, 'lockstep: joint_states and odom subscribers '
            'to wait for before the first step (the controller, plus any recorder)')
        self.resend_period = common.declare(
            self, 'lockstep_resend_period', 0.2,
            'lockstep: wall seconds between re-sends of a state nobody answered')
        where = f'ROS parameters of {self.get_fully_qualified_name()}'
        for name, value in (('real_time_factor', self.real_time_factor),
                            ('lean_limit', lean_limit),
                            ('rider_lean_limit', rider_lean_limit),
                            ('lockstep_resend_period', self.resend_period)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ParameterError(f'{where}: {name}: must be a positive number, '
                                     f'got {value!r}')
        for name, value in (('watchdog_ticks', self.watchdog_ticks),
                            ('lockstep_subscribers', self.subscribers)):
            if not (isinstance(value, int) and value >= 1):
                raise ParameterError(f'{where}: {name}: must be a whole number >= 1, '
                                     f'got {value!r}')
        if not (isinstance(self.end_time, float) and self.end_time >= 0):
            raise ParameterError(f'{where}: end_time: must be a number >= 0')

        self.model = Bicycle(parameters)
        self.warn = common.Warnings(self.get_logger())
        path = scenario_file or common.paths.config_file('scenarios/paper.yaml')
        play = scenario.load(path, parameters['rR'])
        self.plant = sim.Plant(self.model, sim.initial_state(self.model, play.initial),
                               lean_limit=lean_limit, rider_lean_limit=rider_lean_limit)
        self.dt = 1.0 / rate
        self.dt_ns = round(1e9 / rate)
        self.tick = 0
        self.applied = np.zeros(2)
        self.command = None          # (stamp ns, torques) of the latest valid command
        self.stale = False
        self.paused = False
        self.resets = 0
        self.rejected = 0

        self.clock_pub = common.quiet_publisher(self, Clock, 'clock')
        self.joint_pub = common.quiet_publisher(self, JointState, 'joint_states')
        self.odom_pub = common.quiet_publisher(self, common.Odometry, 'odom')
        self.diag_pub = common.quiet_publisher(self, DiagnosticArray, 'diagnostics')
        self.create_subscription(JointState, 'torque_cmd', self.on_command, 10)
        self.create_service(Trigger, '~/reset', self.on_reset)
        self.create_service(SetBool, '~/pause', self.on_pause)
        if self.time_mode == 'realtime':
            self.create_timer(self.dt / self.real_time_factor, self.on_timer)
        else:
            self.create_timer(self.resend_period / 2, self.resend_if_idle)
        self.last_publish = 0.0
        # Lockstep publishes the first state only once every expected subscriber listens, so
        # that nobody misses tick 0; realtime starts at once.
        self.started = self.time_mode == 'realtime'
        self.try_start()

    # -- time ------------------------------------------------------------------------------
    @property
    def now_ns(self):
        """Return the simulation time [ns] of the current state."""
        return self.tick * self.dt_ns

    def advance(self, torques):
        """Advance one control period with `torques` (model signs) held."""
        if self.at_end():
            return
        self.applied = np.asarray(torques, dtype=float)
        failed_before = self.plant.failure
        self.plant.step(self.applied, self.dt)
        if self.plant.failure and not failed_before:
            self.get_logger().error(f'{self.plant.failure}; the bicycle is frozen as fallen '
                                    '(~/reset starts again)')
        self.tick += 1
        self.publish()

    def on_timer(self):
        """Realtime tick: step with the latest command, or zero torque if it is stale."""
        if self.paused:
            return
        fresh = (self.command is not None
                 and self.now_ns - self.command[0] < self.watchdog_ticks * self.dt_ns)
        if not fresh and not self.stale:
            self.get_logger().warning('no fresh torque_cmd: applying zero torque')
        self.stale = not fresh
        self.advance(self.command[1] if fresh else np.zeros(2))

    def on_command(self, msg):
        """Check a torque_cmd; in lockstep, the command for this tick advances time."""
        try:
            torques = common.torques_from_message(msg)
        except common.BadMessage as error:
            self.rejected += 1
            self.warn(error.kind, f'torque_cmd ignored: {error}')
            return
        stamp = common.nanoseconds_of(msg.header.stamp)
        self.command = (stamp, torques)
        if (self.time_mode == 'lockstep' and self.started and stamp == self.now_ns
                and not self.paused):
            self.advance(torques)

    def try_start(self):
        """Publish the first state, in lockstep once the expected subscribers listen."""
        if self.started or min(self.count_subscribers('joint_states'),
                               self.count_subscribers('odom')) >= self.subscribers:
            self.started = True
            self.publish()

    def resend_if_idle(self):
        """Lockstep: publish the current state again if no command answered it for a while."""
        if not self.started:
            self.try_start()
        elif (time.monotonic() - self.last_publish >= self.resend_period
              and not self.at_end()):
            self.publish()

    def at_end(self):
        """Return whether simulation time has reached end_time (never if it is 0)."""
        return bool(self.end_time) and self.now_ns >= round(self.end_time * 1e9)

    # -- services --------------------------------------------------------------------------
    def on_reset(self, request, response):
        """Back to the initial state; simulation time keeps running forward."""
        self.plant.restore_initial_state()
        self.applied = np.zeros(2)
        self.resets += 1
        self.publish()
        response.success = True
        response.message = f'reset to the initial state at t = {self.now_ns * 1e-9:.3f} s'
        return response

    def on_pause(self, request, response):
        """Pause (true) or resume (false) the integration."""
        self.paused = bool(request.data)
        response.success = True
        response.message = 'paused' if self.paused else 'running'
        return response

    # -- output ----------------------------------------------------------------------------
    def publish(self):
        """Publish clock, joint_states, odom and diagnostics of the current state."""
        stamp = common.stamp_from_nanoseconds(self.now_ns)
        state = self.plant.state
        q, rates = self.model.rates(state)
        clock = Clock()
        clock.clock = stamp
        self.clock_pub.publish(clock)
        self.joint_pub.publish(common.joint_state_message(stamp, state, rates, self.applied))
        self.odom_pub.publish(common.odometry_message(stamp, state, q, rates))
        self.diag_pub.publish(self.diagnostics(stamp))
        self.last_publish = time.monotonic()

    def diagnostics(self, stamp):
        """Build the diagnostic_msgs/DiagnosticArray: OK, stale command, or fallen."""
        status = DiagnosticStatus(name=f'{self.get_fully_qualified_name()}: bicycle',
                                  hardware_id='bike_lean_ros')
        if self.plant.fallen:
            status.level, status.message = DiagnosticStatus.ERROR, 'fallen'
        elif self.stale:
            status.level, status.message = DiagnosticStatus.WARN, 'stale command'
        elif self.paused:
            status.level, status.message = DiagnosticStatus.OK, 'paused'
        else:
            status.level, status.message = DiagnosticStatus.OK, 'OK'
        lean = self.plant.state[common.S['lean']]
        rider = self.plant.state[common.S['rider_lean']]
        status.values = [KeyValue(key=k, value=v) for k, v in (
            ('time_mode', self.time_mode), ('lean [rad]', f'{lean:.6f}'),
            ('rider_lean [rad]', f'{rider:.6f}'),
            ('fall_time [s]', '' if self.plant.fall_time is None
             else f'{self.plant.fall_time:.6f}'),
            ('resets', str(self.resets)), ('rejected commands', str(self.rejected)),
            ('integration failure', self.plant.failure or ''))]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = stamp
        return msg


def main(args=None):
    """Run the plant node."""
    return common.run(PlantNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
