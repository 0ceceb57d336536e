"""PPO training of one config into one run directory, fresh or resumed.

The run directory gets ``config.yaml`` (the resolved config and package versions),
``model.zip`` with ``vecnormalize.pkl``, ``best_model.zip`` with ``best_vecnormalize.pkl``,
``checkpoints/``, ``eval/evaluations.npz``, ``monitor/`` CSVs and ``tb/`` TensorBoard logs.
"""

from __future__ import annotations

import platform
import time
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback
from stable_baselines3.common.utils import set_random_seed

from agents.build import make_eval_env, make_model, make_training_env
from agents.config import ConfigError, load_run_config
from agents.interrupt import StopRequest
from agents.progress import DEFAULT_EVERY_S, ProgressLines, progress_mode
from agents.threads import set_torch_threads

__all__ = ["resume_run", "start_run", "train", "versions"]

PACKAGES = ("cpg-env", "gymnasium", "mujoco", "stable-baselines3", "torch", "numpy", "ray")


def versions() -> dict[str, str]:
    """Python and package versions, recorded in every run directory."""
    found = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            found[name] = "not installed"
    return found


class SaveNormalizer(BaseCallback):
    """Called on a new best model: save the statistics that belong to it."""

    def __init__(self, path: Path) -> None:
        super().__init__()
        self.path = path

    def _on_step(self) -> bool:
        normalizer = self.model.get_vec_normalize_env()
        if normalizer is not None:
            normalizer.save(str(self.path))
        return True


def scheduled_log_std(schedule: dict[str, Any], timesteps: int) -> float:
    """The log std of ``log_std_schedule`` after ``timesteps`` env steps: linear from
    ``start`` to ``end`` over the first ``steps``, then ``end``."""
    fraction = min(timesteps / schedule["steps"], 1.0)
    return schedule["start"] + (schedule["end"] - schedule["start"]) * fraction


class LogStdSchedule(BaseCallback):
    """Holds the Gaussian policy's log std (every action alike) at the config's schedule: set at
    the start of every rollout from the env steps so far, and no longer learned.

    The schedule is in absolute env steps, so a resumed run continues it where it stopped.
    """

    def __init__(self, schedule: dict[str, Any]) -> None:
        super().__init__()
        self.schedule = schedule

    def _log_std(self) -> torch.Tensor:
        log_std = self.model.policy.log_std
        assert isinstance(log_std, torch.Tensor)
        return log_std

    def _on_training_start(self) -> None:
        self._log_std().requires_grad_(False)

    def _on_rollout_start(self) -> None:
        value = scheduled_log_std(self.schedule, self.model.num_timesteps)
        with torch.no_grad():
            self._log_std().fill_(value)

    def _on_step(self) -> bool:
        return True


class PrintProgress(BaseCallback):
    """A :class:`~agents.progress.ProgressLines` line after each rollout that is due: the
    progress bar's information where output is not a terminal."""

    def __init__(self, total: int, evaluation: EvalCallback, every_s: float) -> None:
        super().__init__()
        self.total, self.evaluation, self.every_s = total, evaluation, every_s
        self.lines: ProgressLines | None = None

    def _on_training_start(self) -> None:
        self.lines = ProgressLines(self.total, self.model.num_timesteps, self.every_s)

    def _on_rollout_end(self) -> None:
        results = self.evaluation.evaluations_results
        assert self.lines is not None
        last = float(np.mean(results[-1])) if results else None
        self.lines.update(self.model.num_timesteps, last)

    def _on_step(self) -> bool:
        return True


class StopOnInterrupt(BaseCallback):
    """Ends ``learn`` at the next env step once Ctrl-C was pressed (see agents.interrupt)."""

    def __init__(self, stop: StopRequest) -> None:
        super().__init__()
        self.stop = stop

    def _on_step(self) -> bool:
        return not self.stop.requested


def _resume_evaluations(callback: EvalCallback, path: Path) -> None:
    """Continue the evaluation log and the best score of an earlier session of the run."""
    if not path.is_file():
        return
    with np.load(path) as old:
        callback.evaluations_timesteps = list(old["timesteps"])
        callback.evaluations_results = [list(r) for r in old["results"]]
        callback.evaluations_length = [list(r) for r in old["ep_lengths"]]
    if callback.evaluations_results:
        callback.best_mean_reward = max(float(np.mean(r)) for r in callback.evaluations_results)


def start_run(
    config: dict[str, Any],
    run_dir: str | Path,
    *,
    progress_bar: bool = True,
    progress_every_s: float = DEFAULT_EVERY_S,
) -> dict[str, Any]:
    """Train a fresh PPO agent on ``config`` into the new (or empty) ``run_dir``.

    Writes ``config`` with the package versions to ``run_dir/config.yaml`` first. Returns the
    summary of :func:`resume_run`. Ctrl-C saves the model and its statistics before returning,
    with ``summary["interrupted"]`` set. ``progress_bar``: a progress bar on a terminal, a line
    every ``progress_every_s`` seconds elsewhere (agents.progress).
    """
    run_dir = Path(run_dir)
    if run_dir.exists() and any(run_dir.iterdir()):
        raise ConfigError(f"run directory exists and is not empty: {run_dir} (use --resume)")
    run_dir.mkdir(parents=True, exist_ok=True)
    _write_config(config, run_dir)
    set_torch_threads(config["torch_threads"])
    set_random_seed(config["seed"])
    venv = make_training_env(config, monitor_dir=run_dir / "monitor")
    model = make_model(config, venv, tensorboard_log=run_dir / "tb")
    return _learn(model, config, run_dir, resume=False, progress=(progress_bar, progress_every_s))


def resume_run(
    run_dir: str | Path,
    *,
    total_timesteps: int | None = None,
    torch_threads: int | None = None,
    progress_bar: bool = True,
    progress_every_s: float = DEFAULT_EVERY_S,
) -> dict[str, Any]:
    """Continue the run in ``run_dir`` up to ``total_timesteps`` (default: its config's).

    Loads ``model.zip`` and ``vecnormalize.pkl`` and continues the same timestep counter, the
    monitor CSVs and the evaluation log (and its best score). A new ``total_timesteps`` or
    ``torch_threads`` is recorded in ``config.yaml``.
    """
    run_dir = Path(run_dir)
    config = load_run_config(run_dir)
    if total_timesteps is not None:
        config["total_timesteps"] = int(total_timesteps)
    if torch_threads is not None:
        config["torch_threads"] = int(torch_threads)
    for name in ("model.zip",) + (("vecnormalize.pkl",) if config["normalize"] else ()):
        if not (run_dir / name).is_file():
            raise ConfigError(f"cannot resume {run_dir}: no {name}")
    _write_config(config, run_dir)
    set_torch_threads(config["torch_threads"])
    set_random_seed(config["seed"])
    stats = run_dir / "vecnormalize.pkl" if config["normalize"] else None
    venv = make_training_env(config, monitor_dir=run_dir / "monitor", stats=stats, append=True)
    model = PPO.load(
        run_dir / "model.zip",
        env=venv,
        device=config["device"],
        tensorboard_log=str(run_dir / "tb"),
    )
    return _learn(model, config, run_dir, resume=True, progress=(progress_bar, progress_every_s))


def train(
    config: dict[str, Any] | None,
    run_dir: str | Path,
    *,
    resume: bool = False,
    total_timesteps: int | None = None,
    progress_bar: bool = True,
) -> dict[str, Any]:
    """:func:`start_run` with ``config``, or with ``resume`` :func:`resume_run` (``config``
    is then read from the run directory and must be ``None``)."""
    if resume:
        if config is not None:
            raise ValueError("config must be None when resuming (it is read from the run)")
        return resume_run(run_dir, total_timesteps=total_timesteps, progress_bar=progress_bar)
    if config is None:
        raise ValueError("config must be a config dict to start a run, got None")
    if total_timesteps is not None:
        config = {**config, "total_timesteps": int(total_timesteps)}
    return start_run(config, run_dir, progress_bar=progress_bar)


def _write_config(config: dict[str, Any], run_dir: Path) -> None:
    record = {**config, "versions": versions()}
    (run_dir / "config.yaml").write_text(yaml.safe_dump(record, sort_keys=False))


def _callbacks(config: dict[str, Any], run_dir: Path, resume: bool) -> list[BaseCallback]:
    n_envs = config["n_envs"]
    evaluation = EvalCallback(
        make_eval_env(config, seed=config["seed"] + 10_000),
        n_eval_episodes=config["eval"]["episodes"],
        eval_freq=max(config["eval"]["freq"] // n_envs, 1),
        log_path=str(run_dir / "eval"),
        best_model_save_path=str(run_dir),
        callback_on_new_best=SaveNormalizer(run_dir / "best_vecnormalize.pkl"),
        deterministic=True,
        verbose=0,
    )
    if resume:
        _resume_evaluations(evaluation, run_dir / "eval" / "evaluations.npz")
    checkpoints = CheckpointCallback(
        save_freq=max(config["checkpoint_freq"] // n_envs, 1),
        save_path=str(run_dir / "checkpoints"),
        name_prefix="model",
        save_vecnormalize=config["normalize"],
    )
    callbacks: list[BaseCallback] = [evaluation, checkpoints]
    if config["log_std_schedule"]:
        callbacks.append(LogStdSchedule(config["log_std_schedule"]))
    return callbacks


def _learn(
    model: PPO,
    config: dict[str, Any],
    run_dir: Path,
    *,
    resume: bool,
    progress: tuple[bool, float],
) -> dict[str, Any]:
    """Learn up to the config's ``total_timesteps``, save, and sum up (the shared step)."""
    callbacks = _callbacks(config, run_dir, resume)
    evaluation = callbacks[0]
    assert isinstance(evaluation, EvalCallback)
    mode = progress_mode(progress[0])
    if mode == "lines":
        callbacks.append(PrintProgress(config["total_timesteps"], evaluation, progress[1]))
    venv = model.get_env()
    start_steps = model.num_timesteps
    remaining = config["total_timesteps"] - start_steps
    start, interrupted = time.perf_counter(), False
    try:
        if remaining > 0:
            with StopRequest() as stop:
                model.learn(
                    remaining,
                    callback=[*callbacks, StopOnInterrupt(stop)],
                    progress_bar=mode == "bar",
                    reset_num_timesteps=not resume,
                    tb_log_name="PPO",
                )
            interrupted = stop.requested
    except KeyboardInterrupt:
        interrupted = True
    finally:
        model.save(run_dir / "model.zip")
        normalizer = model.get_vec_normalize_env()
        if normalizer is not None:
            normalizer.save(str(run_dir / "vecnormalize.pkl"))
        if venv is not None:
            venv.close()
    results = evaluation.evaluations_results
    return {
        "run_dir": str(run_dir),
        "timesteps": int(model.num_timesteps),
        "requested_timesteps": int(config["total_timesteps"]),
        "start_timesteps": int(start_steps),
        # PPO collects whole rollouts, so it stops at the first multiple of this at or past
        # the requested count.
        "rollout_steps": int(model.n_steps * model.n_envs),
        "wall_time_s": time.perf_counter() - start,
        "last_eval": None if not results else float(np.mean(results[-1])),
        "interrupted": interrupted,
    }
