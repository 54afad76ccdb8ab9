"""
What the markers node keeps between states: the ground track and its simulated-time rate.

ROS-free. `MarkerClock` says which stamps get markers: the first one, then the first at or
past each multiple of the period, in simulated time (a lockstep run at 20x real time still
gets 30 frames per simulated second, a paused one none). `GroundTrack` is the rear contact
point's path as a bounded list of points: a new point once the contact point has moved
`spacing` from the last one, the oldest dropped past `max_points`; time that goes back
(a restarted plant) starts a new track.
"""

import collections
import math

DEFAULT_RATE = 30.0            # [Hz of simulated time]
DEFAULT_TRACK_POINTS = 2000
MIN_TRACK_POINTS = 2
MAX_TRACK_POINTS = 100_000
MAX_MARKER_RATE = 1000.0       # [Hz]
TRACK_SPACING = 0.02           # [m] between track points


class MarkerClock:
    """Which stamps [ns] of simulated time get markers, at `rate` [Hz]."""

    def __init__(self, rate=DEFAULT_RATE):
        self.period_ns = round(1e9 / rate)
        self.next_ns = None

    def due(self, stamp_ns):
        """Return whether the state of `stamp_ns` gets markers (and count it if so)."""
        if self.next_ns is not None and self.next_ns - self.period_ns <= stamp_ns < self.next_ns:
            return False
        # The first stamp, one at or past the next multiple, or time that went back.
        self.next_ns = (stamp_ns // self.period_ns + 1) * self.period_ns
        return True

    def went_back(self, stamp_ns):
        """Return whether `stamp_ns` is before the window of the last frame."""
        return self.next_ns is not None and stamp_ns < self.next_ns - self.period_ns


class GroundTrack:
    """
    The rear contact point's path: at most `max_points` points on the ground, odom [m].

    Each point is stored as `point(x, y, 0.0)` (default a tuple): the markers node stores the
    message type it publishes, so that a frame does not rebuild a long track.
    """

    def __init__(self, max_points=DEFAULT_TRACK_POINTS, spacing=TRACK_SPACING, point=None):
        self.points = collections.deque(maxlen=max_points)
        self.spacing = spacing
        self.point = point or (lambda x, y, z: (x, y, z))
        self.last = None          # (x, y) of the newest point

    def resize(self, max_points):
        """Keep the newest `max_points` points from now on."""
        self.points = collections.deque(self.points, maxlen=max_points)

    def add(self, x, y):
        """Add the contact point (x, y) if it moved `spacing` from the last point."""
        if self.last is not None and math.hypot(x - self.last[0],
                                                y - self.last[1]) < self.spacing:
            return
        self.last = (float(x), float(y))
        self.points.append(self.point(float(x), float(y), 0.0))

    def clear(self):
        """Forget every point (a new track starts)."""
        self.points.clear()
        self.last = None
