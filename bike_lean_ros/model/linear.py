"""
Linearization about the upright, straight-running state (Peterson & Hubbard 2008, Eqn 1-3).

Derivatives are taken by complex step, f'(x) = Im f(x + i h) / h with h = 1e-30, which has no
subtractive cancellation: the Jacobians are exact to rounding, so the benchmark matrices of
Meijaard 2007 come out to about 1e-15.
"""

from dataclasses import dataclass

from bike_lean_ros.core import conventions, names
from bike_lean_ros.model.bicycle import COORDINATE_INDEX
import numpy as np

STEP = 1e-30


def complex_step_jacobian(function, x0):
    """Jacobian of a real-analytic vector function at x0, one complex evaluation per column."""
    x0 = np.asarray(x0, dtype=float)
    columns = []
    for j in range(len(x0)):
        x = x0.astype(complex)
        x[j] += 1j * STEP
        columns.append(np.imag(function(x)) / STEP)
    return np.array(columns).T


@dataclass
class LinearModel:
    """x' = A x + B u, z = G x about the upright state at `speed` [m/s] (paper Eqn 1-3)."""

    speed: float
    states: tuple
    inputs: tuple
    outputs: tuple
    A: np.ndarray
    B: np.ndarray
    G: np.ndarray

    @property
    def eigenvalues(self):
        """Eigenvalues of A, sorted by real part then imaginary part [1/s]."""
        values = np.linalg.eigvals(self.A)
        return values[np.lexsort((values.imag, values.real))]

    def with_inputs(self, inputs):
        """Return the model with only these inputs (names of `inputs`), B's columns in order."""
        missing = [name for name in inputs if name not in self.inputs]
        if missing:
            raise ValueError(f'{", ".join(missing)}: not an input of this linear model '
                             f'(inputs {", ".join(self.inputs)})')
        columns = [self.inputs.index(name) for name in inputs]
        return LinearModel(self.speed, self.states, tuple(inputs), self.outputs, self.A,
                           self.B[:, columns], self.G)

    def as_dict(self):
        """Return a JSON-ready description (lists of floats, eigenvalues as [re, im])."""
        return {
            'speed': self.speed, 'states': list(self.states), 'inputs': list(self.inputs),
            'outputs': list(self.outputs), 'A': self.A.tolist(), 'B': self.B.tolist(),
            'G': self.G.tolist(),
            'eigenvalues': [[float(v.real), float(v.imag)] for v in self.eigenvalues],
        }


def _full_state(model, x):
    full = np.zeros(len(names.FULL_STATES), dtype=np.result_type(x))
    for name, value in zip(model.states, x):
        full[names.FULL_STATE_INDEX[name]] = value
    return full


def upright_state(model, speed):
    """Return the model's state vector (its `states`) for upright running at `speed` [m/s]."""
    x = np.zeros(len(model.states))
    x[model.states.index('rear_wheel_rate')] = conventions.speed_to_rear_wheel_rate(
        speed, model.parameters['rR'])
    return x


def state_function(model):
    """f(x, u) over the model's own states (the paper's seven, or five with a rigid rider)."""
    rows = [names.FULL_STATE_INDEX[name] for name in model.states]

    def f(x, u):
        return model.state_derivative(_full_state(model, x), u)[rows]
    return f


def linearize(model, speed, steer_torque=False):
    """
    Linearize about the upright, zero-steer state at forward speed `speed` [m/s].

    B has the columns of `names.INPUTS` (rider lean, rear wheel torque), or with
    `steer_torque` those of `names.ALL_INPUTS` (the steer torque third); with a rigid rider
    the rider lean torque's column is dropped (it acts on a locked joint).
    """
    x0 = upright_state(model, speed)
    all_inputs = names.ALL_INPUTS if steer_torque else names.INPUTS
    u0 = np.zeros(len(all_inputs))
    f = state_function(model)
    a = complex_step_jacobian(lambda x: f(x, u0), x0)
    b = complex_step_jacobian(lambda u: f(x0, u), u0)
    yaw = COORDINATE_INDEX['yaw']
    g_yaw = complex_step_jacobian(
        lambda x: np.array([model.solve(_full_state(model, x))[1][yaw]]), x0)
    g_wheel = np.zeros((1, len(model.states)))
    g_wheel[0, model.states.index('rear_wheel_rate')] = 1.0
    inputs = all_inputs if not model.rigid_rider else all_inputs[1:]
    if model.rigid_rider:
        b = b[:, 1:]  # the rider lean torque acts on a locked joint
    return LinearModel(float(speed), tuple(model.states), inputs, names.OUTPUTS,
                       a, b, np.vstack([g_yaw, g_wheel]))


def canonical_form(model):
    """
    Benchmark matrices M, C1, K0, K2 of the rigid-rider model (states [lean, steer]).

    M q'' + v C1 q' + (g K0 + v^2 K2) q = [T_lean, T_steer] (Meijaard 2007, Eqn 1).
    """
    if not model.rigid_rider:
        raise ValueError('the canonical form of Meijaard 2007 is for the rigid-rider model')
    lean, steer = (model.states.index(n) for n in ('lean', 'steer'))
    lean_rate, steer_rate = (model.states.index(n) for n in ('lean_rate', 'steer_rate'))
    upright = _full_state(model, upright_state(model, 0.0))
    reduced_mass = model.solve(upright)[3]
    speed_rows = [model.independent.index(COORDINATE_INDEX[n]) for n in ('lean', 'steer')]
    mass = reduced_mass[np.ix_(speed_rows, speed_rows)]

    def stiffness_and_damping(speed):
        a = linearize(model, speed).A
        acc = [lean_rate, steer_rate]
        stiffness = -mass @ a[np.ix_(acc, [lean, steer])]
        damping = -mass @ a[np.ix_(acc, [lean_rate, steer_rate])]
        return stiffness, damping

    k_at_zero, _ = stiffness_and_damping(0.0)
    k_at_one, c_at_one = stiffness_and_damping(1.0)
    g = model.parameters['g']
    return {'M': mass, 'C1': c_at_one, 'K0': k_at_zero / g, 'K2': k_at_one - k_at_zero}


def _weave_real_part(model, speed):
    values = linearize(model, speed).eigenvalues
    oscillatory = values[np.abs(values.imag) > 1e-9]
    if len(oscillatory) == 0:
        raise ValueError(f'no weave mode at {speed} m/s')
    return oscillatory.real.max()


def lateral_eigenvalues(model, speed):
    """Eigenvalues of A without the rear wheel rate, which decouples upright (its zero)."""
    a = linearize(model, speed).A
    keep = [i for i, n in enumerate(model.states) if n != 'rear_wheel_rate']
    values = np.linalg.eigvals(a[np.ix_(keep, keep)])
    return values[np.lexsort((values.imag, values.real))]


def _capsize_eigenvalue(model, speed):
    values = lateral_eigenvalues(model, speed)
    # The capsize eigenvalue is the real one closest to zero (the rider pair, for a free
    # rider, and the castor mode are far from it at every speed of the brackets).
    real = values[np.abs(values.imag) <= 1e-9].real
    return real[np.argmin(np.abs(real))]


def critical_speeds(model, weave_bracket=(3.0, 5.5), capsize_bracket=(5.0, 8.0)):
    """Speeds [m/s] at which the weave real part and the capsize eigenvalue cross zero."""
    from scipy import optimize   # analysis only: kept out of the nodes' start-up
    weave = optimize.brentq(lambda v: _weave_real_part(model, v), *weave_bracket,
                            xtol=1e-13, rtol=1e-15)
    capsize = optimize.brentq(lambda v: _capsize_eigenvalue(model, v), *capsize_bracket,
                              xtol=1e-13, rtol=1e-15)
    return {'weave': weave, 'capsize': capsize}


def transmission_zeros(a, b, c, d=None):
    """
    Finite invariant zeros of (A, B, C, D): generalized eigenvalues of the Rosenbrock pencil.

    Square systems only (as many inputs as outputs); for a SISO channel pass the column of B
    and the row of C. Zeros at infinity are dropped.
    """
    from scipy import linalg

    b = np.atleast_2d(np.asarray(b, dtype=float).reshape(len(a), -1))
    c = np.atleast_2d(np.asarray(c, dtype=float).reshape(-1, len(a)))
    if b.shape[1] != c.shape[0]:
        raise ValueError('transmission_zeros needs as many inputs as outputs')
    d = np.zeros((c.shape[0], b.shape[1])) if d is None else np.atleast_2d(d)
    n = a.shape[0]
    pencil = np.block([[a, b], [c, d]])
    e = np.zeros_like(pencil)
    e[:n, :n] = np.eye(n)
    values = linalg.eigvals(pencil, e)
    finite = values[np.isfinite(values) & (np.abs(values) < 1e8)]
    return finite[np.lexsort((finite.imag, finite.real))]


def lean_torque_to_yaw_rate(model, speed):
    """Poles and zeros of tau_phi_r -> yaw rate at `speed` (the decoupled wheel rate dropped)."""
    lm = linearize(model, speed)
    keep = [i for i, n in enumerate(model.states) if n != 'rear_wheel_rate']
    a = lm.A[np.ix_(keep, keep)]
    b = lm.B[keep, names.INPUT_INDEX['rider_lean_torque']]
    c = lm.G[names.OUTPUT_INDEX['yaw_rate'], keep]
    return {'poles': np.sort_complex(np.linalg.eigvals(a)),
            'zeros': transmission_zeros(a, b, c), 'A': a, 'B': b, 'C': c}


def _first_crossing(function, speeds, rising):
    """Return the first root of `function` on the grid `speeds` where its sign changes, or None."""
    from scipy import optimize   # analysis only
    values = [function(v) for v in speeds]
    for (v0, f0), (v1, f1) in zip(zip(speeds, values), zip(speeds[1:], values[1:])):
        if f0 is None or f1 is None or (f0 < 0.0) == (f1 < 0.0):
            continue
        if (f1 > f0) == rising:
            return optimize.brentq(function, v0, v1, xtol=1e-13, rtol=1e-15)
    return None


def stability_speeds(eigenvalues_at, low=0.0, high=10.0, step=0.1):
    """
    Weave and capsize speeds [m/s] of a Whipple bicycle from its lateral eigenvalues.

    `eigenvalues_at(v)` gives the eigenvalues of the lean and steer (four: any model's,
    BicycleParameters' included). The weave speed is the first speed of [low, high] at
    which the largest real part of the oscillatory pair falls through zero; the capsize
    speed the first one above it at which the largest real eigenvalue rises through zero.
    Either is None where it does not cross in [low, high].
    """
    import numpy as np

    def weave(v):
        values = np.asarray(eigenvalues_at(v))
        oscillatory = values[np.abs(values.imag) > 1e-9]
        return float(oscillatory.real.max()) if len(oscillatory) else None

    def capsize(v):
        values = np.asarray(eigenvalues_at(v))
        return float(values[np.abs(values.imag) <= 1e-9].real.max())

    grid = list(np.arange(low, high + step / 2, step))
    weave_speed = _first_crossing(weave, grid, rising=False)
    above = [v for v in grid if weave_speed is not None and v > weave_speed]
    capsize_speed = _first_crossing(capsize, [weave_speed] + above, rising=True) \
        if above else None
    return {'weave': weave_speed, 'capsize': capsize_speed}
