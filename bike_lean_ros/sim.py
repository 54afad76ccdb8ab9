"""
The ROS-free simulation: the plant's step, and the closed loop that the ROS graph reproduces.

The plant integrates the nonlinear model over one control period with the torques held
(zero-order hold), with scipy's DOP853. `Plant.step` is the one step function: the ROS
plant node calls it every tick, and `run` calls it here, so the two agree step for step.
"""

from dataclasses import dataclass, field
import math

from bike_lean_ros import names
import numpy as np
from scipy.integrate import solve_ivp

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
    initial: np.ndarray = field(init=False)

    def __post_init__(self):
        self.state = np.array(self.state, dtype=float)
        self.initial = self.state.copy()

    def reset(self):
        """Back to the initial state at time zero, upright again."""
        self.state = self.initial.copy()
        self.time = 0.0
        self.fallen = False
        self.fall_time = None

    def step(self, torques, dt):
        """
        Integrate for `dt` [s] with `torques` [N m] held; stop where the lean limit is hit.

        Returns the new state. Once fallen the state stays frozen (time still advances).
        """
        if self.fallen:
            self.time += dt
            return self.state
        torques = (float(torques[0]), float(torques[1]))
        lean = names.FULL_STATE_INDEX['lean']
        rider = names.FULL_STATE_INDEX['rider_lean']
        limit, rider_limit = self.lean_limit, self.rider_lean_limit

        def fall(t, y):
            # The frame on the ground, or the rider's upper body past what a body can do.
            return min(limit - abs(y[lean]), rider_limit - abs(y[rider]))
        fall.terminal = True

        solution = solve_ivp(lambda t, y: self.model.state_derivative(y, torques),
                             (0.0, dt), self.state, method='DOP853', rtol=RTOL, atol=ATOL,
                             events=fall)
        if solution.status < 0:
            raise RuntimeError(f'integration failed at t = {self.time:.6f} s: '
                               f'{solution.message}')
        self.state = solution.y[:, -1].copy()
        if solution.status == 1:
            self.fallen = True
            self.fall_time = self.time + float(solution.t_events[0][0])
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


CSV_COLUMNS = (('time',) + names.FULL_STATES + ('pitch', 'yaw_rate', 'pitch_rate',
               'front_wheel_rate') + names.INPUTS
               + ('yaw_rate_ref', 'rear_wheel_rate_ref', 'speed', 'energy'))


def record(model, time, state, torques, reference):
    """One row of the simulation output, in the order of CSV_COLUMNS."""
    out = model.outputs(state)
    speed = -state[names.FULL_STATE_INDEX['rear_wheel_rate']] * model.parameters['rR']
    return ([time] + list(state) + [out['pitch'], out['yaw_rate'], out['pitch_rate'],
            out['front_wheel_rate']] + list(torques) + list(reference)
            + [speed, out['energy']])


@dataclass
class Run:
    """The result of a simulation: rows of CSV_COLUMNS and whether and when it fell."""

    rows: list
    fallen: bool
    fall_time: float

    @property
    def table(self):
        """Return the rows as a float array, columns as CSV_COLUMNS."""
        return np.array(self.rows, dtype=float)

    def column(self, name):
        """One column by its name in CSV_COLUMNS."""
        return self.table[:, CSV_COLUMNS.index(name)]

    def write_csv(self, path):
        """Write the run with a header naming each column and its unit."""
        header = ','.join(names.column(name) for name in CSV_COLUMNS)
        np.savetxt(path, self.table, delimiter=',', header=header, comments='',
                   fmt='%.17g')


def run(model, state, duration, dt, controller=None, reference=None):
    """
    Simulate `duration` [s] in control periods of `dt` [s].

    `controller(time, state) -> torques` is evaluated at the start of every period and held
    (zero-order hold); without one the torques are zero. `reference(time) -> (yaw rate,
    rear wheel rate)` is only recorded here (the controller reads its own). Stops early if
    the bicycle falls.
    """
    plant = Plant(model, state)
    steps = int(round(duration / dt))
    if steps < 1 or abs(steps * dt - duration) > 1e-9 * max(1.0, duration):
        raise ValueError(f'duration {duration} s is not a whole number of steps of {dt} s')
    rows = []
    for k in range(steps + 1):
        time = k * dt
        torques = (0.0, 0.0) if controller is None else controller(time, plant.state)
        ref = (math.nan, math.nan) if reference is None else reference(time)
        rows.append(record(model, time, plant.state, torques, ref))
        if k == steps or plant.fallen:
            break
        plant.step(torques, dt)
        plant.time = (k + 1) * dt  # no accumulated rounding in the clock
    return Run(rows, plant.fallen, plant.fall_time)


def measured_outputs(model, state):
    """Return the controlled outputs z = (yaw rate, rear wheel rate) [rad/s] of a state."""
    return (model.yaw_rate(state), state[names.FULL_STATE_INDEX['rear_wheel_rate']])


def paper_states(state):
    """Return the paper's seven states (names.STATES) of a full state vector."""
    return state[:len(names.STATES)]


def closed_loop(model, controller, scenario, rate):
    """
    Run a scenario with a controller at `rate` [Hz], zero-order hold on the torques.

    The controller sees the state and outputs at the start of each tick and the reference
    in force then; this is what the ROS graph does in lockstep.
    """
    controller.reset()
    dt = 1.0 / rate

    def law(time, state):
        return controller(paper_states(state), measured_outputs(model, state),
                          scenario.reference(time))
    return run(model, initial_state(model, scenario.initial), scenario.duration, dt,
               controller=law, reference=scenario.reference)
