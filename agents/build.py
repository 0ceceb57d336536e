"""Build Stable-Baselines3 objects from a config: vectorised envs, VecNormalize, PPO; and load
a trained agent back from its run directory with its frozen normalisation statistics (PPO
rebuilt from the config, weights loaded from the snapshot: agents.checkpoint).

``vec_env: batched`` trains on the native vector env of ``gymnasium.make_vec`` (cpg_env.vector)
through :class:`BatchedVecEnv`, with SB3's ``VecMonitor`` in place of one ``Monitor`` per env."""

from __future__ import annotations

import copy
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.monitor import ResultsWriter
from stable_baselines3.common.vec_env import (
    DummyVecEnv,
    SubprocVecEnv,
    VecEnv,
    VecMonitor,
    VecNormalize,
)
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvStepReturn

from agents.config import ConfigError, load_run_config

if TYPE_CHECKING:
    from agents.evaluate import Policy

__all__ = [
    "Agent",
    "BatchedVecEnv",
    "SpacesEnv",
    "gym_id",
    "load_agent",
    "make_eval_env",
    "make_model",
    "make_training_env",
]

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
        venv = VecNormalize(venv, gamma=ppo_gamma(config), **config["normalize_kwargs"])
    return venv


class BatchedVecEnv(VecEnv):
    """SB3's ``VecEnv`` over a Gymnasium vector env with next-step autoreset.

    SB3 resets an env in the step that ends its episode: the step's observation is then the
    new episode's first, the last one goes to ``info["terminal_observation"]``, and
    ``info["TimeLimit.truncated"]`` marks a time limit. This adapter resets the ended envs at
    once (``reset_mask``), so they continue exactly as ``DummyVecEnv`` of the single envs
    does; ``seed(s)`` seeds env ``i`` with ``s + i`` at the next reset, as there. Info dicts
    carry only those keys (the vector env's own info stays in :attr:`last_info`).
    """

    def __init__(self, venv: gym.vector.VectorEnv) -> None:
        self.venv = venv
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self._actions: np.ndarray | None = None
        self.last_info: dict[str, Any] = {}

    def reset(self) -> np.ndarray:
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        # Gymnasium types seed as an int; its vector envs (and cpg_env's) take a list too.
        reset: Any = self.venv.reset
        obs, self.last_info = reset(seed=seeds)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        obs, reward, terminated, truncated, self.last_info = self.venv.step(self._actions)
        done = terminated | truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if done.any():
            for i in np.flatnonzero(done).tolist():
                infos[i]["terminal_observation"] = obs[i].copy()
                infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            fresh, _ = self.venv.reset(options={"reset_mask": done})
            obs = np.where(done[:, None], fresh, obs)
        return obs, reward.astype(np.float32), done, infos

    def close(self) -> None:
        self.venv.close()

    def _indices(self, indices: VecEnvIndices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, int):
            return [indices]
        return list(indices)

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The vector env's attribute, once per requested env (it is shared by all)."""
        return [getattr(self.venv, attr_name) for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        method = getattr(self.venv, method_name)
        return [method(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None for _ in range(self.num_envs)]


def make_batched_env(
    config: dict[str, Any], monitor_dir: Path | None = None, *, append: bool = False
) -> VecEnv:
    """The config's env as one native vector env, seeded as ``make_vec_env`` seeds, with a
    ``VecMonitor`` writing ``monitor_dir/batched.monitor.csv`` (continued when ``append``)."""
    import cpg_env  # noqa: F401  registers the ids

    registry_id = config["env_id"].split(":", 1)[-1]
    native = gym.make_vec(registry_id, num_envs=config["n_envs"], **config["env_kwargs"])
    venv = BatchedVecEnv(native)
    venv.seed(config["seed"])
    filename = None if monitor_dir is None else str(Path(monitor_dir) / "batched")
    if monitor_dir is not None:
        Path(monitor_dir).mkdir(parents=True, exist_ok=True)
    # VecMonitor always starts its CSV afresh; a resumed run continues it instead.
    monitored = VecMonitor(venv, None if append else filename)
    if append and filename is not None:
        header: dict[str, float | str] = {"t_start": monitored.t_start, "env_id": registry_id}
        monitored.results_writer = ResultsWriter(filename, header=header, override_existing=False)
    return monitored


def make_eval_env(config: dict[str, Any], seed: int) -> VecEnv:
    """One env for periodic evaluation, normalised like training but frozen."""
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

    env = gym.make(config["env_id"].split(":", 1)[-1], **config["env_kwargs"])
    try:
        return SpacesEnv(num_envs or config["n_envs"], env.observation_space, env.action_space)
    finally:
        env.close()


class Agent:
    """A trained policy with its frozen observation normalisation: ``act(obs) -> action``.

    ``source`` says what was loaded (``model/ (512 steps)``)."""

    def __init__(
        self,
        model: PPO,
        normalizer: VecNormalize | None,
        config: dict[str, Any],
        source: str = "",
    ) -> None:
        self.model, self.normalizer, self.config = model, normalizer, config
        self.env_id: str = config["env_id"]
        self.env_kwargs: dict[str, Any] = config["env_kwargs"]
        self.source = source

    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        if self.normalizer is not None:
            obs = np.asarray(self.normalizer.normalize_obs(obs))
        action, _ = self.model.predict(obs, deterministic=deterministic)
        return action


def frozen_normalizer(config: dict[str, Any], venv: VecEnv) -> VecNormalize:
    """The config's VecNormalize around ``venv``, frozen (no updates, no reward scaling)."""
    return VecNormalize(
        venv,
        gamma=ppo_gamma(config),
        training=False,
        norm_reward=False,
        **{k: v for k, v in config["normalize_kwargs"].items() if k != "norm_reward"},
    )


def load_agent(
    run_dir: str | Path, best: bool = False, device: str = "cpu", *, trust_pickle: bool = False
) -> Policy:
    """Load a run's newest complete snapshot (``model/``, or the latest checkpoint if that is
    missing or damaged; with ``best``, ``best_model/``) with its frozen statistics; of an
    RLlib run (``backend: rllib``), its ``checkpoint/`` (or ``best_checkpoint/``) with its
    observation filter (:func:`agents.rllib_backend.load_rllib_agent`).

    PPO is rebuilt from the run's config and the weights loaded into it; nothing is
    unpickled. The ``model.zip`` and ``vecnormalize.pkl`` of an older cpg-env are pickles,
    loaded only with ``trust_pickle``.
    """
    from agents import checkpoint
    from agents.rundir import SnapshotError, find_snapshot

    run_dir = Path(run_dir)
    config = load_run_config(run_dir)
    if config["backend"] == "rllib":
        from agents.rllib_backend import load_rllib_agent

        return load_rllib_agent(run_dir, best=best, device=device)
    try:
        snapshot, skipped = find_snapshot(run_dir, best=best)
    except SnapshotError:
        if trust_pickle and (run_dir / f"{'best_' if best else ''}model.zip").is_file():
            return load_pickled_agent(run_dir, config, best, device)
        raise
    config = {**config, "device": device}
    venv: VecEnv = spaces_env(config)
    if config["normalize"]:
        venv = frozen_normalizer(config, venv)
    model = make_model(config, venv)
    checkpoint.restore(model, snapshot.path, optimizer=False)
    source = f"{snapshot.path.relative_to(run_dir)}/ ({snapshot.steps} steps)"
    if skipped:
        source += f"; skipped: {skipped[0]}"
    normalizer = model.get_vec_normalize_env()
    return Agent(model, normalizer, config, source)


def load_pickled_agent(run_dir: Path, config: dict[str, Any], best: bool, device: str) -> Agent:
    """``model.zip`` and ``vecnormalize.pkl`` of an older cpg-env (pickles: trusted only)."""
    prefix = "best_" if best else ""
    model = PPO.load(run_dir / f"{prefix}model.zip", device=device)
    normalizer = None
    if config["normalize"]:
        stats = run_dir / f"{prefix}vecnormalize.pkl"
        if not stats.is_file():
            raise ConfigError(f"no {stats.name} in {run_dir} (the run normalises observations)")
        dummy = make_vec_env(gym_id(config["env_id"]), n_envs=1, env_kwargs=config["env_kwargs"])
        normalizer = VecNormalize.load(str(stats), dummy)
        normalizer.training = False
        normalizer.norm_reward = False
    return Agent(model, normalizer, config, f"{prefix}model.zip (pickle, trusted)")
