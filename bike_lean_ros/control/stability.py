"""
The reference envelope: the speeds at which a controller's closed loop is stable.

`envelope(model, controller, settings)` takes a controller of `modes.build` and finds,
within settings['speed_range'], the speeds at which the linearized closed loop of *its*
gains is stable with a margin: the upright linearization x' = A(v) x + B u (`model/linear.py`)
sampled with a zero-order hold at the control rate, closed by the law as the controller
evaluates it each tick (lqr: u = -K x; lqi: plus -K_i xi with xi integrating G(v) x;
scheduled: K(v) interpolated at the speed; with the actuator, its first-order lag
discretized as `modes.Actuator` does; saturation and the anti-windup clamp are not linear
and are left out). A speed counts as stable when every closed-loop mode decays at least at
DECAY_MARGIN [1/s] (|eigenvalue| <= exp(-DECAY_MARGIN T) of the sampled loop, T the control
period; for fast rates this is max Re eig(A(v) - B K(v)) <= -DECAY_MARGIN). The interval
kept is the stable one that holds the design speed (lqr, lqi), else the widest. Its yaw
rate limit is min(yaw_rate_limit, max_lateral_acceleration / speed) at each speed inside
it. `control.references` clamps references into it.

A(v), B, G(v) of the upright bicycle are polynomials in the speed (M q'' + v C1 q' +
(g K0 + v^2 K2) q = B u, Meijaard 2007): three linearizations give every speed exactly; a
fourth checks it (else every speed is linearized). About 0.1 s in all.
"""

from dataclasses import dataclass
import math
import time

from bike_lean_ros.core import names
from bike_lean_ros.model import linear
import numpy as np

DECAY_MARGIN = 0.1        # [1/s] the slowest closed-loop mode must decay at least this fast
GRID_STEP = 0.1           # [m/s] spacing of the speeds tried before the edges are refined
EDGE_TOLERANCE = 1e-4     # [m/s] how exactly each edge of a stable interval is located
POLYNOMIAL_TOLERANCE = 1e-9   # relative misfit of the polynomial A(v) that is accepted


class EnvelopeError(ValueError):
    """No speed of speed_range at which the controller's closed loop is stable."""


@dataclass(frozen=True)
class Envelope:
    """The stable speed interval of a controller and the yaw-rate rule applied inside it."""

    speed_low: float                 # [m/s]
    speed_high: float                # [m/s]
    yaw_rate_limit: float            # [rad/s]
    max_lateral_acceleration: float  # [m/s^2]
    mode: str = ''
    speed_range: tuple = ()          # [m/s] what the settings allowed
    intervals: tuple = ()            # every stable interval within speed_range, [m/s]
    decay_margin: float = DECAY_MARGIN
    points: int = 0                  # speeds evaluated
    seconds: float = 0.0             # wall time of the computation

    def clamp_speed(self, speed):
        """Return `speed` [m/s] clamped into [speed_low, speed_high]."""
        return min(max(speed, self.speed_low), self.speed_high)

    def yaw_rate_bound(self, speed):
        """Largest |yaw rate| [rad/s] accepted at `speed` [m/s] (clamped into the envelope)."""
        return min(self.yaw_rate_limit,
                   self.max_lateral_acceleration / self.clamp_speed(speed))

    @property
    def max_yaw_rate(self):
        """Largest |yaw rate| [rad/s] accepted anywhere in the envelope (at speed_low)."""
        return self.yaw_rate_bound(self.speed_low)

    def as_dict(self):
        """Return a JSON-ready description."""
        return {'mode': self.mode, 'speed_low': self.speed_low,
                'speed_high': self.speed_high, 'speed_range': list(self.speed_range),
                'intervals': [list(i) for i in self.intervals],
                'decay_margin': self.decay_margin, 'yaw_rate_limit': self.yaw_rate_limit,
                'max_lateral_acceleration': self.max_lateral_acceleration,
                'max_yaw_rate': self.max_yaw_rate,
                'yaw_rate_at_speed_high': self.yaw_rate_bound(self.speed_high),
                'points': self.points, 'seconds': self.seconds}


def range_envelope(settings, mode=''):
    """Return the envelope of speed_range itself (no stability analysis)."""
    low, high = settings['speed_range']
    return Envelope(float(low), float(high), settings['yaw_rate_limit'],
                    settings['max_lateral_acceleration'], mode=mode,
                    speed_range=(float(low), float(high)), intervals=((low, high),))


class _Plant:
    """A(v), B, G(v) of the upright linearization at any speed."""

    def __init__(self, model, check_speed, inputs=names.INPUTS):
        self.inputs = tuple(inputs)
        self.model = model
        fits = [self._linearize(v) for v in (0.0, 1.0, 2.0)]
        a0, a1, a2 = (f.A for f in fits)
        g0, g1, g2 = (f.G for f in fits)
        # p(v) = p0 + v c1 + v^2 c2 through v = 0, 1, 2.
        self._a = (a0, (4 * a1 - 3 * a0 - a2) / 2, (a2 - 2 * a1 + a0) / 2)
        self._g = (g0, (4 * g1 - 3 * g0 - g2) / 2, (g2 - 2 * g1 + g0) / 2)
        self.b = fits[0].B
        self.evaluations = 3
        check = self._linearize(check_speed)
        self.evaluations += 1
        a, g = self._poly(self._a, check_speed), self._poly(self._g, check_speed)
        scale = max(1.0, float(np.abs(check.A).max()))
        self.exact = (np.abs(a - check.A).max() <= POLYNOMIAL_TOLERANCE * scale
                      and np.abs(g - check.G).max() <= POLYNOMIAL_TOLERANCE * scale
                      and np.abs(check.B - self.b).max() <= POLYNOMIAL_TOLERANCE * scale)

    def _linearize(self, v):
        """Linearize at v [m/s] with the controller's inputs (with the steer torque's)."""
        if self.inputs == names.INPUTS:
            return linear.linearize(self.model, v)
        return linear.linearize(self.model, v, steer_torque=True).with_inputs(self.inputs)

    @staticmethod
    def _poly(c, v):
        return c[0] + v * c[1] + v * v * c[2]

    def at(self, v):
        """Return (A, B, G) at speed v [m/s]."""
        if self.exact:
            return self._poly(self._a, v), self.b, self._poly(self._g, v)
        self.evaluations += 1
        lm = self._linearize(v)
        return lm.A, lm.B, lm.G


def _law(controller):
    """Return (K(v), K_i or None, actuator decay or None) of a controller of modes.build."""
    if hasattr(controller, 'gains_at'):
        def gains(v):
            return controller.gains_at(v)[0]
    else:
        fixed = np.asarray(controller.gains.K, dtype=float)

        def gains(v):
            return fixed
    integral = getattr(controller, 'integral_gain', None)
    actuator = getattr(controller, 'actuator', None)
    return gains, (None if integral is None else np.asarray(integral, dtype=float)), \
        (None if actuator is None else actuator.decay)


def _sampled(a, b, period):
    """Zero-order-hold discretization (Ad, Bd) of x' = A x + B u over `period` [s]."""
    n, m = b.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = a, b
    from scipy import linalg    # imported here, as in control.lqr.lqr
    phi = linalg.expm(block * period)
    return phi[:n, :n], phi[:n, n:]


def closed_loop_matrix(a, b, g, k, period, integral_gain=None, decay=None):
    """
    Return the one-tick transition matrix of the linearized closed loop, as the plant and law run.

    States [x_k, (xi_k), (u_{k-1})]: u_k = d u_{k-1} + (1 - d)(-K x_k - K_i xi_k) with the
    actuator (d its decay), else u_k = -K x_k - K_i xi_k; xi_{k+1} = xi_k + T G x_k;
    x_{k+1} = Ad x_k + Bd u_k.
    """
    ad, bd = _sampled(a, b, period)
    n, m = b.shape
    p = 0 if integral_gain is None else integral_gain.shape[1]
    # The law's command from [x, xi]: c = -[K, K_i] [x; xi].
    gain = np.hstack([k, integral_gain]) if p else k
    inner = np.zeros((n + p, n + p))
    inner[:n, :n] = ad
    if p:
        inner[n:, :n] = period * g
        inner[n:, n:] = np.eye(p)
    inner_b = np.vstack([bd, np.zeros((p, m))])
    if decay is None or decay == 0.0:
        return inner - inner_b @ gain
    # With the lag the applied torque u_k is a state: [x; xi; u_{k-1}].
    size = n + p
    full = np.zeros((size + m, size + m))
    # u_k = d u_{k-1} - (1 - d) gain [x; xi]
    u_from_z = -(1.0 - decay) * gain
    u_from_u = decay * np.eye(m)
    full[:size, :size] = inner + inner_b @ u_from_z
    full[:size, size:] = inner_b @ u_from_u
    full[size:, :size] = u_from_z
    full[size:, size:] = u_from_u
    return full


def decay_rate(model_plant, law, v, period):
    """Slowest decay rate [1/s] of the closed loop at speed v (negative: it grows)."""
    gains, integral, decay = law
    a, b, g = model_plant.at(v)
    matrix = closed_loop_matrix(a, b, g, gains(v), period, integral, decay)
    radius = float(np.abs(np.linalg.eigvals(matrix)).max())
    if radius == 0.0:
        return math.inf
    return -math.log(radius) / period


def envelope(model, controller, settings, margin=DECAY_MARGIN, step=GRID_STEP,
             tolerance=EDGE_TOLERANCE):
    """
    Return the Envelope of a controller (of `modes.build(model, settings)`).

    EnvelopeError if no speed of speed_range is stable with the margin. See the module's
    docstring for the model of the loop.
    """
    started = time.perf_counter()
    low, high = (float(s) for s in settings['speed_range'])
    period = 1.0 / settings['rate']
    plant = _Plant(model, high, controller.gains.inputs)
    law = _law(controller)
    count = max(2, int(math.ceil((high - low) / step)) + 1)
    grid = np.linspace(low, high, count)
    stable = [decay_rate(plant, law, v, period) >= margin for v in grid]
    points = [len(grid)]

    def is_stable(speed):
        points[0] += 1
        return decay_rate(plant, law, speed, period) >= margin
    intervals = _stable_intervals(grid, stable, is_stable, tolerance)
    points = points[0]
    mode = getattr(controller, 'mode', settings.get('mode', ''))
    if not intervals:
        worst = max(grid, key=lambda v: decay_rate(plant, law, v, period))
        raise EnvelopeError(
            f'{mode}: the closed loop is not stable (slowest mode decaying at least '
            f'{margin:g} /s) at any speed of speed_range [{low:g}, {high:g}] m/s (best at '
            f'{worst:.3g} m/s: {decay_rate(plant, law, worst, period):.3g} /s)')
    design = getattr(getattr(controller, 'gains', None), 'speed', None)
    chosen = None
    if mode in ('lqr', 'lqi') and design is not None:
        chosen = next((iv for iv in intervals if iv[0] <= design <= iv[1]), None)
    if chosen is None:
        chosen = max(intervals, key=lambda iv: iv[1] - iv[0])
    return Envelope(chosen[0], chosen[1], settings['yaw_rate_limit'],
                    settings['max_lateral_acceleration'], mode=mode, speed_range=(low, high),
                    intervals=tuple(intervals), decay_margin=margin,
                    points=points + plant.evaluations,
                    seconds=time.perf_counter() - started)


def _stable_intervals(grid, stable, is_stable, tolerance):
    """
    Return the (low, high) speed intervals where `stable` holds on the grid.

    Each edge inside the grid is bisected with `is_stable(speed)` to `tolerance`: the
    interval ends at the last stable speed found.
    """
    def edge(inside, outside):
        while abs(outside - inside) > tolerance:
            middle = 0.5 * (inside + outside)
            if is_stable(middle):
                inside = middle
            else:
                outside = middle
        return inside

    intervals = []
    i = 0
    while i < len(grid):
        if not stable[i]:
            i += 1
            continue
        j = i
        while j + 1 < len(grid) and stable[j + 1]:
            j += 1
        start = grid[i] if i == 0 else edge(grid[i], grid[i - 1])
        stop = grid[j] if j == len(grid) - 1 else edge(grid[j], grid[j + 1])
        intervals.append((float(start), float(stop)))
        i = j + 1
    return intervals
