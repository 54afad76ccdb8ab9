"""
The equations of motion compiled with numba, for real states: a leaf of the model.

The same computation as the Python path of `bicycle.Bicycle` (which stays for complex
numbers, that is complex-step linearization): the generated Kane terms of
`_generated_eom` compiled as they are, then M = J'K, f = J'b and the elimination of the
dependent speeds with an LU of the small blocks. `pitch` is the one Newton solve of the
holonomic constraint (the Python path starts from it for complex states too).
`dop853.py` integrates these kernels; `warm_up.py` compiles them.

numba compiles on first use and caches the machine code beside this file (`cache=True`),
so only the first process after an install pays the ~10 s compile.
"""

import math

from bike_lean_ros.core import names
from bike_lean_ros.model import _generated_eom as eom
from bike_lean_ros.model import holonomic, layout
import numba
import numpy as np

_jit = numba.njit(cache=True, error_model='numpy')
_GENERATED = eom.build(math.sin, math.cos, math.tan, math.sqrt)
_configuration_terms = _jit(_GENERATED['configuration_terms'])
_velocity_terms = _jit(_GENERATED['velocity_terms'])
_holonomic = _jit(_GENERATED['holonomic'])
_heights = _jit(_GENERATED['heights'])

# Compile-time constants (numba freezes module globals).
_S = names.FULL_STATE_INDEX
_LEAN, _STEER, _RIDER, _YAW = _S['lean'], _S['steer'], _S['rider_lean'], _S['yaw']
_STATE_COUNT = len(names.FULL_STATES)
_Q = layout.COORDINATE_INDEX
_Q_LEAN, _Q_PITCH, _Q_STEER, _Q_RIDER = _Q['lean'], _Q['pitch'], _Q['steer'], _Q['rider_lean']
_N = layout.COORDINATE_COUNT
_DEPENDENT = np.array(layout.DEPENDENT)
_INDEPENDENT = np.array(layout.INDEPENDENT)
_SPEED_STATES = np.array(layout.SPEED_STATES)
_KINEMATIC_STATES = np.array(layout.KINEMATIC_STATES)
_KINEMATIC_COORDINATES = np.array(layout.KINEMATIC_COORDINATES)
_CONFIG_COORDINATES = np.array(layout.CONFIG_COORDINATES)
_ANGLE_STATES = np.array(layout.ANGLE_STATES)
_ANGLE_COORDINATES = np.array(layout.ANGLE_COORDINATES)
_RATE_STATES = np.array(layout.RATE_STATES)
_RATE_COORDINATES = np.array(layout.RATE_COORDINATES)
_CONFIGURATION_NONZERO = layout.CONFIGURATION_NONZERO
_VELOCITY_NONZERO = layout.VELOCITY_NONZERO
_CONFIGURATION_SIZE = layout.CONFIGURATION_SIZE
_VELOCITY_SIZE = layout.VELOCITY_SIZE
_J0, _J1 = layout.CONFIGURATION_BLOCKS['J'][:2]
_K0, _K1 = layout.CONFIGURATION_BLOCKS['K'][:2]
_A0, _A1 = layout.CONFIGURATION_BLOCKS['constraint_matrix'][:2]
_F0, _F1 = layout.VELOCITY_BLOCKS['force_terms'][:2]
_W0, _W1 = layout.VELOCITY_BLOCKS['constraint_rate'][:2]
_BODY_ROWS = layout.CONFIGURATION_BLOCKS['J'][2]
_INPUT_FORCES = layout.INPUT_FORCES


def _entries(start, stop):
    """Return the flat positions, rows and columns of a block's entries that are nonzero."""
    positions = [int(i) for i in layout.CONFIGURATION_NONZERO if start <= i < stop]
    return (np.array(positions), np.array([(i - start) // _N for i in positions]),
            np.array([(i - start) % _N for i in positions]))


# J and K are sparse: loop over their structurally nonzero entries only.
_J_AT, _J_ROW, _J_COLUMN = _entries(_J0, _J1)
_K_AT, _K_ROW, _K_COLUMN = _entries(_K0, _K1)

# The rear frame pitch [rad] that grounds the front wheel, or NaN if none: holonomic.py's
# Newton solve on the compiled terms.
pitch = _jit(holonomic.newton(_holonomic))


@_jit
def _lu_factor(matrix):
    """LU factorization with partial pivoting of a small square matrix, in place."""
    n = matrix.shape[0]
    pivots = np.empty(n, dtype=np.int64)
    for k in range(n):
        best = k
        for i in range(k + 1, n):
            if abs(matrix[i, k]) > abs(matrix[best, k]):
                best = i
        pivots[k] = best
        if best != k:
            for j in range(n):
                matrix[k, j], matrix[best, j] = matrix[best, j], matrix[k, j]
        for i in range(k + 1, n):
            matrix[i, k] /= matrix[k, k]
            for j in range(k + 1, n):
                matrix[i, j] -= matrix[i, k] * matrix[k, j]
    return pivots


@_jit
def _lu_solve(lu, pivots, rhs):
    """Solve with a factorization of `_lu_factor`; `rhs` (n, m) is overwritten by x."""
    n, m = rhs.shape
    for k in range(n):
        if pivots[k] != k:
            for j in range(m):
                rhs[k, j], rhs[pivots[k], j] = rhs[pivots[k], j], rhs[k, j]
    for j in range(m):
        for i in range(n):
            for k in range(i):
                rhs[i, j] -= lu[i, k] * rhs[k, j]
        for i in range(n - 1, -1, -1):
            for k in range(i + 1, n):
                rhs[i, j] -= lu[i, k] * rhs[k, j]
            rhs[i, j] /= lu[i, i]
    return rhs


@_jit
def _kinematics(state, free_rider, guess, p):
    """
    Evaluate the configuration terms, q, all nine rates and T at a state.

    Returns (flat configuration terms, q, rates, T, LU and pivots of the dependent block
    of the constraint matrix). Everything is NaN where no pitch grounds the front wheel.
    """
    lean, steer = state[_LEAN], state[_STEER]
    rider = state[_RIDER] if free_rider else 0.0
    pitch_ = pitch(lean, steer, guess, p)
    count = 4 if free_rider else 3
    flat = np.zeros(_CONFIGURATION_SIZE)
    q = np.zeros(_N)
    t_matrix = np.zeros((_N, count))
    dependent_lu = np.zeros((5, 5))
    pivots = np.arange(5)
    if math.isnan(pitch_):
        q[:] = math.nan
        t_matrix[:] = math.nan
        return flat, q, np.full(_N, math.nan), t_matrix, dependent_lu, pivots
    values = _configuration_terms(state[_YAW], lean, pitch_, steer, rider, p)
    for i in range(len(_CONFIGURATION_NONZERO)):
        flat[_CONFIGURATION_NONZERO[i]] = values[i]
    # A = flat[_A0:_A1] as 5 x 9, row-major; T = [I; -A_dep^-1 A_ind].
    independent_block = np.empty((5, count))
    for i in range(5):
        for j in range(5):
            dependent_lu[i, j] = flat[_A0 + i * _N + _DEPENDENT[j]]
        for k in range(count):
            independent_block[i, k] = flat[_A0 + i * _N + _INDEPENDENT[k]]
    pivots = _lu_factor(dependent_lu)
    _lu_solve(dependent_lu, pivots, independent_block)
    for k in range(count):
        t_matrix[_INDEPENDENT[k], k] = 1.0
        for i in range(5):
            t_matrix[_DEPENDENT[i], k] = -independent_block[i, k]
    coordinate_rates = np.zeros(_N)
    for i in range(_N):
        for k in range(count):
            coordinate_rates[i] += t_matrix[i, k] * state[_SPEED_STATES[k]]
    for k in range(len(_KINEMATIC_STATES)):
        q[_KINEMATIC_COORDINATES[k]] = state[_KINEMATIC_STATES[k]]
    q[_CONFIG_COORDINATES[0]] = state[_YAW]
    q[_CONFIG_COORDINATES[1]] = lean
    q[_CONFIG_COORDINATES[2]] = pitch_
    q[_CONFIG_COORDINATES[3]] = steer
    q[_CONFIG_COORDINATES[4]] = rider
    return flat, q, coordinate_rates, t_matrix, dependent_lu, pivots


@_jit
def rates(state, free_rider, guess, p):
    """Return (q, dq/dt) of the nine coordinates at a state (NaN if no pitch exists)."""
    _, q, coordinate_rates, _, _, _ = _kinematics(state, free_rider, guess, p)
    return q, coordinate_rates


@_jit
def derivative(state, torques, free_rider, guess, p):
    """
    Return (d(state)/dt, pitch) under the torques [N m].

    The torques are (rider lean, rear wheel), or with the steer torque third
    (names.ALL_INPUTS).

    Both are NaN where no pitch grounds the front wheel.
    """
    out, pitch_, _ = evaluate(state, torques, free_rider, guess, p, False)
    return out, pitch_


@_jit
def evaluate(state, torques, free_rider, guess, p, with_input):
    """
    Return (d(state)/dt, pitch, d(d(state)/dt)/d(torques)) under the torques [N m].

    The derivative is affine in the torques, so the third (12 x len(torques), only
    `with_input`, else zero) carries it to other torques exactly. All NaN where no pitch
    grounds the front wheel. With M = J'K and the speeds u = T u_ind + w:
    (JT)'(KT) du_ind/dt = (JT)'(b - K w) + T'B tau.
    """
    flat, q, r, t_matrix, dependent_lu, pivots = _kinematics(state, free_rider, guess, p)
    c = _CONFIG_COORDINATES
    out = np.empty(_STATE_COUNT)
    inputs = len(torques)
    input_matrix = np.zeros((_STATE_COUNT, inputs))
    if math.isnan(q[c[2]]):
        out[:] = math.nan
        input_matrix[:] = math.nan
        return out, math.nan, input_matrix
    count = t_matrix.shape[1]
    values = _velocity_terms(q[c[0]], q[c[1]], q[c[2]], q[c[3]], q[c[4]],
                             r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8], p)
    vflat = np.zeros(_VELOCITY_SIZE)
    for i in range(len(_VELOCITY_NONZERO)):
        vflat[_VELOCITY_NONZERO[i]] = values[i]
    w_terms = _w_terms(vflat, dependent_lu, pivots)
    reduced_mass, reduced_forcing = _reduced_system(flat, vflat, t_matrix, w_terms, torques,
                                                    with_input)
    _lu_solve(reduced_mass, _lu_factor(reduced_mass), reduced_forcing)
    accelerations = w_terms
    for i in range(_N):
        for k in range(count):
            accelerations[i] += t_matrix[i, k] * reduced_forcing[k, 0]
    for k in range(len(_ANGLE_STATES)):
        out[_ANGLE_STATES[k]] = r[_ANGLE_COORDINATES[k]]
    for k in range(len(_RATE_STATES)):
        out[_RATE_STATES[k]] = accelerations[_RATE_COORDINATES[k]]
        for j in range(inputs if with_input else 0):
            for a in range(count):
                input_matrix[_RATE_STATES[k], j] += (t_matrix[_RATE_COORDINATES[k], a]
                                                     * reduced_forcing[a, 1 + j])
    return out, q[c[2]], input_matrix


@_jit
def _w_terms(vflat, dependent_lu, pivots):
    """Return the accelerations' velocity-product part w (zero but in the dependent ones)."""
    dependent_w = np.empty((5, 1))
    for i in range(5):
        dependent_w[i, 0] = -vflat[_W0 + i]
    _lu_solve(dependent_lu, pivots, dependent_w)
    w_terms = np.zeros(_N)
    for i in range(5):
        w_terms[_DEPENDENT[i]] = dependent_w[i, 0]
    return w_terms


@_jit
def _reduced_system(flat, vflat, t_matrix, w_terms, torques, with_input):
    """
    Return ((JT)'(KT), right-hand sides) of the independent accelerations.

    The right-hand sides are the forcing (JT)'(b - K w) + T'B tau, then (`with_input`) the
    T'B column of each unit torque.
    """
    count = t_matrix.shape[1]
    inputs = len(torques)
    jt = np.zeros((_BODY_ROWS, count))
    kt = np.zeros((_BODY_ROWS, count))
    residual = vflat[_F0:_F1].copy()
    for e in range(len(_J_AT)):
        value, row, column = flat[_J_AT[e]], _J_ROW[e], _J_COLUMN[e]
        for k in range(count):
            jt[row, k] += value * t_matrix[column, k]
    for e in range(len(_K_AT)):
        value, row, column = flat[_K_AT[e]], _K_ROW[e], _K_COLUMN[e]
        for k in range(count):
            kt[row, k] += value * t_matrix[column, k]
        residual[row] -= value * w_terms[column]
    reduced_mass = np.zeros((count, count))
    reduced_forcing = np.zeros((count, 1 + inputs if with_input else 1))
    for a in range(count):
        for row in range(_BODY_ROWS):
            reduced_forcing[a, 0] += jt[row, a] * residual[row]
            for b in range(count):
                reduced_mass[a, b] += jt[row, a] * kt[row, b]
        for i in range(_N):
            for j in range(inputs):
                generalized = t_matrix[i, a] * _INPUT_FORCES[i, j]
                reduced_forcing[a, 0] += generalized * torques[j]
                if with_input:
                    reduced_forcing[a, 1 + j] += generalized
    return reduced_mass, reduced_forcing


@_jit
def energies(state, free_rider, guess, p, masses, gravity):
    """Return (q, dq/dt, kinetic energy [J], potential energy [J]) at a state."""
    flat, q, coordinate_rates, _, _, _ = _kinematics(state, free_rider, guess, p)
    # Kinetic energy u'Mu/2 = (Ju)'(Ku)/2.
    j_rates = np.zeros(_BODY_ROWS)
    k_rates = np.zeros(_BODY_ROWS)
    for e in range(len(_J_AT)):
        j_rates[_J_ROW[e]] += flat[_J_AT[e]] * coordinate_rates[_J_COLUMN[e]]
    for e in range(len(_K_AT)):
        k_rates[_K_ROW[e]] += flat[_K_AT[e]] * coordinate_rates[_K_COLUMN[e]]
    # A loop, not j_rates @ k_rates: numba's @ calls BLAS through scipy.linalg.cython_blas,
    # and importing scipy.linalg would cost the plant's start 0.2 s.
    kinetic = 0.0
    for i in range(_BODY_ROWS):
        kinetic += j_rates[i] * k_rates[i]
    kinetic *= 0.5
    heights = _heights(q[_Q_LEAN], q[_Q_PITCH], q[_Q_STEER], q[_Q_RIDER], p)
    potential = 0.0
    for i in range(len(masses)):
        potential += gravity * masses[i] * heights[i]
    return q, coordinate_rates, kinetic, potential
