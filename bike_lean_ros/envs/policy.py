"""The paper's LQR as a policy of the environments: `LQRPolicy(env)(observation) -> action`."""

from bike_lean_ros.core import names
from bike_lean_ros.envs import spec
import numpy as np

_X = slice(0, len(names.STATES))
_YAW = len(names.STATES)
_WHEEL = names.STATE_INDEX['rear_wheel_rate']


class LQRPolicy:
    """
    The controller `bike-lean simulate --controller lqr` runs, on an environment's observation.

    `env`: a TrackYawRate environment (or its vector version); the policy takes the law the
    environment designed (its bicycle, rate and settings: the paper's weights) and returns
    the action in REP 103 signs, the steer torque zero where the input set has one. A batch
    of observations (N, 10) gives a batch of actions.
    """

    def __init__(self, env):
        task = getattr(env.unwrapped, 'task', None)
        if task is None or task.name != 'TrackYawRate':
            raise spec.EnvError('LQRPolicy: expected a BikeLean/TrackYawRate-v0 environment')
        missing = [n for n in names.INPUTS if n not in task.inputs]
        if missing:
            raise spec.EnvError(f'LQRPolicy: the input set {", ".join(task.inputs)} has no '
                                f'{", ".join(missing)}: the paper\'s law drives both of '
                                f'{", ".join(names.INPUTS)}')
        self.task = task
        self.controller = task.controller
        self._signs = task.observation_signs
        self._rows = [names.INPUTS.index(n) if n in names.INPUTS else None
                      for n in task.inputs]

    def _action(self, torques):
        return np.array([0.0 if i is None else torques[..., i] for i in self._rows]).T \
            * self.task.action_signs

    def __call__(self, observation):
        """Return the action (torques [N m], REP 103) for an observation (or a batch)."""
        model = np.asarray(observation, dtype=float) * self._signs    # benchmark signs
        if model.ndim == 1:
            x, z, r = model[_X], (model[_YAW], model[_WHEEL]), model[_YAW + 1:]
            return self._action(np.asarray(self.controller(x, z, r), dtype=float))
        gains = self.controller.gains
        torques = -model[:, _X] @ gains.K.T + model[:, _YAW + 1:] @ gains.feedforward.T
        return np.column_stack([np.zeros(len(model)) if i is None else torques[:, i]
                                for i in self._rows]) * self.task.action_signs
