"""
Residual learning on the paper's LQR: PPO learns torques added to the LQR's, then rides it.

    python examples/train_residual_policy.py --steps 200000 --out residual   # train, save
    python -m bike_lean_ros.envs.serve examples.train_residual_policy:Served  # in the graph

The agent's action in [-1, 1] adds SCALE N m to each torque of `envs.LQRPolicy`; the reward
is the LQR's own cost (OUT/curve.png: against the LQR alone on the same seeded episodes).
Needs `pip install ".[rl]"`. `Served` serves $BIKE_LEAN_RESIDUAL (residual/model.zip).
"""

import argparse
import os
import pathlib
import time

from bike_lean_ros import envs
import gymnasium as gym
import numpy as np

ENV, SCALE, EVAL_SEEDS = 'BikeLean/TrackYawRate-v0', 2.0, range(1000, 1004)


class Residual(gym.Wrapper):
    """The agent's action a in [-1, 1] applies LQR(observation) + SCALE a [N m]."""

    def __init__(self, env):
        super().__init__(env)
        self.lqr, self.last = envs.LQRPolicy(env), None
        self.action_space = gym.spaces.Box(-1.0, 1.0, env.action_space.shape, np.float32)

    def reset(self, **kwargs):
        self.last, info = self.env.reset(**kwargs)
        return self.last, info

    def step(self, action):
        torques = self.lqr(self.last) + SCALE * np.clip(action, -1.0, 1.0)
        self.last, *rest = self.env.step(torques)
        return (self.last, *rest)


def evaluate(model, env):
    """Return the mean return of the deterministic policy (None: the LQR) on EVAL_SEEDS."""
    total = 0.0
    for seed in EVAL_SEEDS:
        (observation, _), done = env.reset(seed=seed), False
        while not done:
            action = (model.predict(observation, deterministic=True)[0] if model
                      else 0 * observation[:2])
            observation, reward, terminated, truncated, _ = env.step(action)
            total, done = total + reward, terminated or truncated
    return total / len(EVAL_SEEDS)


def main():
    """Train, evaluating every --every steps; save OUT/model.zip, curve.csv, curve.png."""
    parser = argparse.ArgumentParser()
    for name, kind, default in (('--steps', int, 200_000), ('--every', int, 20_000),
                                ('--out', pathlib.Path, pathlib.Path('residual'))):
        parser.add_argument(name, type=kind, default=default)
    args = parser.parse_args()
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    train = make_vec_env(ENV, n_envs=4, seed=0, wrapper_class=Residual)
    model = PPO('MlpPolicy', train, n_steps=512, batch_size=256, seed=0, verbose=0,
                policy_kwargs={'log_std_init': -2.0, 'net_arch': [64, 64]})
    check = Residual(gym.make(ENV))
    lqr, curve, start = evaluate(None, check), [(0, evaluate(model, check))], time.time()
    while curve[-1][0] < args.steps:
        model.learn(args.every, reset_num_timesteps=False)
        curve.append((model.num_timesteps, evaluate(model, check)))
        print(f'{curve[-1]} at {time.time() - start:.0f} s (the LQR alone: {lqr})', flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    model.save(args.out / 'model.zip')
    np.savetxt(args.out / 'curve.csv', [(s, r, lqr) for s, r in curve], delimiter=',',
               header='steps,return,lqr_return', comments='')
    from matplotlib.figure import Figure
    ax = (fig := Figure(figsize=(6.4, 3.6), layout='constrained')).subplots()
    ax.plot(*zip(*curve), 'o-', label='LQR + learned residual (PPO)')
    ax.axhline(lqr, color='k', ls='--', label='the LQR alone')
    ax.set(xlabel='environment steps (5 ms each)', ylabel='mean return, 4 seeded episodes',
           title=f'{ENV}: residual PPO, {time.time() - start:.0f} s')
    ax.legend(), ax.grid(alpha=0.3)
    fig.savefig(args.out / 'curve.png', dpi=110)


class Served:
    """The saved residual policy for `serve`: LQR(observation) + SCALE a."""

    def __init__(self, env):
        from stable_baselines3 import PPO
        self.lqr, self.model = envs.LQRPolicy(env), PPO.load(os.environ.get(
            'BIKE_LEAN_RESIDUAL', 'residual/model.zip'))

    def __call__(self, o):
        return self.lqr(o) + SCALE * np.clip(self.model.predict(o, deterministic=True)[0], -1, 1)


if __name__ == '__main__':
    main()
