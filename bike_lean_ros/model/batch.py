"""
Many bicycles one control period at once: the plant's compiled step in a parallel loop.

`step` advances every active bicycle of a batch by one period with its torques held, each
by the same `dop853.integrate` that `sim.Plant` calls for one bicycle (the same kernels,
tolerances and fall event; nothing of the physics is written again), the bicycles spread
over the cores by numba's `prange`. Each bicycle carries what a `Plant` carries from tick
to tick: its integrator's next step size, its pitch guess and the end slope and input
matrix of its last step (NaN where it has none: the first step, or after a fall), so that
a bicycle of the batch follows the same steps as a `Plant` of its own. `outputs` is the
yaw rate (and the pitch guess) of states not stepped here: a start, a fall.

Compiled by numba's JIT on first use and cached (`warm_up.py` warms it): the extension of
`ahead.py` takes no `prange`. `serial_step` and `serial_outputs` are the same in one
thread, for small batches.
"""

import math

from bike_lean_ros.model import dop853, kernels
from bike_lean_ros.model.layout import COORDINATE_INDEX
from bike_lean_ros.model.status import Status
import numba
import numpy as np

_jit = numba.njit(cache=True, error_model='numpy')
_OK, _FELL = int(Status.OK), int(Status.FELL)
_YAW = COORDINATE_INDEX['yaw']
_PITCH = COORDINATE_INDEX['pitch']


@_jit
def _advance(i, states, torques, duration, step_sizes, guesses, known_slopes, known_inputs,
             known_torques, model, tolerances, limits, status, end_times, yaw_rates):
    """Advance bicycle i by `duration` (`step`'s work for one bicycle)."""
    advanced = dop853.integrate(
        states[i].copy(), torques[i].copy(), duration, step_sizes[i], guesses[i], model,
        tolerances, limits, (known_slopes[i].copy(), known_inputs[i].copy(),
                             known_torques[i].copy()))
    status[i] = advanced.status
    end_times[i] = advanced.end_time
    step_sizes[i] = advanced.step_size
    guesses[i] = advanced.pitch_guess
    if advanced.status == _OK or advanced.status == _FELL:
        states[i, :] = advanced.state
    known_slopes[i, :] = advanced.end_slope
    known_inputs[i, :, :] = advanced.end_input
    known_torques[i, :] = torques[i]
    yaw_rates[i] = advanced.end_energies[1][_YAW]


@numba.njit(parallel=True, cache=True, error_model='numpy')
def step(states, torques, active, duration, step_sizes, guesses, known_slopes, known_inputs,
         known_torques, model, tolerances, limits, status, end_times, yaw_rates):
    """
    Advance each bicycle i with active[i] by `duration` [s] with torques[i] held, in place.

    `states` (N, 12), `torques` (N, inputs), `step_sizes` and `guesses` (N,), the known end
    slopes (N, 12), input matrices (N, 12, inputs) and their torques (N, inputs); `model`,
    `tolerances`, `limits` as `dop853.integrate` takes them. Writes each active bicycle's
    `status` (a `Status`), `end_times` (the fall's offset into the period, or `duration`)
    and `yaw_rates` (at the end; NaN unless it ended OK); a failed integration keeps its
    state, as `sim.Plant` does.
    """
    for i in numba.prange(states.shape[0]):
        if active[i]:
            _advance(i, states, torques, duration, step_sizes, guesses, known_slopes,
                     known_inputs, known_torques, model, tolerances, limits, status,
                     end_times, yaw_rates)


@_jit
def serial_step(states, torques, active, duration, step_sizes, guesses, known_slopes,
                known_inputs, known_torques, model, tolerances, limits, status, end_times,
                yaw_rates):
    """Do what `step` does, in one thread (for batches too small to wake the others)."""
    for i in range(states.shape[0]):
        if active[i]:
            _advance(i, states, torques, duration, step_sizes, guesses, known_slopes,
                     known_inputs, known_torques, model, tolerances, limits, status,
                     end_times, yaw_rates)


@_jit
def _output(i, states, guesses, model, yaw_rates):
    """Write the yaw rate of state i and keep its pitch as the guess (`outputs`' work)."""
    free_rider, p, masses, gravity = model
    q, rates, _, _ = kernels.energies(states[i].copy(), free_rider, guesses[i], p, masses,
                                      gravity)
    if not math.isnan(q[_PITCH]):
        guesses[i] = q[_PITCH]
    yaw_rates[i] = rates[_YAW]


@numba.njit(parallel=True, cache=True, error_model='numpy')
def outputs(states, chosen, guesses, model, yaw_rates):
    """
    Write the yaw rate [rad/s] of each chosen state, updating its pitch guess (in place).

    As `Bicycle.outputs` does for one state: NaN where no pitch grounds the front wheel.
    """
    for i in numba.prange(states.shape[0]):
        if chosen[i]:
            _output(i, states, guesses, model, yaw_rates)


@_jit
def serial_outputs(states, chosen, guesses, model, yaw_rates):
    """Do what `outputs` does, in one thread."""
    for i in range(states.shape[0]):
        if chosen[i]:
            _output(i, states, guesses, model, yaw_rates)


def warm_up(model):
    """Compile (or load from the cache) the kernels for the paper's two and three inputs."""
    for kernel, inputs in ((k, i) for k in (step, serial_step) for i in (2, 3)):
        states = np.array([model.upright_state(5.0)])
        shape = (1, states.shape[1])
        kernel(states, np.zeros((1, inputs)), np.ones(1, dtype=np.bool_), 0.005,
               np.full(1, 0.005), np.zeros(1), np.full(shape, math.nan),
               np.full(shape + (inputs,), math.nan), np.zeros((1, inputs)),
               model.kernel_model, (1e-11, 1e-11), (1.0, 1.0), np.zeros(1, dtype=np.int64),
               np.zeros(1), np.zeros(1))
    for kernel in (outputs, serial_outputs):
        kernel(states, np.ones(1, dtype=np.bool_), np.zeros(1), model.kernel_model,
               np.zeros(1))
