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
    """Check --path and what goes with it; return the path, its data, controller, duration."""
    if args.scenario:
        raise ParameterError('--path and --scenario: give one (a path sets the references '
                             'and the start)')
    if args.no_reference:
        raise ParameterError('--path and --no-reference: give one (the path follower sends '
                             'the references)')
    from bike_lean_ros.control import path
    try:
        followed = path.load(args.path)
    except ParameterError as error:
        raise ParameterError(f'--path: {error}') from None
    duration = args.duration
    if duration is None:
        duration = round((followed.length / followed.speed + AFTER_THE_END) * rate) / rate
    return {'path': str(pathlib.Path(args.path).resolve()), 'path_data': followed,
            'controller': args.controller or 'lean_steer', 'duration': duration}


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
