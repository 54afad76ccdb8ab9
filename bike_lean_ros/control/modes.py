"""
The controller modes, each a discrete-time law evaluated once per control tick.

Every controller takes the paper's seven states `x` (names.STATES), the measured outputs
`z` = (yaw rate, rear wheel rate) and the reference `r` = (yaw rate, rear wheel rate), all in
benchmark signs and SI units, and returns the torques (rider lean, rear wheel) [N m] held
over the next period. The ROS controller node calls exactly these objects.

- `lqr`: the paper's law u = -K x + (K F + N) r, designed at one speed.
- `lqi`: the same plus integral action on the output errors, with anti-windup.
- `scheduled`: K, F, N designed on a speed grid and interpolated at the measured speed.
An `Actuator` (saturation and a first-order lag) can follow any of them.
"""

import math

from bike_lean_ros.control.lqr import design_lqi, design_lqr
from bike_lean_ros.core import names
from bike_lean_ros.model import linear
import numpy as np

WHEEL = names.STATE_INDEX['rear_wheel_rate']


class Actuator:
    """Torque saturation and a first-order lag, discretized exactly at the control period."""

    def __init__(self, limits, time_constant, period):
        self.limits = np.asarray(limits, dtype=float)
        self.decay = 0.0 if time_constant <= 0 else math.exp(-period / time_constant)
        self.output = np.zeros(2)

    def reset(self):
        """Return to zero torque."""
        self.output = np.zeros(2)

    def saturate(self, command):
        """Clip a command to the torque limits."""
        return np.clip(command, -self.limits, self.limits)

    def __call__(self, command):
        """Return the torque delivered over the next period for a command."""
        target = self.saturate(command)
        self.output = self.decay * self.output + (1.0 - self.decay) * target
        return self.output.copy()


class LQR:
    """The paper's law with fixed gains."""

    mode = 'lqr'

    def __init__(self, gains, actuator=None):
        self.gains = gains
        self.actuator = actuator
        self._feedforward = gains.feedforward

    def reset(self):
        """Forget the controller's own state (integrators, actuator)."""
        if self.actuator is not None:
            self.actuator.reset()

    def _law(self, x, z, r):
        return -self.gains.K @ x + self._feedforward @ r

    def __call__(self, x, z, r):
        """Torques [N m] for states x, measured outputs z and reference r."""
        u = self._law(np.asarray(x, dtype=float), np.asarray(z, dtype=float),
                      np.asarray(r, dtype=float))
        return u if self.actuator is None else self.actuator(u)


class LQI(LQR):
    """LQR with integral states xi' = z - r on both outputs, clamped against windup."""

    mode = 'lqi'

    def __init__(self, gains, integral_gain, period, integral_limit, actuator=None):
        super().__init__(gains, actuator)
        self.integral_gain = integral_gain
        self.period = period
        self.limit = np.asarray(integral_limit, dtype=float)
        self.integral = np.zeros(2)

    def reset(self):
        """Forget the integrated errors and the actuator's state."""
        super().reset()
        self.integral = np.zeros(2)

    def _law(self, x, z, r):
        u = super()._law(x, z, r) - self.integral_gain @ self.integral
        step = self.period * (z - r)
        if self.actuator is not None:
            # Conditional integration: while a torque saturates, do not integrate further
            # in the direction that drives it deeper into the limit.
            saturated = np.abs(u) >= self.actuator.limits
            push = -(self.integral_gain @ step)
            deeper = saturated & (np.sign(push) == np.sign(u))
            if deeper.any():
                step = step * 0.0
        self.integral = np.clip(self.integral + step, -self.limit, self.limit)
        return u


class Scheduled(LQR):
    """K, F and N interpolated linearly over a grid of design speeds at the measured speed."""

    mode = 'scheduled'

    def __init__(self, schedule, rear_wheel_radius, actuator=None):
        super().__init__(schedule[0], actuator)
        self.speeds = np.array([g.speed for g in schedule])
        self.k = np.stack([g.K for g in schedule])
        self.feedforwards = np.stack([g.feedforward for g in schedule])
        self.radius = rear_wheel_radius

    def gains_at(self, speed):
        """Interpolated (K, K F + N) at `speed` [m/s], held at the grid's ends."""
        v = min(max(speed, self.speeds[0]), self.speeds[-1])
        i = int(np.clip(np.searchsorted(self.speeds, v) - 1, 0, len(self.speeds) - 2))
        w = (v - self.speeds[i]) / (self.speeds[i + 1] - self.speeds[i])
        k = (1 - w) * self.k[i] + w * self.k[i + 1]
        feedforward = (1 - w) * self.feedforwards[i] + w * self.feedforwards[i + 1]
        return k, feedforward

    def _law(self, x, z, r):
        k, feedforward = self.gains_at(-x[WHEEL] * self.radius)
        return -k @ x + feedforward @ r


def design_schedule(model, settings):
    """LQR gains on the grid of settings['schedule_speeds'] (first, last, points)."""
    first, last, points = settings['schedule_speeds']
    return [design_lqr(linear.linearize(model, v), settings['output_weights'],
                       settings['input_weights'])
            for v in np.linspace(first, last, int(points))]


def build(model, settings, mode=None):
    """Build the controller of `settings` (a validated controller config) for a model."""
    mode = mode or settings['mode']
    period = 1.0 / settings['rate']
    actuator = (Actuator(settings['torque_limits'], settings['actuator_time_constant'],
                         period) if settings['actuator_enabled'] else None)
    if mode == 'scheduled':
        return Scheduled(design_schedule(model, settings), model.parameters['rR'], actuator)
    lm = linear.linearize(model, settings['design_speed'])
    if mode == 'lqi':
        gains, integral_gain = design_lqi(lm, settings['output_weights'],
                                          settings['input_weights'],
                                          settings['integral_weights'])
        return LQI(gains, integral_gain, period, settings['integral_limit'], actuator)
    if mode == 'lqr':
        return LQR(design_lqr(lm, settings['output_weights'], settings['input_weights']),
                   actuator)
    raise ValueError(f'unknown controller mode {mode!r}')
