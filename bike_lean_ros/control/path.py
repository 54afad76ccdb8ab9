"""
Paths on the ground plane: the files of config/paths/, their checks, and the geometry.

A path file (YAML, benchmark axes: x forward, y right; metres)::

    description: ...
    speed: 5.0                 # [m/s] the speed to ride it at
    points:                    # [s, x, y]: arc length from the start, then the point
      - [0.0, -10.0, 0.0]
      - [0.25, -9.75, 0.0]

Checked on loading, each fault one line naming the file (ParameterError, exit 2 at the
command line): at least MIN_POINTS points of three finite numbers; the arc length
strictly increasing and equal to the length of the polyline (within ARC_TOLERANCE of the
spacing); points no further apart than MAX_SPACING and no closer than MIN_SPACING (no
zero-length segment); no turn of more than MAX_TURN between neighbouring segments (a path
that doubles back); the speed within the bounds of a
speed reference; every turn wide enough for the speed: the tightest radius (the circle
through three neighbouring points, and the turn between two segments over their mean
length) at least speed^2 / MAX_LATERAL_ACCELERATION (the
controller's clamp of yaw-rate references: 3 m/s^2, about 17 degrees of lean), so that
the yaw rate the path asks for, speed / radius, is one the controller accepts. The arc
length used is the polyline's own (the file's s is checked against it); `from_points`
makes the same Path of points alone (a nav_msgs/Path).

`python -m bike_lean_ros.control.path --out config/paths` writes the project's paths: a
circle, a figure-eight and a double lane change after ISO 3888-1, each with a straight
lead-in and lead-out.
"""

from dataclasses import dataclass
import json
import math

from bike_lean_ros.core import limits
from bike_lean_ros.core.errors import quote
from bike_lean_ros.model.parameters import ParameterError, read_yaml
import numpy as np

MIN_POINTS = 3
MAX_POINTS = 100_000
MAX_SPACING = 2.0              # [m] between neighbouring points
MIN_SPACING = 1e-6             # [m] closer is a zero-length segment
MAX_TURN = math.pi / 2         # [rad] between neighbouring segments; more doubles back
ARC_TOLERANCE = 1e-3           # relative to the spacing: s must be the polyline's length
MAX_LATERAL_ACCELERATION = 3.0  # [m/s^2] as the controller's max_lateral_acceleration
SPACING = 0.25                 # [m] of the generated paths


@dataclass
class Path:
    """A checked path: arc length s [m], points x, y [m] (benchmark axes), speed [m/s]."""

    s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    speed: float
    source: str = '<path>'
    description: str = ''

    @property
    def length(self):
        """Return the path's length [m]."""
        return float(self.s[-1] - self.s[0])

    @property
    def heading(self):
        """Return the tangent's direction at each point [rad] (atan2 of dy, dx)."""
        dx, dy = np.gradient(self.x, self.s), np.gradient(self.y, self.s)
        return np.unwrap(np.arctan2(dy, dx))

    @property
    def curvature(self):
        """Return the curvature at each point [1/m], positive turning right (benchmark)."""
        return np.gradient(self.heading, self.s)

    def min_radius(self):
        """Return the tightest turn radius [m] (inf for a straight path)."""
        return float(np.min(_circumradii(self.x, self.y)))


def _circumradii(x, y):
    """Radius [m] of the circle through each three neighbouring points (inf if in line)."""
    ax, ay, bx, by, cx, cy = x[:-2], y[:-2], x[1:-1], y[1:-1], x[2:], y[2:]
    a = np.hypot(bx - cx, by - cy)
    b = np.hypot(ax - cx, ay - cy)
    c = np.hypot(ax - bx, ay - by)
    area2 = np.abs((bx - ax) * (cy - ay) - (by - ay) * (cx - ax))
    with np.errstate(divide='ignore', invalid='ignore'):
        radius = np.where(area2 > 1e-12 * a * b, a * b * c / (2.0 * area2), np.inf)
    return radius


def _check_turns(x, y, speed, tightest, source):
    """
    Refuse a path that doubles back, or turns more sharply than the bicycle can ride.

    The turn at each point is the angle between the segments before and after it. More
    than MAX_TURN is a reversal (points in a line that go back and forth have an infinite
    circumradius, so the radius check alone lets them through); the turn over the mean of
    the two segments is the curvature there, at most 1 / tightest radius.
    """
    dx, dy = np.diff(x), np.diff(y)
    turn = np.abs(np.arctan2(dx[:-1] * dy[1:] - dy[:-1] * dx[1:],
                             dx[:-1] * dx[1:] + dy[:-1] * dy[1:]))
    back = np.nonzero(turn > MAX_TURN)[0]
    if len(back):
        i = int(back[0]) + 1
        raise ParameterError(f'{source}: points[{i}]: the path doubles back on itself (it '
                             f'turns by {math.degrees(turn[i - 1]):.4g} deg there; at most '
                             f'{math.degrees(MAX_TURN):g} deg between neighbouring '
                             'segments)')
    gaps = np.hypot(dx, dy)
    curvature = turn / (0.5 * (gaps[:-1] + gaps[1:]))
    sharp = np.nonzero(curvature * tightest > 1.0 + 1e-9)[0]
    if len(sharp):
        i = int(sharp[0]) + 1
        raise ParameterError(
            f'{source}: points[{i}]: turn radius {1.0 / curvature[i - 1]:.4g} m is too '
            f'tight for {speed:g} m/s: at least {tightest:.4g} m (speed^2 / '
            f'{MAX_LATERAL_ACCELERATION:g} m/s^2 lateral acceleration)')


def _arc_length(table, source):
    """
    Return (s, x, y) of checked [s, x, y] rows; ParameterError names the first bad point.

    s must increase, the points be at most MAX_SPACING apart and s step as the polyline.
    The arc length returned is the polyline's own, which s was checked against: a path that
    comes as points only (a nav_msgs/Path, `from_points`) is then the same path.
    """
    s, x, y = table.T
    ds = np.diff(s)
    gaps = np.hypot(np.diff(x), np.diff(y))
    same = np.nonzero(gaps < MIN_SPACING)[0]
    if len(same):
        i = int(same[0]) + 1
        raise ParameterError(f'{source}: points[{i}]: {gaps[i - 1]:.3g} m from the point '
                             f'before: a zero-length segment (points at least '
                             f'{MIN_SPACING:g} m apart)')
    bad = np.nonzero(ds <= 0.0)[0]
    if len(bad):
        i = int(bad[0]) + 1
        raise ParameterError(f'{source}: points[{i}]: arc length s = {s[i]:g} m does not '
                             f'increase (the point before has {s[i - 1]:g} m)')
    far = np.nonzero(gaps > MAX_SPACING)[0]
    if len(far):
        i = int(far[0]) + 1
        raise ParameterError(f'{source}: points[{i}]: {gaps[i - 1]:.6g} m from the point '
                             f'before; at most {MAX_SPACING:g} m apart')
    wrong = np.nonzero(np.abs(ds - gaps) > ARC_TOLERANCE * np.maximum(gaps, 1e-3))[0]
    if len(wrong):
        i = int(wrong[0]) + 1
        raise ParameterError(f'{source}: points[{i}]: arc length step {ds[i - 1]:.6g} m '
                             f'but the points are {gaps[i - 1]:.6g} m apart: s must be the '
                             'length along the path')
    return s[0] + np.concatenate([[0.0], np.cumsum(gaps)]), x, y


def parse(data, source='<path>'):
    """Return the Path of a path file's content; ParameterError names the file and fault."""
    if not isinstance(data, dict):
        raise ParameterError(f'{source}: expected a mapping with speed and points, got '
                             f'{quote(data)}')
    unknown = sorted(str(k) for k in set(data) - {'description', 'speed', 'points'})
    if unknown:
        raise ParameterError(f'{source}: {unknown[0]}: unknown key (expected description, '
                             'speed, points)')
    speed = data.get('speed')
    if isinstance(speed, bool) or not isinstance(speed, (int, float)) \
            or not math.isfinite(speed):
        raise ParameterError(f'{source}: speed: expected a finite number [m/s], got '
                             f'{quote(speed)}')
    if not limits.MIN_SPEED <= speed <= limits.MAX_SPEED:
        raise ParameterError(f'{source}: speed: must be in [{limits.MIN_SPEED:g}, '
                             f'{limits.MAX_SPEED:g}] m/s, got {speed:g}')
    points = data.get('points')
    if not isinstance(points, list) or len(points) < MIN_POINTS:
        raise ParameterError(f'{source}: points: expected a list of at least {MIN_POINTS} '
                             f'[s, x, y] points, got '
                             f'{len(points) if isinstance(points, list) else quote(points)}')
    if len(points) > MAX_POINTS:
        raise ParameterError(f'{source}: points: at most {MAX_POINTS} points, got '
                             f'{len(points)}')
    for i, point in enumerate(points):
        if not (isinstance(point, list) and len(point) == 3 and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in point)):
            raise ParameterError(f'{source}: points[{i}]: expected [s, x, y] numbers, got '
                                 f'{quote(point)}')
        if not all(math.isfinite(v) for v in point):
            raise ParameterError(f'{source}: points[{i}]: not a finite number: '
                                 f'{quote(point)}')
    s, x, y = _arc_length(np.array(points, dtype=float), source)
    path = Path(s, x, y, float(speed), source, str(data.get('description', '')))
    tightest = speed ** 2 / MAX_LATERAL_ACCELERATION
    _check_turns(x, y, speed, tightest, source)
    radii = _circumradii(x, y)
    if np.min(radii) < tightest:
        i = int(np.argmin(radii)) + 1
        raise ParameterError(
            f'{source}: points[{i}]: turn radius {radii[i - 1]:.4g} m is too tight for '
            f'{speed:g} m/s: at least {tightest:.4g} m (speed^2 / '
            f'{MAX_LATERAL_ACCELERATION:g} m/s^2 lateral acceleration)')
    return path


def from_points(x, y, speed, source='<path>'):
    """
    Return the checked Path through points x, y [m] (benchmark axes) ridden at `speed`.

    The checks of a path file (`parse`) with the arc length of the points themselves: a
    repeated point is a zero-length segment; ParameterError names `source`.
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    with np.errstate(invalid='ignore'):
        s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])[:len(x)]
    return parse({'speed': speed, 'points': np.column_stack([s, x, y]).tolist()}, source)


def load(path):
    """Load and check a path file (ParameterError naming the file if it cannot be used)."""
    data = read_yaml(path)
    if data is None:
        raise ParameterError(f'{path}: empty path file: expected speed and points')
    return parse(data, source=str(path))


# -- the project's paths ------------------------------------------------------------------
def _arcs(segments, start=(0.0, 0.0), heading=0.0, spacing=SPACING, substeps=20):
    """
    Points of segments (length [m], curvature at the start, at the end [1/m]) each.

    The curvature varies linearly along each segment: straight lines, circular arcs and
    clothoids (Euler spirals, the transition curves of road design); benchmark axes, a
    positive curvature turns right (+y). Integrated with `substeps` midpoint steps between
    points (the heading is exact: quadratic in the arc length).
    """
    xs, ys = [start[0]], [start[1]]
    x, y, psi = start[0], start[1], heading
    for length, start_curvature, end_curvature in segments:
        steps = max(1, int(round(length / spacing)))
        h = length / steps / substeps
        rate = (end_curvature - start_curvature) / length
        u = 0.0
        for _ in range(steps):
            for _ in range(substeps):
                middle = psi + h * (start_curvature + rate * (u + h / 4.0)) / 2.0
                x, y = x + h * math.cos(middle), y + h * math.sin(middle)
                psi += h * (start_curvature + rate * (u + h / 2.0))
                u += h
            xs.append(x)
            ys.append(y)
    return np.array(xs), np.array(ys)


def _lane_change(spacing=SPACING):
    """ISO 3888-1's double lane change as a centre line of cosine transitions."""
    # ISO 3888-1 (severe lane change, for cars): entry lane 15 m, transition 30 m, side lane
    # 25 m (offset 3.5 m here: the standard's 1.1 x width + 0.25 m lanes for a car become a
    # lane width apart for a bicycle), transition 25 m, exit lane 15 m; plus 10 m lead-in
    # and lead-out of straight road.
    offset = 3.5
    sections = [(10.0 + 15.0, None), (30.0, (0.0, offset)), (25.0, None),
                (25.0, (offset, 0.0)), (15.0 + 10.0, None)]
    xs, ys, x0, y = [], [], 0.0, 0.0
    for length, move in sections:
        u = np.arange(0.0, length, spacing / 4.0)
        if move is None:
            yy = np.full_like(u, y)
        else:
            yy = move[0] + (move[1] - move[0]) * (1.0 - np.cos(np.pi * u / length)) / 2.0
            y = move[1]
        xs.append(x0 + u)
        ys.append(yy)
        x0 += length
    x = np.concatenate(xs + [[x0]])
    y = np.concatenate(ys + [[y]])
    # Resample by arc length at `spacing`.
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    grid = np.linspace(0.0, s[-1], int(round(s[-1] / spacing)) + 1)
    return np.interp(grid, s, x) - 10.0, np.interp(grid, s, y)


def project_paths(radius=10.0, speed=5.0):
    """Return {file name: file content} of the project's paths."""
    lead, transition = 10.0, 10.0
    k = 1.0 / radius
    # Curvature ramps (clothoids) of `transition` metres into and out of every turn, so
    # that the yaw rate asked for changes over transition / speed seconds, not at once; the
    # arcs make each lobe's heading turn one full revolution.
    lobe = 2 * math.pi * radius - transition
    circle = _arcs([(lead, 0.0, 0.0), (transition, 0.0, k), (lobe, k, k),
                    (transition, k, 0.0), (lead, 0.0, 0.0)], start=(-lead, 0.0))
    eight = _arcs([(lead, 0.0, 0.0), (transition, 0.0, k), (lobe - transition / 2, k, k),
                   (2 * transition, k, -k), (lobe - transition / 2, -k, -k),
                   (transition, -k, 0.0), (lead, 0.0, 0.0)], start=(-lead, 0.0))
    lane = _lane_change()
    shapes = {
        'circle.yaml': (circle, f'A circle of radius {radius:g} m turning right (one lap), '
                        f'with {lead:g} m of straight lead-in and lead-out and '
                        f'{transition:g} m clothoids between them and the circle.'),
        'figure_eight.yaml': (eight, f'A figure-eight of two circles of radius {radius:g} m: '
                              'one lap turning right, then one turning left, joined by a '
                              f'{2 * transition:g} m clothoid through zero curvature; '
                              f'{lead:g} m of straight lead-in and lead-out, joined to the '
                              f'circles by {transition:g} m clothoids.'),
        'double_lane_change.yaml': (lane, 'A double lane change after ISO 3888-1: entry lane '
                                    '15 m, transition 30 m, side lane 25 m (3.5 m to the '
                                    'left), transition 25 m, exit lane 15 m (cosine '
                                    'transitions of the centre line), with 10 m of lead-in '
                                    'and lead-out.'),
    }
    files = {}
    for name, ((x, y), description) in shapes.items():
        if name == 'double_lane_change.yaml':
            y = -y      # to the left: negative y in benchmark axes
        s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])[:len(x)]
        lines = ['# Generated by `python -m bike_lean_ros.control.path --out config/paths`.',
                 '# Benchmark axes: x forward, y right [m]; s is the arc length [m].',
                 f'description: {json.dumps(description)}', f'speed: {speed:g}', 'points:']
        lines += [f'  - [{a:.6f}, {b:.6f}, {c:.6f}]' for a, b, c in zip(s, x, y)]
        files[name] = '\n'.join(lines) + '\n'
    return files


def main(argv=None):
    """Write the project's path files into --out."""
    import argparse
    import pathlib

    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument('--out', required=True, type=pathlib.Path)
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for name, text in project_paths().items():
        (args.out / name).write_text(text)
        print(f'wrote {args.out / name}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
