"""
The nonlinear bicycle with a leaning rider: state derivative, pitch, yaw rate, energy.

The generated Kane terms (`_generated_eom`) give, per body, the partial velocities and the
velocity-product accelerations; here they become the mass matrix M(q) and forcing f(q, u) of
the nine coordinates, and the five velocity constraints A(q) u = 0 eliminate the dependent
speeds (x, y, yaw, pitch and front wheel rates):

    u = T u_ind + w-terms,  T = [I; -A_dep^-1 A_ind],
    (T' M T) du_ind/dt = T' (f - M w),  w_dep = -A_dep^-1 dA/dt u.

Every function accepts complex input, so derivatives can be taken by complex step.
States and units are those of `bike_lean_ros.names` (benchmark signs: x forward, y right,
z down, positive yaw turns right).
"""

import cmath
import math

from bike_lean_ros import names
from bike_lean_ros.model import _generated_eom as eom
import numpy as np
from scipy import linalg

_REAL = eom.build(math.sin, math.cos, math.tan, math.sqrt)
_COMPLEX = eom.build(cmath.sin, cmath.cos, cmath.tan, cmath.sqrt)

COORDINATE_INDEX = {name: i for i, name in enumerate(eom.COORDINATES)}
# Coordinates whose rates the constraints make dependent.
DEPENDENT = tuple(COORDINATE_INDEX[n] for n in ('x', 'y', 'yaw', 'pitch', 'front_wheel_angle'))
# Independent speeds of the model with a free rider, in the order of the paper's states.
INDEPENDENT = tuple(COORDINATE_INDEX[n] for n in ('lean', 'rear_wheel_angle', 'steer',
                                                  'rider_lean'))
_DEPENDENT_LIST = list(DEPENDENT)
# Coordinates taken from the state as they are, and those of the configuration tuple
# (yaw, lean, pitch, steer, rider lean) that the generated functions receive.
_KINEMATIC_STATE_NAMES = ('x', 'y', 'rear_wheel_angle', 'front_wheel_angle')
_KINEMATIC_COORDINATES = [COORDINATE_INDEX[n] for n in _KINEMATIC_STATE_NAMES]
# d(state)/dt: coordinates' rates for the angle-like states, accelerations for the rates.
_ANGLE_STATES, _ANGLE_COORDINATES = (list(v) for v in zip(*(
    (names.FULL_STATE_INDEX[n], COORDINATE_INDEX[n]) for n in (
        'lean', 'steer', 'rider_lean', 'x', 'y', 'yaw', 'rear_wheel_angle',
        'front_wheel_angle'))))
_RATE_STATES, _RATE_COORDINATES = (list(v) for v in zip(*(
    (names.FULL_STATE_INDEX[n + '_rate'], COORDINATE_INDEX[c]) for n, c in (
        ('lean', 'lean'), ('steer', 'steer'), ('rider_lean', 'rider_lean'),
        ('rear_wheel', 'rear_wheel_angle')))))
_CONFIG_COORDINATES = [COORDINATE_INDEX[n] for n in ('yaw', 'lean', 'pitch', 'steer',
                                                     'rider_lean')]
RIGID_RIDER_STATES = tuple(n for n in names.STATES if not n.startswith('rider_lean'))


def _slices(layout):
    """Slice and shape of each named block of a flat generated output."""
    out, start = {}, 0
    for key, (rows, columns) in layout:
        out[key] = (slice(start, start + rows * columns), (rows, columns))
        start += rows * columns
    return out


_CONFIGURATION = _slices(eom.CONFIGURATION_LAYOUT)
_VELOCITY = _slices(eom.VELOCITY_LAYOUT)
_INPUT_FORCES = np.array(eom.INPUT_FORCES)
_CONFIGURATION_NONZERO = np.array(eom.CONFIGURATION_NONZERO)
_VELOCITY_NONZERO = np.array(eom.VELOCITY_NONZERO)
_CONFIGURATION_SIZE = sum(r * c for _, (r, c) in eom.CONFIGURATION_LAYOUT)
_VELOCITY_SIZE = sum(r * c for _, (r, c) in eom.VELOCITY_LAYOUT)


def _block(flat, blocks, kind):
    where, shape = blocks[kind]
    return flat[where].reshape(shape)


# LAPACK's LU directly: numpy.linalg's checks cost more than these 5x5 solves themselves.
_LU = {dtype: linalg.get_lapack_funcs(('getrf', 'getrs', 'gesv'), dtype=dtype)
       for dtype in (np.float64, np.complex128)}


class PitchError(RuntimeError):
    """The holonomic constraint has no solution near the guess (the bicycle is on its side)."""


class Bicycle:
    """
    The bicycle of Peterson & Hubbard 2008, or with `rigid_rider` the Whipple bicycle.

    The state is `names.FULL_STATES`: the paper's seven states then x, y, yaw and the wheel
    angles. With a rigid rider the rider lean and its rate stay zero.
    """

    def __init__(self, parameters, rigid_rider=False):
        self.parameters = parameters
        self.rigid_rider = rigid_rider
        self._p = parameters.as_tuple
        self._masses = np.array([parameters[f'm{b}'] for b in eom.BODIES])
        self.independent = INDEPENDENT[:3] if rigid_rider else INDEPENDENT
        self.states = RIGID_RIDER_STATES if rigid_rider else names.STATES
        self._independent_list = list(self.independent)
        self._pitch_guess = 0.0

    # -- configuration ---------------------------------------------------------------------
    def pitch(self, lean, steer, guess=None):
        """Rear frame pitch [rad] that puts the front wheel on the ground (Newton, to 1e-12)."""
        f = (_COMPLEX if isinstance(lean + steer, complex) else _REAL)['holonomic']
        pitch = self._pitch_guess if guess is None else guess
        for _ in range(30):
            height, slope = f(lean, pitch, steer, self._p)
            step = height / slope
            pitch = pitch - step
            if abs(step) < 1e-14:
                if not isinstance(pitch, complex):
                    self._pitch_guess = pitch
                return pitch
        raise PitchError(f'no pitch puts the front wheel on the ground at lean {lean!r} rad, '
                         f'steer {steer!r} rad')

    def contact_height(self, lean, steer, pitch):
        """Residual of the holonomic constraint: the front contact's height [m]."""
        return _REAL['holonomic'](lean, pitch, steer, self._p)[0]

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
        gen = _COMPLEX if complex_step else _REAL
        # Python floats: the generated arithmetic is several times slower on numpy scalars.
        state = np.asarray(state).tolist()
        config = self._configuration(state)
        dtype = np.complex128 if complex_step else np.float64
        flat = np.zeros(_CONFIGURATION_SIZE, dtype=dtype)
        flat[_CONFIGURATION_NONZERO] = gen['configuration_terms'](*config, self._p)
        getrf, getrs, _ = _LU[dtype]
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
        q[_KINEMATIC_COORDINATES] = [state[s[n]] for n in _KINEMATIC_STATE_NAMES]
        q[_CONFIG_COORDINATES] = config
        return gen, flat, (lu, pivots), t_matrix, q, rates

    def rates(self, state):
        """Return the configuration q and the rates dq/dt of all nine coordinates."""
        _, _, _, _, q, rates = self._kinematics(state)
        return q, rates

    def solve(self, state, torques=(0.0, 0.0), generalized_forces=None):
        """
        All coordinate rates and accelerations at a state.

        Returns (configuration q, rates dq/dt, accelerations d2q/dt2, reduced mass matrix,
        mass matrix), indexed by `_generated_eom.COORDINATES`. `torques` are (rider lean,
        rear wheel) [N m]; `generalized_forces` (9,) adds forces on the coordinates (e.g.
        the benchmark's lean and steer torques).
        """
        torques = np.asarray(torques)
        if np.iscomplexobj(torques) and not np.iscomplexobj(state):
            state = np.asarray(state, dtype=complex)
        gen, flat, (lu, pivots), t_matrix, q, rates = self._kinematics(state)
        dtype = flat.dtype.type
        _, getrs, gesv = _LU[dtype]
        vflat = np.zeros(_VELOCITY_SIZE, dtype=dtype)
        vflat[_VELOCITY_NONZERO] = gen['velocity_terms'](*q[_CONFIG_COORDINATES].tolist(),
                                                         *rates.tolist(), self._p)
        w_terms = np.zeros(9, dtype=dtype)
        w_terms[_DEPENDENT_LIST] = -getrs(lu, pivots, _block(
            vflat, _VELOCITY, 'constraint_rate'))[0][:, 0]

        jacobian = _block(flat, _CONFIGURATION, 'J')
        mass_matrix = jacobian.T @ _block(flat, _CONFIGURATION, 'K')
        forcing = jacobian.T @ vflat[_VELOCITY['force_terms'][0]] + _INPUT_FORCES @ torques
        if generalized_forces is not None:
            forcing = forcing + np.asarray(generalized_forces)

        reduced_mass = t_matrix.T @ mass_matrix @ t_matrix
        reduced_forcing = t_matrix.T @ (forcing - mass_matrix @ w_terms)
        accelerations = t_matrix @ gesv(reduced_mass, reduced_forcing)[2] + w_terms
        return q, rates, accelerations, reduced_mass, mass_matrix

    def state_derivative(self, state, torques=(0.0, 0.0), generalized_forces=None):
        """d(state)/dt for `names.FULL_STATES` under the input torques [N m]."""
        _, rates, acc, _, _ = self.solve(state, torques, generalized_forces)
        derivative = np.empty(len(names.FULL_STATES), dtype=acc.dtype)
        derivative[_ANGLE_STATES] = rates[_ANGLE_COORDINATES]
        derivative[_RATE_STATES] = acc[_RATE_COORDINATES]
        return derivative

    # -- outputs ---------------------------------------------------------------------------
    def outputs(self, state):
        """Quantities derived from a state: pitch, dependent rates and energy (a dict)."""
        _, flat, _, _, q, rates = self._kinematics(state)
        mass_matrix = _block(flat, _CONFIGURATION, 'J').T @ _block(flat, _CONFIGURATION, 'K')
        c = COORDINATE_INDEX
        heights = np.array(_REAL['heights'](q[c['lean']], q[c['pitch']], q[c['steer']],
                                            q[c['rider_lean']], self._p))
        kinetic = 0.5 * rates @ mass_matrix @ rates
        potential = self.parameters['g'] * self._masses @ heights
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

    def yaw_rate(self, state):
        """Yaw rate [rad/s] (positive turns right) from the nonholonomic constraints."""
        return self.rates(state)[1][COORDINATE_INDEX['yaw']]

    def upright_state(self, speed):
        """Return the upright, straight-running state at `speed` [m/s] (wheel rate -v/rR)."""
        state = np.zeros(len(names.FULL_STATES))
        state[names.FULL_STATE_INDEX['rear_wheel_rate']] = -speed / self.parameters['rR']
        return state
