"""
The controller node: the LQR (or lqi, scheduled) law of `control.modes` on ROS topics.

Inputs: joint_states and odom (a state is complete when both carry the same stamp),
references from yaw_rate_ref and speed_ref (std_msgs/Float64, rad/s REP 103 and m/s),
cmd_vel (geometry_msgs/Twist: linear.x speed, angular.z yaw rate) and, in lockstep, the
reference node's stamped `reference` (geometry_msgs/TwistStamped). Output: torque_cmd
(sensor_msgs/JointState, efforts in N m: rider_lean and rear_wheel, and steer in the modes
with the steer torque: lean_steer all three, steer rear_wheel and steer) stamped with the
state it answers. It answers every new state once, at once (the plant publishes one per
control period); in lockstep only after the stamped reference of that tick has arrived,
otherwise with the latest reference. It needs no clock: stamps come with the states.

Its diagnostics (1 Hz wall, and when the plant reports a change) carry the tracking figures
over every tick answered (`control.tracking`), which bringup's summary prints. `ros2 param
set` re-designs the law live (mode, design_speed, weights, ...): a setting that does not
validate or design is refused with the reason, and the old law stays; the bicycle, `rate`
and `time_mode` are read-only. A design computed before is read back (`control.designs`).
"""

import array
import math
import time

from bike_lean_ros.control import config, designs, modes, references, stability, tracking
from bike_lean_ros.control.lqr import DesignError
from bike_lean_ros.core import conventions, names, reports
from bike_lean_ros.model.bicycle import Bicycle
from bike_lean_ros.model.parameters import ParameterError
from bike_lean_ros.ros import diagnostics, messages, node_parameters, preamble, runtime, \
    wiring
from bike_lean_ros.sim.answering import Answer, Answering, Resend, StampPairs
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

WHEEL = names.STATE_INDEX['rear_wheel_rate']
WENT_BACK_LOG_PERIOD = 1.0   # [s wall] at most one "time went back" line a period


class ControllerNode(Node):
    """ROS shell around a controller of `control.modes`."""

    NAME = 'controller'

    def __init__(self, **node_options):
        super().__init__(self.NAME, **node_options)
        parameters, values = preamble.begin(
            self, diagnostics=True,
            validate=lambda values: config.validate(values, node_parameters.where(self)))
        self.time_mode = values.pop('time_mode')
        self.model = Bicycle(parameters)
        self.radius = parameters['rR']
        self.settings, self.law, envelope = self.design(values)
        # Acceptance and clamping of references (ROS-free): into the speeds at which the
        # closed loop of these gains is stable, and the yaw rate the rule allows there.
        self.references = references.References(self.settings, self.radius, envelope)
        # The handshake's rules (sim/answering.py): joint_states and odom paired by stamp
        # (the latest of each), each tick answered once, in lockstep with its reference
        # (stamp ns -> (yaw rate, speed) REP 103, shaped when its tick is answered).
        self.pairs = StampPairs(keep=1)
        self.answering = Answering(lockstep=self.time_mode == 'lockstep')
        self.reference = None           # (yaw rate, wheel rate), model signs
        self.command = JointState()     # torque_cmd, filled in place each tick
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)   # the log line's throttle
        self.resets_seen = None
        self.plant_status = None
        self.tracking = tracking.Tracking()
        self.last_diagnostics = -math.inf
        self.redesigned = None          # (settings, law) checked, waiting to be applied

        # The topics and their QoS: the graph's table (core/graph.py).
        self.torque_pub = wiring.publisher(self, JointState, 'torque_cmd')
        for message_class, topic, callback in (
                (JointState, 'joint_states', self.on_joint_state),
                (Odometry, 'odom', self.on_odometry),
                (Float64, 'yaw_rate_ref', self.on_yaw_rate_ref),
                (Float64, 'speed_ref', self.on_speed_ref), (Twist, 'cmd_vel', self.on_cmd_vel),
                (DiagnosticArray, 'diagnostics', self.on_diagnostics)):
            wiring.subscription(self, message_class, topic, callback)
        if self.time_mode == 'lockstep':
            wiring.subscription(self, TwistStamped, 'reference', self.on_stamped_reference)
        self.add_on_set_parameters_callback(self.check_parameters)
        self.add_post_set_parameters_callback(self.apply_parameters)
        self.get_logger().info(f'{self.law.mode} controller at {self.settings["rate"]} Hz, '
                               f'{self.time_mode}; {self.envelope_words(envelope)}')

    @staticmethod
    def envelope_words(envelope):
        """Say which speeds and yaw rates the references are clamped into."""
        return (f'speed references clamped into [{envelope.speed_low:.3g}, '
                f'{envelope.speed_high:.3g}] m/s, where the closed loop of these gains is '
                f'stable; |yaw rate| to min({envelope.yaw_rate_limit:g} rad/s, '
                f'{envelope.max_lateral_acceleration:g} m/s^2 / speed)')

    # -- design and live parameters -------------------------------------------------------------
    def design(self, values):
        """Return (settings, law, envelope); ParameterError says what is wrong."""
        settings = config.validate(values, node_parameters.where(self))
        try:
            return (settings, *designs.designed(self.model, settings))
        except (DesignError, stability.EnvelopeError) as error:
            raise ParameterError(f'{node_parameters.where(self)}: {error}') from None

    def check_parameters(self, parameters):
        """Validate and design a live change; refuse it with the reason if it fails."""
        changes = {p.name: list(p.value) if isinstance(p.value, array.array) else p.value
                   for p in parameters if p.name in config.BY_NAME}
        if not changes:
            return SetParametersResult(successful=True)
        values = dict(self.settings, **changes)
        try:
            for name, value in changes.items():
                if isinstance(config.BY_NAME[name].default, float):
                    values[name] = node_parameters.as_float(value, node_parameters.where(self),
                                                            name)
            self.redesigned = self.design(values)
        except ParameterError as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def apply_parameters(self, parameters):
        """Take the law designed by check_parameters; the references are clamped anew."""
        if self.redesigned is None:
            return
        self.settings, self.law, envelope = self.redesigned
        self.redesigned = None
        self.get_logger().info(f're-designed: {self.law.mode} at design speed '
                               f'{self.settings["design_speed"]:g} m/s; '
                               f'{self.envelope_words(envelope)}')
        self.references.settings = self.settings
        reference, reports = self.references.set_envelope(envelope)
        self._warn_all(reports)
        if reference is not None:
            self.reference = reference

    # -- references -----------------------------------------------------------------------------
    def _warn_all(self, reports):
        for kind, message in reports:
            self.warn(kind, message)

    def _set_reference(self, yaw_rate=None, speed=None, measured_speed=None):
        """
        Take a REP 103 yaw rate [rad/s] and/or speed [m/s]; return the model reference.

        None while no speed reference has come: a tick answered then holds the speed of its
        state (`measured_speed` [m/s]).
        """
        reference, reports = self.references.update(yaw_rate=yaw_rate, speed=speed,
                                                    measured_speed=measured_speed)
        self._warn_all(reports)
        return reference

    def on_yaw_rate_ref(self, msg):
        self.reference = self._set_reference(yaw_rate=msg.data)

    def on_speed_ref(self, msg):
        self.reference = self._set_reference(speed=msg.data)

    def on_cmd_vel(self, msg):
        self.reference = self._set_reference(yaw_rate=msg.angular.z, speed=msg.linear.x)

    def on_stamped_reference(self, msg):
        stamp = messages.nanoseconds_of(msg.header.stamp)
        self.act(self.answering.reference(stamp, (msg.twist.angular.z, msg.twist.linear.x)))

    # -- state ----------------------------------------------------------------------------------
    def on_joint_state(self, msg):
        self.state_arrived(self.pairs.first(messages.nanoseconds_of(msg.header.stamp), msg))

    def on_odometry(self, msg):
        self.state_arrived(self.pairs.second(messages.nanoseconds_of(msg.header.stamp), msg))

    def on_diagnostics(self, msg):
        """Follow the plant: reset the law's own state on a reset; report on a change."""
        for _, plant in reports.read_array(msg, reports.PlantReport):
            if self.resets_seen is not None and plant.resets != self.resets_seen:
                self.law.reset()
                self.get_logger().info('plant reset: controller state reset')
            self.resets_seen = plant.resets
            said = (plant.message, plant.finished)
            if said != self.plant_status:
                # Finished or fallen: the tracking figures of every tick answered, now.
                self.plant_status = said
                self.publish_diagnostics(force=True)

    def state_arrived(self, pair):
        """Take a tick's joint_states and odom (None until both came) as the rules say."""
        if pair is None:
            return
        joint_state, odometry = pair
        try:
            x, z = messages.model_state_from_messages(joint_state, odometry)
        except ValueError as error:
            self.warn('state', f'state ignored: {error}')
            return
        self.act(self.answering.state(messages.nanoseconds_of(joint_state.header.stamp),
                                      (x, z)))

    def act(self, action):
        """Answer a tick (evaluate the law), send an answer again, or wait (None)."""
        if isinstance(action, Resend):
            self.torque_pub.publish(action.command)
        elif isinstance(action, Answer):
            self.answer(action)

    def answer(self, action):
        """Evaluate the law once for the state of `action.stamp` and publish torque_cmd."""
        if action.went_back:
            self.law.reset()     # the plant restarted: time went back
            self.tracking = tracking.Tracking()
            self.get_logger().info(
                'simulation time went back: controller state reset '
                f'(count {self.answering.went_back_count})',
                throttle_duration_sec=WENT_BACK_LOG_PERIOD,
                throttle_time_source_type=self.steady)
        x, z = action.state
        measured = conventions.rear_wheel_rate_to_speed(float(x[WHEEL]), self.radius)
        if action.reference is not None:
            # This tick's reference shaped with this tick's state, as sim.closed_loop does.
            reference = self._set_reference(*action.reference, measured)
        else:
            reference = self.reference
        if reference is None:     # no speed reference yet: hold the speed of this state
            reference = self.reference = self._set_reference(measured_speed=measured)
        torques = self.law(x, z, np.asarray(reference))
        command = messages.torque_message(action.stamp, torques,
                                          modes.MODE_INPUTS[self.law.mode], self.command)
        self.answering.answered(action.stamp, command)
        self.torque_pub.publish(command)
        self.tracking.update(float(z[0]), float(z[1]), reference, torques)

    # -- diagnostics ----------------------------------------------------------------------------
    def publish_diagnostics(self, force=False):
        """Publish the tracking figures (REP 103 signs) once a second, or now if forced."""
        now = time.monotonic()
        if not force and now - self.last_diagnostics < 0.5 * preamble.DIAGNOSTICS_PERIOD:
            return
        self.last_diagnostics = now
        t = self.tracking
        sign = conventions.YAW_SIGN
        report = reports.ControllerReport(
            message=self.law.mode, mode=self.law.mode,
            design_speed=self.settings['design_speed'],
            last_stamp=self.answering.last_stamp, ticks=t.ticks,
            time_went_back=self.answering.went_back_count, yaw_rate=sign * t.yaw_rate,
            yaw_rate_ref=sign * t.yaw_rate_ref,
            speed=conventions.rear_wheel_rate_to_speed(t.rear_wheel_rate, self.radius),
            final_yaw_rate_error=sign * t.final_yaw_rate_error,
            rms_yaw_rate_error=t.rms_yaw_rate_error,
            peak_rider_lean_torque=t.peak_rider_lean_torque,
            peak_rear_wheel_torque=t.peak_rear_wheel_torque,
            peak_steer_torque=t.peak_steer_torque)
        self.diag_pub.publish(diagnostics.array_of(
            report, self.get_fully_qualified_name(),
            None if self.answering.last_stamp is None
            else messages.stamp_from_nanoseconds(self.answering.last_stamp)))


def main(args=None):
    """Run the controller node."""
    return runtime.run(ControllerNode, args)


if __name__ == '__main__':
    runtime.exit_now(main())
