"""
The paper's Figures 5-7 and the two figures past it (controllers, gain scheduling).

Figures 3 and 4 are `run_figures`' (one drawing for a simulated run and a bag). Each
function here writes one PNG of what the analysis or the runs give; benchmark signs.
"""

from bike_lean_ros.analysis.figures.linear_analysis import frequency_response
from bike_lean_ros.analysis.figures.paper import DESIGN_SPEED, fmt, FREQUENCIES, \
    LONG_DURATION, REAL_TOLERANCE, SPEEDS
from bike_lean_ros.analysis.plotting import save
from bike_lean_ros.analysis.run_figures import axis_label
import numpy as np


def _figure(plt, rows, height=3.2):
    """Return a figure of `rows` panels one above the other, sharing the time axis."""
    fig, axes = plt.subplots(rows, 1, figsize=(8.0, height * rows), sharex=True,
                             squeeze=False)
    return fig, axes[:, 0]


def plot_fig5(plt, tf, path):
    """Write Figure 5: the poles and zeros of `tf`, all of them and a zoom on the RHP."""
    poles, zeros = tf['poles'], tf['zeros']
    fig, (wide, zoom) = plt.subplots(1, 2, figsize=(11.0, 4.8),
                                     gridspec_kw={'width_ratios': [1.1, 1.0]})
    for ax, size in ((wide, 9), (zoom, 9)):
        ax.plot(poles.real, poles.imag, 'x', color='C3', ms=size, mew=2, label='poles')
        ax.plot(zeros.real, zeros.imag, 'o', mfc='none', color='C0', ms=size, mew=2,
                label='zeros')
        ax.axvline(0.0, color='k', lw=0.8)
        ax.axhline(0.0, color='0.6', lw=0.8)
        ax.grid(alpha=0.3)
        ax.set_xlabel('real part [1/s]')
        ax.set_ylim(-10.0, 10.0)
    far = zeros.real.min()
    right = max(zeros.real.max(), poles.real.max())
    wide.set_xlim(far - 8.0, right + 8.0)
    wide.set_ylabel('imaginary part [1/s]')
    wide.set_title('all poles and zeros', fontsize=10)
    wide.annotate(f'zero at {fmt(far, 2)}', xy=(far, 0.0), xytext=(far + 3.0, 4.0),
                  arrowprops={'arrowstyle': '->'}, fontsize=9)
    wide.legend(loc='lower left')
    near = [v.real for v in np.concatenate([poles, zeros]) if v.real > far]
    low = min(-5.0, min(v for v in near if v > -10.0) - 1.0)
    zoom.set_xlim(low, right + 2.0)
    zoom.axvspan(0.0, right + 2.0, color='C3', alpha=0.06, lw=0)
    zoom.set_title(f'zoom: {fmt(low, 0)} to {fmt(right + 2.0, 0)} (shaded: right half plane)',
                   fontsize=10)
    marks = [(z, 'zero', 1.2) for z in zeros] + [(p, 'pole', -1.6) for p in poles]
    for value, kind, dy in marks:
        if value.real > 0 and abs(value.imag) <= REAL_TOLERANCE:
            zoom.annotate(f'{kind} {fmt(value.real, 3)}', (value.real, 0.0),
                          xytext=(value.real, dy), ha='center', fontsize=8)
    fig.suptitle(f'Figure 5: poles and zeros of rider lean torque -> yaw rate at '
                 f'{DESIGN_SPEED:g} m/s', fontsize=11)
    save(fig, path)


def plot_fig6(plt, tf, path):
    """Write Figure 6, the Bode plot of `tf`; return its magnitude [dB] and phase [deg]."""
    response = frequency_response(tf['A'], tf['B'], tf['C'], FREQUENCIES)
    magnitude = 20.0 * np.log10(np.abs(response))
    phase = np.degrees(np.unwrap(np.angle(response)))
    fig, (top, bottom) = _figure(plt, 2)
    top.semilogx(FREQUENCIES, magnitude)
    top.set_ylabel('magnitude [dB]\n(rad/s per N m)')
    top.set_title(f'Figure 6: Bode plot of rider lean torque -> yaw rate at '
                  f'{DESIGN_SPEED:g} m/s', fontsize=10)
    bottom.semilogx(FREQUENCIES, phase)
    bottom.set_ylabel('phase [deg]')
    bottom.set_xlabel('frequency [rad/s]')
    for ax in (top, bottom):
        ax.grid(alpha=0.3, which='both')
    bottom.set_xlim(FREQUENCIES[0], FREQUENCIES[-1])
    save(fig, path)
    return magnitude, phase


STYLE = {
    'weave': {'color': 'C0', 'marker': 'o'},
    'capsize': {'color': 'C1', 'marker': 'o'},
    'capsize, mixed': {'color': 'C1', 'marker': 'o', 'mfc': 'none'},
    'castor': {'color': 'C2', 'marker': 'o'},
    'rider': {'color': 'C3', 'marker': 'o'},
    'mixed': {'color': '0.5', 'marker': 'o', 'mfc': 'none'},
}
LEGEND = {
    'weave': 'weave (complex pair)',
    'capsize': 'capsize',
    'capsize, mixed': 'capsize branch, mostly rider lean',
    'castor': 'castor',
    'rider': 'rider pair (rider lean)',
    'mixed': 'mixed modes (no clear label)',
}


def plot_fig7(plt, analysis, path):
    """Write Figure 7: the eigenvalues over speed, by mode, and the critical speeds."""
    fig, (top, bottom) = _figure(plt, 2, height=3.6)
    points = {label: ([], [], []) for label in STYLE}
    for v, values, labels, _ in analysis['sweep']:
        for value, label in zip(values, labels):
            points[label][0].append(v)
            points[label][1].append(value.real)
            points[label][2].append(value.imag)
    for label, (v, re, im) in points.items():
        if not v:
            continue
        style = dict(STYLE[label], ls='none', ms=2.5)
        top.plot(v, re, label=LEGEND[label], **style)
        bottom.plot(v, im, **style)
    critical = analysis['critical_leaning']
    for ax in (top, bottom):
        ax.axhline(0.0, color='k', lw=0.8)
        ax.grid(alpha=0.3)
        for name, ls in (('weave', '--'), ('capsize', ':')):
            ax.axvline(critical[name], color='k', ls=ls, lw=1.0)
    top.text(critical['weave'] - 0.1, 12.0, f'weave speed\n{fmt(critical["weave"], 2)} m/s',
             ha='right', va='top', fontsize=8)
    top.text(critical['capsize'] + 0.1, 12.0,
             f'capsize speed\n{fmt(critical["capsize"], 2)} m/s', ha='left', va='top',
             fontsize=8)
    top.set_ylim(-28.0, 13.0)
    top.set_ylabel('real part [1/s]')
    top.set_title('Figure 7: eigenvalues of the leaning-rider bicycle (rear wheel rate, '
                  'a zero, left out)', fontsize=10)
    top.legend(loc='lower left', fontsize=8, ncol=2, markerscale=2.5)
    bottom.set_ylabel('imaginary part [1/s]')
    bottom.set_xlabel('forward speed [m/s]')
    bottom.set_xlim(SPEEDS[0], SPEEDS[-1])
    save(fig, path)


def plot_controllers(plt, runs, actuator, path):
    """Write fig_controllers: lqr, lqi and lqr with actuator limits on the paper scenario."""
    fig, (top, bottom) = _figure(plt, 2)
    ref = runs['lqr']
    top.plot(ref.column('time'), ref.column('yaw_rate_ref'), 'k--', lw=1.0,
             label='reference')
    for key, label, style in (
            ('lqr', 'lqr (the paper)', {'lw': 4.0, 'alpha': 0.45}),
            ('lqi', 'lqi (integral action)', {'lw': 1.5}),
            ('lqr_actuator', f'lqr with {actuator}', {'lw': 1.5, 'ls': '--'})):
        run = runs[key]
        top.plot(run.column('time'), run.column('yaw_rate'), label=label, **style)
        bottom.plot(run.column('time'), run.column('rider_lean_torque'), label=label,
                    **style)
    top.set_ylabel(axis_label('yaw_rate'))
    top.set_title('Controllers on the paper scenario, extended to '
                  f'{LONG_DURATION:g} s', fontsize=10)
    top.legend(loc='lower right', fontsize=8)
    bottom.set_ylabel(axis_label('rider_lean_torque'))
    bottom.set_xlabel('time [s]')
    bottom.legend(loc='upper right', fontsize=8)
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    save(fig, path)


def plot_scheduled(plt, runs, radius, duration, description, path):
    """Write fig_scheduled: fixed 7 m/s gains against the schedule on a speed change."""
    fig, (top, bottom) = _figure(plt, 2)
    ref = runs['scheduled']
    top.plot(ref.column('time'), ref.column('yaw_rate_ref'), 'k--', lw=1.0,
             label='reference')
    bottom.plot(ref.column('time'), -radius * ref.column('rear_wheel_rate_ref'),
                'k--', lw=1.0, label='reference')
    for key, label in (('fixed', f'lqr, fixed gains of {DESIGN_SPEED:g} m/s'),
                       ('scheduled', 'scheduled lqr')):
        run = runs[key]
        t = run.column('time')
        line, = top.plot(t, run.column('yaw_rate'), label=label)
        bottom.plot(t, run.column('speed'), label=label, color=line.get_color())
        if run.fallen:
            for ax, name in ((top, 'yaw_rate'), (bottom, 'speed')):
                ax.plot(t[-1], run.column(name)[-1], 'x', ms=10, mew=2,
                        color=line.get_color())
            top.annotate(f'fell at {fmt(run.fall_time, 2)} s', (t[-1], run.column(
                'yaw_rate')[-1]), xytext=(10, 0), textcoords='offset points', fontsize=8)
    top.set_ylabel(axis_label('yaw_rate'))
    top.set_title(f'Speed change, {description}: fixed against scheduled gains',
                  fontsize=10)
    top.legend(loc='lower right', fontsize=8)
    bottom.set_ylabel(axis_label('speed'))
    bottom.set_xlabel('time [s]')
    bottom.set_xlim(0.0, duration)
    bottom.legend(loc='lower right', fontsize=8)
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    save(fig, path)
