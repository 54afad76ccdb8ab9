"""
What the view of a run shows, and where: one description for the live viewer and for a bag.

ROS-free and free of the viewer's library: `view.live` turns this description into Rerun
entities and a blueprint, the viewer node (`ros/nodes/viewer.py`) feeds it from the topics
and `view.bag` from a recorded bag, so that both show the same thing the same way.

The 3D view is REP 103 (odom: x forward, y left, z up; metres). Each bicycle is drawn from
`model.geometry.markers` (the nonlinear poses of the markers node): both wheels as discs
about their axles, the rear frame, the fork and the handlebar as strips, the rider's upper
body as a cylinder rolled by the rider lean, with a head on top; its ground track and, with
`--path`, the path. The plots are against simulation time (the timeline `sim_time`), in the
topics' signs (REP 103: a positive yaw rate turns left): yaw rate and its reference, speed
and its reference, lean, steer and rider lean, and the torques of the mode.
"""

from dataclasses import dataclass
import math

from bike_lean_ros.core import conventions, names
from bike_lean_ros.model import geometry
import numpy as np

APPLICATION = 'bike_lean_ros'
TIMELINE = 'sim_time'
FRAME_RATE = 30.0           # [frames per second] of the 3D view, at most (wall time live)
PLOT_RATE = 100.0           # [Hz of simulated time] of the plots' samples, at most
# The ground track and the plot samples go out less often than frames: each is one message
# of many points, and a browser takes a few large messages faster than many small ones.
TRACK_PERIOD = 0.2          # [s] between two logs of the ground track (wall live; bag: sim)
TRACK_POINTS = 500          # most points of the logged track (the newest kept whole)
TAIL_POINTS = 150           # newest track points sent with every frame (3 m at 0.02 m)
PLOT_PERIOD = 0.25          # [s wall] between two batches of live plot samples
GROUND_HALF_SIZE = 40.0     # [m] of the ground plane about the origin
HEAD_RADIUS = geometry.HEAD
WHEEL_WIDTH = 0.05          # [m] of a wheel's disc
TRACK_RADIUS = 0.02         # [m] of the ground track's line
STRIP_RADIUS = 0.025        # [m] of the frame's, fork's and handlebar's lines
# RGB (0-255) of each part; the browser test looks for these in the picture.
COLOURS = {'ground': (222, 226, 214), 'rear_wheel': (40, 40, 48), 'front_wheel': (40, 40, 48),
           'frame': (25, 90, 205), 'fork': (215, 80, 25), 'handlebar': (120, 120, 130),
           'rider': (235, 185, 60), 'head': (235, 185, 60), 'track': (40, 150, 60),
           'path': (190, 40, 170)}
BACKGROUND = (250, 250, 252)
EYE = (-3.2, -3.6, 2.1)     # [m] where the camera starts, behind and right of the start
LOOK_AT = (0.6, 0.0, 0.7)   # [m] what it looks at; it follows the first bicycle from there


@dataclass(frozen=True)
class Series:
    """One line of a plot: its key (in `plot_values`), legend and RGB colour."""

    key: str
    label: str
    colour: tuple


@dataclass(frozen=True)
class Plot:
    """One time-series plot of a bicycle: its name (entity), title and lines."""

    name: str
    title: str
    series: tuple


PLOTS = (
    Plot('yaw_rate', 'yaw rate [rad/s] (positive turns left)', (
        Series('yaw_rate', 'yaw rate', (25, 90, 205)),
        Series('yaw_rate_ref', 'reference', (120, 120, 130)))),
    Plot('speed', 'speed [m/s]', (
        Series('speed', 'speed', (25, 90, 205)),
        Series('speed_ref', 'reference', (120, 120, 130)))),
    Plot('angles', 'lean, steer, rider lean [rad]', (
        Series('lean', 'lean', (25, 90, 205)),
        Series('steer', 'steer', (215, 80, 25)),
        Series('rider_lean', 'rider lean', (235, 160, 30)))),
    Plot('torques', 'torques [N m]', tuple(
        Series(f'{joint}_torque', joint.replace('_', ' '), colour) for joint, colour in (
            ('rider_lean', (235, 160, 30)), ('rear_wheel', (40, 150, 60)),
            ('steer', (215, 80, 25))))),
)
TORQUE_JOINTS = ('rider_lean', 'rear_wheel', 'steer')
S = names.FULL_STATE_INDEX


def bike_name(namespace):
    """Return the entity name of the bicycle of a graph's namespace ('bike' without one)."""
    name = namespace.strip('/').replace('/', '_')
    return name or 'bike'


def world_entity(bike, part):
    """Return the entity path of a part of a bicycle in the 3D view."""
    return f'world/{bike}/{part}'


def plot_entity(bike, plot, series=None):
    """Return the entity path of a plot of a bicycle (or of one of its lines)."""
    return f'plots/{bike}/{plot}' + (f'/{series}' if series else '')


def follow_entity(bikes):
    """
    Return the entity the camera follows: the first bicycle's rear contact point.

    It is the 3D view's origin (a translation on the ground, updated with every frame), so
    that the camera keeps its direction and distance to the bicycle as it rides.
    """
    return world_entity(bikes[0], 'follow')


@dataclass
class Shape:
    """
    One drawn part of the bicycle in REP 103.

    Kinds: 'disc' and 'cylinder' (centre, quaternion x y z w about the part's own z,
    radius, length), 'ball' (centre, radius), 'strip' (points), or the rear contact point
    ('point', not drawn: the camera follows it).
    """

    part: str
    kind: str
    centre: tuple = (0.0, 0.0, 0.0)
    quaternion: tuple = (0.0, 0.0, 0.0, 1.0)
    radius: float = 0.0
    length: float = 0.0
    points: tuple = ()


def shapes(parameters, state, pitch):
    """Return the Shapes of one state (model.geometry's poses; ValueError if no pose)."""
    markers = geometry.markers(parameters, state, pitch)
    out = []
    for marker in markers:
        if marker.ns == 'wheels':
            part = ('rear_wheel', 'front_wheel')[marker.number]
            out.append(Shape(part, 'disc', marker.position, marker.orientation,
                             marker.scale[0] / 2.0, WHEEL_WIDTH))
        elif marker.ns == 'rider':
            out.append(Shape('rider', 'cylinder', marker.position, marker.orientation,
                             marker.scale[0] / 2.0, marker.scale[2]))
        else:
            out.append(Shape(marker.ns, 'strip', points=marker.points))
    head = geometry.outline(parameters, state, pitch)['head'].mean(axis=0)
    out.append(Shape('head', 'ball', tuple(geometry.to_rep103(head)), radius=HEAD_RADIUS))
    out.append(Shape('contact', 'point', points=((*contact_point(state), 0.0),)))
    if not all(math.isfinite(v) for s in out for v in (*s.centre, *np.ravel(s.points))):
        raise ValueError('a pose with non-finite coordinates')
    return out


def thin_track(points, most=TRACK_POINTS):
    """Return at most `most` of the track's points: every k-th of the older half, the newest."""
    points = list(points)
    if len(points) <= most:
        return points
    half = most // 2
    old, new = points[:-half], points[-half:]
    step = -(-len(old) // (most - half))
    return old[::step] + new


def contact_point(state):
    """Return the rear contact point of a state on the ground, REP 103 (x, y) [m]."""
    x, y, _ = geometry.to_rep103([state[S['x']], state[S['y']], 0.0])
    return float(x), float(y)


def plot_values(model):
    """
    Return {series key: value or array} in the topics' signs from model-sign quantities.

    `model` holds any of: lean, steer, rider_lean [rad]; yaw_rate, yaw_rate_ref [rad/s];
    speed, speed_ref [m/s]; and <joint>_torque [N m] already in the joints' topic signs (as
    joint_states' effort). Missing keys are left out; values may be NaN (not plotted).
    """
    signs = {'lean': 1.0, 'rider_lean': 1.0, 'steer': conventions.JOINT_SIGNS['steer'],
             'yaw_rate': conventions.YAW_SIGN, 'yaw_rate_ref': conventions.YAW_SIGN,
             'speed': 1.0, 'speed_ref': 1.0}
    signs.update({f'{j}_torque': 1.0 for j in TORQUE_JOINTS})
    return {key: sign * np.asarray(model[key], dtype=float) for key, sign in signs.items()
            if key in model}
