"""
Ride every bicycle: the paper's law re-designed for each, its scenario, one table, one figure.

`bike-lean bicycles --ride OUT` writes OUT/bicycles.md, a row per bicycle of the catalogue
(model/catalog.py) with Jason on it (the Benchmark with its own rider, the paper's split):
the weave and capsize speeds of the bicycle with the rider locked, the closed-loop poles of
the LQR designed from the bicycle's own linearization at the settings' design speed, the
envelope of speeds where those gains hold, and the paper's scenario run as `bike-lean
simulate --bicycle NAME --rider jason --controller` runs it (fell or not, RMS yaw-rate
error, peak torques); and OUT/bicycles_eigenvalues.png, the eigenvalues of the ten
bicycles alone (Whipple bicycles, as Meijaard 2007 draws the benchmark's) against speed.
"""

import pathlib

from bike_lean_ros import sim
from bike_lean_ros.control import config, designs, references, stability, tracking
from bike_lean_ros.control import scenario as scenarios
from bike_lean_ros.control.lqr import design_lqr, DesignError
from bike_lean_ros.core import paths
from bike_lean_ros.model import catalog, linear
from bike_lean_ros.model.bicycle import Bicycle

RIDER = 'jason'
SPEEDS = (0.0, 10.0)        # [m/s] of the figure
FIGURE = 'bicycles_eigenvalues.png'
TABLE = 'bicycles.md'


def ridden(name):
    """Return the bicycle `name` as the table rides it: with Jason, or its own rider."""
    if name == 'benchmark':
        return catalog.load_bicycle(name)
    if name not in catalog.riders_bicycles(RIDER):
        return None
    return catalog.load_bicycle(name, RIDER)


def ride(name, settings=None):
    """Return the row of one bicycle (a dict; None values where it does not apply)."""
    parameters = ridden(name)
    row = {'bicycle': name, 'rider': None if parameters is None else (
        parameters.rider or "its own (the paper's split)")}
    if parameters is None:
        return row
    settings = settings or config.load(paths.config_file('controller.yaml'))
    locked = Bicycle(parameters, rigid_rider=True)
    row.update(linear.stability_speeds(lambda v: linear.lateral_eigenvalues(locked, v)))
    model = Bicycle(parameters)
    try:
        gains = design_lqr(linear.linearize(model, settings['design_speed']),
                           settings['output_weights'], settings['input_weights'])
        controller, envelope = designs.designed(model, settings)
    except (DesignError, stability.EnvelopeError) as error:
        row['held'] = str(error)
        return row
    row.update(poles=sorted(gains.closed_loop_eigenvalues, key=lambda z: (z.real, z.imag)),
               envelope=(envelope.speed_low, envelope.speed_high), held=None)
    play = scenarios.load(paths.config_file('scenarios/paper.yaml'), parameters['rR'])
    shaping = references.References(settings, parameters['rR'], envelope)
    run = sim.closed_loop(model, controller, play, settings['rate'], shaping=shaping)
    figures = tracking.of_run(run)
    row.update(fell=run.fallen, fall_time=run.fall_time,
               rms_yaw_rate_error=figures.rms_yaw_rate_error,
               peak_torques=(figures.peak_rider_lean_torque, figures.peak_rear_wheel_torque))
    return row


def _speed(value):
    return '> 10' if value is None else f'{value:.3f}'


def _poles(poles):
    parts = []
    for z in poles:
        if z.imag < -1e-9:
            continue
        parts.append(f'{z.real:.2f} ± {z.imag:.2f}j' if z.imag > 1e-9 else f'{z.real:.2f}')
    return ', '.join(parts)


def markdown_row(row):
    """Return one row of the table."""
    if row['rider'] is None:
        return (f'| {row["bicycle"]} | (none: its measurements lack the seat and handlebar '
                'geometry that seats a rider) | | | | | | | |')
    head = (f'| {row["bicycle"]} | {row["rider"]} | {_speed(row["weave"])} | '
            f'{_speed(row["capsize"])} |')
    if row.get('held'):
        return head + f' (the gains cannot hold it: {row["held"]}) | | | | |'
    fell = 'no' if not row['fell'] else f'yes, at {row["fall_time"]:.2f} s'
    low, high = row['envelope']
    return (head + f' {_poles(row["poles"])} | {low:.2f}..{high:.2f} | {fell} | '
            f'{row["rms_yaw_rate_error"]:.4f} | {row["peak_torques"][0]:.1f}, '
            f'{row["peak_torques"][1]:.1f} |')


def table(rows, settings):
    """Return bicycles.md: the table of every bicycle with its caption."""
    lines = [
        '# Every bicycle with Jason', '',
        'Written by `bike-lean bicycles --ride OUT` (bike_lean_ros/analysis/bicycle_table.py). '
        'Each bicycle of `bike-lean bicycles` with Jason on it (yeadon, split at the hips), '
        "the Benchmark with its own rider (the paper's split). Weave and capsize: the "
        'bicycle with the rider locked (a Whipple bicycle), the speeds [m/s] where its '
        "weave stops growing and its capsize starts. Poles: the closed loop of the paper's "
        f"LQR designed from the bicycle's own linearization at {settings['design_speed']:g} "
        'm/s (continuous time, [1/s], one of each conjugate pair). Envelope: the speeds '
        f'[m/s] where those gains hold at {settings["rate"]:g} Hz. The paper\'s scenario: '
        '`bike-lean simulate --bicycle NAME --rider jason --controller lqr` (8 s; RMS '
        'yaw-rate error [rad/s]; peak torques [N m]: rider lean, rear wheel).', '',
        '| bicycle | rider | weave | capsize | closed-loop poles | envelope | fell | RMS '
        'yaw-rate error | peak torques |',
        '| --- | --- | --- | --- | --- | --- | --- | --- | --- |',
    ]
    lines += [markdown_row(row) for row in rows]
    return '\n'.join(lines) + '\n'


def eigenvalue_figure(path):
    """Draw the lateral eigenvalues of the ten bicycles alone against speed."""
    import numpy as np
    from bike_lean_ros.analysis.plotting import pyplot
    plt = pyplot()
    speeds = np.linspace(SPEEDS[0], SPEEDS[1], 201)
    figure, axes = plt.subplots(2, 5, figsize=(17, 7), sharex=True, sharey=True)
    for ax, name in zip(axes.flat, catalog.bicycle_names()):
        locked = Bicycle(catalog.load_bicycle(name), rigid_rider=True)
        values = np.array([linear.lateral_eigenvalues(locked, v) for v in speeds])
        ax.plot(speeds, values.real, '.', color='tab:blue', markersize=1.5)
        imaginary = np.where(np.abs(values.imag) > 1e-9, np.abs(values.imag), np.nan)
        ax.plot(speeds, imaginary, '.', color='tab:orange', markersize=1.5)
        critical = linear.stability_speeds(lambda v: linear.lateral_eigenvalues(locked, v))
        if critical['weave'] is not None:
            ax.axvspan(critical['weave'], critical['capsize'] or SPEEDS[1], color='tab:green',
                       alpha=0.15, lw=0)
        ax.axhline(0.0, color='k', lw=0.6)
        ax.set_title(name.capitalize() + (' (with its rider)' if name == 'benchmark' else ''))
        ax.set_ylim(-12, 12)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel('speed [m/s]')
    for ax in axes[:, 0]:
        ax.set_ylabel('eigenvalue [1/s]')
    figure.suptitle('The bicycles of BicycleParameters alone, rider locked: real parts (blue), '
                    '|imaginary parts| (orange), self-stable speeds shaded')
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


def write(out_dir):
    """Write bicycles.md and the figure into `out_dir`; return the rows and the paths."""
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    settings = config.load(paths.config_file('controller.yaml'))
    rows = [ride(name, settings) for name in catalog.bicycle_names()]
    (out / TABLE).write_text(table(rows, settings))
    eigenvalue_figure(out / FIGURE)
    return rows, [out / TABLE, out / FIGURE]


def unheld(rows):
    """Return the bicycles whose closed loop fell or whose gains cannot hold them."""
    return [row['bicycle'] for row in rows
            if row['rider'] is not None and (row.get('held') or row.get('fell'))]
