"""
`bike-lean steer-report`: what the steer torque changes, as figures and tables.

Writes into --out: `zeros.png` and `zeros.md` (the transmission zeros to yaw rate of each
input set over 1..10 m/s, `zeros.py`), `steer_modes.png` (the paper's scenario under lqr,
lean_steer and steer: yaw rate, torques, rider lean) and `steer_modes.md` (the table of
settling time, peak torques, peak rider lean, the wrong-way yaw rate and final errors);
with --paths also `paths.png` and `paths.md`: the ground track of each mode on each path
of config/paths against the path, and the cross-track figures.
Benchmark signs: a positive yaw rate turns right.
"""

from dataclasses import dataclass

from bike_lean_ros.core import paths

MODES = ('lqr', 'lean_steer', 'steer')
SPEEDS = tuple(float(v) for v in range(1, 11))
SETTLING_BAND = 0.02      # of the step: the settling time is the last exit from this band


@dataclass
class ModeFigures:
    """The figures of one mode on a step scenario."""

    mode: str
    fallen: bool
    settling_time: float       # [s] after the step: last time |yaw rate error| > 2 % step
    #                            (inf: still outside at the end)
    wrong_way: float           # largest yaw rate against the step after it, / step
    peak_torques: tuple        # [N m] rider lean, rear wheel, steer
    peak_rider_lean: float     # [rad]
    final_yaw_rate_error: float       # [rad/s]
    final_rear_wheel_rate_error: float  # [rad/s]


def figures_of_run(mode, run, step_time, step):
    """Return the ModeFigures of a `sim.Run` with a yaw-rate step `step` at `step_time`."""
    import numpy as np

    from bike_lean_ros.core import names
    time = run.column('time')
    error = run.column('yaw_rate') - run.column('yaw_rate_ref')
    after = time >= step_time
    outside = np.nonzero(after & (np.abs(error) > SETTLING_BAND * abs(step)))[0]
    settling = (time[outside[-1]] - step_time) if len(outside) else 0.0
    if len(outside) and outside[-1] == len(time) - 1:
        settling = float('inf')    # still outside the band at the end of the run
    against = -np.sign(step) * run.column('yaw_rate')[after]
    return ModeFigures(
        mode, run.fallen, float(settling), float(max(0.0, against.max()) / abs(step)),
        tuple(float(np.abs(run.column(n)).max()) for n in names.ALL_INPUTS),
        float(np.abs(run.column('rider_lean')).max()), float(error[-1]),
        float(run.column('rear_wheel_rate')[-1] - run.column('rear_wheel_rate_ref')[-1]))


def comparison_markdown(rows):
    """Return the Markdown table of ModeFigures rows."""
    lines = ['| mode | fell | settling (2 %) [s] | wrong-way yaw rate [% of step] | peak '
             'rider lean / rear wheel / steer torque [N m] | peak rider lean [rad] | final '
             'yaw-rate error [rad/s] | final wheel-rate error [rad/s] |',
             '| --- | --- | --- | --- | --- | --- | --- | --- |']
    for r in rows:
        settled = (f'{r.settling_time:.3f}' if r.settling_time != float('inf')
                   else 'not within the run')
        lines.append(f'| {r.mode} | {"yes" if r.fallen else "no"} | {settled} | '
                     f'{100 * r.wrong_way:.3f} | '
                     + ' / '.join(f'{t:.2f}' for t in r.peak_torques)
                     + f' | {r.peak_rider_lean:.4f} | {r.final_yaw_rate_error:.2e} | '
                     f'{r.final_rear_wheel_rate_error:.2e} |')
    return '\n'.join(lines) + '\n'


def _zeros_figure(table, path):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from bike_lean_ros.control import zeros
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), sharex=True, sharey=True)
    for ax, (key, entries) in zip(axes, table.items()):
        for entry in entries:
            values = entry.zeros[(entry.zeros.real > -30)]
            for z in values:
                rhp = z.real > 1e-9
                ax.plot(entry.speed, z.real, 'o' if abs(z.imag) < 1e-9 else 'x',
                        color='tab:red' if rhp else 'tab:blue', ms=5)
        ax.axhline(0.0, color='k', lw=0.8)
        ax.set_title(f'{key}: {", ".join(zeros.INPUT_SETS[key])}', fontsize=10)
        ax.set_xlabel('speed [m/s]')
        ax.set_xlim(0.5, 10.5)
        ax.set_ylim(-30.0, 22.0)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel('real part of the zero [1/s] (below -30 /s not shown)')
    axes[2].text(0.5, 0.8, 'no right half plane zero at any speed:\nthe one zero is -v/c '
                 '(-12.5 /s at 1 m/s,\n-125 /s at 10 m/s)', transform=axes[2].transAxes,
                 ha='center', fontsize=9)
    fig.suptitle('Transmission zeros to yaw rate (red: right half plane; o real, x complex)')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _modes_figure(runs, path, step_time):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(12, 7), sharex=True)
    colors = {'lqr': 'tab:blue', 'lean_steer': 'tab:green', 'steer': 'tab:orange'}
    for mode, run in runs.items():
        t = run.column('time')
        c = colors[mode]
        axes[0, 0].plot(t, run.column('yaw_rate'), color=c, label=mode)
        axes[0, 1].plot(t, run.column('rider_lean_torque'), color=c, label=mode)
        axes[1, 0].plot(t, run.column('steer_torque'), color=c, label=mode)
        axes[1, 1].plot(t, run.column('rider_lean'), color=c, label=mode)
    axes[0, 0].plot(t, run.column('yaw_rate_ref'), 'k--', lw=1, label='reference')
    titles = ('yaw rate [rad/s] (positive: right)', 'rider lean torque [N m]',
              'steer torque [N m]', 'rider lean [rad]')
    for ax, title in zip(axes.flat, titles):
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
        ax.axvline(step_time, color='0.6', lw=0.8)
        ax.legend(fontsize=8)
    for ax in axes[1]:
        ax.set_xlabel('time [s]')
    fig.suptitle("The paper's scenario (yaw-rate step 0.2 rad/s at 1 s) under each mode")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


PATH_FILES = ('circle', 'figure_eight', 'double_lane_change')


def path_runs(model, settings, rate):
    """Follow each path of config/paths under each mode: {(path, mode): PathRun}."""
    from bike_lean_ros.control import config, modes, path, path_following
    from bike_lean_ros.sim import path_loop
    runs = {}
    for name in PATH_FILES:
        followed = path.load(paths.config_file(f'paths/{name}.yaml'))
        changed = config.validate(dict(settings, design_speed=followed.speed,
                                       reference_model=False))
        for mode in MODES:
            follower = path_following.PathFollower(followed, model.parameters['rR'],
                                                   1.0 / rate, mode)
            runs[name, mode] = path_loop.closed_loop(
                model, modes.build(model, changed, mode), follower, rate)
    return runs


def paths_markdown(runs):
    """Return the Markdown table of the path runs."""
    lines = ['| path | mode | completed | RMS cross-track [m] | max cross-track [m] | '
             'completion time [s] |', '| --- | --- | --- | --- | --- | --- |']
    for (name, mode), result in runs.items():
        summary = result.summary()
        fell = (f'no: fell at {result.run.fall_time:.2f} s' if result.run.fallen else 'yes')
        done = summary['completion_time']
        lines.append(f'| {name} | {mode} | {fell} | {summary["rms_cross_track_error"]:.3f} | '
                     f'{summary["max_cross_track_error"]:.3f} | '
                     f'{"-" if done is None else f"{done:.2f}"} |')
    return '\n'.join(lines) + '\n'


def _paths_figure(runs, path):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    import numpy as np

    from bike_lean_ros.control import path as path_files
    colors = {'lqr': 'tab:blue', 'lean_steer': 'tab:green', 'steer': 'tab:orange'}
    fig, axes = plt.subplots(1, len(PATH_FILES), figsize=(16, 5.6))
    for ax, name in zip(axes, PATH_FILES):
        followed = path_files.load(paths.config_file(f'paths/{name}.yaml'))
        # Benchmark axes (y right) drawn as seen from above: x to the right, y down.
        ax.plot(followed.x, followed.y, 'k-', lw=3, alpha=0.25, label='path')
        for mode in MODES:
            result = runs[name, mode]
            summary = result.summary()
            label = (f'{mode}: fell at {result.run.fall_time:.1f} s' if result.run.fallen
                     else f'{mode}: RMS {summary["rms_cross_track_error"]:.3f} m')
            ax.plot(result.run.column('x'), result.run.column('y'), color=colors[mode],
                    lw=1.2, label=label)
            if result.run.fallen:
                ax.plot(result.run.column('x')[-1], result.run.column('y')[-1], 'x',
                        color=colors[mode], ms=10, mew=2)
        lateral = float(np.ptp(followed.y))
        if lateral > 0.2 * float(np.ptp(followed.x)):
            ax.set_aspect('equal', adjustable='datalim')
            title = f'{name} at {followed.speed:g} m/s'
        else:    # a lane change: 3.5 m over 130 m, drawn with y stretched
            ax.set_ylim(followed.y.min() - 1.5, followed.y.max() + 1.5)
            title = f'{name} at {followed.speed:g} m/s (y stretched)'
        ax.invert_yaxis()
        ax.set_title(title, fontsize=10)
        ax.set_xlabel('x [m] (forward)')
        ax.set_ylabel('y [m] (right, benchmark axes; drawn downwards)')
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc='best')
    fig.suptitle('Ground track against the path (x: where the bicycle fell)')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def cmd_steer_report(args):
    """Write the zeros and the mode comparison (figures and Markdown) into --out."""
    import os

    from bike_lean_ros import sim
    from bike_lean_ros.control import config, modes, scenario, zeros
    from bike_lean_ros.model.bicycle import Bicycle
    from bike_lean_ros.model.parameters import BicycleParameters
    parameters = BicycleParameters.from_yaml(args.params)
    settings = config.load(args.controller_config)
    play = scenario.load(paths.config_file('scenarios/paper.yaml'), parameters['rR'])
    model = Bicycle(parameters)
    table = zeros.table(model, SPEEDS)
    os.makedirs(args.out, exist_ok=True)      # checked by the command line, made here
    with open(os.path.join(args.out, 'zeros.md'), 'w', encoding='utf-8') as f:
        f.write(zeros.markdown(table))
    _zeros_figure(table, os.path.join(args.out, 'zeros.png'))
    runs, rows = {}, []
    steps = play.steps
    step_time, step = steps[1][0], steps[1][1] - steps[0][1]
    for mode in MODES:
        runs[mode] = sim.closed_loop(model, modes.build(model, settings, mode), play,
                                     settings['rate'])
        rows.append(figures_of_run(mode, runs[mode], step_time, step))
    with open(os.path.join(args.out, 'steer_modes.md'), 'w', encoding='utf-8') as f:
        f.write(comparison_markdown(rows))
    _modes_figure(runs, os.path.join(args.out, 'steer_modes.png'), step_time)
    print(comparison_markdown(rows), end='')
    written = 'zeros.png, zeros.md, steer_modes.png, steer_modes.md'
    if args.paths:
        followed = path_runs(model, settings, settings['rate'])
        with open(os.path.join(args.out, 'paths.md'), 'w', encoding='utf-8') as f:
            f.write(paths_markdown(followed))
        _paths_figure(followed, os.path.join(args.out, 'paths.png'))
        print(paths_markdown(followed), end='')
        written += ', paths.png, paths.md'
    print(f'wrote {written} in {args.out}')
    return 0
