"""
The equations of motion and the plant's integrator, compiled with numba, for real states.

The same computation as the Python path of `bicycle.Bicycle` (which stays for complex
numbers, that is complex-step linearization): the generated Kane terms of
`_generated_eom` compiled as they are, then M = J'K, f = J'b and the elimination of the
dependent speeds with LAPACK's LU (numpy.linalg.solve). `integrate` advances one control
period with the torques held by the Dormand-Prince 8(5,3) method (Hairer, Norsett & Wanner,
"Solving Ordinary Differential Equations I", II.10): scipy's DOP853 coefficient tables,
error norm and step-size control, without scipy's per-step Python overhead. It stops where
the fall function crosses zero, found by bisection on the step length.

numba compiles on first use and caches the machine code beside this file (`cache=True`),
so only the first process after an install pays the ~10 s compile.
"""

import importlib.util
import math
import pathlib

from bike_lean_ros.core import names
from bike_lean_ros.model import _generated_eom as eom
from bike_lean_ros.model import layout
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

# Newton on the holonomic constraint (the same rule as Bicycle.pitch).
PITCH_ITERATIONS = 30
PITCH_STEP_TOLERANCE = 1e-14


def _scipy_dop853_tables():
    """
    Return scipy's own DOP853 coefficient module, read without importing scipy.integrate.

    `scipy.integrate.DOP853` takes these tables from `scipy/integrate/_ivp/
    dop853_coefficients.py` (numpy only); importing the package for them costs every node
    about 0.5 s of start-up (scipy.integrate brings scipy.optimize and scipy.sparse), and
    the plant needs nothing else of it. test_model checks the tables equal DOP853's.
    """
    origin = pathlib.Path(importlib.util.find_spec('scipy').origin).parent
    path = origin / 'integrate' / '_ivp' / 'dop853_coefficients.py'
    spec = importlib.util.spec_from_file_location('_scipy_dop853_coefficients', path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# DOP853: the tables and the step-size rule of scipy.integrate.DOP853 (order 8, error
# estimator of order 7: the step-size exponent is -1/8).
_TABLES = _scipy_dop853_tables()
_STAGES = _TABLES.N_STAGES
_A = np.ascontiguousarray(_TABLES.A[:_STAGES, :_STAGES])
_B = np.ascontiguousarray(_TABLES.B)
_E3 = np.ascontiguousarray(_TABLES.E3)
_E5 = np.ascontiguousarray(_TABLES.E5)
ERROR_ESTIMATOR_ORDER = 7
_ERROR_EXPONENT = -1.0 / (ERROR_ESTIMATOR_ORDER + 1)
SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
FALL_TIME_TOLERANCE = 1e-12   # [s] bisection on the step length

# Status codes of `integrate` (bicycle.STATUS names them).
OK, FELL, STEP_TOO_SMALL = 0, 1, -1


@_jit
def pitch(lean, steer, guess, p):
    """Return the rear frame pitch [rad] that grounds the front wheel, or NaN if none."""
    value = guess
    for _ in range(PITCH_ITERATIONS):
        height, slope = _holonomic(lean, value, steer, p)
        step = height / slope
        value = value - step
        if abs(step) < PITCH_STEP_TOLERANCE:
            return value
    return math.nan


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
    Return (d(state)/dt, pitch) under the torques (rider lean, rear wheel) [N m].

    Both are NaN where no pitch grounds the front wheel.
    """
    out, pitch_, _ = _evaluate(state, torques, free_rider, guess, p, False)
    return out, pitch_


@_jit
def _evaluate(state, torques, free_rider, guess, p, with_input):
    """
    Return (d(state)/dt, pitch, d(d(state)/dt)/d(torques)) under the torques [N m].

    The derivative is affine in the torques, so the third (12 x 2, only `with_input`,
    else zero) carries it to other torques exactly. All NaN where no pitch grounds the
    front wheel. With M = J'K and
    the speeds u = T u_ind + w: (JT)'(KT) du_ind/dt = (JT)'(b - K w) + T'B tau.
    """
    flat, q, r, t_matrix, dependent_lu, pivots = _kinematics(state, free_rider, guess, p)
    c = _CONFIG_COORDINATES
    out = np.empty(_STATE_COUNT)
    input_matrix = np.zeros((_STATE_COUNT, 2))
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
    dependent_w = np.empty((5, 1))
    for i in range(5):
        dependent_w[i, 0] = -vflat[_W0 + i]
    _lu_solve(dependent_lu, pivots, dependent_w)
    w_terms = np.zeros(_N)     # zero but in the dependent coordinates
    for i in range(5):
        w_terms[_DEPENDENT[i]] = dependent_w[i, 0]
    # JT, KT (rows: body terms) and b - K w.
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
    # Right-hand sides: the forcing, then T'B of each unit torque.
    reduced_forcing = np.zeros((count, 3 if with_input else 1))
    for a in range(count):
        for row in range(_BODY_ROWS):
            reduced_forcing[a, 0] += jt[row, a] * residual[row]
            for b in range(count):
                reduced_mass[a, b] += jt[row, a] * kt[row, b]
        for i in range(_N):
            for j in range(2):
                generalized = t_matrix[i, a] * _INPUT_FORCES[i, j]
                reduced_forcing[a, 0] += generalized * torques[j]
                if with_input:
                    reduced_forcing[a, 1 + j] += generalized
    _lu_solve(reduced_mass, _lu_factor(reduced_mass), reduced_forcing)
    accelerations = w_terms
    for i in range(_N):
        for k in range(count):
            accelerations[i] += t_matrix[i, k] * reduced_forcing[k, 0]
    for k in range(len(_ANGLE_STATES)):
        out[_ANGLE_STATES[k]] = r[_ANGLE_COORDINATES[k]]
    for k in range(len(_RATE_STATES)):
        out[_RATE_STATES[k]] = accelerations[_RATE_COORDINATES[k]]
        for j in range(2 if with_input else 0):
            for a in range(count):
                input_matrix[_RATE_STATES[k], j] += (t_matrix[_RATE_COORDINATES[k], a]
                                                     * reduced_forcing[a, 1 + j])
    return out, q[c[2]], input_matrix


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
    kinetic = 0.5 * (j_rates @ k_rates)
    heights = _heights(q[_Q_LEAN], q[_Q_PITCH], q[_Q_STEER], q[_Q_RIDER], p)
    potential = 0.0
    for i in range(len(masses)):
        potential += gravity * masses[i] * heights[i]
    return q, coordinate_rates, kinetic, potential


@_jit
def _fall_margin(state, lean_limit, rider_lean_limit):
    """Positive while upright: the frame off the ground and the rider within reach."""
    return min(lean_limit - abs(state[_LEAN]), rider_lean_limit - abs(state[_RIDER]))


@_jit
def _stage_step(state, slope, h, torques, free_rider, guess, p, stages):
    """
    One DOP853 step of length h from (state, slope).

    Returns (new state, pitch guess, input matrix of `_evaluate` at the new state).
    """
    stages[0] = slope
    point = np.empty(_STATE_COUNT)
    for s in range(1, _STAGES):
        for i in range(_STATE_COUNT):
            increment = 0.0
            for j in range(s):
                increment += _A[s, j] * stages[j, i]
            point[i] = state[i] + h * increment
        stages[s], guess = _next(derivative(point, torques, free_rider, guess, p), guess)
    new_state = np.empty(_STATE_COUNT)
    for i in range(_STATE_COUNT):
        combination = 0.0
        for j in range(_STAGES):
            combination += _B[j] * stages[j, i]
        new_state[i] = state[i] + h * combination
    stages[_STAGES], pitch_, input_matrix = _evaluate(new_state, torques, free_rider, guess,
                                                      p, True)
    return new_state, guess if math.isnan(pitch_) else pitch_, input_matrix


@_jit
def _next(evaluated, guess):
    """Return (derivative, next pitch guess): the pitch just found, or the old guess."""
    slope, pitch_ = evaluated
    return slope, guess if math.isnan(pitch_) else pitch_


@_jit
def _error_norm(state, new_state, h, stages, rtol, atol):
    """Return scipy's DOP853 error norm of the step just taken (stages filled)."""
    err5_norm_2, err3_norm_2 = 0.0, 0.0
    for i in range(_STATE_COUNT):
        err5, err3 = 0.0, 0.0
        for j in range(_STAGES + 1):
            err5 += _E5[j] * stages[j, i]
            err3 += _E3[j] * stages[j, i]
        scale = atol + max(abs(state[i]), abs(new_state[i])) * rtol
        err5_norm_2 += (err5 / scale) ** 2
        err3_norm_2 += (err3 / scale) ** 2
    if err5_norm_2 == 0.0 and err3_norm_2 == 0.0:
        return 0.0
    return abs(h) * err5_norm_2 / math.sqrt((err5_norm_2 + 0.01 * err3_norm_2) * _STATE_COUNT)


@_jit
def integrate(state, torques, duration, step_size, free_rider, guess, p, rtol, atol,
              lean_limit, rider_lean_limit, known_slope, known_input, known_torques, masses,
              gravity):
    """
    Advance `duration` [s] with the torques held; stop where the bicycle falls.

    `step_size` is the step to try first (the previous call's next step size; `duration`
    on the first call). The previous call's end slope and input matrix at this state,
    under its `known_torques`, give the slope under `torques` without an evaluation (the
    derivative is affine in the torques); pass NaN as `known_slope` when there are none.
    Returns (state, next step
    size [s], pitch guess, status, end or fall time [s from the start], derivative
    evaluations, end slope, end input matrix, and `energies` at the end state: q, dq/dt,
    kinetic and potential energy); status OK, FELL or STEP_TOO_SMALL. Only with OK are the
    end slope, input matrix and energies those of the returned state (else NaN).
    """
    stages = np.empty((_STAGES + 1, _STATE_COUNT))
    evaluations = 0
    if math.isnan(known_slope[0]):
        slope, guess = _next(derivative(state, torques, free_rider, guess, p), guess)
        evaluations = 1
    else:
        slope = known_slope + known_input @ (torques - known_torques)
    input_matrix = np.full((_STATE_COUNT, 2), math.nan)
    time = 0.0
    h_abs = min(step_size, duration)
    min_step = 1e-12 * duration
    margin = _fall_margin(state, lean_limit, rider_lean_limit)
    while time < duration:
        rejected = False
        while True:
            if h_abs < min_step:
                return (state, h_abs, guess, STEP_TOO_SMALL, time, evaluations, slope,
                        input_matrix) + _no_energies()
            final = h_abs >= duration - time - min_step
            h = duration - time if final else h_abs
            h_abs = h
            new_state, new_guess, new_input = _stage_step(state, slope, h, torques,
                                                          free_rider, guess, p, stages)
            evaluations += _STAGES
            error = _error_norm(state, new_state, h, stages, rtol, atol)
            if error < 1.0:
                if error == 0.0:
                    factor = MAX_FACTOR
                else:
                    factor = min(MAX_FACTOR, SAFETY * error ** _ERROR_EXPONENT)
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                break
            # NaN (no pitch grounds the wheel) rejects too, and shrinks the step.
            shrink = SAFETY * error ** _ERROR_EXPONENT
            h_abs *= shrink if shrink > MIN_FACTOR else MIN_FACTOR
            rejected = True
        new_margin = _fall_margin(new_state, lean_limit, rider_lean_limit)
        if margin > 0.0 and not new_margin > 0.0:
            # Bisect the step length for the crossing; every trial step is shorter than
            # the accepted one, so as accurate.
            low, high, at_fall = 0.0, h, new_state
            while high - low > FALL_TIME_TOLERANCE:
                middle = 0.5 * (low + high)
                trial, _, _ = _stage_step(state, slope, middle, torques, free_rider, guess,
                                          p, stages)
                evaluations += _STAGES
                if _fall_margin(trial, lean_limit, rider_lean_limit) > 0.0:
                    low = middle
                else:
                    high, at_fall = middle, trial
            return (at_fall, h_abs, guess, FELL, time + high, evaluations,
                    np.full(_STATE_COUNT, math.nan),
                    np.full((_STATE_COUNT, 2), math.nan)) + _no_energies()
        state, slope, guess, margin = new_state, stages[_STAGES].copy(), new_guess, new_margin
        input_matrix = new_input
        time = duration if final else time + h
    return (state, h_abs, guess, OK, duration, evaluations, slope, input_matrix) + energies(
        state, free_rider, guess, p, masses, gravity)


@_jit
def _no_energies():
    """Return the NaN stand-in of `energies`' result."""
    return (np.full(_N, math.nan), np.full(_N, math.nan), math.nan, math.nan)


def warm_up():
    """
    Compile every kernel (or load it from numba's cache) with the types Bicycle passes.

    Returns the seconds it took: about 10 s on a cold cache, well under 1 s on a warm one.
    `scripts/_env.sh` runs it after installing the package, so that the nodes start
    without compiling.
    """
    import time

    from bike_lean_ros.core import paths
    from bike_lean_ros.model.bicycle import Bicycle
    from bike_lean_ros.model.parameters import BicycleParameters

    start = time.perf_counter()
    model = Bicycle(BicycleParameters.from_yaml(paths.config_file('bicycle.yaml')))
    state = model.upright_state(5.0)
    model.state_derivative(state, (0.0, 0.0))
    model.rates(state)
    model.outputs(state)
    state, _, _, _, _, slope, input_matrix, _ = model.integrate(
        state, (0.0, 0.0), 0.005, 0.005, 1e-11, 1e-11, 1.0, 1.0)
    model.integrate(state, (0.0, 0.0), 0.005, 0.005, 1e-11, 1e-11, 1.0, 1.0,
                    (slope, input_matrix, np.zeros(2)))
    model.integrate(state, (0.0, 0.0), 0.005, 0.005, 1e-11, 1e-11, 0.0, 0.0)   # a fall
    return time.perf_counter() - start


if __name__ == '__main__':
    print(f'bike_lean_ros: compiled kernels ready in {warm_up():.1f} s '
          f'(cache: {numba.config.CACHE_DIR or "beside " + __file__})')
