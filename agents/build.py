"""Build Stable-Baselines3 objects from a config: vectorised envs, VecNormalize, PPO; and load
a trained agent back from its run directory with its frozen normalisation statistics."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv, VecNormalize

from agents.config import ConfigError, load_run_config

if TYPE_CHECKING:
    from agents.evaluate import Policy

__all__ = ["Agent", "gym_id", "load_agent", "make_eval_env", "make_model", "make_training_env"]

ACTIVATION_FNS = {
    "tanh": torch.nn.Tanh,
    "relu": torch.nn.ReLU,
    "elu": torch.nn.ELU,
    "leaky_relu": torch.nn.LeakyReLU,
    "gelu": torch.nn.GELU,
    "silu": torch.nn.SiLU,
}


def gym_id(env_id: str) -> str:
    """The id with its module prefix, so that subprocess workers import cpg_env first."""
    if ":" not in env_id and env_id.startswith("cpg_env/"):
        return f"cpg_env:{env_id}"
    return env_id


def make_training_env(
    config: dict[str, Any],
    monitor_dir: Path | None = None,
    stats: Path | None = None,
    *,
    append: bool = False,
) -> VecEnv:
    """The vectorised, seeded (and, if configured, normalised) training env.

    ``stats``: continue from saved VecNormalize statistics. ``append``: continue the monitor
    CSVs in ``monitor_dir`` instead of starting them afresh.
    """
    vec_cls = SubprocVecEnv if config["vec_env"] == "subproc" else DummyVecEnv
    venv = make_vec_env(
        gym_id(config["env_id"]),
        n_envs=config["n_envs"],
        seed=config["seed"],
        vec_env_cls=vec_cls,
        env_kwargs=config["env_kwargs"],
        monitor_dir=None if monitor_dir is None else str(monitor_dir),
        monitor_kwargs={"override_existing": not append},
    )
    if stats is not None:
        return VecNormalize.load(str(stats), venv)
    if config["normalize"]:
        venv = VecNormalize(venv, gamma=ppo_gamma(config), **config["normalize_kwargs"])
    return venv


def make_eval_env(config: dict[str, Any], seed: int) -> VecEnv:
    """One env for periodic evaluation, normalised like training but frozen."""
    venv = make_vec_env(
        gym_id(config["env_id"]), n_envs=1, seed=seed, env_kwargs=config["env_kwargs"]
    )
    if config["normalize"]:
        venv = VecNormalize(
            venv,
            gamma=ppo_gamma(config),
            training=False,
            norm_reward=False,
            **{k: v for k, v in config["normalize_kwargs"].items() if k != "norm_reward"},
        )
    return venv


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


class Agent:
    """A trained policy with its frozen observation normalisation: ``act(obs) -> action``."""

    def __init__(self, model: PPO, normalizer: VecNormalize | None, config: dict[str, Any]) -> None:
        self.model, self.normalizer, self.config = model, normalizer, config
        self.env_id: str = config["env_id"]
        self.env_kwargs: dict[str, Any] = config["env_kwargs"]

    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        if self.normalizer is not None:
            obs = np.asarray(self.normalizer.normalize_obs(obs))
        action, _ = self.model.predict(obs, deterministic=deterministic)
        return action


def load_agent(run_dir: str | Path, best: bool = False, device: str = "cpu") -> Policy:
    """Load ``model.zip`` (or ``best_model.zip``) with the statistics saved beside it; of an
    RLlib run (``backend: rllib``), its ``checkpoint/`` (or ``best_checkpoint/``) with its
    observation filter (:func:`agents.rllib_backend.load_rllib_agent`)."""
    run_dir = Path(run_dir)
    config = load_run_config(run_dir)
    if config["backend"] == "rllib":
        from agents.rllib_backend import load_rllib_agent

        return load_rllib_agent(run_dir, best=best, device=device)
    prefix = "best_" if best else ""
    model_path = run_dir / f"{prefix}model.zip"
    if not model_path.is_file():
        raise ConfigError(f"no {model_path.name} in {run_dir}")
    model = PPO.load(model_path, device=device)
    normalizer = None
    if config["normalize"]:
        stats = run_dir / f"{prefix}vecnormalize.pkl"
        if not stats.is_file():
            raise ConfigError(f"no {stats.name} in {run_dir} (the run normalises observations)")
        dummy = make_vec_env(gym_id(config["env_id"]), n_envs=1, env_kwargs=config["env_kwargs"])
        normalizer = VecNormalize.load(str(stats), dummy)
        normalizer.training = False
        normalizer.norm_reward = False
    return Agent(model, normalizer, config)
