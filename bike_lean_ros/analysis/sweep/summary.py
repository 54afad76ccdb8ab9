"""
A sweep's summary.md: what ran, the upright fractions, the upright speed bands, failures.

Every number is of the rows in DIR/sweep.csv of this spec's points (a resumed sweep's
included); the run's own wall times only in the line that says what ran.
"""

from bike_lean_ros.analysis.sweep.heatmaps import FIGURES
from bike_lean_ros.analysis.sweep.rows import CSV_NAME
from bike_lean_ros.analysis.sweep.table import cells, fraction, panels

SUMMARY_NAME = 'summary.md'
ERRORS_SHOWN = 10


def summary_markdown(spec, data, new, seconds, workers_text, settings):
    """Return summary.md: what ran, upright fractions, the upright speed bands, failures."""
    lines = [f'# Sweep: {spec.source}', '']
    if spec.description:
        lines += [' '.join(spec.description.split()), '']
    return '\n'.join(lines + _what_ran(spec, data, new, seconds, workers_text, settings)
                     + _upright_table(data) + _band_table(data) + _errors(data)
                     + _figures())


def _what_ran(spec, data, new, seconds, workers_text, settings):
    """Return the lines of what ran: points, runs, each run's loop, uncertainty, failures."""
    import numpy as np
    total = len(data['point'])
    errors = [e for e in data['error'] if e]
    exceptions = int(np.sum(~np.isfinite(data['upright'])))
    run_times = data['run_time [s]'][np.isfinite(data['run_time [s]'])]
    return [
        f'- points: {len(spec.points)} in the spec, {total} rows here; {len(new)} run in this '
        f'invocation ({workers_text}) in {seconds:.1f} s'
        + (f', {len(new) / seconds:.2f} runs/s' if new and seconds > 0 else ''),
        f'- each run: `sim.closed_loop` at {settings["rate"]:g} Hz, '
        + ("the scenario's duration" if spec.duration is None else f'{spec.duration:g} s')
        + '; controller designed on the nominal bicycle, uncertainty in the plant only'
        + (f'; run time median {np.median(run_times):.3f} s' if len(run_times) else ''),
        '- uncertainty (uniform, relative): '
        + (', '.join(f'{k} +-{100 * v:g} %' for k, v in spec.uncertainties.items())
           or 'none'),
        f'- failed points (an exception, no result): {exceptions}; rows with an error '
        f'string (including integration failures, counted as falls): {len(errors)}']


def _upright_table(data):
    """Return the table of upright fractions, one row per (mode, scenario)."""
    import numpy as np
    lines = [
        '', '## Upright fraction', '',
        '| mode | scenario | runs | upright | fraction | yaw-rate error RMS, median of '
        'upright [rad/s] | peak rider lean torque, max of upright [N m] |',
        '| --- | --- | --- | --- | --- | --- | --- |']
    upright = data['upright']
    rms = data['yaw_rate_error_rms [rad/s]']
    peak = data['peak_rider_lean_torque [N m]']
    for mode, scenario, mask in panels(data):
        share, n = fraction(upright[mask])
        ok = mask & (upright == 1)
        lines.append(f'| {mode} | {scenario} | {n} | {int(np.sum(ok))} | {share:.3f} | '
                     + (f'{np.median(rms[ok]):.4g} | {np.max(peak[ok]):.4g} |' if ok.any()
                        else '- | - |'))
    return lines


def _band_table(data):
    """Return the table of the speed bands where every run of a design stayed upright."""
    import numpy as np
    lines = ['', '## Where every run stayed upright', '',
             "Operating speeds (of the sweep's values) at which every run of a design "
             'stayed upright, lowest to highest; "gaps" lists the speeds inside that '
             'band where one fell.', '',
             '| mode | scenario | design speed [m/s] | upright speeds [m/s] | gaps |',
             '| --- | --- | --- | --- | --- |']
    upright = data['upright']
    for mode, scenario, mask in panels(data):
        speeds, designs, grid, counts = cells(data, mask, lambda rows: float(
            np.all(upright[rows] == 1)))
        for d, design in enumerate(designs):
            good = [s for s in range(len(speeds)) if counts[d, s] and grid[d, s] == 1.0]
            if not counts[d].any():
                continue
            design_text = 'schedule' if not np.isfinite(design) else f'{design:g}'
            if not good:
                lines.append(f'| {mode} | {scenario} | {design_text} | none | |')
                continue
            gaps = [f'{speeds[s]:g}' for s in range(good[0], good[-1] + 1)
                    if counts[d, s] and grid[d, s] != 1.0]
            lines.append(f'| {mode} | {scenario} | {design_text} | {speeds[good[0]]:g} .. '
                         f'{speeds[good[-1]]:g} | {", ".join(gaps)} |')
    return lines


def _errors(data):
    """Return the first ERRORS_SHOWN errors of the rows, one a point (none: no lines)."""
    if not any(data['error']):
        return []
    shown = {}
    for key, error in zip(data['point'], data['error']):
        if error and len(shown) < ERRORS_SHOWN:
            shown[key] = error
    return ['', f'## Errors (first {ERRORS_SHOWN})', ''] + [
        f'- point {k}: {e}' for k, e in shown.items()]


def _figures():
    """Return the closing lines: the figures and the CSV."""
    return ['', '## Figures', '', f'![upright fraction]({FIGURES[0]})', '',
            f'![yaw-rate error]({FIGURES[1]})', '',
            f'Rows: [{CSV_NAME}]({CSV_NAME}) (one a point; the inputs, upright 1/0, fall '
            "time, tracking figures, peak torques, the run's own wall time, the error).",
            '']
