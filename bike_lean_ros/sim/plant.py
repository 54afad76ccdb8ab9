"""
The plant's step: the bicycle's state and simulation time, one control period at a time.

The plant integrates the nonlinear model over one control period with the torques held
(zero-order hold) with DOP853: compiled (`Bicycle.integrate`, carrying its step
size from tick to tick), or scipy's `solve_ivp` for a model built with `compiled=False`.
`Plant.step` is the one step function: the ROS plant node calls it every tick, and
`sim.loop.run` calls it, so the two agree step for step.
"""

from dataclasses import dataclass, field
import math
import threading

from bike_lean_ros.core import names
from bike_lean_ros.model.bicycle import PitchError
from bike_lean_ros.model.layout import COORDINATE_INDEX
from bike_lean_ros.model.status import Status
import numpy as np

# Integration tolerances: tight enough that the energy of a torque-free run drifts by less
# than 1e-8 (relative) over 10 s (see test_model.py).
RTOL = 1e-11
ATOL = 1e-11
DEFAULT_LEAN_LIMIT = math.radians(60.0)
# The hinge has no stop in the model: past this the rider has fallen off the bicycle.
DEFAULT_RIDER_LEAN_LIMIT = math.radians(60.0)


@dataclass
class Plant:
    """The bicycle's state and simulation time, advanced one control period at a time."""

    model: object
    state: np.ndarray
    time: float = 0.0
    lean_limit: float = DEFAULT_LEAN_LIMIT
    rider_lean_limit: float = DEFAULT_RIDER_LEAN_LIMIT
    fallen: bool = False
    fall_time: float = None
    failure: str = None        # why the integration failed, if it did (then also fallen)
    initial: np.ndarray = field(init=False)
    step_size: float = field(init=False, default=None)   # [s] the integrator's next try
    # (state, slope, input matrix, torques, outputs) at the end of the last step, while
    # valid: while self.state is that array (never changed in place).
    _end: tuple = field(init=False, default=None, repr=False)
    # (q, rates) of the last state whose pitch was found (`kinematics`).
    _kinematics: tuple = field(init=False, default=None, repr=False)

    def __post_init__(self):
        self.state = np.array(self.state, dtype=float)
        self.initial = self.state.copy()

    def restore_initial_state(self):
        """Back to the initial state, upright again; the time runs on."""
        self.state = self.initial.copy()
        self.fallen = False
        self.fall_time = None
        self.failure = None
        self.step_size = None
        self._end = None

    def step(self, torques, dt):
        """
        Integrate for `dt` [s] with `torques` [N m] held; stop where the lean limit is hit.

        Returns the new state. Once fallen the state stays frozen (time still advances).
        An integration that fails (a configuration where no pitch grounds the front wheel,
        or a step size that vanishes) also freezes it as fallen, with `failure` saying why.
        """
        if self.fallen:
            self.time += dt
            return self.state
        # Two torques (names.INPUTS) or three (names.ALL_INPUTS: the steer torque too).
        torques = tuple(float(torque) for torque in torques)
        if self.model.compiled:
            return self._compiled_step(torques, dt)
        lean = names.FULL_STATE_INDEX['lean']
        rider = names.FULL_STATE_INDEX['rider_lean']
        limit, rider_limit = self.lean_limit, self.rider_lean_limit

        def fall(t, y):
            # The frame on the ground, or the rider's upper body past what a body can do.
            return min(limit - abs(y[lean]), rider_limit - abs(y[rider]))
        fall.terminal = True

        from scipy.integrate import solve_ivp   # only for models built with compiled=False
        try:
            solution = solve_ivp(lambda t, y: self.model.state_derivative(y, torques),
                                 (0.0, dt), self.state, method='DOP853', rtol=RTOL,
                                 atol=ATOL, events=fall)
        except PitchError as error:
            return self._failed(f'integration failed at t = {self.time:.6f} s: {error}',
                                0.0, dt)
        if solution.status < 0:
            return self._failed(f'integration failed at t = {self.time:.6f} s: '
                                f'{solution.message}', 0.0, dt)
        self.state = solution.y[:, -1].copy()
        if solution.status == 1:
            self.fallen = True
            self.fall_time = self.time + float(solution.t_events[0][0])
        self.time += dt
        return self.state

    def _compiled_step(self, torques, dt):
        # The derivative is affine in the torques: the last step's end slope and input
        # matrix give the slope under the new torques without another evaluation. They
        # hold while self.state is the array that step returned (reset clears them).
        torques = np.array(torques)
        known = self._end[1:4] if self._end and self._end[0] is self.state else None
        step = self.model.integrate(self.state, torques, dt, self.step_size or dt, RTOL, ATOL,
                                    self.lean_limit, self.rider_lean_limit, known)
        self.step_size = step.step_size
        if step.status is Status.STEP_TOO_SMALL:
            return self._failed(f'integration failed at t = {self.time + step.end_time:.6f} s: '
                                'the step size fell below 1e-12 of the control period '
                                '(no pitch grounds the front wheel, or a singular '
                                'configuration)', step.end_time, dt)
        self.state = step.state
        self._end = ((step.state, step.end_slope, step.end_input, torques, step.outputs)
                     if step.status is Status.OK else None)
        if step.status is Status.FELL:
            self.fallen = True
            self.fall_time = self.time + step.end_time
        self.time += dt
        return self.state

    def check_start(self):
        """
        Fall at once (at the current time) if the state cannot start a run.

        A lean or rider lean already at or past its limit, or a configuration where no
        pitch grounds the front wheel, makes the plant fallen before any step (an event at
        t = 0 rather than a run that integrates a bicycle lying on the ground). Returns
        whether it is fallen.
        """
        lean = abs(self.state[names.FULL_STATE_INDEX['lean']])
        rider = abs(self.state[names.FULL_STATE_INDEX['rider_lean']])
        if not (lean < self.lean_limit and rider < self.rider_lean_limit):
            self.fallen, self.fall_time = True, self.time
            return True
        try:
            self.model.outputs(self.state)
        except PitchError as error:
            self.fallen, self.fall_time = True, self.time
            self.failure = f'cannot start at t = {self.time:.6f} s: {error}'
        return self.fallen

    def preload(self, dt):
        """
        Load the compiled kernels in a thread of their own; return it (None: not compiled).

        The extension of `model/ahead.py` loads in a millisecond; numba's JIT kernels (where
        it is not built) take about a second, numba's import and its cache. A node that
        starts this and goes on (its start gate, discovery) finds them loaded when it needs
        them, or waits only for the rest (`model.bicycle.kernels` holds a lock, numba its
        compiler's). A twin plant makes every call the steps make, on the initial state:
        this plant's model and state (the pitch's guess) stay untouched, so a run is the
        same to the bit whenever the load ends.
        """
        if not self.model.compiled:
            return None

        def load():
            try:
                model = type(self.model)(self.model.parameters,
                                         rigid_rider=self.model.rigid_rider)
                twin = Plant(model, self.initial, lean_limit=self.lean_limit,
                             rider_lean_limit=self.rider_lean_limit)
                twin.outputs()
                twin.kinematics()
                for _ in range(2):        # the first step, and one that knows its start
                    twin.step((0.0,) * len(names.INPUTS), dt)
            except Exception:    # noqa: B902 - the plant's own call raises it in its place
                pass
        thread = threading.Thread(target=load, name='kernel preload', daemon=True)
        thread.start()
        return thread

    def outputs(self):
        """Return the model's outputs of the state, from the last step's end if it is that."""
        if self._end is not None and self._end[0] is self.state:
            return self._end[4]
        return self.model.outputs(self.state)

    def kinematics(self):
        """
        Return (q, rates) of the current state (model.layout's coordinates and their rates).

        A state where no pitch grounds the front wheel (a start that cannot be, or a frozen
        failed integration) has none: the last state's that had one, else the state's own
        coordinates with pitch and every rate zero.
        """
        try:
            self._kinematics = self.model.rates(self.state)
        except PitchError:
            if self._kinematics is None:
                q = np.zeros(len(COORDINATE_INDEX))
                for name, i in COORDINATE_INDEX.items():
                    if name in names.FULL_STATE_INDEX:
                        q[i] = self.state[names.FULL_STATE_INDEX[name]]
                self._kinematics = (q, np.zeros(len(COORDINATE_INDEX)))
        return self._kinematics

    def fall_description(self):
        """Return how the bicycle fell, in one line: when, and why or at which angles."""
        lean = self.state[names.FULL_STATE_INDEX['lean']]
        rider = self.state[names.FULL_STATE_INDEX['rider_lean']]
        why = self.failure or (
            f'lean {lean:+.4f} rad ({math.degrees(lean):+.1f} deg), rider lean '
            f'{rider:+.4f} rad ({math.degrees(rider):+.1f} deg); limits '
            f'{self.lean_limit:.4f} and {self.rider_lean_limit:.4f} rad')
        return f'the bicycle fell at t = {self.fall_time:.4f} s: {why}'

    def _failed(self, message, offset, dt):
        """Freeze the state as fallen at `offset` [s] into the step; keep the message."""
        self.fallen = True
        self.fall_time = self.time + offset
        self.failure = message
        self._end = None
        self.time += dt
        return self.state


def initial_state(model, values=None):
    """Return a full state vector from a mapping of state names (missing names are zero)."""
    state = np.zeros(len(names.FULL_STATES))
    for name, value in (values or {}).items():
        if name not in names.FULL_STATE_INDEX:
            raise KeyError(f'unknown state {name!r} (expected one of '
                           f'{", ".join(names.FULL_STATES)})')
        if model.rigid_rider and name.startswith('rider_lean') and value != 0.0:
            raise ValueError(f'{name} must be zero for the rigid-rider model')
        state[names.FULL_STATE_INDEX[name]] = float(value)
    return state
