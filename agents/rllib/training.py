"""The RLlib backend's training: one session of a run on a connected Ray (build or restore
the algorithm, train whole iterations, evaluate and checkpoint on the config's grid, log to
TensorBoard), fresh or resumed, into a run directory laid out like a Stable-Baselines3 run.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from agents import rundir
from agents.episodes import periodic_evaluation
from agents.errors import ConfigError, RunError
from agents.interrupt import StopRequest
from agents.progress import ProgressLines, progress_mode
from agents.protocols import RunSummary
from agents.rllib.agent import RLlibAgent
from agents.rllib.checkpoints import BEST, CHECKPOINT, STATE, complete_checkpoint, save_checkpoint
from agents.rllib.cluster import env_runner_nodes, ray_session
from agents.rllib.schema import ppo_config
from agents.rundir import load_run_config
from agents.threads import set_torch_threads

__all__ = ["resume_run", "start_run"]


class _Run:
    """The bookkeeping of one session of a run: counters, evaluation log, TensorBoard."""

    def __init__(self, config: dict[str, Any], run_dir: Path, state: dict[str, Any]) -> None:
        from torch.utils.tensorboard import SummaryWriter

        self.config, self.run_dir = config, run_dir
        self.steps = int(state.get("timesteps", 0))
        self.iterations = int(state.get("iterations", 0))
        self.log_path = run_dir / "eval" / "evaluations.npz"
        self.timesteps: list[int] = []
        self.results: list[list[float]] = []
        self.lengths: list[list[int]] = []
        if self.log_path.is_file():
            with np.load(self.log_path) as old:
                self.timesteps = [int(t) for t in old["timesteps"]]
                self.results = [list(map(float, r)) for r in old["results"]]
                self.lengths = [list(map(int, r)) for r in old["ep_lengths"]]
        # a log written after the checkpoint resumed from holds evaluations it no longer has
        keep = [k for k, t in enumerate(self.timesteps) if t <= self.steps]
        self.timesteps = [self.timesteps[k] for k in keep]
        self.results = [self.results[k] for k in keep]
        self.lengths = [self.lengths[k] for k in keep]
        freq, every = config["eval"]["freq"], config["checkpoint_freq"]
        self.next_eval = (self.steps // freq + 1) * freq
        self.next_checkpoint = (self.steps // every + 1) * every
        self.writer = SummaryWriter(str(run_dir / "tb" / "RLlib_PPO"), purge_step=self.steps)

    def state(self) -> dict[str, Any]:
        return {"timesteps": self.steps, "iterations": self.iterations}

    @property
    def best(self) -> float:
        return max((float(np.mean(r)) for r in self.results), default=-np.inf)

    def record(self, result: dict[str, Any]) -> None:
        """Count the iteration's env steps and log its learning curves."""
        runners, learner = result["env_runners"], result["learners"].get("default_policy", {})
        self.steps += int(runners["num_env_steps_sampled"])
        self.iterations += 1
        scalars = {
            "rollout/ep_rew_mean": runners.get("episode_return_mean"),
            "rollout/ep_len_mean": runners.get("episode_len_mean"),
            "time/iteration_s": result.get("time_this_iter_s"),
            "time/fps": runners["num_env_steps_sampled"] / max(result["time_this_iter_s"], 1e-9),
            **{f"train/{k}": learner.get(k) for k in LEARNER_SCALARS},
        }
        for tag, value in scalars.items():
            if value is not None and np.isfinite(value):
                self.writer.add_scalar(tag, float(value), self.steps)

    def evaluate(self, algo: Any) -> None:
        """Save the latest checkpoint, evaluate it as load_agent would, keep the best."""
        latest = self.run_dir / CHECKPOINT
        save_checkpoint(algo, latest, self.state())
        returns, lengths = periodic_evaluation(RLlibAgent(latest, self.config), self.config)
        new_best = float(np.mean(returns)) > self.best
        self.timesteps.append(self.steps)
        self.results.append(returns)
        self.lengths.append(lengths)
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.log_path.with_name("evaluations.tmp.npz")
        np.savez(tmp, timesteps=self.timesteps, results=self.results, ep_lengths=self.lengths)
        tmp.replace(self.log_path)
        self.writer.add_scalar("eval/mean_reward", float(np.mean(returns)), self.steps)
        if new_best:
            save_checkpoint(algo, self.run_dir / BEST, self.state())


LEARNER_SCALARS = ("total_loss", "policy_loss", "vf_loss", "entropy", "mean_kl_loss")


class _Progress:
    """A tqdm bar on a terminal, :class:`~agents.progress.ProgressLines` elsewhere."""

    def __init__(self, total: int, start: int, enabled: bool) -> None:
        from tqdm import tqdm

        mode = progress_mode(enabled)
        self.total = total
        self.bar = tqdm(total=total, initial=min(start, total), unit="step", disable=mode != "bar")
        self.lines = ProgressLines(total, start) if mode == "lines" else None

    def update(self, before: int, steps: int, last_eval: float | None) -> None:
        self.bar.update(min(steps, self.total) - min(before, self.total))
        if last_eval is not None:
            self.bar.set_postfix(eval=f"{last_eval:.1f}")
        if self.lines is not None:
            self.lines.update(steps, last_eval)

    def close(self) -> None:
        self.bar.close()


def _train_loop(algo: Any, run: _Run, progress_bar: bool) -> bool:
    """Train whole iterations up to ``total_timesteps``; True if interrupted by Ctrl-C.

    Ctrl-C ends the loop after the iteration under way (agents.interrupt); a second one
    raises ``KeyboardInterrupt`` at once.
    """
    bar = _Progress(run.config["total_timesteps"], run.steps, progress_bar)
    try:
        with StopRequest() as stop:
            while run.steps < run.config["total_timesteps"] and not stop.requested:
                _iteration(algo, run, bar)
    except KeyboardInterrupt:
        return True
    finally:
        bar.close()
    return stop.requested


def _iteration(algo: Any, run: _Run, bar: _Progress) -> None:
    """One training iteration, then the evaluation and the checkpoint that are due."""
    import ray

    config = run.config
    try:
        result = algo.train()
    except ray.exceptions.RayError as err:
        last = complete_checkpoint(run.run_dir / CHECKPOINT)
        kept = json.loads((last / STATE).read_text())["timesteps"] if last else 0
        first = (str(err).strip().splitlines() or [type(err).__name__])[0]
        raise RunError(
            f"training stopped at {run.steps} steps: {type(err).__name__}: {first}; "
            f"the last complete checkpoint ({kept} steps) is in {run.run_dir / CHECKPOINT}"
            f", continue with train.py --resume {run.run_dir}"
        ) from None
    before = run.steps
    run.record(result)
    if run.steps >= run.next_eval:
        run.evaluate(algo)
        run.next_eval = (run.steps // config["eval"]["freq"] + 1) * config["eval"]["freq"]
    bar.update(before, run.steps, float(np.mean(run.results[-1])) if run.results else None)
    if run.steps >= run.next_checkpoint:
        every = config["checkpoint_freq"]
        name = f"step_{run.steps:09d}"
        save_checkpoint(algo, run.run_dir / "checkpoints" / name, run.state())
        run.next_checkpoint = (run.steps // every + 1) * every


def _session(
    config: dict[str, Any],
    run_dir: Path,
    state: dict[str, Any],
    checkpoint: Path | None,
    *,
    local: bool,
    progress_bar: bool,
) -> RunSummary:
    """Build (and restore) the algorithm, train, save: one session on a connected Ray."""
    import ray

    set_torch_threads(config["torch_threads"])  # the learner's, in this process
    run = _Run(config, run_dir, state)
    algo, interrupted, nodes, start_steps, start = None, False, [], run.steps, time.perf_counter()
    try:
        try:
            algo = ppo_config(config).build_algo()
        except ray.exceptions.RayError as err:
            first = (str(err).strip().splitlines() or [type(err).__name__])[0]
            raise RunError(f"RLlib could not start its workers: {first}") from None
        if checkpoint is not None:
            algo.restore_from_path(str(checkpoint.resolve()))
        nodes = env_runner_nodes(algo)
        (run_dir / "cluster.json").write_text(
            json.dumps({"env_runner_nodes": nodes, "nodes": len(set(nodes)), "local": local})
        )
        start_steps, start = run.steps, time.perf_counter()  # as SB3's: training, not set-up
        interrupted = _train_loop(algo, run, progress_bar)
        save_checkpoint(algo, run_dir / CHECKPOINT, run.state())
    finally:
        run.writer.close()
        if algo is not None:
            algo.stop()
    batch = int(config["rllib"].get("train_batch_size_per_learner", 4000))
    return {
        "run_dir": str(run_dir),
        "timesteps": run.steps,
        "requested_timesteps": int(config["total_timesteps"]),
        "start_timesteps": start_steps,
        "rollout_steps": batch * max(int(config["rllib"].get("num_learners", 0)), 1),
        "rollout_text": "RLlib trains whole iterations of train_batch_size_per_learner",
        "wall_time_s": time.perf_counter() - start,
        "last_eval": None if not run.results else float(np.mean(run.results[-1])),
        "interrupted": interrupted,
        "env_runner_nodes": len(set(nodes)),
    }


def start_run(
    config: dict[str, Any],
    run_dir: str | Path,
    *,
    ray_address: str | None = None,
    progress_bar: bool = True,
) -> RunSummary:
    """Train a fresh RLlib PPO agent on ``config`` (``backend: rllib``) into ``run_dir``.

    ``ray_address`` (or ``RAY_ADDRESS``): the cluster to join; without it a local Ray
    instance is started and shut down. Returns the summary an SB3 run returns
    (agents.protocols.RunSummary).
    """
    run_dir = Path(run_dir)
    rundir.check_fresh(run_dir)
    with ray_session(
        ray_address, config
    ) as local:  # an unreachable cluster leaves no run directory
        run_dir.mkdir(parents=True, exist_ok=True)
        rundir.write_config(config, run_dir)
        return _session(config, run_dir, {}, None, local=local, progress_bar=progress_bar)


def resume_run(
    run_dir: str | Path,
    *,
    total_timesteps: int | None = None,
    overrides: dict[str, Any] | None = None,
    torch_threads: int | None = None,
    ray_address: str | None = None,
    progress_bar: bool = True,
) -> RunSummary:
    """Continue the RLlib run in ``run_dir`` from its latest complete checkpoint, up to
    ``total_timesteps`` (default: its config's). ``overrides``: ``rllib`` keys to change for
    this and later sessions (the sampling fan-out, ``num_env_runners`` and
    ``num_envs_per_env_runner``). A new ``torch_threads`` is recorded too."""
    run_dir = Path(run_dir)
    config = load_run_config(run_dir)
    checkpoint = complete_checkpoint(run_dir / CHECKPOINT)
    if checkpoint is None:
        raise ConfigError(f"cannot resume {run_dir}: no complete {CHECKPOINT}/")
    if total_timesteps is not None:
        config["total_timesteps"] = int(total_timesteps)
    config["rllib"].update(overrides or {})
    if torch_threads is not None:
        config["torch_threads"] = int(torch_threads)
    state = json.loads((checkpoint / STATE).read_text())
    with ray_session(ray_address, config) as local:
        rundir.write_config(config, run_dir)
        return _session(config, run_dir, state, checkpoint, local=local, progress_bar=progress_bar)
