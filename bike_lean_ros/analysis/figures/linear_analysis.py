"""
The linear analysis behind Figures 5-7: the transfer function, its response, the modes.

Of `model.linear`'s lateral model of the leaning-rider bicycle (the rear wheel rate left
out): rider lean torque -> yaw rate at the design speed (poles, zeros, frequency
response) and the eigenvalues over speed, each labelled with its mode.
"""

from bike_lean_ros.analysis.figures.paper import DESIGN_SPEED, FREQUENCIES, LATERAL, MIXED, \
    REAL_TOLERANCE, RIDER_DOMINATED, SPEEDS
from bike_lean_ros.model import linear
import numpy as np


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


def model_analysis(model, rigid):
    """Return the transfer function at DESIGN_SPEED, the modes over SPEEDS, the critical speeds."""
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


def bode_numbers(magnitude, phase):
    """Return summary.md's Bode numbers: the ends of the response and the phase's range."""
    return {'frequency_low': float(FREQUENCIES[0]),
            'magnitude_low_db': float(magnitude[0]),
            'phase_low_deg': float(phase[0]),
            'frequency_high': float(FREQUENCIES[-1]),
            'magnitude_high_db': float(magnitude[-1]),
            'phase_high_deg': float(phase[-1]),
            'phase_range_deg': [float(phase.min()), float(phase.max())]}
