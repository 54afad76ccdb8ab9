"""
Figures 3-7 of Peterson & Hubbard 2008, two figures past the paper, and a Markdown summary.

`write_figures(out_dir)` runs the linear analysis and the closed-loop simulations of the
ROS-free library and writes, into `out_dir`:

- fig3_yaw_rate_and_wheel_rate.png: the paper scenario (lqr), yaw rate and rear wheel rate;
- fig4_torques_and_angles.png: the same run, both torques and the lean, steer and rider
  lean angles;
- fig5_pole_zero.png: poles and zeros of tau_phi_r -> yaw rate at 7 m/s;
- fig6_bode.png: the frequency response of that transfer function;
- fig7_eigenvalues_vs_speed.png: the eigenvalues of the leaning-rider model over speed;
- fig_controllers.png: lqr, lqi and lqr with actuator limits on the paper scenario, 20 s;
- fig_scheduled.png: fixed 7 m/s gains against gain scheduling on scenarios/speed_change;
- summary.md: the measured numbers beside the paper's;
- fig_turn_still.png: a still of `bike-lean animate` of the paper's run at 8 s.

Every number in the summary is computed in the run; the paper's numbers are the decoded
values of test/data/peterson_hubbard_2008.json (PAPER below). Benchmark signs and
SI units throughout: x forward, y right, z down, a positive yaw rate turns right.
"""

import math
import pathlib

from bike_lean_ros import sim
from bike_lean_ros.control import config, modes
from bike_lean_ros.control import scenario as scenarios
from bike_lean_ros.core import names, paths
from bike_lean_ros.core.errors import BadInput
from bike_lean_ros.model import linear
from bike_lean_ros.model.bicycle import Bicycle
from bike_lean_ros.model.parameters import BicycleParameters
import numpy as np

# The paper's numbers as printed and as decoded (test/data/peterson_hubbard_2008.json:
# its PDF extraction lost every digit 0 and every minus sign), and the benchmark's critical
# speeds (Meijaard et al. 2007, test/data/whipple_benchmark.json).
PAPER = {
    # Eqn 13: the non-zero magnitudes of K's tau_phi_r row, state order of names.STATES
    # without rear_wheel_rate; then K's tau_theta_r entry on rear_wheel_rate.
    'K': (
        (('rider_lean_torque', 'lean'), '185.2', 185.2),
        (('rider_lean_torque', 'steer'), '95.9', 95.9),
        (('rider_lean_torque', 'rider_lean'), '12.4', 120.4),
        (('rider_lean_torque', 'lean_rate'), '5.8', 5.8),
        (('rider_lean_torque', 'steer_rate'), '7.9', 7.9),
        (('rider_lean_torque', 'rider_lean_rate'), '34.8', 34.8),
        (('rear_wheel_torque', 'rear_wheel_rate'), '1.', 10.0),
    ),
    # Eqn 14: N[rider_lean_torque, yaw_rate]; Eqn 15: F's yaw-rate column and wheel entry.
    'N': ((('rider_lean_torque', 'yaw_rate'), '1.87', 10.87),),
    'F': (
        (('lean', 'yaw_rate'), '.734', 0.734),
        (('steer', 'yaw_rate'), '.153', 0.153),
        (('rider_lean', 'yaw_rate'), '.262', 0.262),
        (('rear_wheel_rate', 'rear_wheel_rate'), '1', 1.0),
    ),
    'critical_speeds_leaning': {'weave': ('4.53', 4.53), 'capsize': ('6.4', 6.04)},
    'critical_speeds_meijaard': {'weave': 4.2923825363, 'capsize': 6.0242620154},
}

DESIGN_SPEED = 7.0          # [m/s], the paper's linearization speed
LONG_DURATION = 20.0        # [s], the paper scenario extended for the steady state
PAPER_DURATION = 8.0        # [s], Figures 3-4
SPEEDS = np.linspace(0.0, 10.0, 201)   # [m/s], Figure 7
FREQUENCIES = np.logspace(-3.0, 3.0, 1201)  # [rad/s], Figure 6
REAL_TOLERANCE = 1e-9       # |imaginary part| below which an eigenvalue counts as real
SIGN_TOLERANCE = 1e-4       # [rad/s or rad], smaller values do not start a new sign lobe
RIDER_DOMINATED = 0.9       # rider_lean share of an eigenvector's angles for the rider pair
MIXED = 0.5                 # a capsize eigenvector with a larger rider_lean share is mixed

# The states of the lateral A of linear.lean_torque_to_yaw_rate (the wheel rate removed).
LATERAL = tuple(n for n in names.STATES if n != 'rear_wheel_rate')

FILES = (
    'fig3_yaw_rate_and_wheel_rate.png', 'fig4_torques_and_angles.png', 'fig5_pole_zero.png',
    'fig6_bode.png', 'fig7_eigenvalues_vs_speed.png', 'fig_controllers.png',
    'fig_scheduled.png', 'summary.md', 'fig_turn_still.png',
)
TABLE_HEADINGS = (
    '## 1. Gains at 7 m/s',
    '## 2. Critical speeds',
    '## 3. Right-half-plane zeros and poles at 7 m/s',
    '## 4. Closed loop on the paper scenario',
    '## 5. Peak torques without and with actuator limits',
    '## 6. Speed change: fixed gains against gain scheduling',
)


class FiguresError(BadInput):
    """An option of write_figures that cannot be used; the message says why."""


def fmt(value, digits=4):
    """Format a number as it appears in summary.md (fixed point, `digits` decimals)."""
    return f'{value:.{digits}f}'


def fmt_error(value):
    """Format an error as it appears in summary.md (three significant digits, exponent)."""
    return f'{value:.3e}'


def _fmt_complex(value, digits=4):
    if abs(value.imag) <= REAL_TOLERANCE:
        return fmt(value.real, digits)
    return f'{fmt(value.real, digits)} {"+-"[value.imag < 0]} {fmt(abs(value.imag), digits)}j'


def _settings(base, rate, **overrides):
    values = dict(base)
    values.update(rate=rate, **overrides)
    return config.validate(values)


def _run(model, settings, mode, scenario, rate):
    return sim.closed_loop(model, modes.build(model, settings, mode), scenario, rate)


def sign_lobes(time, values, start, tolerance=SIGN_TOLERANCE):
    """
    Split a signal after `start` into lobes of one sign.

    Samples with |value| <= tolerance neither start nor end a lobe. Returns a list of
    dicts: sign ('+' or '-'), start and end time [s], peak (the signed extreme) and its time.
    """
    lobes = []
    for t, v in zip(time, values):
        if t < start or abs(v) <= tolerance:
            continue
        sign = '+' if v > 0 else '-'
        if not lobes or lobes[-1]['sign'] != sign:
            lobes.append({'sign': sign, 'start': float(t), 'end': float(t),
                          'peak': float(v), 'peak_time': float(t)})
        lobe = lobes[-1]
        lobe['end'] = float(t)
        if abs(v) > abs(lobe['peak']):
            lobe['peak'], lobe['peak_time'] = float(v), float(t)
    return lobes


def frequency_response(a, b, c, frequencies):
    """Return C (j w I - A)^-1 B at each frequency [rad/s] of a SISO (A, b, c)."""
    identity = np.eye(len(a))
    return np.array([c @ np.linalg.solve(1j * w * identity - a, b.astype(complex))
                     for w in frequencies])


def classify_modes(a):
    """
    Eigenvalues of the lateral A and the mode of each: weave, castor, capsize, rider or mixed.

    The weave is the complex pair; the castor the most negative real eigenvalue; of the
    other three real ones the capsize is the one nearest zero, as in
    linear.critical_speeds ('capsize, mixed' where rider_lean has more than MIXED of its
    eigenvector's angle part), and the other two the rider pair ('mixed' unless rider_lean
    has at least RIDER_DOMINATED of the angles). Without a complex pair (below about
    0.55 m/s) the real modes other than the castor are 'mixed'. Also returns each
    eigenvector's rider_lean share.
    """
    values, vectors = np.linalg.eig(a)
    angles = np.abs(vectors[[LATERAL.index(n) for n in ('lean', 'steer', 'rider_lean')], :])
    share = angles[2] / np.linalg.norm(angles, axis=0)
    labels = ['mixed'] * len(values)
    real = [i for i in range(len(values)) if abs(values[i].imag) <= REAL_TOLERANCE]
    complex_ = [i for i in range(len(values)) if i not in real]
    castor = min(real, key=lambda i: values[i].real)
    labels[castor] = 'castor'
    rest = sorted((i for i in real if i != castor), key=lambda i: abs(values[i]))
    if len(complex_) == 2 and len(rest) == 3:
        for i in complex_:
            labels[i] = 'weave'
        capsize, rider = rest[0], rest[1:]
        labels[capsize] = 'capsize' if share[capsize] <= MIXED else 'capsize, mixed'
        for i in rider:
            labels[i] = 'rider' if share[i] >= RIDER_DOMINATED else 'mixed'
    return values, labels, share


def _model_analysis(model, rigid):
    tf = linear.lean_torque_to_yaw_rate(model, DESIGN_SPEED)
    sweep = []
    for v in SPEEDS:
        entry = linear.lean_torque_to_yaw_rate(model, v)
        values, labels, _ = classify_modes(entry['A'])
        sweep.append((v, values, labels, entry['zeros']))
    rhp_zero_counts = [int(np.sum((z.real > 0) & (np.abs(z.imag) <= REAL_TOLERANCE)))
                       for v, _, _, z in sweep if v > 0]
    return {
        'tf': tf, 'sweep': sweep,
        'critical_rigid': linear.critical_speeds(rigid),
        'critical_leaning': linear.critical_speeds(model),
        'rhp_zero_counts': (min(rhp_zero_counts), max(rhp_zero_counts)),
    }


# --- plots -------------------------------------------------------------------------------

def _figure(plt, rows, height=3.2):
    fig, axes = plt.subplots(rows, 1, figsize=(8.0, height * rows), sharex=True,
                             squeeze=False)
    return fig, axes[:, 0]


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    import matplotlib.pyplot as plt
    plt.close(fig)


def _label(name, text=None):
    return f'{text or name.replace("_", " ")} [{names.UNITS[name]}]'


def _plot_fig3(plt, run, step_time, path):
    t = run.column('time')
    fig, (top, bottom) = _figure(plt, 2)
    top.plot(t, run.column('yaw_rate'), label='yaw rate $\\dot\\psi$')
    top.plot(t, run.column('yaw_rate_ref'), '--', label='reference $\\dot\\psi_{ref}$')
    top.axhline(0.0, color='0.6', lw=0.8)
    top.set_ylabel(_label('yaw_rate'))
    top.set_title('Figure 3: step to a right-hand turn (lqr at 7 m/s); '
                  'yaw rate goes +, -, + (two RHP zeros)', fontsize=10)
    top.legend(loc='lower right')
    bottom.plot(t, run.column('rear_wheel_rate'), label='rear wheel rate $\\dot\\theta_R$')
    bottom.plot(t, run.column('rear_wheel_rate_ref'), '--',
                label='reference $\\dot\\theta_{R,ref}$')
    bottom.set_ylabel(_label('rear_wheel_rate'))
    bottom.set_xlabel('time [s]')
    bottom.legend(loc='upper right')
    bottom.annotate('negative = forward (benchmark signs)', xy=(0.02, 0.08),
                    xycoords='axes fraction', fontsize=8, color='0.3')
    for ax in (top, bottom):
        ax.axvline(step_time, color='0.8', lw=0.8, zorder=0)
        ax.grid(alpha=0.3)
    _save(fig, path)


def _plot_fig4(plt, run, path):
    t = run.column('time')
    fig, (top, bottom) = _figure(plt, 2)
    top.plot(t, run.column('rider_lean_torque'), label='rider lean torque $\\tau_{\\phi r}$')
    top.plot(t, run.column('rear_wheel_torque'), label='rear wheel torque $\\tau_{\\theta r}$')
    top.set_ylabel('torque [N m]')
    top.set_title('Figure 4: torques and angles of the run of Figure 3', fontsize=10)
    top.legend(loc='upper right')
    for name, symbol in (('lean', '\\phi'), ('steer', '\\delta'),
                         ('rider_lean', '\\phi_R')):
        bottom.plot(t, run.column(name), label=f'{name.replace("_", " ")} ${symbol}$')
    bottom.axhline(0.0, color='0.6', lw=0.8)
    bottom.set_ylabel('angle [rad]')
    bottom.set_xlabel('time [s]')
    bottom.legend(loc='upper right')
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    _save(fig, path)


def _plot_fig5(plt, tf, path):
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
    _save(fig, path)


def _plot_fig6(plt, tf, path):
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
    _save(fig, path)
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


def _plot_fig7(plt, analysis, path):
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
    _save(fig, path)


def _plot_controllers(plt, runs, actuator, path):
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
    top.set_ylabel(_label('yaw_rate'))
    top.set_title('Controllers on the paper scenario, extended to '
                  f'{LONG_DURATION:g} s', fontsize=10)
    top.legend(loc='lower right', fontsize=8)
    bottom.set_ylabel(_label('rider_lean_torque'))
    bottom.set_xlabel('time [s]')
    bottom.legend(loc='upper right', fontsize=8)
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    _save(fig, path)


def _plot_scheduled(plt, runs, radius, duration, description, path):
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
    top.set_ylabel(_label('yaw_rate'))
    top.set_title(f'Speed change, {description}: fixed against scheduled gains',
                  fontsize=10)
    top.legend(loc='lower right', fontsize=8)
    bottom.set_ylabel(_label('speed'))
    bottom.set_xlabel('time [s]')
    bottom.set_xlim(0.0, duration)
    bottom.legend(loc='lower right', fontsize=8)
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    _save(fig, path)


# --- measurements ------------------------------------------------------------------------

def _head(run, end):
    """Return the part of a run up to time `end` [s]."""
    fell = run.fallen and run.fall_time <= end
    return sim.Run([row for row in run.rows if row[0] <= end + 1e-9], fell,
                   run.fall_time if fell else None)


def _at(run, name, time):
    t = run.column('time')
    return float(run.column(name)[int(np.argmin(np.abs(t - time)))])


def _until(run, end):
    """Return a boolean mask of the samples with time <= end."""
    return run.column('time') <= end + 1e-9


def _error_at(run, output, time):
    return _at(run, output, time) - _at(run, f'{output}_ref', time)


def _lobes(run, name, start, end, count=3):
    mask = _until(run, end)
    return sign_lobes(run.column('time')[mask], run.column(name)[mask], start)[:count]


def _peaks(run):
    return {name: float(np.max(np.abs(run.column(name)))) for name in names.INPUTS}


def _outcome(run):
    return {'fell': bool(run.fallen),
            'fall_time': None if run.fall_time is None else float(run.fall_time)}


def _complex_list(values):
    return [[float(v.real), float(v.imag)] for v in values]


def _real_rhp(values):
    return sorted(float(v.real) for v in values
                  if v.real > 0 and abs(v.imag) <= REAL_TOLERANCE)


def _measure(analysis, gains, paper_runs, step_time, change_runs, change_step):
    tf = analysis['tf']
    lqr, lqi, limited = paper_runs['lqr'], paper_runs['lqi'], paper_runs['lqr_actuator']
    end = PAPER_DURATION
    paper = {
        'wheel_rate_error_8s': _error_at(lqr, 'rear_wheel_rate', end),
        'yaw_rate_error_lqr_8s': _error_at(lqr, 'yaw_rate', end),
        'yaw_rate_error_lqr_20s': _error_at(lqr, 'yaw_rate', LONG_DURATION),
        'yaw_rate_error_lqi_20s': _error_at(lqi, 'yaw_rate', LONG_DURATION),
        'yaw_rate_lobes': _lobes(lqr, 'yaw_rate', step_time, end),
        'steer_lobes': _lobes(lqr, 'steer', step_time, end),
        'rider_lean_first': _lobes(lqr, 'rider_lean', step_time, end, 1)[0],
        'lean_first': _lobes(lqr, 'lean', step_time, end, 1)[0],
        'final_8s': {name: _at(lqr, name, end) for name in ('lean', 'steer', 'rider_lean')},
        'lqr': _outcome(lqr), 'lqi': _outcome(lqi),
    }
    torques = {
        'unlimited': dict(_peaks(lqr), **_outcome(lqr)),
        'lqi': dict(_peaks(lqi), **_outcome(lqi)),
        'limited': dict(_peaks(limited), **_outcome(limited),
                        yaw_rate_error_20s=_error_at(limited, 'yaw_rate', LONG_DURATION)),
    }
    change = {}
    for key, run in change_runs.items():
        t = run.column('time')
        error = run.column('yaw_rate') - run.column('yaw_rate_ref')
        after = t >= change_step
        change[key] = dict(
            rms_yaw_rate_error=float(np.sqrt(np.mean(error[after] ** 2))),
            final_yaw_rate_error=float(error[-1]), final_time=float(t[-1]),
            final_speed=float(run.column('speed')[-1]), **_outcome(run))
    return {
        'gains': {'K': gains.K.tolist(), 'N': gains.N.tolist(), 'F': gains.F.tolist()},
        'critical_speeds': {'rigid': dict(analysis['critical_rigid']),
                            'leaning': dict(analysis['critical_leaning'])},
        'pole_zero_7mps': {
            'poles': _complex_list(tf['poles']), 'zeros': _complex_list(tf['zeros']),
            'rhp_zeros': _real_rhp(tf['zeros']), 'rhp_poles': _real_rhp(tf['poles']),
            'rhp_zero_count_over_speed': list(analysis['rhp_zero_counts']),
        },
        'bode_7mps': dict(analysis['bode']),
        'paper_scenario': paper, 'torques': torques, 'speed_change': change,
    }


# --- summary -----------------------------------------------------------------------------

def _entry(matrix, rows, columns, row, column):
    return float(np.asarray(matrix)[rows.index(row), columns.index(column)])


def _gain_rows(measured):
    gains = measured['gains']
    tables = (('K', names.INPUTS, names.STATES), ('N', names.INPUTS, names.OUTPUTS),
              ('F', names.STATES, names.OUTPUTS))
    lines = []
    for key, rows, columns in tables:
        for (row, column), printed, decoded in PAPER[key]:
            ours = _entry(gains[key], rows, columns, row, column)
            digits = len(printed.split('.')[1]) if '.' in printed else 0
            agrees = round(abs(ours), digits) == round(decoded, digits)
            lines.append(f'| {key}[{row}, {column}] | {fmt(ours)} | `{printed}` | '
                         f'{decoded:g} | {"yes" if agrees else "**no**"} |')
    return lines


def _lobe_text(lobes, unit):
    return '; '.join(f'{lobe["sign"]} from {fmt(lobe["start"], 3)} s, extreme '
                     f'{fmt(lobe["peak"])} {unit} at {fmt(lobe["peak_time"], 3)} s'
                     for lobe in lobes)


def _sign(value):
    return '+' if value > 0 else '-' if value < 0 else '0'


def _fell(outcome):
    return f'fell at {fmt(outcome["fall_time"], 3)} s' if outcome['fell'] else 'upright'


def summary_markdown(measured, step_time, sources):
    """Return summary.md: the measured numbers beside the paper's, in six tables."""
    crit = measured['critical_speeds']
    pz = measured['pole_zero_7mps']
    bode = measured['bode_7mps']
    paper = measured['paper_scenario']
    torques = measured['torques']
    change = measured['speed_change']
    lines = [
        '# Peterson & Hubbard 2008, reproduced',
        '',
        f'Parameters: `{sources["params"]}`; controller settings: '
        f'`{sources["controller"]}`; control and sampling rate {sources["rate"]:g} Hz. '
        'Benchmark signs (x forward, y right, z down; a positive yaw rate turns right; '
        'a negative rear wheel rate rolls forward), SI units. Every number of ours below '
        'was computed in this run.',
        '',
        TABLE_HEADINGS[0],
        '',
        'Paper: Eqn 13-15 as extracted from the PDF (every 0 and minus sign lost), decoded '
        'in test/data/peterson_hubbard_2008.json; "agrees" compares |ours| rounded '
        'to the printed decimals with the decoded magnitude.',
        '',
        '| entry [row, column] | ours (signed) | paper as extracted | paper decoded | agrees |',
        '|---|---|---|---|---|',
    ]
    lines += _gain_rows(measured)
    k = np.asarray(measured['gains']['K'])
    lines += [
        '',
        'Full K (rows ' + ', '.join(names.INPUTS) + '; columns ' + ', '.join(names.STATES)
        + '):',
        '',
        '```',
        *(' '.join(f'{fmt(v):>10}' for v in row) for row in k),
        '```',
        '',
        TABLE_HEADINGS[1],
        '',
        'Paper: Meijaard et al. 2007 (test/data/whipple_benchmark.json) for the rigid '
        'rider; Peterson & Hubbard 2008, Figure 7 caption ("4.53", "6.4", read as 6.04) for '
        'the leaning rider.',
        '',
        '| model | mode | ours [m/s] | reference [m/s] | difference [m/s] |',
        '|---|---|---|---|---|',
    ]
    for mode in ('weave', 'capsize'):
        ours = crit['rigid'][mode]
        ref = PAPER['critical_speeds_meijaard'][mode]
        lines.append(f'| rigid rider | {mode} | {fmt(ours, 10)} | {ref} (Meijaard 2007) | '
                     f'{ours - ref:.2e} |')
    for mode in ('weave', 'capsize'):
        ours = crit['leaning'][mode]
        printed, decoded = PAPER['critical_speeds_leaning'][mode]
        lines.append(f'| leaning rider | {mode} | {fmt(ours)} | {decoded:g} (printed '
                     f'"{printed}") | {fmt(ours - decoded)} |')
    low, high = pz['rhp_zero_count_over_speed']
    lines += [
        '',
        TABLE_HEADINGS[2],
        '',
        'Paper: Figure 5 and its caption (two real RHP zeros and two real RHP poles at '
        '7 m/s) and the text ("these zeros remain in the RHP for all forward velocities").',
        '',
        '| quantity | ours [1/s] | paper |',
        '|---|---|---|',
        f'| real RHP zeros of tau_phi_r -> yaw rate | '
        f'{", ".join(fmt(z) for z in pz["rhp_zeros"])} | two real RHP zeros |',
        f'| real RHP poles | {", ".join(fmt(p) for p in pz["rhp_poles"])} | '
        'two real RHP poles |',
        f'| all zeros | {", ".join(_fmt_complex(complex(*z)) for z in pz["zeros"])} | '
        'Figure 5 (real axis to about -100) |',
        f'| all poles | {", ".join(_fmt_complex(complex(*p)) for p in pz["poles"])} | '
        'Figure 5 |',
        f'| Bode at {bode["frequency_low"]:g} rad/s | {fmt(bode["magnitude_low_db"], 2)} dB, '
        f'phase {fmt(bode["phase_low_deg"], 1)} deg (phase range '
        f'{fmt(bode["phase_range_deg"][0], 1)}..{fmt(bode["phase_range_deg"][1], 1)} deg) | '
        'Figure 6 (magnitude axis -20..-100 dB) |',
        f'| number of real RHP zeros, {fmt(SPEEDS[1], 2)}..{fmt(SPEEDS[-1], 2)} m/s '
        f'({len(SPEEDS) - 1} speeds) | {low}..{high} | 2 at all speeds |',
        '',
        TABLE_HEADINGS[3],
        '',
        'Paper: the text on Figures 3-4 (steady-state yaw-rate error, perfect wheel-rate '
        'tracking, yaw rate +, -, +, rider right then frame left, final lean > 0, steer > 0, '
        f'rider lean slightly < 0). The references step at {fmt(step_time, 1)} s; errors '
        'are output minus reference.',
        '',
        '| quantity | ours | paper |',
        '|---|---|---|',
        f'| rear wheel rate error at {PAPER_DURATION:g} s (lqr) | '
        f'{fmt_error(paper["wheel_rate_error_8s"])} rad/s | perfect tracking |',
        f'| yaw rate error at {PAPER_DURATION:g} s (lqr) | '
        f'{fmt_error(paper["yaw_rate_error_lqr_8s"])} rad/s | a steady-state error |',
        f'| yaw rate error at {LONG_DURATION:g} s (lqr) | '
        f'{fmt_error(paper["yaw_rate_error_lqr_20s"])} rad/s | - |',
        f'| yaw rate error at {LONG_DURATION:g} s (lqi) | '
        f'{fmt_error(paper["yaw_rate_error_lqi_20s"])} rad/s | - (future work) |',
        f'| yaw rate sign sequence after the step | '
        f'{", ".join(lobe["sign"] for lobe in paper["yaw_rate_lobes"])}: '
        f'{_lobe_text(paper["yaw_rate_lobes"], "rad/s")} | +, -, + |',
        f'| steer sign sequence | '
        f'{", ".join(lobe["sign"] for lobe in paper["steer_lobes"])}: '
        f'{_lobe_text(paper["steer_lobes"], "rad")} | slight +, larger -, then + |',
        f'| first move of rider lean | {_lobe_text([paper["rider_lean_first"]], "rad")} | '
        '+ (rider leans right) |',
        f'| first move of lean | {_lobe_text([paper["lean_first"]], "rad")} | '
        '- (frame leans left) |',
    ]
    for name, expected in (('lean', '+'), ('steer', '+'), ('rider_lean', '- (slightly)')):
        value = paper['final_8s'][name]
        lines.append(f'| {name} at {PAPER_DURATION:g} s | {_sign(value)} ({fmt(value)} rad) '
                     f'| {expected} |')
    unlimited, limited = torques['unlimited'], torques['limited']
    lines += [
        '',
        TABLE_HEADINGS[4],
        '',
        'Paper: no numbers; it says the spikes of Figure 4 (torque axis about -20..20 N m) '
        'are "not achievable with any realistic actuator". Paper scenario, '
        f'{LONG_DURATION:g} s; {sources["actuator"]}.',
        '',
        '| controller | peak rider lean torque [N m] | peak rear wheel torque [N m] | '
        'outcome |',
        '|---|---|---|---|',
        f'| lqr, no limits | {fmt(unlimited["rider_lean_torque"])} | '
        f'{fmt(unlimited["rear_wheel_torque"])} | {_fell(unlimited)} |',
        f'| lqr, limits and lag | {fmt(limited["rider_lean_torque"])} | '
        f'{fmt(limited["rear_wheel_torque"])} | {_fell(limited)}, yaw rate error at '
        f'{LONG_DURATION:g} s {fmt_error(limited["yaw_rate_error_20s"])} rad/s |',
        f'| lqi, no limits | {fmt(torques["lqi"]["rider_lean_torque"])} | '
        f'{fmt(torques["lqi"]["rear_wheel_torque"])} | {_fell(torques["lqi"])} |',
        '',
        TABLE_HEADINGS[5],
        '',
        'Paper: none (gain scheduling is its future work). scenarios/speed_change.yaml, '
        f'{sources["speed_change"]}; RMS over the samples from the step to the end of the '
        'run (or the fall).',
        '',
        '| controller | RMS yaw rate error after the step [rad/s] | final yaw rate error '
        '[rad/s] | final speed [m/s] | outcome |',
        '|---|---|---|---|---|',
    ]
    for key, label in (('fixed', f'lqr, fixed gains of {DESIGN_SPEED:g} m/s'),
                       ('scheduled', 'scheduled lqr')):
        row = change[key]
        lines.append(f'| {label} | {fmt(row["rms_yaw_rate_error"])} | '
                     f'{fmt_error(row["final_yaw_rate_error"])} (at '
                     f'{fmt(row["final_time"], 3)} s) '
                     f'| {fmt(row["final_speed"])} | {_fell(row)} |')
    return '\n'.join(lines) + '\n'


# --- entry points ------------------------------------------------------------------------

def _describe(scenario, radius):
    """Describe a scenario's first step in words, e.g. '4 -> 9 m/s and 0.2 rad/s at 1 s'."""
    _, _, wheel0 = scenario.steps[0]
    time, yaw_rate, wheel = scenario.steps[1]
    return (f'{-wheel0 * radius:.3g} -> {-wheel * radius:.3g} m/s and yaw rate 0 -> '
            f'{yaw_rate:g} rad/s at {time:g} s')


def write_figures(out_dir, params_path=None, controller_path=None, rate=200.0):
    """
    Write Figures 3-7, the two extra figures and summary.md into `out_dir`.

    `params_path` and `controller_path` default to config/bicycle.yaml and
    config/controller.yaml; the controller file's mode and actuator switch are overridden
    per figure and its rate by `rate` [Hz]. Returns the measured numbers (a JSON-ready
    dict) plus 'files', the paths written.
    """
    rate = float(rate)
    if not (math.isfinite(rate) and rate > 0):
        raise FiguresError(f'rate: expected a positive number of Hz, got {rate!r}')
    for duration in (PAPER_DURATION, LONG_DURATION):
        if abs(duration * rate - round(duration * rate)) > 1e-9 * duration * rate:
            raise FiguresError(f'rate: {rate:g} Hz does not divide {duration:g} s into '
                               'whole control periods')
    params_path = str(params_path or paths.config_file('bicycle.yaml'))
    controller_path = str(controller_path or paths.config_file('controller.yaml'))
    parameters = BicycleParameters.from_yaml(params_path)
    base = config.load(controller_path)
    radius = parameters['rR']
    paper_scenario = scenarios.load(paths.config_file('scenarios/paper.yaml'), radius)
    change_scenario = scenarios.load(paths.config_file('scenarios/speed_change.yaml'), radius)
    step_time = paper_scenario.step_times()[1]
    change_step = change_scenario.step_times()[1]
    change_duration = change_scenario.duration
    if abs(change_duration * rate - round(change_duration * rate)) > 1e-9:
        raise FiguresError(f'rate: {rate:g} Hz does not divide {change_duration:g} s into '
                           'whole control periods')

    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    model = Bicycle(parameters)
    rigid = Bicycle(parameters, rigid_rider=True)
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    plain = _settings(base, rate, actuator_enabled=False, design_speed=DESIGN_SPEED)
    limited = _settings(base, rate, actuator_enabled=True, design_speed=DESIGN_SPEED)
    paper_scenario.duration = LONG_DURATION
    paper_runs = {
        'lqr': _run(model, plain, 'lqr', paper_scenario, rate),
        'lqi': _run(model, plain, 'lqi', paper_scenario, rate),
        'lqr_actuator': _run(model, limited, 'lqr', paper_scenario, rate),
    }
    change_runs = {'fixed': _run(model, plain, 'lqr', change_scenario, rate),
                   'scheduled': _run(model, plain, 'scheduled', change_scenario, rate)}
    analysis = _model_analysis(model, rigid)
    gains = modes.build(model, plain, 'lqr').gains

    # Figures 3 and 4 are the first 8 s of the 20 s run: the same steps, the same states.
    first = _head(paper_runs['lqr'], PAPER_DURATION)
    _plot_fig3(plt, first, step_time, out / FILES[0])
    _plot_fig4(plt, first, out / FILES[1])
    _plot_fig5(plt, analysis['tf'], out / FILES[2])
    magnitude, phase = _plot_fig6(plt, analysis['tf'], out / FILES[3])
    analysis['bode'] = {'frequency_low': float(FREQUENCIES[0]),
                        'magnitude_low_db': float(magnitude[0]),
                        'phase_low_deg': float(phase[0]),
                        'frequency_high': float(FREQUENCIES[-1]),
                        'magnitude_high_db': float(magnitude[-1]),
                        'phase_high_deg': float(phase[-1]),
                        'phase_range_deg': [float(phase.min()), float(phase.max())]}
    _plot_fig7(plt, analysis, out / FILES[4])
    actuator = (f'limits {limited["torque_limits"][0]:g} N m (rider lean) and '
                f'{limited["torque_limits"][1]:g} N m (rear wheel), '
                f'{1000.0 * limited["actuator_time_constant"]:g} ms lag')
    change_text = _describe(change_scenario, radius)
    _plot_controllers(plt, paper_runs, actuator, out / FILES[5])
    _plot_scheduled(plt, change_runs, radius, change_duration, change_text,
                    out / FILES[6])

    measured = _measure(analysis, gains, paper_runs, step_time, change_runs, change_step)
    sources = {'params': params_path, 'controller': controller_path, 'rate': rate,
               'actuator': actuator, 'speed_change': change_text}
    (out / FILES[7]).write_text(summary_markdown(measured, step_time, sources))
    # A still of the animation (bike-lean animate): the paper's turn at its end, 8 s.
    from bike_lean_ros.analysis import animation
    animation.still(animation.of_run(first), parameters, out / FILES[8], PAPER_DURATION,
                    title=f"the paper's run at {PAPER_DURATION:g} s (lqr, {rate:g} Hz)")
    measured['files'] = [str(out / name) for name in FILES]
    return measured


def cmd_figures(args):
    """Write the figures and summary.md; print where. ParameterError propagates (exit 2)."""
    import sys
    try:
        measured = write_figures(args.out, args.params, args.controller_config, args.rate)
    except FiguresError as error:
        print(f'bike-lean: error: {error}', file=sys.stderr)
        return 2
    for path in measured['files']:
        print(path)
    return 0
