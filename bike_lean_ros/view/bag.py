"""
`bike-lean view BAG`: the live view's pictures and plots of a recorded run, in a browser.

The bag is a directory of `bike-lean-bringup --record` (joint_states and odom; torque_cmd,
reference, yaw_rate_ref and speed_ref when they are there), or a fleet's `--record`
directory of such bags (one bicycle each). The run is logged to a Rerun server
(`live.Server`, 127.0.0.1 unless `--view-host`) with the description of
`view.layout`, the one the live viewer node uses: frames at `view.layout.FRAME_RATE` per
second of simulated time and the plots at `PLOT_RATE`, on the timeline `sim_time`, to scrub.
The URL is printed; the view stays open until Ctrl-C (exit 0).
"""

import pathlib
import signal
import sys

from bike_lean_ros.core.errors import EXIT_BAD_INPUT, Interrupted
from bike_lean_ros.model import visual
from bike_lean_ros.view import layout, live
import numpy as np


def bag_paths(path):
    """Return [(bicycle, bag path)] of a bag or of a fleet's directory of bags."""
    path = pathlib.Path(path)
    if not path.exists():
        raise live.ViewError(f'{path}: no such bag')
    if not path.is_dir():
        raise live.ViewError(f'{path}: not a bag (a rosbag2 directory with '
                             'metadata.yaml)')
    if (path / 'metadata.yaml').is_file():
        return [(None, path)]
    bags = sorted(p for p in path.iterdir() if (p / 'metadata.yaml').is_file())
    if not bags:
        raise live.ViewError(f'{path}: not a rosbag2 bag (no metadata.yaml), nor a '
                             "directory of bags (a fleet's --record)")
    return [(layout.bike_name(p.name), p) for p in bags]


def read_run(path, model):
    """Return (states, curves, path points) of one bag; BadInput if it lacks the topics."""
    from bike_lean_ros.analysis import animation, bags
    recording = bags.read(path)
    missing = [t for t in ('joint_states', 'odom') if not recording.messages.get(t)]
    if missing:
        raise live.ViewError(f'{path}: no {" and no ".join(missing)} messages (needs '
                             'a bag of bike-lean-bringup --record)')
    states, curves = animation.bag_states(recording, model, path)
    points = []
    for _, message in recording.messages.get('path', ())[-1:]:
        points = [(p.pose.position.x, p.pose.position.y) for p in message.poses]
    namespace = recording.topics['odom'].rsplit('/', 1)[0]
    return states, curves, points, namespace


def plot_columns(curves, radius):
    """Return the plots' values of a bag's curves (topic signs), `view.layout.plot_values`."""
    model = {key: curves[key] for key in ('lean', 'steer', 'rider_lean', 'yaw_rate',
                                          'yaw_rate_ref')}
    model['speed'] = -radius * curves['rear_wheel_rate']
    model['speed_ref'] = -radius * curves['rear_wheel_rate_ref']
    for joint in layout.TORQUE_JOINTS:
        effort = curves.get(f'effort_{joint}')
        if effort is not None and np.any(effort != 0.0):
            model[f'{joint}_torque'] = effort
    return layout.plot_values(model)


def log_run(sink, bike, parameters, states, curves, points):
    """Log one bicycle's run: its frames, ground track, plots and path."""
    from bike_lean_ros.core import names
    every = [layout.S[k] for k in ('x', 'y', 'yaw', 'lean', 'steer', 'rider_lean')]
    frames, plots = visual.MarkerClock(layout.FRAME_RATE), visual.MarkerClock(layout.PLOT_RATE)
    tracks = visual.MarkerClock(1.0 / layout.TRACK_PERIOD)
    track = visual.GroundTrack()
    stamps = np.round(states['time'] * 1e9).astype(np.int64)
    chosen = [i for i, stamp in enumerate(stamps) if plots.due(int(stamp))]
    columns = plot_columns(curves, parameters['rR'])    # first: they are small
    sink.log_plots(bike, states['time'][chosen], {k: v[chosen] for k, v in columns.items()})
    if points:
        sink.log_path(bike, points)
    state = np.zeros(len(names.FULL_STATES))
    for i, stamp in enumerate(stamps):
        for index, key in zip(every, ('x', 'y', 'yaw', 'lean', 'steer', 'rider_lean')):
            state[index] = states[key][i]
        track.add(*layout.contact_point(state))
        if frames.due(int(stamp)):
            try:
                shapes = layout.shapes(parameters, state, states['pitch'][i])
            except (ValueError, ArithmeticError):
                continue
            sink.log_frame(bike, states['time'][i], shapes, track.points,
                           tracks.due(int(stamp)) or i == len(stamps) - 1)


def cmd_view(args):
    """Run `bike-lean view BAG`: log the run, print the URL, serve until Ctrl-C."""
    from bike_lean_ros.model.bicycle import Bicycle
    from bike_lean_ros.model.parameters import BicycleParameters
    host = live.check_host(args.view_host)
    port = live.check_port(args.view_port)
    parameters = BicycleParameters.from_yaml(args.params)
    model = Bicycle(parameters)
    runs = []
    for bike, path in bag_paths(args.bag):
        states, curves, points, namespace = read_run(path, model)
        runs.append((bike or layout.bike_name(namespace), states, curves, points))
    why = live.available()
    if why:
        raise live.ViewError(why)
    server = live.Server(host, port)
    try:
        server.start()
        sink = live.Sink(server.grpc_url, [bike for bike, *_ in runs])
        for bike, states, curves, points in runs:
            log_run(sink, bike, parameters, states, curves, points)
        sink.flush()
        print(f'bike-lean view: {args.bag}: open {server.url}  (Ctrl-C to stop)', flush=True)
        received = []
        why = live.hold(server, signals=received)
        if why:
            print(f'bike-lean view: error: {why}', file=sys.stderr)
            return EXIT_BAD_INPUT
        if signal.SIGINT in received:     # Ctrl-C: 130 and one line, as every subcommand
            raise Interrupted(f'interrupted; the view of {args.bag} is closed')
        return 0
    finally:
        server.stop()
