"""
The plant node: integrates the nonlinear bicycle; its ticker owns simulation time.

A ROS shell around `sim.Plant` (the step) and `sim.Ticker` (the time rules: see
`sim/ticker.py`): it feeds the ticker the commands from `torque_cmd`, the ticks of its wall
timer and its services, does what the ticker decides (step, publish) and publishes, with one
stamp, clock, joint_states and odom; after `start_timeout` wall seconds of waiting for its
start gate it gives up (exit 1). The protocol of a tick, what the plant waits for and what a
controller answers: docs/time-modes.md. A plant that shares its namespace and domain with
another graph stops with one line and exit 1 (`plant_gate.conflict_line`): before tick 0
on another plant's clock (this one publishes none yet), later on a second answer to a
state (`Counts.doubled`) with two torque_cmd writers in the graph. Diagnostics
(`core.reports.PlantReport`) go out once a `diagnostics_period` (wall) and at once when the
status changes (the diagnostic_updater convention). Services: ~/reset (back to the initial
state, time runs on) and ~/pause. While a recorder is there (a `recorder/progress`
publisher), a lockstep or paced step waits for it (`Ticker.hold_for`, `follow_recorder`).
"""

import math
import threading
import time

from bike_lean_ros import sim
from bike_lean_ros.core import announcements, conventions, names, reports, topics
from bike_lean_ros.core.errors import EXIT_FAILURE
from bike_lean_ros.model.bicycle import Bicycle
from bike_lean_ros.ros import declarations, diagnostics, messages, node_parameters, \
    plant_gate, preamble, runtime, wiring
from bike_lean_ros.sim.loop import advance
from bike_lean_ros.sim.ticker import Do, Phase, RECORDER_LAG, Ticker
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger

HOUSEKEEPING = 0.05   # [s wall] period of the start check, re-sends and diagnostics
START_GRACE = 2.0     # [s wall] for subscribers that discovery shows to match before tick 0
# [s wall] the least time from the participant's start to tick 0, and how long what the
# plant sees of the graph stays the same before it: discovery of the nodes already there (a
# recorder started before the graph) is done (ros/plant_gate.Gate).
START_SETTLE, START_QUIET = 0.3, 0.1
START_CHECK = 0.01    # [s wall] period of the start check until tick 0
FOREIGN_CLOCK = 'its plant publishes clock'   # a clock before tick 0: not this plant's
_LOADED = threading.Thread()   # a preload that is over (never started: not alive)
# What the ticker's phase says in diagnostics: (level, message).
PHASE_STATUS = {Phase.WAITING: reports.WARN, Phase.RUNNING: reports.OK,
                Phase.PAUSED: reports.OK, Phase.STALE: reports.WARN,
                Phase.FINISHED: reports.OK}


class PlantNode(Node):
    """ROS shell around `sim.Plant` and `sim.Ticker`: the bicycle and simulation time."""

    NAME = 'plant'

    def __init__(self, **node_options):
        super().__init__(self.NAME, **node_options)
        parameters, self.settings = preamble.begin(self)
        self.time_mode, rate = self.settings['time_mode'], self.settings['rate']
        self.model = Bicycle(parameters)
        start = plant_gate.initial_values(self.settings, parameters['rR'])
        start = sim.initial_state(self.model, start)
        self.plant = sim.Plant(self.model, start,
                               lean_limit=self.settings['lean_limit'],
                               rider_lean_limit=self.settings['rider_lean_limit'])
        self.ticker = Ticker(self.time_mode, rate, **{name: self.settings[name] for name in (
            'end_time', 'real_time_factor', 'watchdog_ticks', 'resend_period', 'start_timeout')})
        self.fall_reported = False
        self.conflict = None            # the line of another graph in this namespace
        self.gate = plant_gate.Gate(START_SETTLE, START_QUIET, START_GRACE, time.monotonic,
                                    runtime.discovering_since(self.context))
        self.last_diagnostics = (-math.inf, None)   # (wall time, what it said)
        self.factor = (time.monotonic(), 0, math.nan)  # (wall, tick, achieved factor)

        self.clock_msg, self.joint_msg = Clock(), messages.new_joint_state()
        self.odom_msg = messages.new_odometry()
        self.clock_pub = wiring.publisher(self, Clock, 'clock')
        self.joint_pub = wiring.publisher(self, JointState, 'joint_states')
        self.odom_pub = wiring.publisher(self, Odometry, 'odom')
        self.diag_pub = wiring.publisher(self, DiagnosticArray, 'diagnostics')
        # Deep: the controller's 200 Hz answers and anyone else's commands share the one
        # reader history; none may be dropped unseen (each bad one is counted).
        wiring.subscription(self, JointState, 'torque_cmd', self.on_command)
        # Until tick 0 a clock is another plant's; the subscription goes with tick 0.
        self.foreign_clock = wiring.subscription(
            self, Clock, 'clock', lambda msg: self.stop_for_conflict(FOREIGN_CLOCK))
        self.create_service(Trigger, '~/reset', self.on_reset)
        self.create_service(SetBool, '~/pause', self.on_pause)
        self.tick_timer = None
        self.create_timer(HOUSEKEEPING, self.housekeeping)
        self.start_timer = self.create_timer(START_CHECK, self.check_start)
        self.follow_recorder()
        self.add_on_set_parameters_callback(self.check_parameters)
        self.add_post_set_parameters_callback(self.apply_parameters)
        self.get_logger().info(f'{self.time_mode} at {rate:g} Hz; waiting for '
                               f'{self.waiting_for() or "nothing"}')
        # The compiled kernels load beside the start gate (numba's JIT kernels take a
        # second; model/ahead.py's a millisecond); the start is checked once they are there
        # (`try_start`).
        self.preload = self.plant.preload(self.ticker.period) or _LOADED

    # -- parameters at run time ---------------------------------------------------------------
    def check_parameters(self, parameters):
        """Refuse what a range cannot; rcl refuses read-only, out-of-range and mistyped ones."""
        return node_parameters.check_live(self, parameters, declarations.PLANT_SETTINGS)

    def apply_parameters(self, parameters):
        """Apply live changes: limits, watchdog and end at once, a new rate on the timer."""
        live = {s.name for s in declarations.PLANT_SETTINGS if not s.read_only}
        for parameter in parameters:
            if parameter.name in live:
                self.settings[parameter.name] = parameter.value
        self.plant.lean_limit = self.settings['lean_limit']
        self.plant.rider_lean_limit = self.settings['rider_lean_limit']
        for name in ('real_time_factor', 'watchdog_ticks', 'resend_period'):
            setattr(self.ticker, name, self.settings[name])
        if any(p.name == 'end_time' for p in parameters):
            self.act(self.ticker.end_at(self.settings['end_time']))
            self.publish_diagnostics()    # finished now, if its last tick was answered
        if any(p.name == 'real_time_factor' for p in parameters) and self.tick_timer:
            self.destroy_timer(self.tick_timer)
            self.tick_timer = None
            self.start_ticking()

    # -- start ----------------------------------------------------------------------------------
    def waiting_for(self):
        """Return what the start still waits for, in words ('' when nothing)."""
        return plant_gate.missing(self, self.settings, announcements.announced(
            self.context.get_domain_id(), self.get_namespace()),
            own_clock_subscriptions=int(self.foreign_clock is not None))

    def check_start(self):
        """Until tick 0 (or giving up): whether the start gate opens now."""
        if self.exit_status is None and not self.ticker.started:
            self.try_start()
        if self.exit_status is not None or self.ticker.started:
            self.start_timer.cancel()

    def try_start(self):
        """Open the start gate once everything it waits for is there; give up on timeout."""
        missing = self.waiting_for()
        publishers = (('clock', self.clock_pub), ('joint_states', self.joint_pub),
                      ('odom', self.odom_pub))
        unmatched = plant_gate.unmatched(self, publishers)
        said = self.gate.check(missing, plant_gate.seen(self, publishers), unmatched)
        if self.preload is not None:
            if self.preload.is_alive():
                return                   # the kernels load; the gate settles meanwhile
            self.preload = None
            if self.plant.check_start():    # past a limit, or no pitch grounds the wheel
                self.report_fall()
        if said == 'late':
            self.warn('unmatched', f'starting without the subscribers of '
                      f'{", ".join(unmatched)} that did not match in {START_GRACE:g} s')
        if said != 'wait':
            self.destroy_subscription(self.foreign_clock)
            self.foreign_clock = None
            self.get_logger().info('started: publishing tick 0')
            self.act(self.ticker.open_gate())
            self.start_ticking()
        elif missing and self.ticker.gave_up():
            self.get_logger().error(f'gave up after {self.ticker.start_timeout:g} s waiting '
                                    f'for {missing}')
            self.exit_status = EXIT_FAILURE

    def start_ticking(self):
        """Realtime and paced: the wall timer of the control period at real_time_factor."""
        if self.time_mode != 'lockstep':
            self.tick_timer = self.create_timer(
                self.ticker.period / self.ticker.real_time_factor, self.on_timer)

    # -- what drives the ticker -------------------------------------------------------------------
    def act(self, decision):
        """Do what the ticker decided: step (then publish), publish, or nothing; return it."""
        if decision.do is Do.STEP:
            advance(self.plant, self.ticker, decision.torques)
            if self.plant.fallen and not self.fall_reported:
                self.report_fall()
        if decision:
            self.publish()
        return decision

    def on_timer(self):
        """Realtime and paced: the wall time of the current tick has come."""
        if self.conflict:
            return
        decision = self.ticker.wall_tick()
        if self.ticker.stale and decision.do is Do.STEP:
            self.warn('stale', f'no fresh torque_cmd for {self.ticker.command_age:.3f} s of '
                      'simulated time: applying zero torque')
        self.act(decision)

    def on_command(self, msg):
        """Give a readable torque_cmd to the ticker; count and warn about the others."""
        try:
            torques = messages.torques_from_message(msg)
        except messages.BadMessage as error:
            self.ticker.reject()
            self.warn(error.kind, f'torque_cmd ignored: {error}')
            return
        if self.conflict:
            return
        doubled = self.ticker.counts.doubled
        self.act(self.ticker.on_command(messages.nanoseconds_of(msg.header.stamp), torques))
        # A doubled answer just now only: the graph query stays off the tick's path.
        if (self.ticker.counts.doubled > doubled
                and self.count_publishers('torque_cmd') > 1):
            self.stop_for_conflict('two controllers answer the state of '
                                   f't = {self.ticker.command[0] * 1e-9:.3f} s')
        elif self.ticker.finished:
            self.publish_diagnostics()    # the last tick is answered: finished

    def housekeeping(self):
        """Start check, re-send of an unanswered state, diagnostics at their period."""
        if self.exit_status is not None:
            return
        if self.ticker.started and self.act(self.ticker.housekeeping()):
            self.warn('resent', f'state at t = {self.ticker.time:.3f} s sent again: no '
                      f'torque_cmd answered it for {self.ticker.resend_period:g} s; '
                      + plant_gate.awaited_answer(self, self.time_mode, self.ticker.time))
        self.publish_diagnostics()

    def stop_for_conflict(self, what):
        """Another graph shares this namespace and domain: say so once, stop (exit 1)."""
        if self.conflict or self.exit_status is not None:
            return
        self.conflict = plant_gate.conflict_line(self, what)
        self.get_logger().error(self.conflict)
        self.publish_diagnostics()      # its status changed: the run's monitor reads it
        self.exit_status = EXIT_FAILURE

    # -- the recorder ---------------------------------------------------------------------------
    def follow_recorder(self):
        """While a recorder is there (a recorder/progress publisher), steps wait for it."""
        wiring.subscription(self, Time, topics.PROGRESS, self.on_progress)
        self.create_timer(HOUSEKEEPING, lambda: self.act(self.ticker.hold_for(
            RECORDER_LAG if self.count_publishers(topics.PROGRESS) else 0)))

    def on_progress(self, msg):
        """Take the progress of the recorder (written to this stamp): a held step may go."""
        self.act(self.ticker.on_progress(messages.nanoseconds_of(msg)))
        if self.ticker.finished:
            self.publish_diagnostics()    # the last tick is written: finished

    def report_fall(self):
        """Log the fall once, at error level, with its time and angles."""
        self.fall_reported = True
        self.get_logger().error(f'{self.plant.fall_description()}; frozen until ~/reset')

    # -- services -------------------------------------------------------------------------------
    def on_reset(self, request, response):
        """Back to the initial state; simulation time keeps running forward."""
        self.plant.restore_initial_state()
        self.fall_reported = False
        if self.plant.check_start():
            self.report_fall()
        self.act(self.ticker.reset())
        response.success = True
        response.message = f'reset to the initial state at t = {self.ticker.time:.3f} s'
        return response

    def on_pause(self, request, response):
        """Pause (true) or resume (false) the integration; diagnostics go on."""
        self.act(self.ticker.pause(request.data))
        self.publish_diagnostics()
        response.success = True
        response.message = 'paused' if self.ticker.paused else 'running'
        return response

    # -- output ---------------------------------------------------------------------------------
    def publish(self):
        """Publish clock, joint_states and odom of the current state, with one stamp."""
        stamp = messages.stamp_from_nanoseconds(self.ticker.stamp_ns)
        q, rates = self.plant.kinematics()
        self.clock_msg.clock = stamp
        self.clock_pub.publish(self.clock_msg)
        self.joint_pub.publish(messages.fill_joint_state(
            self.joint_msg, stamp, self.plant.state, rates, self.ticker.applied))
        self.odom_pub.publish(messages.fill_odometry(self.odom_msg, stamp, q, rates))
        self.publish_diagnostics()

    def status(self):
        """Return (level, message) of the bicycle now."""
        if self.conflict:
            return reports.ERROR, 'another graph in this namespace'
        if self.plant.fallen:
            return reports.ERROR, 'fallen'
        phase = self.ticker.phase()
        return PHASE_STATUS[phase], phase.value

    def publish_diagnostics(self):
        """Publish diagnostics at diagnostics_period, and at once when the status changed."""
        now = time.monotonic()
        counts = self.ticker.counts
        said = (self.status(), counts.resets, counts.rejected)
        last_time, last_said = self.last_diagnostics
        if said == last_said and now - last_time < self.settings['diagnostics_period']:
            return
        wall, tick, factor = self.factor
        if now - wall >= self.settings['diagnostics_period'] or not math.isfinite(factor):
            if now > wall:
                factor = (self.ticker.tick - tick) * self.ticker.period / (now - wall)
            self.factor = (now, self.ticker.tick, factor)
        self.last_diagnostics = (now, said)
        self.diag_pub.publish(diagnostics.array_of(
            self.report(factor), self.get_fully_qualified_name(),
            messages.stamp_from_nanoseconds(self.ticker.stamp_ns)))

    def report(self, factor):
        """Return the plant's report: what it does, the bicycle's state, the counts."""
        level, message = self.status()
        if message == Phase.WAITING.value:
            message = f'waiting for {self.waiting_for() or "the first command"}'
        state, ticker, counts = self.plant.state, self.ticker, self.ticker.counts
        return reports.PlantReport(
            level=level, message=message, time_mode=self.time_mode, time=ticker.time,
            stamp=ticker.stamp_ns,
            ticks=ticker.tick, finished=ticker.finished, achieved_factor=factor,
            startup=ticker.startup_seconds(), ticking=ticker.ticking_seconds(),
            lean=state[names.FULL_STATE_INDEX['lean']],
            rider_lean=state[names.FULL_STATE_INDEX['rider_lean']],
            speed=conventions.rear_wheel_rate_to_speed(
                state[names.FULL_STATE_INDEX['rear_wheel_rate']], self.model.parameters['rR']),
            fall_time=self.plant.fall_time, resets=counts.resets, rejected=counts.rejected,
            ignored=counts.ignored, doubled=counts.doubled, conflict=self.conflict or '',
            zero_torque=counts.zero_torque, late=counts.late,
            resent=counts.resent, held=counts.held, failure=self.plant.failure or '')


def main(args=None):
    """Run the plant node."""
    return runtime.run(PlantNode, args)


if __name__ == '__main__':
    runtime.exit_now(main())
