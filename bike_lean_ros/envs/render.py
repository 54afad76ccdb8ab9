"""
What the environments draw: the frame of `bike-lean animate`, or the live view (Rerun).

`frame` draws the episode so far with `analysis.animation.scene` (the 3D bicycle that the
camera follows, its ground track, the torque strip) and returns the last frame as RGB.
`LiveView` logs each tick to the view of `bringup --view` (analysis/live.py) where
its extra (`pip install ".[view]"`) is installed.
"""

from bike_lean_ros.core import names
from bike_lean_ros.envs import spec
import numpy as np


def episode_run(history):
    """Return the columns `animation.scene` draws (model signs) of an episode's ticks."""
    s = names.FULL_STATE_INDEX
    states = np.array([state for _, state, _, _ in history])
    run = {name: states[:, s[name]] for name in ('x', 'y', 'yaw', 'lean', 'steer',
                                                 'rider_lean')}
    run['time'] = np.array([time for time, _, _, _ in history])
    run['pitch'] = np.array([pitch for _, _, pitch, _ in history])
    torques = [list(t) + [0.0] * (len(names.ALL_INPUTS) - len(t)) for *_, t in history]
    for name, column in zip(names.ALL_INPUTS, np.array(torques).T):
        run[name] = column
    return run


def frame(task, history, fps=20.0):
    """Return the RGB frame, (height, width, 3) uint8, of the episode's last tick."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from bike_lean_ros.analysis import animation
    run = episode_run(history if len(history) > 1 else history * 2)
    index = animation.frames(run, fps)
    index[-1] = len(run['time']) - 1
    fig, update = animation.scene(plt, run, task.parameters, index,
                                  title=f'BikeLean/{task.name}-v0')
    try:
        fig.set_dpi(animation.DPI)
        update(len(index) - 1)
        fig.canvas.draw()
        return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    finally:
        plt.close(fig)


class LiveView:
    """The live view of one bicycle (Rerun's web viewer); EnvError where it is not installed."""

    BIKE = 'bike'

    def __init__(self, task):
        from bike_lean_ros.view import live
        missing = live.available()
        if missing:
            raise spec.EnvError(f'render_mode "human": {missing}')
        self.task = task
        self.server = live.Server()
        self.server.start()
        self.sink = live.Sink(self.server.grpc_url, [self.BIKE])
        print(f'BikeLean: the live view is at {self.server.url}', flush=True)

    def show(self, tick):
        """Log one tick (time, model state, pitch, torques) to the view."""
        from bike_lean_ros.view import layout as view_layout
        time, state, pitch, _ = tick
        self.sink.log_frame(self.BIKE, time, view_layout.shapes(self.task.parameters, state,
                                                                pitch))

    def close(self):
        """Stop the view's server."""
        self.server.stop()
