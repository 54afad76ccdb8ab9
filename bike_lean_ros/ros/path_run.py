"""
`bringup --path FILE`: the path_follower in place of the reference node, the path latched.

The file is checked before any node starts (`control.path.load`: one line naming it, exit
2). The plant starts on the path's first point, upright at its speed (its `path`
parameter); the controller runs `--controller` (default lean_steer), designed at the
path's speed and taking the references as they come (`reference_model` false), as `bike-lean
simulate --path` does; the follower rides the path at its speed. bringup's monitor node
publishes the path on `path` (nav_msgs/Path, transient local), so that the follower and a
recorder get it whenever they join. Without `--duration` the run lasts the path's length
at its speed plus 5 s, as `simulate --path`.
"""

import pathlib

from bike_lean_ros.model.parameters import ParameterError

AFTER_THE_END = 5.0    # [s] of the run after the path's length at its speed (simulate --path)


def check(args, rate):
    """Check --path and what goes with it; fill args.path_data, the mode and the duration."""
    if args.scenario:
        raise ParameterError('--path and --scenario: give one (a path sets the references '
                             'and the start)')
    if args.no_reference:
        raise ParameterError('--path and --no-reference: give one (the path follower sends '
                             'the references)')
    from bike_lean_ros.control import path
    try:
        args.path_data = path.load(args.path)
    except ParameterError as error:
        raise ParameterError(f'--path: {error}') from None
    args.path = str(pathlib.Path(args.path).resolve())
    args.controller = args.controller or 'lean_steer'
    if args.duration is None:
        followed = args.path_data
        args.duration = round((followed.length / followed.speed + AFTER_THE_END)
                              * rate) / rate


def plant_arguments(args):
    """Return the plant's extra ROS arguments: start on the path; wait for the follower."""
    return ['-p', f'path:={args.path}',
            '-p', f'start_odom_subscribers:={2 + bool(args.record)}']


def node_arguments(node, args):
    """Return the controller's or the path follower's extra ROS arguments."""
    speed = float(args.path_data.speed)
    if node == 'controller':
        return ['-p', f'mode:={args.controller}', '-p', f'design_speed:={speed!r}',
                '-p', 'reference_model:=false']
    return ['-p', f'mode:={args.controller}', '-p', f'speed:={speed!r}']


def publish_path(node, followed):
    """Publish a checked path on `path`, latched; return the publisher (keep it alive)."""
    from bike_lean_ros.ros import path_messages
    from nav_msgs.msg import Path
    publisher = node.create_publisher(Path, 'path', path_messages.LATCHED)
    publisher.publish(path_messages.path_message(followed))
    return publisher


def summary_line(report):
    """Return the summary's line of the follower's figures (its FollowerReport)."""
    done = report.completion_time
    return (f'  path                RMS cross-track {report.rms_cross_track_error:.9f}'
            f' m, max {report.max_cross_track_error:.9f} m, '
            + (f'completed at t = {done:.6f} s' if done is not None else 'not completed'))
