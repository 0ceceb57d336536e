"""The Stable-Baselines3 envs of a config: vectorised and seeded for training (Gymnasium's
envs in SB3's DummyVecEnv or SubprocVecEnv, or ``vec_env: batched``: the native vector env of
``gymnasium.make_vec`` through :class:`~agents.sb3.batched.BatchedVecEnv`, with SB3's
``VecMonitor``), a frozen one for SB3's evaluation tools, VecNormalize, and the spaces-only
env a trained agent is rebuilt on."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.monitor import ResultsWriter
from stable_baselines3.common.vec_env import (
    DummyVecEnv,
    SubprocVecEnv,
    VecEnv,
    VecMonitor,
    VecNormalize,
)
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices

from agents.config import registry_id
from agents.sb3.algorithms import algo_gamma
from agents.sb3.batched import BatchedVecEnv

__all__ = [
    "SpacesEnv",
    "frozen_normalizer",
    "gym_id",
    "make_batched_env",
    "make_eval_env",
    "make_training_env",
    "spaces_env",
]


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
    venv: VecEnv
    if config["vec_env"] == "batched":
        venv = make_batched_env(config, monitor_dir, append=append)
    else:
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
        venv = VecNormalize(venv, gamma=algo_gamma(config), **config["normalize_kwargs"])
    return venv


def make_batched_env(
    config: dict[str, Any], monitor_dir: Path | None = None, *, append: bool = False
) -> VecEnv:
    """The config's env as one native vector env, seeded as ``make_vec_env`` seeds, with a
    ``VecMonitor`` writing ``monitor_dir/batched.monitor.csv`` (continued when ``append``)."""
    import cpg_env  # noqa: F401  registers the ids

    env_id = registry_id(config["env_id"])
    native = gym.make_vec(env_id, num_envs=config["n_envs"], **config["env_kwargs"])
    venv = BatchedVecEnv(native)
    venv.seed(config["seed"])
    filename = None if monitor_dir is None else str(Path(monitor_dir) / "batched")
    if monitor_dir is not None:
        Path(monitor_dir).mkdir(parents=True, exist_ok=True)
    # VecMonitor always starts its CSV afresh; a resumed run continues it instead.
    monitored = VecMonitor(venv, None if append else filename)
    if append and filename is not None:
        header: dict[str, float | str] = {"t_start": monitored.t_start, "env_id": env_id}
        monitored.results_writer = ResultsWriter(filename, header=header, override_existing=False)
    return monitored


def make_eval_env(config: dict[str, Any], seed: int) -> VecEnv:
    """One env for SB3's own evaluation tools (``evaluate_policy``, ``EvalCallback``),
    normalised like training but frozen. Training's periodic evaluation does not use it: it
    runs agents.episodes, as agents.evaluate does."""
    venv: VecEnv
    if config["vec_env"] == "batched":
        # The same wrapper layers as training (VecMonitor under VecNormalize), which
        # EvalCallback's normalisation sync walks in lockstep; still one single env.
        venv = DummyVecEnv([lambda: gym.make(gym_id(config["env_id"]), **config["env_kwargs"])])
        venv.seed(seed)
        venv = VecMonitor(venv)
    else:
        venv = make_vec_env(
            gym_id(config["env_id"]), n_envs=1, seed=seed, env_kwargs=config["env_kwargs"]
        )
    if config["normalize"]:
        venv = frozen_normalizer(config, venv)
    return venv


class SpacesEnv(VecEnv):
    """A VecEnv that only has the spaces of ``num_envs`` envs: enough to build PPO and
    VecNormalize for a trained agent without creating (or stepping) any env."""

    def __init__(self, num_envs: int, observation_space: Any, action_space: Any) -> None:
        super().__init__(num_envs, observation_space, action_space)

    def _unused(self, *args: Any, **kwargs: Any) -> Any:
        raise NotImplementedError("SpacesEnv has no envs to step")

    reset = step_async = step_wait = set_attr = env_method = _unused  # type: ignore

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        if attr_name == "render_mode":
            return [None] * self.num_envs
        raise AttributeError(f"SpacesEnv has no envs, so no attribute {attr_name!r}")

    def close(self) -> None:
        pass

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        return [False] * self.num_envs


def spaces_env(config: dict[str, Any], num_envs: int | None = None) -> SpacesEnv:
    """:class:`SpacesEnv` with the spaces of the config's env (built once, then closed)."""
    import cpg_env  # noqa: F401  registers the ids

    env = gym.make(registry_id(config["env_id"]), **config["env_kwargs"])
    try:
        return SpacesEnv(num_envs or config["n_envs"], env.observation_space, env.action_space)
    finally:
        env.close()


def frozen_normalizer(config: dict[str, Any], venv: VecEnv) -> VecNormalize:
    """The config's VecNormalize around ``venv``, frozen (no updates, no reward scaling)."""
    return VecNormalize(
        venv,
        gamma=algo_gamma(config),
        training=False,
        norm_reward=False,
        **{k: v for k, v in config["normalize_kwargs"].items() if k != "norm_reward"},
    )
