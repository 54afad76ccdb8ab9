"""
The plant's integrator: Dormand-Prince 8(5,3) over the compiled kernels, with a fall event.

`integrate` advances one control period with the torques held by the method of Hairer,
Norsett & Wanner, "Solving Ordinary Differential Equations I", II.10: scipy's DOP853
coefficient tables, error norm and step-size control, without scipy's per-step Python
overhead (4.4 times faster a tick than `solve_ivp`, and tested step for step against it).
It stops where the fall function crosses zero, found by bisection on the step length.
"""

import importlib.util
import math
import pathlib

from bike_lean_ros.core import names
from bike_lean_ros.model import kernels
from bike_lean_ros.model.kernels import derivative, energies, evaluate
from bike_lean_ros.model.status import Advanced, Status
import numpy as np

_jit = kernels._jit


# Compile-time constants (numba freezes module globals).
_OK, _FELL, _STEP_TOO_SMALL = int(Status.OK), int(Status.FELL), int(Status.STEP_TOO_SMALL)
_S = names.FULL_STATE_INDEX
_LEAN, _RIDER = _S['lean'], _S['rider_lean']
_STATE_COUNT = len(names.FULL_STATES)
_COORDINATES = kernels._N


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


@_jit
def _fall_margin(state, limits):
    """Positive while upright: the frame off the ground and the rider within reach."""
    lean_limit, rider_lean_limit = limits
    return min(lean_limit - abs(state[_LEAN]), rider_lean_limit - abs(state[_RIDER]))


@_jit
def _next(evaluated, guess):
    """Return (derivative, next pitch guess): the pitch just found, or the old guess."""
    slope, pitch_ = evaluated
    return slope, guess if math.isnan(pitch_) else pitch_


@_jit
def _stage_step(state, slope, h, torques, free_rider, guess, p, stages):
    """
    One DOP853 step of length h from (state, slope).

    Returns (new state, pitch guess, input matrix of `kernels.evaluate` at the new state).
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
    stages[_STAGES], pitch_, input_matrix = evaluate(new_state, torques, free_rider, guess, p,
                                                     True)
    return new_state, guess if math.isnan(pitch_) else pitch_, input_matrix


@_jit
def _error_norm(state, new_state, h, stages, tolerances):
    """Return scipy's DOP853 error norm of the step just taken (stages filled)."""
    rtol, atol = tolerances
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
def _accepted_step(state, slope, h_abs, remaining, min_step, torques, guess, model,
                   tolerances, stages):
    """
    Take one step that meets the tolerances, shrinking it after each rejection.

    Returns (accepted, final, new state, pitch guess, input matrix, step taken [s], next
    step size [s], evaluations); not accepted once the step falls below `min_step`.
    """
    free_rider, p = model[0], model[1]
    rejected = False
    evaluations = 0
    while h_abs >= min_step:
        final = h_abs >= remaining - min_step
        h = remaining if final else h_abs
        h_abs = h
        new_state, new_guess, new_input = _stage_step(state, slope, h, torques, free_rider,
                                                      guess, p, stages)
        evaluations += _STAGES
        error = _error_norm(state, new_state, h, stages, tolerances)
        if error < 1.0:
            factor = MAX_FACTOR if error == 0.0 else min(MAX_FACTOR,
                                                         SAFETY * error ** _ERROR_EXPONENT)
            if rejected:
                factor = min(1.0, factor)
            return True, final, new_state, new_guess, new_input, h, h_abs * factor, evaluations
        # NaN (no pitch grounds the wheel) rejects too, and shrinks the step.
        shrink = SAFETY * error ** _ERROR_EXPONENT
        h_abs *= shrink if shrink > MIN_FACTOR else MIN_FACTOR
        rejected = True
    return (False, False, state, guess, np.full((_STATE_COUNT, len(torques)), math.nan), 0.0,
            h_abs, evaluations)


@_jit
def _fall(state, slope, h, torques, guess, model, limits, stages):
    """
    Bisect the step length for where the fall function crosses zero within a step of h.

    Every trial step is shorter than the accepted one, so as accurate. Returns (the state
    at the fall, its time [s after `state`], evaluations).
    """
    free_rider, p = model[0], model[1]
    low, high, at_fall = 0.0, h, state
    evaluations = 0
    while high - low > FALL_TIME_TOLERANCE:
        middle = 0.5 * (low + high)
        trial, _, _ = _stage_step(state, slope, middle, torques, free_rider, guess, p, stages)
        evaluations += _STAGES
        if _fall_margin(trial, limits) > 0.0:
            low = middle
        else:
            high, at_fall = middle, trial
    return at_fall, high, evaluations


@_jit
def integrate(state, torques, duration, step_size, guess, model, tolerances, limits, known):
    """
    Advance `duration` [s] with the torques held; stop where the bicycle falls.

    `step_size` is the step to try first (the previous call's next step size; `duration`
    on the first call); `model` is (free rider, parameter array, body masses [kg], gravity
    [m/s^2]), `tolerances` (rtol, atol), `limits` the lean and rider lean where the bicycle
    has fallen [rad]. `known` is the previous call's end slope and input matrix at this
    state and its torques: the derivative is affine in the torques, so they give the slope
    under `torques` without an evaluation; pass a NaN slope when there are none. Returns
    an `Advanced`.
    """
    free_rider, p, masses, gravity = model
    stages = np.empty((_STAGES + 1, _STATE_COUNT))
    evaluations = 0
    known_slope, known_input, known_torques = known
    if math.isnan(known_slope[0]):
        slope, guess = _next(derivative(state, torques, free_rider, guess, p), guess)
        evaluations = 1
    else:
        slope = np.empty(_STATE_COUNT)
        # Loops, not known_input @ (...): numba's @ calls BLAS through scipy.linalg's
        # cython_blas, and importing scipy.linalg would cost the plant's start 0.2 s.
        for i in range(_STATE_COUNT):
            change = 0.0
            for j in range(len(torques)):
                change += known_input[i, j] * (torques[j] - known_torques[j])
            slope[i] = known_slope[i] + change
    input_matrix = np.full((_STATE_COUNT, len(torques)), math.nan)
    time = 0.0
    h_abs = min(step_size, duration)
    min_step = 1e-12 * duration
    margin = _fall_margin(state, limits)
    while time < duration:
        accepted, final, new_state, new_guess, new_input, h, h_abs, count = _accepted_step(
            state, slope, h_abs, duration - time, min_step, torques, guess, model, tolerances,
            stages)
        evaluations += count
        if not accepted:
            return Advanced(state, h_abs, guess, _STEP_TOO_SMALL, time, evaluations, slope,
                            input_matrix, _no_energies())
        new_margin = _fall_margin(new_state, limits)
        if margin > 0.0 and not new_margin > 0.0:
            at_fall, offset, count = _fall(state, slope, h, torques, guess, model, limits,
                                           stages)
            return Advanced(at_fall, h_abs, guess, _FELL, time + offset, evaluations + count,
                            np.full(_STATE_COUNT, math.nan),
                            np.full((_STATE_COUNT, len(torques)), math.nan), _no_energies())
        state, slope, guess, margin = new_state, stages[_STAGES].copy(), new_guess, new_margin
        input_matrix = new_input
        time = duration if final else time + h
    return Advanced(state, h_abs, guess, _OK, duration, evaluations, slope, input_matrix,
                    energies(state, free_rider, guess, p, masses, gravity))


@_jit
def _no_energies():
    """Return the NaN stand-in of `kernels.energies`' result."""
    return (np.full(_COORDINATES, math.nan), np.full(_COORDINATES, math.nan), math.nan,
            math.nan)
