"""The ROS-free closed loop that the ROS graph reproduces (in lockstep, step for step)."""

from dataclasses import dataclass
import math

from bike_lean_ros.core import conventions, names
from bike_lean_ros.sim.answering import Answering
from bike_lean_ros.sim.columns import CSV_COLUMNS, csv_header, csv_line, record
from bike_lean_ros.sim.plant import initial_state, Plant
from bike_lean_ros.sim.ticker import Do, Ticker
import numpy as np

WHEEL = names.FULL_STATE_INDEX['rear_wheel_rate']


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
        """Write the run as `bike-lean simulate` does: REP 103 signs, a header saying so."""
        with open(path, 'w', encoding='utf-8') as out:
            out.write(csv_header() + '\n')
            out.writelines(csv_line(row) for row in self.rows)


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

    Time is the graph's: a lockstep `Ticker` answered by the controller every tick, as the
    plant node's ticker is answered by the controller node.
    """
    check_steps(duration, dt)
    plant = Plant(model, state)
    ticker = Ticker('lockstep', 1.0 / dt, end_time=duration)
    ticker.open_gate()
    rows = []
    plant.check_start()
    while True:
        time = ticker.time
        if plant.fallen and ticker.tick == 0:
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
        if plant.fallen:
            break
        decision = ticker.on_command(ticker.stamp_ns, torques)
        if decision.do is not Do.STEP:
            break           # the last tick answered: finished
        advance(plant, ticker, decision.torques)
    return Run(rows, plant.fallen, plant.fall_time, plant.failure)


def advance(plant, ticker, torques):
    """Step `plant` one period of `ticker` with `torques` held; its time is the ticker's."""
    plant.step(torques, ticker.period)
    plant.time = ticker.time     # counted in ticks: no rounding accumulates


def measured_outputs(state, outputs):
    """Return the controlled outputs z = (yaw rate, rear wheel rate) [rad/s] of a state."""
    return (outputs['yaw_rate'], state[names.FULL_STATE_INDEX['rear_wheel_rate']])


def paper_states(state):
    """Return the paper's seven states (names.STATES) of a full state vector."""
    return state[:len(names.STATES)]


def closed_loop(model, controller, scenario, rate, on_row=None, keep_rows=True,
                shaping=None, warn=None):
    """
    Run a scenario with a controller at `rate` [Hz], zero-order hold on the torques.

    The controller sees the state and outputs at the start of each tick and the reference
    in force then; this is what the ROS graph does in lockstep. `shaping` (a
    `control.references.References`, as the controller node holds one) shapes each tick's
    reference as the node shapes the one the reference node sends (REP 103, in m/s): clamped
    into the envelope of the gains, from the tick's state, by the same function; then the
    graph and this loop agree at every tick, wherever the references go (a fresh one per
    run: it keeps what was asked). `warn(kind, message)` hears what it clamps. Without
    `shaping` the scenario's references are taken as they are (a study of the law alone).
    The rows record the reference the controller tracked. `on_row`, `keep_rows`: as in
    `run`.
    """
    controller.reset()
    dt = 1.0 / rate
    tracked = {}      # time -> the reference of that tick
    # The controller node's rules (sim/answering.py), the tick's time for its stamp: in
    # lockstep each tick's state is answered once, with that tick's reference.
    rules = Answering(lockstep=True)

    def shaped(reference, state):
        if shaping is None:
            return reference
        measured = conventions.rear_wheel_rate_to_speed(state[WHEEL], shaping.radius)
        yaw_rate, speed = reference
        result, reports = shaping.update(yaw_rate=yaw_rate, speed=speed,
                                         measured_speed=measured)
        for kind, message in reports:
            if warn is not None:
                warn(kind, message)
        return result

    def law(time, state, outputs):
        # The reference node's message of the tick (REP 103 when shaped), then its state.
        rules.reference(time, scenario.reference(time) if shaping is None
                        else scenario.rep103_reference(time, shaping.radius))
        answer = rules.state(time, (state, outputs))
        tracked.clear()
        tracked[time] = shaped(answer.reference, state)
        torques = controller(paper_states(state), measured_outputs(state, outputs),
                             tracked[time])
        rules.answered(time, torques)
        return torques

    def recorded(time):
        # A bicycle fallen at t = 0 is never controlled: its one row has the scenario's.
        return tracked.get(time) or scenario.reference(time)
    return run(model, initial_state(model, scenario.initial), scenario.duration, dt,
               controller=law, reference=recorded, on_row=on_row, keep_rows=keep_rows)
