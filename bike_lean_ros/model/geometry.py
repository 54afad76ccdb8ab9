"""
Where every part of the bicycle is: poses from a state, for pictures and markers (ROS-free).

The frames and points are those of the derivation (`codegen/generate_eom.py`): the yaw
frame A (yaw about the ground's z), the leaned frame L (lean about A's x), the rear frame
C (pitch about L's y), the steer-axis frame D (C tilted by lam about its y), the fork
frame E (steer about D's z), the rider's upper body BRf (rider lean about C's x, about the
hinge at height hR). Ground frame N of the benchmark: x forward, y right, z down; metres.
`conventions` turns these into REP 103 for ROS.

`pose(parameters, state, pitch)` gives each body's origin and rotation matrix (columns: the
body's axes in N); `outline(...)` the points of the drawing (wheel rims, the frame's
tubes, fork and handlebar, the rider's torso and head), each in N.
"""

from dataclasses import dataclass
import math

from bike_lean_ros.core import names
import numpy as np

RIM_POINTS = 48           # points of a wheel's rim in an outline
TORSO = 0.6               # [m] the drawn torso, from the hinge up (a picture, not the model)
HEAD = 0.12               # [m] head radius of the drawing
HEAD_TUBE = (0.75, 0.95)  # [m] heights of the head tube's ends in the upright state
HANDLEBAR = 0.25          # [m] half width
BOTTOM_BRACKET = 0.3      # [m] height in the upright state


def rotation(axis, angle):
    """Return the rotation matrix about the body's own x, y or z axis by `angle` [rad]."""
    c, s = math.cos(angle), math.sin(angle)
    if axis == 'x':
        return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    if axis == 'y':
        return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def steer_axis_offsets(p):
    """Return (d1, d2, d3) [m] of the steer axis and the fork offset (Moore 2012)."""
    w, c, lam, rR, rF = (p[k] for k in ('w', 'c', 'lam', 'rR', 'rF'))
    d1 = math.cos(lam) * (c + w - rR * math.tan(lam))
    d3 = -math.cos(lam) * (c - rF * math.tan(lam))
    d2 = (rR + d1 * math.sin(lam) - rF + d3 * math.sin(lam)) / math.cos(lam)
    return d1, d2, d3


@dataclass
class Pose:
    """Origins [m] and rotations (body axes as columns, in N) of the bicycle's bodies."""

    rear_contact: np.ndarray
    rear_centre: np.ndarray
    front_centre: np.ndarray
    front_contact: np.ndarray
    hinge: np.ndarray
    yaw_frame: np.ndarray      # A
    rear_frame: np.ndarray     # C: the rear frame and the rear wheel's axle (its y)
    fork: np.ndarray           # E: the fork, handlebar and the front wheel's axle (its y)
    rider: np.ndarray          # BRf: the upper body


def pose(parameters, state, pitch):
    """
    Return the Pose of a full state (names.FULL_STATES) at the given pitch [rad].

    The pitch is the one that grounds the front wheel (`Bicycle.pitch(lean, steer)`, or the
    CSV's pitch column); the front contact point is then on the ground.
    """
    p = parameters
    s = names.FULL_STATE_INDEX
    x, y, yaw, lean, steer, rider = (float(state[s[k]]) for k in (
        'x', 'y', 'yaw', 'lean', 'steer', 'rider_lean'))
    a = rotation('z', yaw)
    leaned = a @ rotation('x', lean)
    c = leaned @ rotation('y', pitch)
    d = c @ rotation('y', p['lam'])
    e = d @ rotation('z', steer)
    body = c @ rotation('x', rider)
    contact = np.array([x, y, 0.0])
    rear = contact - p['rR'] * leaned[:, 2]
    d1, d2, d3 = steer_axis_offsets(p)
    front = rear + d1 * d[:, 0] + d2 * d[:, 2] + d3 * e[:, 0]
    axle = e[:, 1]
    down = np.cross(axle, np.cross(a[:, 2], axle))
    front_contact = front + p['rF'] * down / np.linalg.norm(down)
    hinge = rear + (p['rR'] - p['hR']) * c[:, 2]
    return Pose(contact, rear, front, front_contact, hinge, a, c, e, body)


def _rim(centre, axle, radius, points=RIM_POINTS):
    """Points of a circle of `radius` about `centre`, in the plane normal to `axle`."""
    u = np.cross(axle, [0.0, 0.0, 1.0])
    if np.linalg.norm(u) < 1e-9:
        u = np.cross(axle, [1.0, 0.0, 0.0])
    u = u / np.linalg.norm(u)
    v = np.cross(axle, u)
    t = np.linspace(0.0, 2.0 * math.pi, points + 1)
    return centre + radius * (np.outer(np.cos(t), u) + np.outer(np.sin(t), v))


def reference_points(parameters):
    """
    Return the drawing's points in the upright state, from the rear contact (x, z; z down).

    Rear frame: rear axle, bottom bracket, seat (at the hinge), head tube top and bottom on
    the steer axis. Fork: head tube bottom and top, the front axle, the handlebar's centre.
    """
    p = parameters
    d1, d2, d3 = steer_axis_offsets(p)
    lam = p['lam']
    axis_x = (math.cos(lam), -math.sin(lam))     # D.x in (x, z), upright
    axis_z = (math.sin(lam), math.cos(lam))      # D.z (down the steer axis)
    start = (d1 * axis_x[0], -p['rR'] + d1 * axis_x[1])

    def on_axis(height):
        along = (-height - start[1]) / axis_z[1]
        return (start[0] + along * axis_z[0], -height)
    bottom, top = on_axis(HEAD_TUBE[0]), on_axis(HEAD_TUBE[1])
    bar = on_axis(HEAD_TUBE[1] + 0.1)
    return {'rear_axle': (0.0, -p['rR']), 'bottom_bracket': (p['xBF'], -BOTTOM_BRACKET),
            'seat': (p['xBR'], -p['hR']), 'head_bottom': bottom, 'head_top': top,
            'front_axle': (p['w'], -p['rF']), 'handlebar': bar}


def outline(parameters, state, pitch):
    """
    Return the drawing of a state as named polylines, each an (n, 3) array in N [m].

    'rear_wheel', 'front_wheel' (rims), 'frame' (axle - bottom bracket - seat - head tube -
    axle), 'fork' (head tube top down to the front axle), 'handlebar', 'torso', 'head'.
    """
    p = parameters
    at = pose(p, state, pitch)
    ref = reference_points(p)
    rear_ref = np.array([0.0, 0.0, -p['rR']])
    d1, d2, d3 = steer_axis_offsets(p)
    d_ref = rotation('y', p['lam'])
    front_ref = rear_ref + d1 * d_ref[:, 0] + d2 * d_ref[:, 2] + d3 * d_ref[:, 0]

    def rear_point(name):
        x, z = ref[name]
        return at.rear_centre + at.rear_frame @ (np.array([x, 0.0, z]) - rear_ref)

    def fork_point(name, side=0.0):
        x, z = ref[name]
        local = d_ref.T @ (np.array([x, side, z]) - front_ref)
        return at.front_centre + at.fork @ local

    frame = [rear_point(k) for k in ('rear_axle', 'bottom_bracket', 'seat', 'head_top',
                                     'head_bottom', 'bottom_bracket')]
    fork = [fork_point('handlebar'), fork_point('head_top'), fork_point('head_bottom'),
            at.front_centre]
    bar = [fork_point('handlebar', -HANDLEBAR), fork_point('handlebar', HANDLEBAR)]
    base = at.hinge + p['xBR'] * at.rider[:, 0]
    shoulder = base - TORSO * at.rider[:, 2]
    head_centre = shoulder - HEAD * at.rider[:, 2]
    return {
        'rear_wheel': _rim(at.rear_centre, at.rear_frame[:, 1], p['rR']),
        'front_wheel': _rim(at.front_centre, at.fork[:, 1], p['rF']),
        'frame': np.array(frame), 'fork': np.array(fork), 'handlebar': np.array(bar),
        'torso': np.array([base, shoulder]),
        'head': _rim(head_centre, at.rider[:, 1], HEAD, 16),
    }


# -- markers (REP 103) -------------------------------------------------------------------------
# The half turn about x between the model's axes (z down) and REP 103's (z up).
_P = np.diag([1.0, -1.0, -1.0])
WHEEL_WIDTH = 0.04        # [m] of a wheel's cylinder
TORSO_WIDTH = 0.25        # [m] of the rider's cylinder


@dataclass
class Marker:
    """
    One marker of the bicycle in REP 103 (frame odom: x forward, y left, z up; metres).

    `kind` is 'cylinder' (along its own z; `scale` = diameter, diameter, length) or
    'line_strip' (`points`, in odom); `orientation` is a unit quaternion (x, y, z, w).
    `ns` and `number` (the message's id) are stable: a body keeps them from message to
    message.
    """

    ns: str
    number: int               # the marker's id within its namespace
    kind: str
    position: tuple = (0.0, 0.0, 0.0)
    orientation: tuple = (0.0, 0.0, 0.0, 1.0)
    scale: tuple = (1.0, 1.0, 1.0)
    points: tuple = ()


def quaternion(matrix):
    """Return the unit quaternion of a rotation matrix as x, y, z, w (w >= 0)."""
    from scipy.spatial.transform import Rotation
    return tuple(float(v) for v in Rotation.from_matrix(matrix).as_quat(canonical=True))


def to_rep103(points):
    """Return points (or one point) of the model's ground frame N in REP 103's odom."""
    return np.asarray(points, dtype=float) @ _P


def markers(parameters, state, pitch):
    """
    Return the bicycle's markers of a state (both wheels, frame, fork and handlebar, rider).

    The wheels are cylinders of their radii about their axles (the front one through steer
    and pitch), the rider's upper body a cylinder along its torso, rolled about the frame's
    x by the rider lean; the frame and the fork are line strips of `outline`.
    """
    p = parameters
    at = pose(p, state, pitch)
    drawing = outline(p, state, pitch)
    upright = rotation('x', -math.pi / 2.0)   # a cylinder's z onto its body's y (the axle)

    def rep103(rotation_matrix):
        return _P @ rotation_matrix @ _P

    def strip(ns, *names_):
        points = np.vstack([drawing[n] for n in names_])
        return Marker(ns, 0, 'line_strip', points=tuple(map(tuple, to_rep103(points))))
    torso = drawing['torso']
    return [
        Marker('wheels', 0, 'cylinder', tuple(to_rep103(at.rear_centre)),
               quaternion(rep103(at.rear_frame) @ upright),
               (2 * p['rR'], 2 * p['rR'], WHEEL_WIDTH)),
        Marker('wheels', 1, 'cylinder', tuple(to_rep103(at.front_centre)),
               quaternion(rep103(at.fork) @ upright), (2 * p['rF'], 2 * p['rF'], WHEEL_WIDTH)),
        strip('frame', 'frame'),
        strip('fork', 'fork'),
        strip('handlebar', 'handlebar'),
        Marker('rider', 0, 'cylinder', tuple(to_rep103(torso.mean(axis=0))),
               quaternion(rep103(at.rider)),
               (TORSO_WIDTH, TORSO_WIDTH, float(np.linalg.norm(torso[1] - torso[0])))),
    ]
