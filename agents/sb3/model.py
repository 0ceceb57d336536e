"""SB3's PPO of a config: its arguments (activation functions resolved from their names)."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import torch
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecEnv

__all__ = ["make_model", "ppo_gamma", "ppo_kwargs"]

ACTIVATION_FNS = {
    "tanh": torch.nn.Tanh,
    "relu": torch.nn.ReLU,
    "elu": torch.nn.ELU,
    "leaky_relu": torch.nn.LeakyReLU,
    "gelu": torch.nn.GELU,
    "silu": torch.nn.SiLU,
}


def ppo_gamma(config: dict[str, Any]) -> float:
    return float(config["ppo"].get("gamma", 0.99))


def ppo_kwargs(config: dict[str, Any]) -> dict[str, Any]:
    """PPO arguments of the config, activation functions resolved from their names."""
    kwargs = copy.deepcopy(config["ppo"])
    policy_kwargs = kwargs.get("policy_kwargs")
    if policy_kwargs and "activation_fn" in policy_kwargs:
        policy_kwargs["activation_fn"] = ACTIVATION_FNS[policy_kwargs["activation_fn"]]
    return kwargs


def make_model(config: dict[str, Any], env: VecEnv, tensorboard_log: Path | None = None) -> PPO:
    return PPO(
        "MlpPolicy",
        env,
        seed=config["seed"],
        device=config["device"],
        tensorboard_log=None if tensorboard_log is None else str(tensorboard_log),
        verbose=0,
        **ppo_kwargs(config),
    )
