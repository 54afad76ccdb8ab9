"""
The nonlinear bicycle with a leaning rider: state derivative, pitch, yaw rate, energy.

The generated Kane terms (`_generated_eom`) give, per body, the partial velocities and the
velocity-product accelerations; here they become the mass matrix M(q) and forcing f(q, u) of
the nine coordinates, and the five velocity constraints A(q) u = 0 eliminate the dependent
speeds (x, y, yaw, pitch and front wheel rates):

    u = T u_ind + w-terms,  T = [I; -A_dep^-1 A_ind],
    (T' M T) du_ind/dt = T' (f - M w),  w_dep = -A_dep^-1 dA/dt u.

Every function accepts complex input, so derivatives can be taken by complex step.
States and units are those of `bike_lean_ros.core.names` (benchmark signs: x forward, y right,
z down, positive yaw turns right).
"""

import cmath
import functools
import math
import threading
from typing import NamedTuple

from bike_lean_ros.core import conventions, names
from bike_lean_ros.model import _generated_eom as eom
from bike_lean_ros.model import ahead, holonomic
from bike_lean_ros.model.layout import ANGLE_COORDINATES, ANGLE_STATES, \
    CONFIG_COORDINATES, CONFIGURATION_BLOCKS, CONFIGURATION_NONZERO, CONFIGURATION_SIZE, \
    COORDINATE_INDEX, DEPENDENT, INDEPENDENT, INPUT_FORCES, KINEMATIC_COORDINATES, \
    KINEMATIC_STATE_NAMES, RATE_COORDINATES, RATE_STATES, VELOCITY_BLOCKS, \
    VELOCITY_NONZERO, VELOCITY_SIZE
from bike_lean_ros.model.status import Advanced, Status
import numpy as np

_REAL = eom.build(math.sin, math.cos, math.tan, math.sqrt)
_real_pitch = holonomic.newton(_REAL['holonomic'])
_COMPLEX = eom.build(cmath.sin, cmath.cos, cmath.tan, cmath.sqrt)
_DEPENDENT_LIST = list(DEPENDENT)
_ANGLE_STATES, _ANGLE_COORDINATES = list(ANGLE_STATES), list(ANGLE_COORDINATES)
_RATE_STATES, _RATE_COORDINATES = list(RATE_STATES), list(RATE_COORDINATES)
_KINEMATIC_COORDINATES = list(KINEMATIC_COORDINATES)
_CONFIG_COORDINATES = list(CONFIG_COORDINATES)
_COMPILED = {}   # the compiled kernels, on first use (ahead.py's, or numba's: ~0.5 s)
_IMPORTING = threading.RLock()


def _say_if_compiling():
    """Say on stderr, once, that numba compiles the kernels now (a cache that is empty)."""
    import os
    import pathlib
    import sys
    here = pathlib.Path(__file__).resolve().parent
    where = pathlib.Path(os.environ['NUMBA_CACHE_DIR']) if os.environ.get('NUMBA_CACHE_DIR') \
        else here / '__pycache__'
    if not any(where.rglob('kernels*.nbi')) if where.is_dir() else True:
        print("bike_lean_ros: compiling the plant's numba kernels (once, a minute or so; later "
              'starts load them from the cache)', file=sys.stderr, flush=True)


def _load_compiled():
    """Fill `_COMPILED`: the kernels compiled ahead of time if fresh, else numba's JIT."""
    module = ahead.load()
    if module is not None:      # one extension: rates, derivative, energies, integrate
        _COMPILED.update(kernels=module, dop853=module, kind='ahead of time')
        return
    _say_if_compiling()
    from bike_lean_ros.model import dop853, kernels as jit_kernels
    _COMPILED.update(kernels=jit_kernels, dop853=dop853, kind='numba JIT')


def kernels():
    """Return the module of the compiled rates, derivative and energies (loaded once)."""
    if 'kernels' not in _COMPILED:
        with _IMPORTING:         # a preload in another thread (sim.Plant.preload) first
            if 'kernels' not in _COMPILED:
                _load_compiled()
    return _COMPILED['kernels']


def integrator():
    """Return the module of the compiled DOP853 `integrate`, loading it on first use."""
    if 'dop853' not in _COMPILED:
        kernels()
    return _COMPILED['dop853']


def compiled_kind():
    """Return which compiled kernels this process runs: 'ahead of time' or 'numba JIT'."""
    kernels()
    return _COMPILED['kind']


class Integration(NamedTuple):
    """What `Bicycle.integrate` returns."""

    state: np.ndarray          # the state at the end, or where the bicycle fell
    step_size: float           # [s] the step to try first next time
    status: Status
    end_time: float            # [s from the start] the duration, or the fall time
    evaluations: int           # derivative evaluations
    end_slope: np.ndarray      # d(state)/dt at the end (NaN unless OK)
    end_input: np.ndarray      # d(end_slope)/d(torques) (NaN unless OK)
    outputs: dict              # `Bicycle.outputs` of the end state (None unless OK)


def _unknown(inputs):
    """Return the stand-in of `integrate`'s `known` when there is none, for `inputs` torques."""
    return (np.full(len(names.FULL_STATES), math.nan),
            np.full((len(names.FULL_STATES), inputs), math.nan), np.zeros(inputs))


_UNKNOWN = {count: _unknown(count) for count in (len(names.INPUTS), len(names.ALL_INPUTS))}
RIGID_RIDER_STATES = tuple(n for n in names.STATES if not n.startswith('rider_lean'))


def _block(flat, blocks, kind):
    start, stop, rows, columns = blocks[kind]
    return flat[start:stop].reshape((rows, columns))


_CONFIGURATION, _VELOCITY = CONFIGURATION_BLOCKS, VELOCITY_BLOCKS


@functools.cache
def _lu(dtype):
    """
    Return LAPACK's getrf, getrs and gesv for the dtype.

    LAPACK directly: numpy.linalg's checks cost more than these 5x5 solves themselves.
    Imported on first use: the plant's real states take the compiled kernels, and a node
    that never solves here starts without scipy.linalg.
    """
    from scipy import linalg
    return linalg.get_lapack_funcs(('getrf', 'getrs', 'gesv'), dtype=dtype)


def _outputs(q, rates, kinetic, potential):
    """Return the dict of `Bicycle.outputs` from q, dq/dt and the energies [J]."""
    c = COORDINATE_INDEX
    return {
        'pitch': q[c['pitch']],
        'yaw_rate': rates[c['yaw']],
        'pitch_rate': rates[c['pitch']],
        'front_wheel_rate': rates[c['front_wheel_angle']],
        'x_rate': rates[c['x']],
        'y_rate': rates[c['y']],
        'energy': kinetic + potential,
        'kinetic_energy': kinetic,
        'potential_energy': potential,
    }


class PitchError(RuntimeError):
    """The holonomic constraint has no solution near the guess (the bicycle is on its side)."""


class Bicycle:
    """
    The bicycle of Peterson & Hubbard 2008, or with `rigid_rider` the Whipple bicycle.

    The state is `names.FULL_STATES`: the paper's seven states then x, y, yaw and the wheel
    angles. With a rigid rider the rider lean and its rate stay zero. Real states are
    evaluated by the compiled kernels of `kernels.py` unless `compiled` is False; complex
    ones (complex step) always by the Python code here, which is the reference for both.
    """

    def __init__(self, parameters, rigid_rider=False, compiled=True, terms=None):
        if not rigid_rider and not getattr(parameters, 'has_rider', True):
            # A Whipple bicycle of model/catalog.py: its upper body has no mass to lean.
            raise ValueError(f'{parameters.source}: no upper body to lean (a Whipple '
                             'bicycle): lock the rider (rigid_rider=True) or give a rider')
        self.parameters = parameters
        # The generated terms of real arithmetic (another implementation's, to time it).
        self.terms = _REAL if terms is None else terms
        self.rigid_rider = rigid_rider
        self.compiled = compiled
        self._p = parameters.as_tuple
        self._p_array = np.array(self._p, dtype=float)   # what the compiled kernels take
        self._masses = np.array([parameters[f'm{b}'] for b in eom.BODIES], dtype=float)
        # What the compiled integrator takes of the model.
        self._kernel_model = (not rigid_rider, self._p_array, self._masses,
                              float(parameters['g']))
        self.independent = INDEPENDENT[:3] if rigid_rider else INDEPENDENT
        self.states = RIGID_RIDER_STATES if rigid_rider else names.STATES
        self._independent_list = list(self.independent)
        self._pitch_guess = 0.0

    @property
    def kernel_model(self):
        """Return what the compiled integrator takes of the model: (free rider, p, masses, g)."""
        return self._kernel_model

    @property
    def default_terms(self):
        """Whether the model runs the package's own equations (not another implementation's)."""
        return self.terms is _REAL

    # -- configuration ---------------------------------------------------------------------
    def pitch(self, lean, steer, guess=None):
        """
        Rear frame pitch [rad] that puts the front wheel on the ground (Newton, to 1e-14).

        The Newton solve is `holonomic.newton`'s, run as Python on the real terms (the
        compiled kernels run the same code): linearizing needs no numba. For a complex lean
        or steer (complex step) one Newton step in complex arithmetic from the real root
        adds the imaginary part: the residual there is first order in the imaginary parts,
        so the step is exact to the order complex step uses.
        """
        real = _real_pitch(float(lean.real), float(steer.real),
                           float(self._pitch_guess if guess is None else guess), self._p)
        if math.isnan(real):
            raise PitchError(f'no pitch puts the front wheel on the ground at lean {lean!r} '
                             f'rad, steer {steer!r} rad')
        if isinstance(lean + steer, complex):
            height, slope = _COMPLEX['holonomic'](lean, real, steer, self._p)
            return real - height / slope
        self._pitch_guess = real
        return real

    def contact_height(self, lean, steer, pitch):
        """Residual of the holonomic constraint: the front contact's height [m]."""
        return self.terms['holonomic'](lean, pitch, steer, self._p)[0]

    # -- dynamics --------------------------------------------------------------------------
    def _configuration(self, state):
        s = names.FULL_STATE_INDEX
        lean, steer = state[s['lean']], state[s['steer']]
        rider = 0.0 if self.rigid_rider else state[s['rider_lean']]
        pitch = self.pitch(lean, steer)
        return state[s['yaw']], lean, pitch, steer, rider

    def _speeds(self, state):
        s = names.FULL_STATE_INDEX
        speeds = [state[s['lean_rate']], state[s['rear_wheel_rate']], state[s['steer_rate']]]
        if not self.rigid_rider:
            speeds.append(state[s['rider_lean_rate']])
        return np.array(speeds)

    def _kinematics(self, state):
        """Evaluate the configuration terms and all nine rates at a state (no accelerations)."""
        complex_step = np.iscomplexobj(state)
        gen = _COMPLEX if complex_step else self.terms
        # Python floats: the generated arithmetic is several times slower on numpy scalars.
        state = np.asarray(state).tolist()
        config = self._configuration(state)
        dtype = np.complex128 if complex_step else np.float64
        flat = np.zeros(CONFIGURATION_SIZE, dtype=dtype)
        flat[CONFIGURATION_NONZERO] = gen['configuration_terms'](*config, self._p)
        getrf, getrs, _ = _lu(dtype)
        constraint = _block(flat, _CONFIGURATION, 'constraint_matrix')
        ind, dep = self._independent_list, _DEPENDENT_LIST
        lu, pivots, _ = getrf(constraint[:, dep])
        # T maps the independent speeds to all nine; rows of locked coordinates stay zero.
        t_matrix = np.zeros((9, len(ind)), dtype=dtype)
        t_matrix[ind, range(len(ind))] = 1.0
        t_matrix[dep] = -getrs(lu, pivots, constraint[:, ind])[0]
        rates = t_matrix @ self._speeds(state)
        q = np.zeros(9, dtype=dtype)
        s = names.FULL_STATE_INDEX
        q[_KINEMATIC_COORDINATES] = [state[s[n]] for n in KINEMATIC_STATE_NAMES]
        q[_CONFIG_COORDINATES] = config
        return gen, flat, (lu, pivots), t_matrix, q, rates

    def _real(self, state):
        """Return the state as a float array if the compiled kernels take it, else None."""
        if not self.compiled:
            return None
        if type(state) is np.ndarray and state.dtype == np.float64 \
                and state.flags.c_contiguous:
            return state     # the plant's own state, every tick: no copy, no checks
        if np.iscomplexobj(state):
            return None
        return np.ascontiguousarray(state, dtype=float)

    def _checked_pitch(self, pitch, state):
        """Keep a compiled kernel's pitch as the next guess; raise if there was none."""
        if math.isnan(pitch):
            s = names.FULL_STATE_INDEX
            self.pitch(state[s['lean']], state[s['steer']])   # raises PitchError
        self._pitch_guess = pitch

    def rates(self, state):
        """Return the configuration q and the rates dq/dt of all nine coordinates."""
        real = self._real(state)
        if real is not None:
            q, rates = kernels().rates(real, not self.rigid_rider, self._pitch_guess,
                                       self._p_array)
            self._checked_pitch(q[COORDINATE_INDEX['pitch']], real)
            return q, rates
        _, _, _, _, q, rates = self._kinematics(state)
        return q, rates

    def solve(self, state, torques=(0.0, 0.0), generalized_forces=None):
        """
        All coordinate rates and accelerations at a state.

        Returns (configuration q, rates dq/dt, accelerations d2q/dt2, reduced mass matrix,
        mass matrix), indexed by `_generated_eom.COORDINATES`. `torques` are (rider lean,
        rear wheel) or (rider lean, rear wheel, steer) [N m] (names.ALL_INPUTS);
        `generalized_forces` (9,) adds forces on the coordinates (e.g. the benchmark's
        lean torque).
        """
        torques = np.asarray(torques)
        if np.iscomplexobj(torques) and not np.iscomplexobj(state):
            state = np.asarray(state, dtype=complex)
        gen, flat, (lu, pivots), t_matrix, q, rates = self._kinematics(state)
        dtype = flat.dtype.type
        _, getrs, gesv = _lu(dtype)
        vflat = np.zeros(VELOCITY_SIZE, dtype=dtype)
        vflat[VELOCITY_NONZERO] = gen['velocity_terms'](*q[_CONFIG_COORDINATES].tolist(),
                                                        *rates.tolist(), self._p)
        w_terms = np.zeros(9, dtype=dtype)
        w_terms[_DEPENDENT_LIST] = -getrs(lu, pivots, _block(
            vflat, _VELOCITY, 'constraint_rate'))[0][:, 0]

        jacobian = _block(flat, _CONFIGURATION, 'J')
        mass_matrix = jacobian.T @ _block(flat, _CONFIGURATION, 'K')
        forcing = (jacobian.T @ _block(vflat, _VELOCITY, 'force_terms')[:, 0]
                   + INPUT_FORCES[:, :len(torques)] @ torques)
        if generalized_forces is not None:
            forcing = forcing + np.asarray(generalized_forces)

        reduced_mass = t_matrix.T @ mass_matrix @ t_matrix
        reduced_forcing = t_matrix.T @ (forcing - mass_matrix @ w_terms)
        accelerations = t_matrix @ gesv(reduced_mass, reduced_forcing)[2] + w_terms
        return q, rates, accelerations, reduced_mass, mass_matrix

    def state_derivative(self, state, torques=(0.0, 0.0), generalized_forces=None):
        """d(state)/dt for `names.FULL_STATES` under 2 or 3 input torques [N m] (ALL_INPUTS)."""
        real = self._real(state) if generalized_forces is None else None
        if real is not None and not np.iscomplexobj(torques):
            derivative, pitch = kernels().derivative(
                real, np.asarray(torques, dtype=float), not self.rigid_rider,
                self._pitch_guess, self._p_array)
            self._checked_pitch(pitch, real)
            return derivative
        _, rates, acc, _, _ = self.solve(state, torques, generalized_forces)
        derivative = np.empty(len(names.FULL_STATES), dtype=acc.dtype)
        derivative[_ANGLE_STATES] = rates[_ANGLE_COORDINATES]
        derivative[_RATE_STATES] = acc[_RATE_COORDINATES]
        return derivative

    def integrate(self, state, torques, duration, step_size, rtol, atol, lean_limit,
                  rider_lean_limit, known=None):
        """
        Advance a real state `duration` [s] with the torques held (compiled DOP853).

        Stops where |lean| reaches `lean_limit` or |rider lean| `rider_lean_limit` [rad].
        `known`: (end slope, end input matrix, torques) of the previous call if it ended at
        this state, which spares one evaluation. Returns an `Integration`; unless its status
        is OK the end slope is NaN and the outputs None.
        """
        torques = np.asarray(torques, dtype=float)
        if known is not None and len(known[2]) != len(torques):
            known = None     # the previous step had another set of inputs
        advanced = Advanced._make(integrator().integrate(
            self._real(state), torques, float(duration), float(step_size),
            self._pitch_guess, self._kernel_model, (float(rtol), float(atol)),
            (float(lean_limit), float(rider_lean_limit)),
            tuple(known or _UNKNOWN[len(torques)])))
        self._pitch_guess = advanced.pitch_guess
        status = Status(advanced.status)
        return Integration(advanced.state, advanced.step_size, status, advanced.end_time,
                           advanced.evaluations, advanced.end_slope, advanced.end_input,
                           _outputs(*advanced.end_energies) if status is Status.OK else None)

    # -- outputs ---------------------------------------------------------------------------
    def outputs(self, state):
        """Quantities derived from a state: pitch, dependent rates and energy (a dict)."""
        c = COORDINATE_INDEX
        real = self._real(state)
        if real is not None:
            q, rates, kinetic, potential = kernels().energies(
                real, not self.rigid_rider, self._pitch_guess, self._p_array, self._masses,
                self.parameters['g'])
            self._checked_pitch(q[c['pitch']], real)
        else:
            _, flat, _, _, q, rates = self._kinematics(state)
            mass_matrix = (_block(flat, _CONFIGURATION, 'J').T
                           @ _block(flat, _CONFIGURATION, 'K'))
            heights = np.array(self.terms['heights'](
                q[c['lean']], q[c['pitch']], q[c['steer']], q[c['rider_lean']], self._p))
            kinetic = 0.5 * rates @ mass_matrix @ rates
            potential = self.parameters['g'] * self._masses @ heights
        return _outputs(q, rates, kinetic, potential)

    def upright_state(self, speed):
        """Return the upright, straight-running state at `speed` [m/s] (wheel rate -v/rR)."""
        state = np.zeros(len(names.FULL_STATES))
        state[names.FULL_STATE_INDEX['rear_wheel_rate']] = conventions.speed_to_rear_wheel_rate(
            speed, self.parameters['rR'])
        return state
