"""
Transmission zeros from each set of torques to the yaw rate, over speed.

The paper's lean torque alone has two real right half plane zeros at every speed (its
inverse yaw response); its future work is to remove them with a steer torque. A zero of
yaw rate from a set of inputs is an invariant zero of (A, B_set, c_yaw): a complex s at
which the Rosenbrock matrix [[A - s I, B], [c, 0]] loses rank.

With one input, the zeros are python-control's (`control.ss(...).zeros()`). With two inputs
and one output python-control needs slycot, which this project does not install, so: an
invariant zero of the fat system is a zero of every combination B w of its inputs; the
candidates are the zeros of one combination (python-control), and a candidate is kept where
the Rosenbrock matrix of all the inputs is rank deficient (smallest singular value below
RANK_TOLERANCE of the largest; a candidate that is only a zero of that combination sits
at 1e-4 or more, a true zero at 1e-16). The rear wheel rate, which decouples upright, is
left out (its pole at 0 would otherwise be a zero of nothing). Benchmark signs: a
positive yaw rate turns right.
"""

from dataclasses import dataclass

from bike_lean_ros.core import names
from bike_lean_ros.model import linear
import numpy as np

# The input sets of the controller modes, without the decoupled rear wheel torque.
INPUT_SETS = {
    'lean': ('rider_lean_torque',),
    'steer': ('steer_torque',),
    'lean_steer': ('rider_lean_torque', 'steer_torque'),
}
RANK_TOLERANCE = 1e-9
FINITE = 1e8      # [1/s] larger zeros are numerical infinities


@dataclass
class Zeros:
    """The zeros of one input set to yaw rate at one speed [1/s], sorted by real part."""

    speed: float
    inputs: tuple
    zeros: np.ndarray

    @property
    def right_half_plane(self):
        """Return the zeros with a positive real part."""
        return self.zeros[self.zeros.real > 1e-9]


def lateral_system(model, speed, inputs):
    """Return (A, B, c) of the upright model at `speed` without the rear wheel rate."""
    lm = linear.linearize(model, speed, steer_torque=True)
    keep = [i for i, n in enumerate(lm.states) if n != 'rear_wheel_rate']
    columns = [lm.inputs.index(name) for name in inputs]
    return (lm.A[np.ix_(keep, keep)], lm.B[np.ix_(keep, columns)],
            lm.G[names.OUTPUT_INDEX['yaw_rate'], keep][np.newaxis, :])


def _finite(values):
    values = np.asarray(values, dtype=complex)
    values = values[np.isfinite(values) & (np.abs(values) < FINITE)]
    return values[np.lexsort((values.imag, values.real))]


def invariant_zeros(a, b, c):
    """Invariant zeros of (A, B, C) with one output and one or more inputs [1/s]."""
    import control

    if b.shape[1] == 1:
        return _finite(control.ss(a, b, c, 0).zeros())
    combination = np.random.default_rng(0).normal(size=(b.shape[1], 1))
    n = a.shape[0]
    kept = []
    for s in _finite(control.ss(a, b @ combination, c, 0).zeros()):
        rosenbrock = np.block([[a - s * np.eye(n), b], [c, np.zeros((1, b.shape[1]))]])
        singular = np.linalg.svd(rosenbrock, compute_uv=False)
        if singular[-1] <= RANK_TOLERANCE * singular[0]:
            kept.append(s)
    return _finite(kept)


def yaw_rate_zeros(model, speed, inputs):
    """Return the Zeros of yaw rate from the torques `inputs` at `speed` [m/s]."""
    return Zeros(float(speed), tuple(inputs),
                 invariant_zeros(*lateral_system(model, speed, inputs)))


def table(model, speeds):
    """Return {input set name: [Zeros at each speed]} for INPUT_SETS."""
    return {key: [yaw_rate_zeros(model, v, inputs) for v in speeds]
            for key, inputs in INPUT_SETS.items()}


def format_zero(value):
    """Return a zero as text: real ones with 4 decimals, complex ones as a+bj."""
    if abs(value.imag) < 1e-9:
        return f'{value.real:.4f}'
    return f'{value.real:.4f}{value.imag:+.4f}j'


def markdown(zeros_by_set):
    """Return a Markdown table: speed, then the zeros of each input set (RHP in bold)."""
    keys = list(zeros_by_set)
    heads = [f'{k}: {", ".join(INPUT_SETS[k])}' for k in keys]
    lines = ['| speed [m/s] | ' + ' | '.join(heads) + ' |',
             '| --- |' + ' --- |' * len(keys)]
    for row in zip(*(zeros_by_set[k] for k in keys)):
        cells = []
        for entry in row:
            cells.append(', '.join(f'**{format_zero(z)}**' if z.real > 1e-9 else format_zero(z)
                                   for z in entry.zeros) or 'none')
        lines.append(f'| {row[0].speed:g} | ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines) + '\n'
