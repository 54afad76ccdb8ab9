"""
Gymnasium environments of the bicycle: `gym.make("BikeLean/TrackYawRate-v0")`, Balance-v0.

Importing this package registers both (and their native vector versions, for
`gym.make_vec(..., vectorization_mode="vector_entry_point")`); `LQRPolicy(env)` is the
paper's controller as a policy. Observations, actions and `info` use REP 103 signs, as the
graph's topics do. docs/learning.md tells the tasks, the reward and how to train.
"""

try:
    import gymnasium
except ImportError:
    raise ImportError('bike_lean_ros.envs needs gymnasium: pip install ".[rl]" (or pip '
                      'install gymnasium)') from None

from bike_lean_ros.envs.policy import LQRPolicy
from bike_lean_ros.envs.spec import EnvError, load_bicycle

NAMESPACE = 'BikeLean'
IDS = (f'{NAMESPACE}/TrackYawRate-v0', f'{NAMESPACE}/Balance-v0')

for _id, _task in zip(IDS, ('TrackYawRate', 'Balance')):
    if _id not in gymnasium.registry:
        gymnasium.register(id=_id, entry_point=f'bike_lean_ros.envs.single:{_task}',
                           vector_entry_point=f'bike_lean_ros.envs.vector:{_task}Vector')

__all__ = ['EnvError', 'IDS', 'LQRPolicy', 'load_bicycle']
