"""
Path following: yaw-rate and speed references for the inner loop from a path on the ground.

The follower is an LQR on the cross-track and heading errors with the path's curvature as
feedforward, previewed:

    yaw_rate_ref = v kappa(s + v T_preview) - k_i integral(e) - k_e e - k_psi e_psi,
    speed_ref = the path's speed,

e [m] the signed distance from the nearest point of the path (positive to the right of it,
benchmark axes), e_psi [rad] the rear frame's yaw minus the path's heading there, kappa
[1/m] the path's curvature (positive turning right). The error kinematics, linearized on
the path at speed v, are de/dt = v e_psi, de_psi/dt = yaw rate - v kappa: a double
integrator whose LQR (Bryson's rule: Q = diag(1/E^2, 1/PSI^2), R = 1/W^2 with the errors
and the yaw-rate correction one is willing to see) gives k_e and k_psi. Why not pure
pursuit: it cuts every corner by about L^2 / (2 R) (0.3 m for a 2.5 m look-ahead on a 10 m
circle) and has no term for the inner loop's lag, which here is the larger error; the
curvature feedforward, read T_preview ahead (about the inner loop's delay), takes the
bicycle into each turn when it must start leaning, and the LQR only trims what is left.

Tuning (on the figure-eight of config/paths at 5 m/s under lean_steer): E = 0.5 m, PSI =
0.2 rad, W = 0.1 rad/s, 2 m s on the integral, T_preview = 0.6 s give 0.060 m RMS; a
faster outer loop (E = 0.2 m, PSI = 0.1 rad) drives the inner loop unstable and the
bicycle falls, T_preview 0.3 s or 1.0 s give 0.28 and 0.35 m. The inner loop is designed
at the path's speed; lean_steer then takes the reference directly (its reference model,
made for steps, would throw the rider out of every turn of a path).

Benchmark signs and SI units throughout; the ROS-free loop that runs it is
`sim.path_loop.closed_loop`.
"""

from dataclasses import dataclass
import math

from bike_lean_ros.core import conventions
import numpy as np


@dataclass(frozen=True)
class Tuning:
    """Bryson's scales of the outer LQR and the curvature preview."""

    cross_track: float = 0.5   # [m]     E
    heading: float = 0.2       # [rad]   PSI
    yaw_rate: float = 0.1      # [rad/s] W
    integral: float = 2.0      # [m s]   of the integrated cross-track error
    preview_time: float = 0.6  # [s]


# Tuned on config/paths at 5 m/s (module docstring). lean_steer's inner loop follows a
# yaw-rate reference in about a second; the lean-only inner loop (and steer alone) starts
# the wrong way first and settles in 3-4 s, and under the same outer loop it falls on every
# path: it gets an outer loop four times slower, and a longer preview.
TUNING = {'lean_steer': Tuning()}
SLOW_TUNING = Tuning(cross_track=2.0, heading=0.5, yaw_rate=0.05, integral=10.0,
                     preview_time=1.5)
INTEGRAL_LIMIT = 2.0          # [m s] anti-windup clamp of the integral
SEARCH_BACK, SEARCH_AHEAD = 8, 40   # points around the last nearest one (figure-eight crossing)


def outer_gains(speed, tuning=Tuning()):
    """
    Return (k_i, k_e, k_psi) of the LQR on the error kinematics at `speed` [m/s].

    States [integral of e, e, e_psi], input the yaw-rate correction: d/dt = [e, v e_psi,
    w]. The integral takes out what the inner loop leaves in a steady turn (its linear
    feedforward misses the nonlinear turn's steady state by up to 40 % of the yaw rate at
    5 m/s and 0.5 rad/s).
    """
    from bike_lean_ros.control.lqr import lqr
    a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, speed], [0.0, 0.0, 0.0]])
    b = np.array([[0.0], [0.0], [1.0]])
    q = np.diag([1.0 / tuning.integral ** 2, 1.0 / tuning.cross_track ** 2,
                 1.0 / tuning.heading ** 2])
    r = np.array([[1.0 / tuning.yaw_rate ** 2]])
    k, _ = lqr(a, b, q, r)
    return float(k[0, 0]), float(k[0, 1]), float(k[0, 2])


@dataclass
class Errors:
    """The errors of one tick: cross-track [m], heading [rad], progress s [m], done."""

    cross_track: float
    heading: float
    progress: float
    completed: bool


class PathFollower:
    """The outer loop: a state (x, y, yaw, speed) in, (yaw rate, rear wheel rate) out."""

    def __init__(self, path, rear_wheel_radius, period, mode='lean_steer'):
        self.period = period
        self.path = path
        self.radius = rear_wheel_radius
        self.tuning = TUNING.get(mode, SLOW_TUNING)
        self.preview_time = self.tuning.preview_time
        self.heading = path.heading
        self.curvature = path.curvature
        self.k_i, self.k_e, self.k_psi = outer_gains(path.speed, self.tuning)
        self.reset()

    def reset(self):
        """Start again from the path's first point."""
        self.index = 0
        self.integral = 0.0
        self.errors = Errors(0.0, 0.0, 0.0, False)

    def initial_state(self):
        """Return the initial state values (names.FULL_STATES): on the path's start, upright."""
        return start_state(self.path, self.radius)

    def _nearest(self, x, y):
        """Return (segment index, fraction along it) of the nearest point of the path."""
        p = self.path
        low = max(0, self.index - SEARCH_BACK)
        high = min(len(p.s) - 1, self.index + SEARCH_AHEAD)
        ax, ay = p.x[low:high], p.y[low:high]
        dx, dy = p.x[low + 1:high + 1] - ax, p.y[low + 1:high + 1] - ay
        fraction = np.clip(((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
        distance = np.hypot(ax + fraction * dx - x, ay + fraction * dy - y)
        best = int(np.argmin(distance))
        return low + best, float(fraction[best])

    def __call__(self, x, y, yaw):
        """Return the reference (yaw rate [rad/s], rear wheel rate [rad/s]) for a pose."""
        p = self.path
        i, fraction = self._nearest(x, y)
        self.index = i
        s = p.s[i] + fraction * (p.s[i + 1] - p.s[i])
        px = p.x[i] + fraction * (p.x[i + 1] - p.x[i])
        py = p.y[i] + fraction * (p.y[i + 1] - p.y[i])
        theta = self.heading[i] + fraction * (self.heading[i + 1] - self.heading[i])
        # Right-hand normal of the tangent (cos, sin) in x forward, y right: (-sin, cos).
        cross_track = (x - px) * -math.sin(theta) + (y - py) * math.cos(theta)
        heading = math.remainder(yaw - theta, 2.0 * math.pi)
        ahead = np.interp(s + p.speed * self.preview_time, p.s, self.curvature)
        completed = self.errors.completed or (i == len(p.s) - 2 and fraction >= 1.0)
        self.errors = Errors(cross_track, heading, float(s), completed)
        yaw_rate = (p.speed * ahead - self.k_i * self.integral - self.k_e * cross_track
                    - self.k_psi * heading)
        self.integral = min(max(self.integral + self.period * cross_track, -INTEGRAL_LIMIT),
                            INTEGRAL_LIMIT)
        return yaw_rate, conventions.speed_to_rear_wheel_rate(p.speed, self.radius)


def start_state(path, rear_wheel_radius):
    """Return the state values (names.FULL_STATES) on a path's first point, upright, at speed."""
    return {'x': float(path.x[0]), 'y': float(path.y[0]), 'yaw': float(path.heading[0]),
            'rear_wheel_rate': conventions.speed_to_rear_wheel_rate(path.speed,
                                                                    rear_wheel_radius)}


@dataclass
class PathTracking:
    """
    Running figures of a path run, as `sim.path_loop.PathRun.summary` gives them at its end.

    RMS and maximum cross-track error [m] over the ticks until the path's end was passed
    (that tick included; every tick while it has not been), and the completion time [s].
    """

    ticks: int = 0
    squared_cross_track: float = 0.0   # [m^2] summed
    max_cross_track: float = 0.0       # [m]
    completion_time: float = None      # [s] None while not completed

    def update(self, time, errors):
        """Add the Errors of the tick at `time` [s]."""
        if self.completion_time is not None:
            return
        self.ticks += 1
        self.squared_cross_track += errors.cross_track * errors.cross_track
        self.max_cross_track = max(self.max_cross_track, abs(errors.cross_track))
        if errors.completed:
            self.completion_time = time

    @property
    def rms_cross_track(self):
        """Return the RMS cross-track error [m] (NaN before any tick)."""
        return math.sqrt(self.squared_cross_track / self.ticks) if self.ticks else math.nan


PATH_COLUMNS = ('cross_track_error', 'heading_error')
UNITS = {'cross_track_error': 'm', 'heading_error': 'rad'}
