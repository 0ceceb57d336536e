"""A CPG robot in a CleanRL-style training script: Gymnasium wrappers and a vector env.

    python examples/cleanrl_style.py [--env-id cpg_env:cpg_env/Swimmer-v0] [--num-envs 4]
        [--steps 2000]

CleanRL's scripts build each env with ``gym.make(env_id)`` and a stack of Gymnasium wrappers,
then ``gym.vector.SyncVectorEnv``. The ``cpg_env:`` prefix makes ``gym.make`` import the
package itself, so such a script needs no change but the id. (CleanRL's own scripts pin an
older Gymnasium; this is the same construction on the Gymnasium that cpg_env needs.) Random
actions stand in for the policy here; prints the episode returns the wrappers record.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

import gymnasium as gym
import numpy as np


def make_env(env_id: str, gamma: float = 0.99) -> Callable[[], gym.Env]:
    def thunk() -> gym.Env:
        env = gym.make(env_id)
        env = gym.wrappers.FlattenObservation(env)
        env = gym.wrappers.RecordEpisodeStatistics(env)
        env = gym.wrappers.ClipAction(env)
        env = gym.wrappers.NormalizeObservation(env)
        env = gym.wrappers.TransformObservation(
            env, lambda obs: np.clip(obs, -10, 10), env.observation_space
        )
        env = gym.wrappers.NormalizeReward(env, gamma=gamma)
        return gym.wrappers.TransformReward(env, lambda r: float(np.clip(r, -10, 10)))

    return thunk


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--env-id", default="cpg_env:cpg_env/Swimmer-v0")
    parser.add_argument("--num-envs", type=int, default=4)
    parser.add_argument("--steps", type=int, default=2000)
    args = parser.parse_args()

    envs = gym.vector.SyncVectorEnv([make_env(args.env_id) for _ in range(args.num_envs)])
    obs, _ = envs.reset(seed=0)
    envs.action_space.seed(0)
    returns = []
    for _ in range(args.steps):
        obs, reward, terminated, truncated, infos = envs.step(envs.action_space.sample())
        if "episode" in infos:
            returns += infos["episode"]["r"][infos["_episode"]].tolist()
    envs.close()
    print(f"{args.env_id}: observation {obs.shape}, {len(returns)} episodes, returns "
          f"{np.round(returns, 1).tolist()}")  # fmt: skip


if __name__ == "__main__":
    main()
