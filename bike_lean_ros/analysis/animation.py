"""
`bike-lean animate BAG_OR_CSV --out run.gif`: the bicycle moving, from a bag or a CSV.

A matplotlib animation (`matplotlib.animation.FuncAnimation`) written with the Pillow writer
(.gif) or, where ffmpeg is on PATH, the ffmpeg writer (.mp4): a 3D view that follows the
bicycle (wheels, frame, fork and handlebar, the rider's torso at its lean, drawn by
`model.geometry` from the nonlinear kinematics), its ground track, and a strip of both
torques under a time cursor. The input is a rosbag2 bag (`bringup --record`: odom,
joint_states, torque_cmd) or a CSV of `bike-lean simulate --output`. The 3D view is drawn
z up, y left (REP 103), so that a right turn (benchmark: positive yaw rate) turns right on
the screen as seen from behind.
"""

import csv
import math
import os
import pathlib
import shutil

from bike_lean_ros.core import conventions, names
from bike_lean_ros.core.arguments import check_output_file
from bike_lean_ros.core.errors import BadInput, quote_text
from bike_lean_ros.model import geometry
import numpy as np

MAX_FRAMES = 3000           # 2.5 min at 20 fps
DPI = 80                    # 576 x 480 pixels
MAX_CSV_BYTES = 1 << 30     # a CSV of simulate at 200 Hz for an hour is about 0.5 GiB
NEEDED = ('time', 'x', 'y', 'yaw', 'lean', 'steer', 'rider_lean', 'pitch',
          'rider_lean_torque', 'rear_wheel_torque')
OPTIONAL = ('steer_torque',)  # read when the CSV has it (zero otherwise)
VIEW = 1.5                  # [m] half width of the view around the bicycle
HEIGHT = 1.8                # [m] of the view
ELEVATION = 22.0            # [deg]
BEHIND = 125.0              # [deg] the camera's azimuth from the bicycle's heading
# The colour and line width [pt] of each part of geometry.outline.
PART_COLOURS = {'rear_wheel': 'black', 'front_wheel': 'black', 'frame': 'tab:red',
                'fork': 'tab:gray', 'handlebar': 'tab:gray', 'torso': 'tab:green',
                'head': 'tab:green'}
PART_WIDTHS = {'torso': 5.0, 'frame': 2.5}


class AnimationError(BadInput):
    """An input or an output that cannot be used; one line, exit 2."""


def check_output(path, force):
    """Return the writer's name for `path` (.gif: pillow, .mp4: ffmpeg) or raise."""
    suffix = pathlib.Path(path).suffix.lower()
    if suffix not in ('.gif', '.mp4'):
        raise AnimationError(f'--out: {path}: expected a .gif or .mp4 file name')
    if suffix == '.mp4' and shutil.which('ffmpeg') is None:
        raise AnimationError(f'--out: {path}: writing .mp4 needs ffmpeg, which is not on '
                             'PATH; give a .gif name (Pillow) or install ffmpeg')
    check_output_file(path, force, option='--out')
    return 'pillow' if suffix == '.gif' else 'ffmpeg'


def _columns(path, header):
    """
    Return ({name: index} of NEEDED and the OPTIONAL present, the names in REP 103 signs).

    A column headed as `simulate` heads it now ('steer [rad] (REP 103)') is in REP 103
    signs; one with its bare name and unit ('steer [rad]', the CSVs of earlier versions)
    in the model's.
    """
    from bike_lean_ros.sim.columns import csv_column
    index, signed = {}, set()
    for name in NEEDED + OPTIONAL:
        for column in dict.fromkeys((csv_column(name), names.column(name))):
            if column in header:
                index[name] = header.index(column)
                if column != names.column(name):
                    signed.add(name)
                break
        else:
            if name in NEEDED:
                raise AnimationError(f'{path}: no column {csv_column(name)!r} (expected a '
                                     'CSV of bike-lean simulate --output)')
    return index, signed


def read_csv(path):
    """Return the run of a `bike-lean simulate` CSV: {name: array} of NEEDED (model signs)."""
    try:
        size = os.path.getsize(path)
        if size > MAX_CSV_BYTES:
            raise AnimationError(f'{path}: larger than {MAX_CSV_BYTES >> 30} GiB')
        with open(path, 'rb') as f:
            if b'\0' in f.read(4096):
                raise AnimationError(f'{path}: a binary file, not a CSV of bike-lean '
                                     'simulate')
        with open(path, newline='', encoding='utf-8') as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if header is None:
                raise AnimationError(f'{path}: empty, not a CSV of bike-lean simulate')
            index, signed = _columns(path, header)
            read = tuple(index)
            rows = []
            for number, fields in enumerate(reader, start=2):
                if len(fields) != len(header):
                    if not fields:
                        continue
                    raise AnimationError(f'{path}: line {number}: {len(fields)} fields, '
                                         f'the header has {len(header)}')
                try:
                    rows.append([float(fields[index[name]]) for name in read])
                except ValueError:
                    raise AnimationError(f'{path}: line {number}: not a number: '
                                         f'{quote_text(",".join(fields), 120)}') from None
    except UnicodeDecodeError as error:
        raise AnimationError(f'{path}: not UTF-8 text (offset {error.start})') from None
    except OSError as error:
        raise AnimationError(f'{path}: cannot read: {error.strerror or error}') from None
    if len(rows) < 2:
        raise AnimationError(f'{path}: fewer than two rows to animate')
    table = np.array(rows, dtype=float)
    out = {name: conventions.model_value(name, table[:, i]) if name in signed else table[:, i]
           for i, name in enumerate(read)}
    out.setdefault('steer_torque', np.zeros(len(table)))
    return out


def read_bag(path, model):
    """Return the run of a bag in model signs: odom, joint_states and torque_cmd by stamp."""
    from bike_lean_ros.analysis import bags
    return bag_states(bags.read(path), model, path)[0]


def bag_states(recording, model, path):
    """Return (the states of `read_bag`, `bags.curves`) of a bag's recording."""
    from bike_lean_ros.analysis import bags
    radius = model.parameters['rR']
    run = bags.curves(recording, radius)
    if len(run['time']) < 2:
        raise AnimationError(f'{path}: fewer than two states (joint_states and odom of one '
                             'stamp) in the bag')
    odometry = {bags.nanoseconds(m.header.stamp): m for _, m in recording.messages['odom']}
    stamps = np.round(run['time'] * 1e9).astype(np.int64)
    yaw = []
    for stamp in stamps:
        o = odometry[int(stamp)].pose.pose.orientation
        yaw.append(conventions.model_angles_from_quaternion((o.x, o.y, o.z, o.w))[0])
    out = {'time': run['time'], 'x': run['x'], 'y': conventions.YAW_SIGN * run['y'],
           'yaw': np.unwrap(np.array(yaw)), 'lean': run['lean'], 'steer': run['steer'],
           'rider_lean': run['rider_lean']}
    out['pitch'] = np.array([model.pitch(a, b) for a, b in zip(out['lean'], out['steer'])])
    # The torque applied over the step that ended at each stamp (joint_states' effort).
    out['rider_lean_torque'] = run['effort_rider_lean']
    out['rear_wheel_torque'] = run['effort_rear_wheel']
    out['steer_torque'] = np.nan_to_num(run['effort_steer'])
    return out, run


def load(path, model):
    """Read a bag directory or a CSV file."""
    path = pathlib.Path(path)
    if path.is_dir():
        return read_bag(path, model)
    if not path.exists():
        raise AnimationError(f'{path}: no such bag or CSV')
    return read_csv(path)


def _plot(points):
    """Benchmark N (x fwd, y right, z down) -> the picture's axes (x fwd, y left, z up)."""
    points = np.atleast_2d(points)
    return points[:, 0], -points[:, 1], -points[:, 2]


def frames(run, fps):
    """Return the row index of each frame: the rows nearest to times 1/fps apart."""
    time = run['time']
    wanted = np.arange(time[0], time[-1] + 1e-9, 1.0 / fps)
    index = np.clip(np.searchsorted(time, wanted), 0, len(time) - 1)
    return index


def _style_3d(ax):
    """Give the 3D view one scale on every axis, few tick labels, axis names, a legend."""
    from matplotlib.ticker import MultipleLocator
    ax.set_box_aspect((1.0, 1.0, HEIGHT / (2 * VIEW)))   # one scale on every axis
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MultipleLocator(1.0))      # few labels: text is most of a draw
        axis.set_tick_params(labelsize=7, pad=0)
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m] (left)')
    ax.set_zlabel('z [m]')
    ax.legend(loc='upper left', fontsize=8)


def _torque_strip(strip, run):
    """Draw the run's torques under the view (the steer torque if any); return the cursor."""
    time = run['time']
    strip.plot(time, run['rider_lean_torque'], label='rider lean torque', color='tab:green')
    strip.plot(time, run['rear_wheel_torque'], label='rear wheel torque', color='tab:orange')
    steer = run.get('steer_torque')
    if steer is not None and np.any(steer != 0.0):
        strip.plot(time, steer, label='steer torque', color='tab:purple')
    strip.set_xlim(time[0], time[-1])
    strip.set_xlabel('time [s]')
    strip.set_ylabel('torque [N m]')
    strip.grid(alpha=0.3)
    strip.legend(loc='upper right', fontsize=8, ncol=3)
    cursor = strip.axvline(time[0], color='black', lw=1.0)
    return cursor


def scene(plt, run, parameters, index, title=''):
    """
    Build the figure of a run: return (figure, update), update(frame) draws frame `frame`.

    `index`: the run's row of each frame (`frames`); the ground track is drawn at them.
    """
    state = np.zeros(len(names.FULL_STATES))
    s = names.FULL_STATE_INDEX

    def drawing(k):
        for name in ('x', 'y', 'yaw', 'lean', 'steer', 'rider_lean'):
            state[s[name]] = run[name][k]
        return geometry.outline(parameters, state, run['pitch'][k])

    fig = plt.figure(figsize=(7.2, 6.0))
    grid = fig.add_gridspec(2, 1, height_ratios=(3.4, 1.0), hspace=0.05, left=0.1,
                            right=0.97, top=0.95, bottom=0.08)
    ax = fig.add_subplot(grid[0], projection='3d')
    strip = fig.add_subplot(grid[1])
    # The track at the frames' times: as smooth as the animation, a tenth of the points.
    track_x, track_y, _ = _plot(np.column_stack([run['x'][index], run['y'][index],
                                                 0 * index]))
    ahead, = ax.plot([], [], [], color='0.45', lw=1.0, ls='--', label='track ahead')
    past, = ax.plot([], [], [], color='tab:blue', lw=2.0, label='ground track')
    lines = {name: ax.plot([], [], [], color=colour, lw=PART_WIDTHS.get(name, 2.0))[0]
             for name, colour in PART_COLOURS.items()}
    _style_3d(ax)
    label = ax.text2D(0.99, 0.98, '', transform=ax.transAxes, ha='right', va='top',
                      fontsize=9, family='monospace')

    time = run['time']
    cursor = _torque_strip(strip, run)
    if title:
        fig.suptitle(title, fontsize=10, y=0.99)

    def update(frame):
        k = int(index[frame])
        parts = drawing(k)
        for name, line in lines.items():
            line.set_data_3d(*_plot(parts[name]))
        cx, cy = track_x[frame], track_y[frame]
        # mplot3d does not clip: only the track inside the view is drawn.
        inside = (np.abs(track_x - cx) <= VIEW) & (np.abs(track_y - cy) <= VIEW)
        shown_x, shown_y = np.where(inside, track_x, np.nan), np.where(inside, track_y, np.nan)
        past.set_data_3d(shown_x[:frame + 1], shown_y[:frame + 1], 0 * track_x[:frame + 1])
        ahead.set_data_3d(shown_x[frame:], shown_y[frame:], 0 * track_x[frame:])
        ax.set_xlim(cx - VIEW, cx + VIEW)
        ax.set_ylim(cy - VIEW, cy + VIEW)
        ax.set_zlim(0.0, HEIGHT)
        heading = math.degrees(-run['yaw'][k])      # in the picture's axes (y left)
        ax.view_init(elev=ELEVATION, azim=heading - BEHIND)
        cursor.set_xdata([time[k], time[k]])
        label.set_text(f't = {time[k]:6.2f} s\nlean {math.degrees(run["lean"][k]):+6.1f} deg'
                       f'\nrider {math.degrees(run["rider_lean"][k]):+6.1f} deg'
                       f'\nsteer {math.degrees(run["steer"][k]):+6.1f} deg')
        return [*lines.values(), past, ahead, cursor, label]
    return fig, update


def animate(run, parameters, out, fps=20.0, writer='pillow', title=''):
    """Write the animation of `run` to `out`; return the number of frames."""
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import animation
    import matplotlib.pyplot as plt

    index = frames(run, fps)
    if len(index) > MAX_FRAMES:
        raise AnimationError(f'--fps: {len(index)} frames at {fps:g} fps; at most '
                             f'{MAX_FRAMES} (lower --fps or animate a shorter run)')
    fig, update = scene(plt, run, parameters, index, title)
    # The writer's own loop (MovieWriter.saving, grab_frame): one draw a frame, where
    # FuncAnimation.save draws each frame twice (once for the screen, once to grab it).
    writers = {'pillow': animation.PillowWriter, 'ffmpeg': animation.FFMpegWriter}
    movie = writers[writer](fps=fps)
    try:
        with movie.saving(fig, str(out), dpi=DPI):
            for frame in range(len(index)):
                update(frame)
                movie.grab_frame()
    finally:
        plt.close(fig)
    return len(index)


def still(run, parameters, path, time, title='', fps=20.0):
    """Write one frame of the animation, at `time` [s] (the nearest frame), as a PNG."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    index = frames(run, fps)
    fig, update = scene(plt, run, parameters, index, title)
    frame = int(np.argmin(np.abs(run['time'][index] - time)))
    update(frame)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def of_run(run):
    """Return the animation's columns of a `sim.Run` (model signs)."""
    return {name: run.column(name) for name in NEEDED}


def cmd_animate(args):
    """Run `bike-lean animate`: read the input, write the animation, print its path."""
    writer = check_output(args.output, args.force)
    from bike_lean_ros.model.bicycle import Bicycle
    from bike_lean_ros.model.parameters import BicycleParameters
    parameters = BicycleParameters.from_yaml(args.params)
    run = load(args.input, Bicycle(parameters))
    count = animate(run, parameters, args.output, args.fps, writer,
                    title=f'{pathlib.Path(args.input).name}: benchmark bicycle with a leaning '
                    'rider')
    print(f'{args.output} ({count} frames at {args.fps:g} fps)')
    return 0
