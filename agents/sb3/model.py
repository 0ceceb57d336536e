"""The SB3 model of a config: the class ``algo`` names (agents.sb3.algorithms), built with its
section's arguments on the run's env."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import VecEnv

from agents.sb3.algorithms import algo_class, algo_kwargs, algo_of

__all__ = ["make_model"]


def make_model(
    config: dict[str, Any], env: VecEnv, tensorboard_log: Path | None = None
) -> BaseAlgorithm:
    algo = algo_of(config)
    model: BaseAlgorithm = algo_class(algo.name)(
        algo.policy,
        env,
        seed=config["seed"],
        device=config["device"],
        tensorboard_log=None if tensorboard_log is None else str(tensorboard_log),
        verbose=0,
        **algo_kwargs(config, env.action_space.shape),
    )
    return model
