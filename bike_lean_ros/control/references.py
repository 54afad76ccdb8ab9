"""
Reference shaping: references as a controller takes them, clamped into its envelope.

The one shaping of every front end: the controller node applies it to each reference it
receives, and the ROS-free closed loop (`sim.closed_loop`, `bike-lean simulate`) to the
scenario's reference of each tick, so that both track the same reference.

`References` takes references as the controller node receives them (REP 103 yaw rate
[rad/s], speed [m/s]) and returns the model reference (yaw rate, rear wheel rate) in
benchmark signs, with the node's rules: non-finite values, and speeds that are not
positive, are rejected and the last good value stays; the speed is clamped into the
envelope of the gains (`control.stability`: the speeds at which their closed loop is
stable; or speed_range), the yaw rate to min(yaw_rate_limit, max_lateral_acceleration /
speed), again whenever the speed changes. Until a speed reference arrives, the speed
measured at the first tick is held (a yaw rate alone does not start a speed). Each call
returns what it rejected or clamped as (kind, message) pairs, so that the caller can
throttle its warnings per kind.
"""

from dataclasses import dataclass, field
import math

from bike_lean_ros.control import stability
from bike_lean_ros.core import conventions

SPEED = 'speed reference'
YAW_RATE = 'yaw rate reference'


@dataclass
class References:
    """
    Acceptance and clamping of references, as the controller node applies them (ROS-free).

    `update(yaw_rate=..., speed=..., measured_speed=...)` takes a REP 103 yaw rate [rad/s]
    and/or a speed [m/s] and returns (reference, reports): the model reference (yaw rate in
    benchmark signs, rear wheel rate [rad/s]) and a list of (kind, message) of what was
    rejected or clamped. The yaw rate starts at zero; the speed at the first speed reference
    or, before one, at the `measured_speed` [m/s] of the first call that gives one (the
    reference is None while neither has come).
    """

    settings: dict
    radius: float                       # rear wheel radius [m]
    envelope: stability.Envelope = None   # None: speed_range and the settings' limits
    requested: list = field(default=None)   # [yaw rate REP 103, speed or None] asked for
    speed: float = field(default=None, init=False)      # [m/s] the speed reference in force
    yaw_rate: float = field(default=None, init=False)   # [rad/s] REP 103, in force
    held: bool = field(default=False, init=False)       # the speed is the measured one

    def __post_init__(self):
        if self.envelope is None:
            self.envelope = stability.range_envelope(self.settings)
        if self.requested is None:
            self.requested = [0.0, None]

    @classmethod
    def of_controller(cls, model, controller, settings):
        """Return the shaping of a controller of `modes.build(model, settings)`, its envelope."""
        return cls(settings, model.parameters['rR'],
                   stability.envelope(model, controller, settings))

    @staticmethod
    def _finite(what, value, reports, positive=False):
        """Return value if it can be a reference, else None (with a report)."""
        try:
            value = float(value)
        except (TypeError, ValueError, OverflowError):
            reports.append((f'{what} not finite', f'{what} {value!r} rejected: not a number; '
                            'keeping the last good reference'))
            return None
        if not math.isfinite(value):
            reports.append((f'{what} not finite', f'{what} {value} rejected: not finite; '
                            'keeping the last good reference'))
            return None
        if positive and value <= 0:
            # Not a bicycle's speed (going backwards, say): a sign error more likely than a
            # wish, so it is rejected rather than clamped to the lowest speed.
            reports.append((f'{what} not positive', f'{what} {value} m/s rejected: not '
                            'positive; keeping the last good reference'))
            return None
        return value

    @staticmethod
    def _clamped(what, value, low, high, unit, reports, said=None):
        if low <= value <= high:
            return value
        clamped = min(max(value, low), high)
        reports.append((f'{what} clamped', f'{said or what} {value} {unit} clamped to '
                        f'{clamped:.6g} {unit}: outside [{low:.6g}, {high:.6g}] {unit}'))
        return clamped

    def update(self, yaw_rate=None, speed=None, measured_speed=None):
        """Take a REP 103 yaw rate and/or a speed; return (model reference or None, reports)."""
        reports = []
        if yaw_rate is not None:
            yaw_rate = self._finite(YAW_RATE, yaw_rate, reports)
            if yaw_rate is not None:
                self.requested[0] = yaw_rate
        if speed is not None:
            speed = self._finite(SPEED, speed, reports, positive=True)
            if speed is not None:
                self.requested[1], self.held = speed, False
        if self.requested[1] is None:
            if measured_speed is None or not math.isfinite(measured_speed):
                return None, reports     # no speed to hold yet
            self.requested[1], self.held = float(measured_speed), True
        return self._reference(reports), reports

    def set_envelope(self, envelope):
        """Use a new envelope (after a re-design); return (reference, reports) again."""
        self.envelope = envelope
        if self.requested[1] is None:
            return None, []
        reports = []
        return self._reference(reports), reports

    def _reference(self, reports):
        env = self.envelope
        speed = self._clamped(SPEED, self.requested[1], env.speed_low, env.speed_high, 'm/s',
                              reports, said='measured speed held' if self.held else None)
        limit = env.yaw_rate_bound(speed)
        yaw = self._clamped(YAW_RATE, self.requested[0], -limit, limit, 'rad/s', reports)
        self.speed, self.yaw_rate = speed, yaw
        return (conventions.YAW_SIGN * yaw,
                conventions.speed_to_rear_wheel_rate(speed, self.radius))
