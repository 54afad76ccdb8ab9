"""
The ROS-free path-following loop.

The follower of `control.path_following` sets each tick's reference, a controller of
`control.modes` the torques, as `loop.closed_loop` does for a scenario.
"""

from dataclasses import dataclass
import math

from bike_lean_ros.control.path_following import PATH_COLUMNS
from bike_lean_ros.core import names
from bike_lean_ros.sim.loop import measured_outputs, paper_states, run
from bike_lean_ros.sim.plant import initial_state
import numpy as np

__all__ = ['closed_loop', 'PATH_COLUMNS', 'PathRun']


@dataclass
class PathRun:
    """A path-following run: the sim.Run, the errors of every tick, the summary figures."""

    run: object
    cross_track: np.ndarray     # [m] each tick
    heading: np.ndarray         # [rad]
    completion_time: float      # [s] when the path's end was passed (NaN: not reached)

    def summary(self):
        """Return RMS and maximum cross-track error [m] (until completion) and the time."""
        done = np.isfinite(self.completion_time)
        ticks = (int(round(self.completion_time / self.period)) + 1 if done
                 else len(self.cross_track))
        e = self.cross_track[:ticks]
        return {'rms_cross_track_error': float(np.sqrt(np.mean(e * e))),
                'max_cross_track_error': float(np.max(np.abs(e))),
                'completion_time': self.completion_time if done else None}

    period: float = 0.005


def closed_loop(model, controller, follower, rate, duration=None, on_row=None,
                keep_rows=True):
    """
    Follow the path: the follower sets each tick's reference, the controller the torques.

    `duration` [s] defaults to the path's length at its speed plus 5 s (the run goes on
    past the end, which is where `completion_time` is taken). `on_row(row)` sees each
    sim row with the two PATH_COLUMNS appended.
    """
    controller.reset()
    follower.reset()
    dt = 1.0 / rate
    path = follower.path
    if duration is None:
        duration = round((path.length / path.speed + 5.0) * rate) / rate
    s = names.FULL_STATE_INDEX
    held = {}
    errors = []
    completion = [math.nan]

    def law(time, state, outputs):
        reference = follower(state[s['x']], state[s['y']], state[s['yaw']])
        held['reference'] = reference
        e = follower.errors
        errors.append((e.cross_track, e.heading))
        if e.completed and math.isnan(completion[0]):
            completion[0] = time
        return controller(paper_states(state), measured_outputs(state, outputs),
                          np.asarray(reference))

    def reference(time):
        return held.get('reference', (math.nan, math.nan))

    def row_out(row):
        if on_row is not None:
            on_row(row + list(errors[-1] if errors else (math.nan, math.nan)))

    result = run(model, initial_state(model, follower.initial_state()), duration, dt,
                 controller=law, reference=reference, on_row=row_out, keep_rows=keep_rows)
    table = np.array(errors) if errors else np.zeros((0, 2))
    return PathRun(result, table[:, 0], table[:, 1], completion[0], dt)
