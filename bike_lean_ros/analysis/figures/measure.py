"""
What summary.md reports of the runs and the analysis, measured (a JSON-ready dict).

The errors at the paper's times, the sign lobes of the yaw rate and the angles after the
step, the peak torques and the falls, the speed change's tracking, beside the gains, the
critical speeds, the poles and zeros and the Bode numbers of the linear analysis.
"""

from bike_lean_ros import sim
from bike_lean_ros.analysis.figures.paper import LONG_DURATION, PAPER_DURATION, \
    REAL_TOLERANCE, SIGN_TOLERANCE
from bike_lean_ros.core import names
import numpy as np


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


def head(run, end):
    """Return the part of a run up to time `end` [s]."""
    fell = run.fallen and run.fall_time <= end
    return sim.Run([row for row in run.rows if row[0] <= end + 1e-9], fell,
                   run.fall_time if fell else None)


def _at(run, name, time):
    """Return a column's value at the sample nearest `time` [s]."""
    t = run.column('time')
    return float(run.column(name)[int(np.argmin(np.abs(t - time)))])


def _until(run, end):
    """Return a boolean mask of the samples with time <= end."""
    return run.column('time') <= end + 1e-9


def _error_at(run, output, time):
    """Return output minus its reference at `time` [s]."""
    return _at(run, output, time) - _at(run, f'{output}_ref', time)


def _lobes(run, name, start, end, count=3):
    """Return the first `count` sign lobes of a column between `start` and `end` [s]."""
    mask = _until(run, end)
    return sign_lobes(run.column('time')[mask], run.column(name)[mask], start)[:count]


def _peaks(run):
    """Return the largest |torque| [N m] of each input."""
    return {name: float(np.max(np.abs(run.column(name)))) for name in names.INPUTS}


def _outcome(run):
    """Return whether and when [s] a run fell."""
    return {'fell': bool(run.fallen),
            'fall_time': None if run.fall_time is None else float(run.fall_time)}


def _complex_list(values):
    """Return complex numbers as [real, imaginary] pairs (JSON-ready)."""
    return [[float(v.real), float(v.imag)] for v in values]


def _real_rhp(values):
    """Return the real parts of the real values in the right half plane, sorted."""
    return sorted(float(v.real) for v in values
                  if v.real > 0 and abs(v.imag) <= REAL_TOLERANCE)


def measure(analysis, gains, paper_runs, step_time, change_runs, change_step):
    """Return the measured numbers of summary.md (a JSON-ready dict)."""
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
