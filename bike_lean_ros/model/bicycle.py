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

_REAL = eom.build(math.sin, math.cos, math.tan, math.sqrt)
_COMPLEX = eom.build(cmath.sin, cmath.cos, cmath.tan, cmath.sqrt)

COORDINATE_INDEX = {name: i for i, name in enumerate(eom.COORDINATES)}
# Coordinates whose rates the constraints make dependent.
DEPENDENT = tuple(COORDINATE_INDEX[n] for n in ('x', 'y', 'yaw', 'pitch', 'front_wheel_angle'))
# Independent speeds of the model with a free rider, in the order of the paper's states.
INDEPENDENT = tuple(COORDINATE_INDEX[n] for n in ('lean', 'rear_wheel_angle', 'steer',
                                                  'rider_lean'))
_DEPENDENT_LIST = list(DEPENDENT)
RIGID_RIDER_STATES = tuple(n for n in names.STATES if not n.startswith('rider_lean'))


def _blocks(layout, kinds):
    """Slices of the flat generated output: one block per kind, all bodies stacked."""
    offsets, start = {}, 0
    for kind in kinds:
        keys = [k for k, _ in layout if k == kind or k.startswith(kind + '_')]
        shapes = {shape for k, shape in layout if k in keys}
        assert len(shapes) == 1, kind
        (rows, columns), = shapes
        size = rows * columns * len(keys)
        shape = (len(keys), rows, columns) if len(keys) > 1 else (rows, columns)
        offsets[kind] = (slice(start, start + size), shape)
        start += size
    assert start == sum(r * c for _, (r, c) in layout)
    return offsets


_CONFIGURATION = _blocks(eom.CONFIGURATION_LAYOUT, ('I', 'Jv', 'Jw', 'constraint_matrix'))
_VELOCITY = _blocks(eom.VELOCITY_LAYOUT, ('av', 'aw', 'constraint_rate'))
# Entries (xx, yy, zz, xy, yz, xz) of the generated inertias, placed in a 3x3 matrix.
_INERTIA_ENTRIES = (0, 3, 5, 3, 1, 4, 5, 4, 2)


def _block(flat, blocks, kind):
    where, shape = blocks[kind]
    return flat[where].reshape(shape)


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
        self._gravity = np.zeros((len(self._masses), 3))
        self._gravity[:, 2] = self._masses * parameters['g']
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

    def solve(self, state, torques=(0.0, 0.0), generalized_forces=None):
        """
        All coordinate rates and accelerations at a state.

        Returns (configuration q, rates dq/dt, accelerations d2q/dt2, reduced mass matrix),
        indexed by `_generated_eom.COORDINATES`. `torques` are (rider lean, rear wheel) [N m];
        `generalized_forces` (9,) adds forces on the coordinates (e.g. the benchmark's lean
        and steer torques).
        """
        complex_step = any(isinstance(v, complex) for v in state)
        gen = _COMPLEX if complex_step else _REAL
        config = self._configuration(state)
        flat = np.array(gen['configuration_terms'](*config, self._p))
        inertia = _block(flat, _CONFIGURATION, 'I')[:, _INERTIA_ENTRIES, 0].reshape(-1, 3, 3)
        jv = _block(flat, _CONFIGURATION, 'Jv')
        jw = _block(flat, _CONFIGURATION, 'Jw')
        constraint = _block(flat, _CONFIGURATION, 'constraint_matrix')

        ind, dep = self._independent_list, _DEPENDENT_LIST
        a_dep = constraint[:, dep]
        a_dep_inverse = np.linalg.inv(a_dep)
        # T maps the independent speeds to all nine; rows of locked coordinates stay zero.
        t_matrix = np.zeros((9, len(ind)), dtype=flat.dtype)
        t_matrix[ind, range(len(ind))] = 1.0
        t_matrix[dep] = -a_dep_inverse @ constraint[:, ind]
        rates = t_matrix @ self._speeds(state)

        vflat = np.array(gen['velocity_terms'](*config, *rates, self._p))
        av = _block(vflat, _VELOCITY, 'av')[:, :, 0]
        aw = _block(vflat, _VELOCITY, 'aw')[:, :, 0]
        w_terms = np.zeros(9, dtype=vflat.dtype)
        w_terms[dep] = -a_dep_inverse @ _block(vflat, _VELOCITY, 'constraint_rate')[:, 0]

        m = self._masses
        mass_matrix = (np.einsum('b,bki,bkj->ij', m, jv, jv)
                       + np.einsum('bki,bkl,blj->ij', jw, inertia, jw))
        omega = jw @ rates
        i_omega = np.einsum('bkl,bl->bk', inertia, omega)
        gyroscopic = np.einsum('bkl,bl->bk', inertia, aw) + np.cross(omega, i_omega)
        forcing = (np.einsum('bki,bk->i', jv, self._gravity - m[:, None] * av)
                   - np.einsum('bki,bk->i', jw, gyroscopic))
        forcing = forcing + np.array(gen['input_forces'](*config[1:], self._p)).reshape(
            9, 2) @ np.asarray(torques)
        if generalized_forces is not None:
            forcing = forcing + np.asarray(generalized_forces)

        reduced_mass = t_matrix.T @ mass_matrix @ t_matrix
        reduced_forcing = t_matrix.T @ (forcing - mass_matrix @ w_terms)
        accelerations = t_matrix @ np.linalg.solve(reduced_mass, reduced_forcing) + w_terms
        q = np.zeros(9, dtype=flat.dtype)
        s = names.FULL_STATE_INDEX
        for name, value in (('x', state[s['x']]), ('y', state[s['y']]),
                            ('yaw', config[0]), ('lean', config[1]), ('pitch', config[2]),
                            ('steer', config[3]), ('rider_lean', config[4]),
                            ('rear_wheel_angle', state[s['rear_wheel_angle']]),
                            ('front_wheel_angle', state[s['front_wheel_angle']])):
            q[COORDINATE_INDEX[name]] = value
        return q, rates, accelerations, reduced_mass, mass_matrix

    def state_derivative(self, state, torques=(0.0, 0.0), generalized_forces=None):
        """d(state)/dt for `names.FULL_STATES` under the input torques [N m]."""
        _, rates, acc, _, _ = self.solve(state, torques, generalized_forces)
        c = COORDINATE_INDEX
        derivative = np.empty(len(names.FULL_STATES), dtype=acc.dtype)
        for state_name, coordinate in (('lean', 'lean'), ('steer', 'steer'),
                                       ('rider_lean', 'rider_lean'),
                                       ('x', 'x'), ('y', 'y'), ('yaw', 'yaw'),
                                       ('rear_wheel_angle', 'rear_wheel_angle'),
                                       ('front_wheel_angle', 'front_wheel_angle')):
            derivative[names.FULL_STATE_INDEX[state_name]] = rates[c[coordinate]]
        for state_name, coordinate in (('lean_rate', 'lean'), ('steer_rate', 'steer'),
                                       ('rider_lean_rate', 'rider_lean'),
                                       ('rear_wheel_rate', 'rear_wheel_angle')):
            derivative[names.FULL_STATE_INDEX[state_name]] = acc[c[coordinate]]
        return derivative

    # -- outputs ---------------------------------------------------------------------------
    def outputs(self, state):
        """Quantities derived from a state: pitch, dependent rates and energy (a dict)."""
        q, rates, _, _, mass_matrix = self.solve(state)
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
        return self.solve(state)[1][COORDINATE_INDEX['yaw']]

    def upright_state(self, speed):
        """Return the upright, straight-running state at `speed` [m/s] (wheel rate -v/rR)."""
        state = np.zeros(len(names.FULL_STATES))
        state[names.FULL_STATE_INDEX['rear_wheel_rate']] = -speed / self.parameters['rR']
        return state
