"""
The ROS-free simulation: the plant's step, and the closed loop that the ROS graph reproduces.

The plant integrates the nonlinear model over one control period with the torques held
(zero-order hold) with DOP853: compiled (`Bicycle.integrate`, carrying its step
size from tick to tick), or scipy's `solve_ivp` for a model built with `compiled=False`.
`Plant.step` is the one step function: the ROS plant node calls it every tick, and `run`
calls it here, so the two agree step for step.
"""

from dataclasses import dataclass, field
import math

from bike_lean_ros import names
from bike_lean_ros.model.bicycle import PitchError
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

    def __post_init__(self):
        self.state = np.array(self.state, dtype=float)
        self.initial = self.state.copy()

    def reset(self):
        """Back to the initial state at time zero, upright again."""
        self.restore_initial_state()
        self.time = 0.0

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
        state, self.step_size, status, offset, _, end_slope, end_input, outputs = \
            self.model.integrate(self.state, torques, dt, self.step_size or dt, RTOL, ATOL,
                                 self.lean_limit, self.rider_lean_limit, known)
        if status == 'step too small':
            return self._failed(f'integration failed at t = {self.time + offset:.6f} s: '
                                'the step size fell below 1e-12 of the control period '
                                '(no pitch grounds the front wheel, or a singular '
                                'configuration)', offset, dt)
        self.state = state
        self._end = (state, end_slope, end_input, torques, outputs) if status == 'ok' \
            else None
        if status == 'fell':
            self.fallen = True
            self.fall_time = self.time + offset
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

    def outputs(self):
        """Return the model's outputs of the state, from the last step's end if it is that."""
        if self._end is not None and self._end[0] is self.state:
            return self._end[4]
        return self.model.outputs(self.state)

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


_WHEEL_RATE = names.FULL_STATE_INDEX['rear_wheel_rate']
CSV_COLUMNS = (('time',) + names.FULL_STATES + ('pitch', 'yaw_rate', 'pitch_rate',
               'front_wheel_rate') + names.ALL_INPUTS
               + ('yaw_rate_ref', 'rear_wheel_rate_ref', 'speed', 'energy'))


_NO_STEER_TORQUE = (0.0,) * len(names.ALL_INPUTS)
_NO_OUTPUTS = {name: math.nan for name in ('pitch', 'yaw_rate', 'pitch_rate',
                                           'front_wheel_rate', 'energy')}


def record(model, time, state, torques, reference, out=None):
    """
    One row of the simulation output, in the order of CSV_COLUMNS (`out`: outputs).

    `torques` are two (no steer torque: its column is zero) or three (names.ALL_INPUTS).
    """
    if out is None:
        try:
            out = model.outputs(state)
        except PitchError:
            out = _NO_OUTPUTS      # a state that no pitch grounds: outputs unknown
    speed = -state[_WHEEL_RATE] * model.parameters['rR']
    return [time, *state.tolist(), out['pitch'], out['yaw_rate'], out['pitch_rate'],
            out['front_wheel_rate'], *torques, *_NO_STEER_TORQUE[len(torques):], *reference,
            speed, out['energy']]


@dataclass
class Run:
    """The result of a simulation: rows of CSV_COLUMNS and whether and when it fell."""

    rows: list
    fallen: bool
    fall_time: float
    failure: str = None     # why the integration failed, if it did

    @property
    def table(self):
        """Return the rows as a float array, columns as CSV_COLUMNS."""
        return np.array(self.rows, dtype=float)

    def column(self, name):
        """One column by its name in CSV_COLUMNS."""
        return self.table[:, CSV_COLUMNS.index(name)]

    def write_csv(self, path):
        """Write the run with a header naming each column and its unit."""
        np.savetxt(path, self.table, delimiter=',', header=csv_header(), comments='',
                   fmt='%.17g')


def csv_header():
    """Return the CSV header line (without newline): each column's name and unit."""
    return ','.join(names.column(name) for name in CSV_COLUMNS)


def csv_line(row):
    """One CSV line of a row (with newline), formatted as `Run.write_csv` formats it."""
    return ','.join('%.17g' % value for value in row) + '\n'


def check_steps(duration, dt):
    """Return the number of periods of `dt` in `duration`; ValueError if not whole."""
    if not (math.isfinite(duration) and math.isfinite(dt) and duration > 0 and dt > 0):
        raise ValueError(f'duration {duration} s and step {dt} s must be positive and finite')
    steps = int(round(duration / dt))
    if steps < 1 or abs(steps * dt - duration) > 1e-9 * max(1.0, duration):
        raise ValueError(f'duration {duration} s is not a whole number of steps of {dt} s')
    return steps


def run(model, state, duration, dt, controller=None, reference=None, on_row=None,
        keep_rows=True):
    """
    Simulate `duration` [s] in control periods of `dt` [s].

    `controller(time, state, outputs) -> torques` (outputs: `model.outputs(state)`) is
    evaluated at the start of every period and held (zero-order hold); without one the
    torques are zero. `reference(time) -> (yaw rate,
    rear wheel rate)` is only recorded here (the controller reads its own). Stops early if
    the bicycle falls; a state that starts past the fall limit (or that no pitch grounds)
    is fallen at t = 0, with its one row. `on_row(row)` sees each row as it is made (to
    write it out as the run goes); with `keep_rows` False the Run keeps only the last row.
    """
    plant = Plant(model, state)
    steps = check_steps(duration, dt)
    rows = []
    plant.check_start()
    for k in range(steps + 1):
        time = k * dt
        if plant.fallen and k == 0:
            out = None      # record() computes what it can (nan where no pitch exists)
            torques = (0.0, 0.0)
        else:
            out = plant.outputs()
            torques = ((0.0, 0.0) if controller is None
                       else controller(time, plant.state, out))
        ref = (math.nan, math.nan) if reference is None else reference(time)
        row = record(model, time, plant.state, torques, ref, out)
        if keep_rows or not rows:
            rows.append(row)
        else:
            rows[0] = row
        if on_row is not None:
            on_row(row)
        if k == steps or plant.fallen:
            break
        plant.step(torques, dt)
        plant.time = (k + 1) * dt  # no accumulated rounding in the clock
    return Run(rows, plant.fallen, plant.fall_time, plant.failure)


def measured_outputs(state, outputs):
    """Return the controlled outputs z = (yaw rate, rear wheel rate) [rad/s] of a state."""
    return (outputs['yaw_rate'], state[names.FULL_STATE_INDEX['rear_wheel_rate']])


def paper_states(state):
    """Return the paper's seven states (names.STATES) of a full state vector."""
    return state[:len(names.STATES)]


def closed_loop(model, controller, scenario, rate, on_row=None, keep_rows=True):
    """
    Run a scenario with a controller at `rate` [Hz], zero-order hold on the torques.

    The controller sees the state and outputs at the start of each tick and the reference
    in force then; this is what the ROS graph does in lockstep. `on_row`, `keep_rows`: as
    in `run`.
    """
    controller.reset()
    dt = 1.0 / rate

    def law(time, state, outputs):
        return controller(paper_states(state), measured_outputs(state, outputs),
                          scenario.reference(time))
    return run(model, initial_state(model, scenario.initial), scenario.duration, dt,
               controller=law, reference=scenario.reference, on_row=on_row,
               keep_rows=keep_rows)
