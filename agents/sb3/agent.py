"""A trained SB3 agent loaded back from its run directory with its frozen normalisation
statistics: the model (PPO, SAC, ...) rebuilt from the config, the weights loaded from the snapshot
(agents.sb3.checkpoint); nothing unpickled unless trusted."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from agents.errors import ConfigError, SnapshotError
from agents.rundir import find_snapshot, load_run_config
from agents.sb3 import checkpoint
from agents.sb3.algorithms import algo_of
from agents.sb3.envs import frozen_normalizer, gym_id, spaces_env
from agents.sb3.model import make_model

__all__ = ["Agent", "load_agent", "load_pickled_agent"]


class Agent:
    """A trained policy with its frozen observation normalisation: ``act(obs) -> action``.

    A recurrent policy (``algo: recurrent_ppo``) carries its LSTM state from one ``act`` to
    the next; :meth:`reset` starts it afresh, as evaluation does at every episode's start.
    ``source`` says what was loaded (``model/ (512 steps)``)."""

    def __init__(
        self,
        model: BaseAlgorithm,
        normalizer: VecNormalize | None,
        config: dict[str, Any],
        source: str = "",
    ) -> None:
        self.model, self.normalizer, self.config = model, normalizer, config
        self.env_id: str = config["env_id"]
        self.env_kwargs: dict[str, Any] = config["env_kwargs"]
        self.source = source
        self.recurrent = algo_of(config).recurrent
        self._state: Any = None
        self._start = np.ones(1, dtype=bool)

    def reset(self) -> None:
        """A new episode: a recurrent policy's LSTM state starts afresh."""
        self._state, self._start = None, np.ones(1, dtype=bool)

    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        if self.normalizer is not None:
            obs = np.asarray(self.normalizer.normalize_obs(obs))
        if not self.recurrent:
            action, _ = self.model.predict(obs, deterministic=deterministic)
            return action
        action, self._state = self.model.predict(
            obs, state=self._state, episode_start=self._start, deterministic=deterministic
        )
        self._start = np.zeros(1, dtype=bool)
        return action


def load_agent(
    run_dir: str | Path, best: bool = False, device: str = "cpu", *, trust_pickle: bool = False
) -> Agent:
    """Load an SB3 run's newest complete snapshot (``model/``, or the latest checkpoint if
    that is missing or damaged; with ``best``, ``best_model/``) with its frozen statistics
    (:func:`agents.backends.load_agent` loads a run of either backend).

    The model is rebuilt from the run's config and the weights loaded into it; nothing is
    unpickled. The ``model.zip`` and ``vecnormalize.pkl`` of an older cpg-env are pickles,
    loaded only with ``trust_pickle``.
    """
    run_dir = Path(run_dir)
    config = load_run_config(run_dir)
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
