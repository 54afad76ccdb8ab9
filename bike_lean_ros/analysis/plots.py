"""
`bike-lean plot BAG --out DIR` and `bike-lean compare BAG...`: figures and numbers from bags.

Everything comes from the bag's own topics (joint_states, odom, torque_cmd, the references,
diagnostics), converted back to the paper's benchmark signs with `conventions` (x forward,
y right, z down; a positive yaw rate turns right; a negative rear wheel rate rolls
forward); only the ground path stays in the REP 105 odom frame (x forward at the start,
y left). Works without ROS.

plot writes fig3_yaw_rate_and_wheel_rate.png, fig4_torques_and_angles.png (the paper's
Figures 3 and 4) and path.png. compare prints one Markdown table, one row per bag, and with
--out writes the overlays compare_yaw_rate.png, compare_torques.png and compare_path.png.
"""

import math
import pathlib
import sys

from bike_lean_ros.analysis import bags, run_figures
from bike_lean_ros.analysis.plotting import pyplot, save
from bike_lean_ros.core import conventions
from bike_lean_ros.core.arguments import check_output_files, UsageError
from bike_lean_ros.core.errors import BadInput, EXIT_BAD_INPUT
from bike_lean_ros.model.parameters import BicycleParameters
import numpy as np

SETTLING_BAND = 0.05     # settling: |yaw rate - final reference| within 5 % of it for good
STEADY_WINDOW = 1.0      # [s] steady-state error: mean over the last second
PLOT_FILES = ('fig3_yaw_rate_and_wheel_rate.png', 'fig4_torques_and_angles.png', 'path.png')
COMPARE_FILES = ('compare_yaw_rate.png', 'compare_torques.png', 'compare_path.png')
SIGNS = run_figures.BAG_SIGNS
COLUMNS = ('bag', 'yaw-rate RMS error [rad/s]',
           'steady-state yaw-rate error [rad/s] (REP 103)',
           'settling time [s]', 'peak rider lean torque [N m]',
           'peak rear wheel torque [N m]', 'energy [J]', 'fell')


class BagUsageError(BadInput):
    """A bag that cannot be plotted (unreadable, or without states); exit 2."""


def load(path, radius):
    """Read a bag and return its curves; BagUsageError if it has no states to show."""
    try:
        recording = bags.read(path)
    except bags.BagError as error:
        raise BagUsageError(str(error)) from None
    run = bags.curves(recording, radius)
    if len(run['time']) < 2:
        raise BagUsageError(f'{path}: fewer than two states (joint_states and odom of one '
                            'stamp) in the bag')
    run['label'] = pathlib.Path(path).name or str(path)
    return run


# --- numbers -----------------------------------------------------------------------------

def settling_time(time, value, reference, band=SETTLING_BAND):
    """
    Return the time [s] from the last reference step until `value` stays in the band.

    The band is `band` times the final reference around it; nan if the final reference is
    zero (no relative band) and inf if the value never settles.
    """
    final = reference[-1]
    if not math.isfinite(final) or final == 0.0:
        return math.nan
    changes = np.flatnonzero(np.diff(reference) != 0.0)
    step = time[changes[-1] + 1] if len(changes) else time[0]
    outside = np.flatnonzero((np.abs(value - final) > band * abs(final)) & (time >= step))
    if not len(outside):
        return 0.0
    if outside[-1] == len(time) - 1:
        return math.inf
    return float(time[outside[-1] + 1] - step)


def energy(run):
    """
    Return the integral of sum_j |torque_j * joint rate_j| dt [J] from joint_states.

    joint_states carries at each stamp the torque held over the step that ended there, so
    each step counts |effort * (rate at its start + rate at its end) / 2| * step.
    """
    t = run['time']
    total = 0.0
    for joint in conventions.JOINTS:
        effort = np.nan_to_num(run[f'effort_{joint}'][1:])
        rate = np.nan_to_num(run[f'velocity_{joint}'])
        total += float(np.sum(np.abs(effort * 0.5 * (rate[1:] + rate[:-1])) * np.diff(t)))
    return total


def metrics(run):
    """Return the compare row of a run (see COLUMNS) as numbers."""
    t, yaw, ref = run['time'], run['yaw_rate'], run['yaw_rate_ref']
    known = np.isfinite(ref)
    error = yaw[known] - ref[known]
    last = known & (t >= t[-1] - STEADY_WINDOW)
    return {
        'rms': float(np.sqrt(np.mean(error ** 2))) if len(error) else math.nan,
        'steady': conventions.rep103_value('yaw_rate', float(np.mean(yaw[last] - ref[last])))
        if last.any() else math.nan,
        'settling': settling_time(t[known], yaw[known], ref[known]) if known.any()
        else math.nan,
        'peak_rider': float(np.max(np.abs(run['rider_lean_torque'])))
        if len(run['rider_lean_torque']) else math.nan,
        'peak_wheel': float(np.max(np.abs(run['rear_wheel_torque'])))
        if len(run['rear_wheel_torque']) else math.nan,
        'energy': energy(run),
        'fell': run['fell'], 'fall_time': run['fall_time'],
    }


def _number(value, digits=4):
    if math.isnan(value):
        return 'n/a'
    if math.isinf(value):
        return 'not settled'
    return f'{value:.{digits}f}'


def markdown_table(runs):
    """Return the Markdown table of COLUMNS, one row per run."""
    lines = ['| ' + ' | '.join(COLUMNS) + ' |', '|' + '|'.join(
        ['---'] + ['---:'] * (len(COLUMNS) - 2) + [':---:']) + '|']
    for run in runs:
        m = metrics(run)
        fell = f'yes, at {m["fall_time"]:.3f} s' if m['fell'] else 'no'
        cells = [run['label'], _number(m['rms']), _number(m['steady']),
                 _number(m['settling'], 3), _number(m['peak_rider'], 3),
                 _number(m['peak_wheel'], 3), _number(m['energy'], 2), fell]
        lines.append('| ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines) + '\n'


# --- figures -----------------------------------------------------------------------------

def _path_axes(ax, title):
    ax.set_aspect('equal', adjustable='datalim')
    ax.set_xlabel('x [m] (odom frame, REP 105: forward at the start)')
    ax.set_ylabel('y [m] (odom frame, REP 105: left)')
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)


def plot_bag(run, out):
    """Write PLOT_FILES of one run into `out`; return their paths."""
    plt = pyplot()
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t, name = run['time'], run['label']
    files = [out / f for f in PLOT_FILES]
    run_figures.plot_figures_3_and_4(run, run_figures.of_bag(name), files[:2])

    fig, ax = plt.subplots(figsize=(7.0, 6.0))
    ax.plot(run['x'], run['y'], label='rear contact point')
    ax.plot(run['x'][:1], run['y'][:1], 'o', color='tab:green', label=f'start, t = {t[0]:g} s')
    ax.plot(run['x'][-1:], run['y'][-1:], 's', color='tab:red',
            label=f'end, t = {t[-1]:g} s')
    _path_axes(ax, f'Path on the ground plane from odom, bag {name}')
    ax.legend(loc='best')
    save(fig, files[2])
    return files


def plot_compare(runs, out):
    """Write COMPARE_FILES overlaying the runs into `out`; return their paths."""
    plt = pyplot()
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = [out / f for f in COMPARE_FILES]
    colors = plt.rcParams['axes.prop_cycle'].by_key()['color']

    fig, ax = plt.subplots(figsize=(8.0, 4.2))
    for i, run in enumerate(runs):
        color = colors[i % len(colors)]
        ax.plot(run['time'], run['yaw_rate'], color=color, label=f'{run["label"]}')
        ax.plot(run['time'], run['yaw_rate_ref'], '--', color=color, lw=0.9,
                label=f'{run["label"]} reference')
    ax.axhline(0.0, color='0.6', lw=0.8)
    ax.set_xlabel('simulation time [s]')
    ax.set_ylabel('yaw rate [rad/s]\n(+ turns right)')
    ax.set_title(f'Yaw rate of each bag (solid) and its reference (dashed), {SIGNS}',
                 fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(loc='best', fontsize=8)
    save(fig, files[0])

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8.0, 6.4), sharex=True)
    for i, run in enumerate(runs):
        color = colors[i % len(colors)]
        top.step(run['torque_time'], run['rider_lean_torque'], where='post', color=color,
                 label=run['label'])
        bottom.step(run['torque_time'], run['rear_wheel_torque'], where='post', color=color,
                    label=run['label'])
    top.set_ylabel('rider lean torque\n$\\tau_{\\phi r}$ [N m]')
    bottom.set_ylabel('rear wheel torque\n$\\tau_{\\theta r}$ [N m]')
    top.set_title(f'Torques of each bag (torque_cmd), {SIGNS}', fontsize=10)
    bottom.set_xlabel('simulation time [s]')
    for ax in (top, bottom):
        ax.axhline(0.0, color='0.6', lw=0.8)
        ax.grid(alpha=0.3)
        ax.legend(loc='best', fontsize=8)
    save(fig, files[1])

    fig, ax = plt.subplots(figsize=(7.0, 6.0))
    for i, run in enumerate(runs):
        ax.plot(run['x'], run['y'], color=colors[i % len(colors)], label=run['label'])
    ax.plot(runs[0]['x'][:1], runs[0]['y'][:1], 'o', color='0.3', label='start')
    _path_axes(ax, 'Paths on the ground plane from odom')
    ax.legend(loc='best', fontsize=8)
    save(fig, files[2])
    return files


# --- commands ----------------------------------------------------------------------------

def _radius(args):
    return BicycleParameters.from_yaml(args.params)['rR']


def _labels(runs, given):
    """Label each run by its directory name, or by the path given if names repeat."""
    names = [run['label'] for run in runs]
    for run, path in zip(runs, given):
        if names.count(run['label']) > 1:
            run['label'] = str(path)


def cmd_plot(args):
    """Write the figures of one bag; exit 2 with one line if it is not a usable bag."""
    check_output_files(args.out, PLOT_FILES, args.force)
    try:
        run = load(args.bag, _radius(args))
    except BagUsageError as error:
        print(f'bike-lean: error: {error}', file=sys.stderr)
        return EXIT_BAD_INPUT
    for path in plot_bag(run, args.out):
        print(path)
    return 0


def cmd_compare(args):
    """Print the comparison table of the bags (and with --out, the overlays)."""
    if args.out:
        check_output_files(args.out, COMPARE_FILES, args.force)
    elif args.force:
        raise UsageError('--force: it replaces the overlays of --out; give it with --out')
    radius = _radius(args)
    try:
        runs = [load(path, radius) for path in args.bags]
    except BagUsageError as error:
        print(f'bike-lean: error: {error}', file=sys.stderr)
        return EXIT_BAD_INPUT
    _labels(runs, args.bags)
    print(markdown_table(runs), end='')
    if args.out:
        for path in plot_compare(runs, args.out):
            print(path, file=sys.stderr)
    return 0
