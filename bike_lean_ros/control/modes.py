"""
The controller modes, each a discrete-time law evaluated once per control tick.

Every controller takes the paper's seven states `x` (names.STATES), the measured outputs
`z` = (yaw rate, rear wheel rate) and the reference `r` = (yaw rate, rear wheel rate), all in
benchmark signs and SI units, and returns the torques (rider lean, rear wheel) [N m] held
over the next period. The ROS controller node calls exactly these objects.

- `lqr`: the paper's law u = -K x + (K F + N) r, designed at one speed.
- `lqi`: the same plus integral action on the output errors, with anti-windup.
- `scheduled`: K, F, N designed on a speed grid and interpolated at the measured speed.
- `lean_steer`: the law of `lqr` with the steer torque as a third input (the paper's future
  work): rider lean, rear wheel and steer torque, the same output weights.
- `steer`: the law of `lqr` with the steer and rear wheel torques; the rider's hinge is
  passive (no rider lean torque, the upper body free on its hinge).
An `Actuator` (saturation and a first-order lag) can follow any of them. The paper's modes
return the two torques of `names.INPUTS`; `lean_steer` and `steer` all three of
`names.ALL_INPUTS` (`steer` with a zero rider lean torque).
"""

import math

from bike_lean_ros.control.lqr import design_lqi, design_lqr
from bike_lean_ros.core import conventions, names
from bike_lean_ros.model import linear
import numpy as np

WHEEL = names.STATE_INDEX['rear_wheel_rate']
# lean_steer's reference model: its torque weights are the feedback's times this, near the
# cheap-control limit (yaw rate then follows the filtered reference with no inverse response.
# Paper run: 1e-6 and 1e-4 dip 0.026 % of the step the wrong way, 1e-2 1.9 %).
REFERENCE_MODEL_TORQUE_SCALE = 1e-6
# The torques each mode designs with, in the order of its gains' rows.
MODE_INPUTS = names.MODE_INPUTS


class Actuator:
    """Torque saturation and a first-order lag, discretized exactly at the control period."""

    def __init__(self, limits, time_constant, period):
        self.limits = np.asarray(limits, dtype=float)
        self.decay = 0.0 if time_constant <= 0 else math.exp(-period / time_constant)
        self.output = np.zeros(len(self.limits))

    def reset(self):
        """Return to zero torque."""
        self.output = np.zeros(len(self.limits))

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
        # The rows of u among the plant's torques: None for the paper's two (u as it is),
        # else the positions in names.ALL_INPUTS (torques not designed with stay zero).
        self._rows = (None if tuple(gains.inputs) == names.INPUTS else
                      [names.ALL_INPUTS.index(name) for name in gains.inputs])

    @property
    def torque_count(self):
        """Return how many torques the law returns: 2 (names.INPUTS) or 3 (ALL_INPUTS)."""
        return len(names.INPUTS) if self._rows is None else len(names.ALL_INPUTS)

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
        if self._rows is not None:
            torques = np.zeros(len(names.ALL_INPUTS))
            torques[self._rows] = u
            u = torques
        return u if self.actuator is None else self.actuator(u)


class Integral:
    """Integral states xi' = error on both outputs, clamped against windup (lqi's action)."""

    def __init__(self, gain, period, limit):
        self.gain = gain
        self.period = period
        self.limit = np.asarray(limit, dtype=float)
        self.state = np.zeros(2)

    def reset(self):
        """Forget the integrated errors."""
        self.state = np.zeros(2)

    def __call__(self, u, error, limits=None):
        """Return u - K_i xi and integrate `error` over one period (not deeper into limits)."""
        u = u - self.gain @ self.state
        step = self.period * error
        if limits is not None:
            # Conditional integration: while a torque saturates, do not integrate further
            # in the direction that drives it deeper into the limit.
            saturated = np.abs(u) >= limits
            push = -(self.gain @ step)
            deeper = saturated & (np.sign(push) == np.sign(u))
            if deeper.any():
                step = step * 0.0
        self.state = np.clip(self.state + step, -self.limit, self.limit)
        return u


class LQI(LQR):
    """LQR with integral states xi' = z - r on both outputs, clamped against windup."""

    mode = 'lqi'

    def __init__(self, gains, integral_gain, period, integral_limit, actuator=None,
                 mode=None):
        super().__init__(gains, actuator)
        self.mode = mode or self.mode     # lqi, or a steer mode with integral action
        self.integral_action = Integral(integral_gain, period, integral_limit)
        self.integral_gain = integral_gain

    @property
    def integral(self):
        """Return the integrated output errors [rad]."""
        return self.integral_action.state

    def reset(self):
        """Forget the integrated errors and the actuator's state."""
        super().reset()
        self.integral_action.reset()

    def _limits(self):
        """Return the saturation of the designed torques (None without an actuator)."""
        if self.actuator is None:
            return None
        return self.actuator.limits if self._rows is None else self.actuator.limits[self._rows]

    def _law(self, x, z, r):
        return self.integral_action(super()._law(x, z, r), z - r, self._limits())


class Scheduled(LQR):
    """K, F and N interpolated linearly over a grid of design speeds at the measured speed."""

    mode = 'scheduled'

    def __init__(self, schedule, rear_wheel_radius, actuator=None, mode=None):
        super().__init__(schedule[0], actuator)
        self.mode = mode or self.mode     # scheduled, or a steer mode with a schedule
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
        k, feedforward = self.gains_at(conventions.rear_wheel_rate_to_speed(x[WHEEL],
                                                                            self.radius))
        return -k @ x + feedforward @ r


class LeanSteer(LQR):
    """
    Rider lean, rear wheel and steer torque: LQR feedback around a reference model.

    Two degrees of freedom. The feedback is the LQR of the three torques (the paper's output
    weights, `gains`). The reference does not enter as a step (u = ... + (K F + N) r, which
    makes the LQR counter-steer: the yaw rate starts the wrong way by 80 % of the step at
    the paper's weights); it drives a reference model, the linearized bicycle closed by
    `model_gains`, whose state x_m and torques u_m the plant is made to follow:

        u = u_m - K (x - x_m),  u_m = -K_m x_m + (K_m F_m + N_m) r_f,
        r_f: r through two first-order lags of `time_constant` each (critically damped).

    With both lean and steer torque, yaw rate has no right half plane zero (its only
    invariant zero is -v/c, `zeros.py`), so near the cheap-control limit (K_m's torque
    weights tiny) the model turns without an inverse response; what that costs is rider
    lean (the rider throws the upper body out of the turn to tip the frame in before the
    front wheel steers in), which `model_gains` bound by a rider-lean weight. The model is
    advanced exactly (matrix exponential over one control period, r held).
    """

    mode = 'lean_steer'

    def __init__(self, gains, model_gains, linear_model, period, time_constant,
                 actuator=None, integral=None):
        super().__init__(gains, actuator)
        self.model_gains = model_gains
        self.model_state = None     # set at the first reference after a reset
        # Integral action (an `Integral`, or None): on z - G x_m with the reference model
        # (it acts on what the model does not predict, not on the model's own transient),
        # else on z - r as lqi.
        self.integral_action = integral
        self.integral_gain = None if integral is None else integral.gain
        self._outputs = linear_model.G
        if model_gains is None:
            return      # no reference model: the law of lqr, u = -K x + (K F + N) r
        from scipy import linalg
        a, b = linear_model.A, linear_model.B
        n, p = a.shape[0], linear_model.G.shape[0]
        self._model_feedforward = model_gains.feedforward
        # The model's state [x_m, r_f, r_1] (r_1 the first lag) and input r, held.
        size = n + 2 * p
        generator = np.zeros((size + p, size + p))
        generator[:n, :n] = a - b @ model_gains.K
        generator[:n, n:n + p] = b @ self._model_feedforward
        generator[n:size, n:size] = -np.eye(2 * p) / time_constant
        generator[n:n + p, n + p:size] = np.eye(p) / time_constant
        generator[n + p:size, size:] = np.eye(p) / time_constant
        transition = linalg.expm(generator * period)
        self._transition = transition[:size, :size]
        self._input = transition[:size, size:]
        self._n, self._p = n, p

    def reset(self):
        """Forget the reference model's state, the integrated errors and the actuator's."""
        super().reset()
        self.model_state = None
        if self.integral_action is not None:
            self.integral_action.reset()

    def _law(self, x, z, r):
        u, z_model = self._feedback(x, r)
        if self.integral_action is None:
            return u
        limits = None if self.actuator is None else self.actuator.limits
        return self.integral_action(u, z - z_model, limits)

    def _feedback(self, x, r):
        """Return (u, the outputs z follows): around the reference model, or as lqr."""
        if self.model_gains is None:
            return super()._law(x, None, r), r
        n, p = self._n, self._p
        if self.model_state is None:
            # Start in the model's steady state of the first reference.
            self.model_state = np.concatenate([self.model_gains.F @ r, r, r])
        x_model = self.model_state[:n]
        u_model = (-self.model_gains.K @ x_model
                   + self._model_feedforward @ self.model_state[n:n + p])
        self.model_state = self._transition @ self.model_state + self._input @ r
        return u_model - self.gains.K @ (x - x_model), self._outputs @ x_model


class Steer(LQR):
    """The paper's law on the steer and rear wheel torques; the rider's hinge passive."""

    mode = 'steer'


def design_schedule(model, settings, mode='scheduled'):
    """LQR gains on the grid of settings['schedule_speeds'] (first, last, points)."""
    first, last, points = settings['schedule_speeds']
    weights = (settings['input_weights'] if mode == 'scheduled'
               else input_weights(settings, mode))
    return [design_lqr(linear_model(model, v, mode), settings['output_weights'], weights)
            for v in np.linspace(first, last, int(points))]


def input_weights(settings, mode):
    """Return R's diagonal for the torques of a mode (MODE_INPUTS), from the settings."""
    weights = dict(zip(names.INPUTS, settings['input_weights']),
                   steer_torque=settings['steer_input_weight'])
    return [weights[name] for name in MODE_INPUTS[mode]]


def torque_limits(settings, mode):
    """Return the saturation of each torque the mode returns [N m]."""
    limits = list(settings['torque_limits'])
    if MODE_INPUTS[mode] != names.INPUTS:
        limits.append(settings['steer_torque_limit'])
    return limits


def linear_model(model, speed, mode):
    """Return the upright linearization at `speed` with the inputs of a mode."""
    if MODE_INPUTS[mode] == names.INPUTS:
        return linear.linearize(model, speed)
    return linear.linearize(model, speed, steer_torque=True).with_inputs(MODE_INPUTS[mode])


def build(model, settings, mode=None):
    """Build the controller of `settings` (a validated controller config) for a model."""
    mode = mode or settings['mode']
    if mode not in MODE_INPUTS:
        raise ValueError(f'unknown controller mode {mode!r}')
    period = 1.0 / settings['rate']
    actuator = (Actuator(torque_limits(settings, mode), settings['actuator_time_constant'],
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
    return build_steer_mode(model, settings, mode, actuator)


def build_steer_mode(model, settings, mode, actuator=None):
    """
    Build `lean_steer` or `steer`, with lqi's integral action or the gain schedule if set.

    `gain_schedule`: the gains of `scheduled` over schedule_speeds with the mode's torques
    (lean_steer only without its reference model, which is designed at one speed).
    `integral_action`: integral states on the output errors (lean_steer's reference model:
    on z - G x_m, the errors from the outputs the model predicts), designed with the lqi
    weights as one LQR.
    """
    period = 1.0 / settings['rate']
    if settings['gain_schedule']:
        return Scheduled(design_schedule(model, settings, mode), model.parameters['rR'],
                         actuator, mode=mode)
    lm = linear_model(model, settings['design_speed'], mode)
    weights = input_weights(settings, mode)
    integral = None
    if settings['integral_action']:
        gains, integral_gain = design_lqi(lm, settings['output_weights'], weights,
                                          settings['integral_weights'])
        integral = Integral(integral_gain, period, settings['integral_limit'])
    else:
        gains = design_lqr(lm, settings['output_weights'], weights)
    if mode == 'steer':
        if integral is None:
            return Steer(gains, actuator)
        return LQI(gains, integral.gain, period, settings['integral_limit'], actuator,
                   mode='steer')
    model_gains = None if not settings['reference_model'] else design_lqr(
        lm, settings['output_weights'], [REFERENCE_MODEL_TORQUE_SCALE * w for w in weights],
        state_weights={'rider_lean': settings['reference_model_rider_lean_weight']})
    return LeanSteer(gains, model_gains, lm, period, settings['reference_time_constant'],
                     actuator, integral)
