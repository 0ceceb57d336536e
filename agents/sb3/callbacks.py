"""The callbacks of an SB3 run (agents.sb3.training): the state a snapshot saves
(:class:`Boundary`), :class:`RunKeeper` (checkpoints, stops, the NaN guard), :class:`GridEval`
(the periodic evaluation on an absolute step grid), :class:`LogStdSchedule` and
:class:`PrintProgress`.

PPO's state is taken at every rollout's start. An off-policy algorithm's rollout is
``train_freq`` steps, often one, so its state is taken only where a snapshot is due (a
checkpoint, an evaluation, a stop, the end), with its replay buffer where configured.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import torch
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback

from agents import rundir
from agents.interrupt import StopRequest, deferred_signals
from agents.progress import ProgressLines
from agents.sb3 import checkpoint, rollout_state
from agents.sb3.algorithms import algo_of

__all__ = [
    "EVALUATIONS",
    "Boundary",
    "GridEval",
    "LogStdSchedule",
    "PrintProgress",
    "RunKeeper",
    "boundary_of",
    "finite_parameters",
    "npz_log",
    "scheduled_log_std",
]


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

    def __init__(self, total: int, evaluation: GridEval, every_s: float) -> None:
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


class Boundary(NamedTuple):
    """The state at the start of a rollout: what a snapshot saves."""

    steps: int
    files: dict[str, bytes]
    wall_time: float


def boundary_of(model: BaseAlgorithm, replay: bool = False) -> Boundary:
    """``model``'s state now, as the files of a snapshot (with ``replay``, its replay buffer)."""
    normalizer = model.get_vec_normalize_env()
    stats = None if normalizer is None else checkpoint.normalizer_arrays(normalizer)
    steps = int(model.num_timesteps)
    buffer = checkpoint.replay_arrays(model) if replay else None
    files = checkpoint.snapshot_files(
        model, stats, steps, None, rollout_state.capture(model), buffer
    )
    return Boundary(steps, files, time.time())


def finite_parameters(model: BaseAlgorithm) -> bool:
    """Whether every policy parameter is finite (an update that diverged makes them NaN)."""
    return all(bool(torch.isfinite(p).all()) for p in model.policy.parameters())


class RunKeeper(BaseCallback):
    """Keeps the run saveable: after each update it checks the parameters, remembers the new
    state (:class:`Boundary`) and writes a checkpoint when one is due; it ends ``learn`` at
    the next step once a stop was requested (Ctrl-C, SIGTERM) or the parameters diverged.

    A checkpoint is due at the first rollout start at or past each multiple of
    ``checkpoint_freq`` env steps (absolute steps, so a resumed run stays on the grid), and
    after every rollout with an evaluation, so that a kill loses at most one evaluation
    interval; those in-between ones are removed when the next checkpoint is complete.
    """

    def __init__(self, config: dict[str, Any], run_dir: Path, boundary: Boundary) -> None:
        super().__init__()
        self.freq, self.run_dir = config["checkpoint_freq"], run_dir
        self.boundary = boundary
        self.stop: StopRequest | None = None
        self.diverged_at: int | None = None
        self.evaluated = False  # an evaluation since the last checkpoint
        self.updating = False  # between a rollout's end and the next rollout's start
        # Off-policy: the state is taken only where a snapshot is due (lazy), and the
        # replay buffer goes with it where configured.
        self.lazy = not algo_of(config).on_policy
        self.replay = self.lazy and config["buffer_in_snapshots"]
        self.current = True  # the boundary is this rollout's start

    @property
    def halted(self) -> bool:
        return self.diverged_at is not None or (self.stop is not None and self.stop.requested)

    def _on_rollout_start(self) -> None:
        self._after_update(final=False)
        self.updating = False

    def _on_rollout_end(self) -> None:
        self.updating = True

    def _on_training_end(self) -> None:
        if self.updating:  # learn ended after an update, not inside a rollout
            self._after_update(final=True)

    def _after_update(self, final: bool) -> None:
        self.current = False
        if self.diverged_at is not None:
            return
        if not finite_parameters(self.model):
            self.diverged_at = int(self.model.num_timesteps)
            return
        previous, steps = self.boundary, int(self.model.num_timesteps)
        kept = steps // self.freq > previous.steps // self.freq
        due = steps > previous.steps and (self.evaluated or kept)
        stopping = self.stop is not None and self.stop.requested
        if self.lazy and not (due or stopping or final):
            return
        self.boundary, self.current = boundary_of(self.model, self.replay), True
        if due:
            self.checkpoint(kept=kept)

    def checkpoint(self, kept: bool) -> None:
        """Write the remembered state as ``checkpoints/step_<N>``; ``kept``: one of the
        ``checkpoint_freq`` grid, else removed once a newer checkpoint is complete."""
        self.save(rundir.checkpoint_dir(self.run_dir, self.boundary.steps), kept=kept)
        self.evaluated = False
        for old in rundir.snapshots(self.run_dir)[1:]:
            if (
                old.parent.name == rundir.CHECKPOINTS
                and old.name < f"step_{self.boundary.steps:09d}"
            ):
                if _manifest_entry(old, "kept", True) is False:
                    import shutil

                    shutil.rmtree(old, ignore_errors=True)
                elif self.replay:
                    # Only the newest checkpoint needs the replay buffer (to resume from);
                    # older ones keep their policy for evaluation, not gigabytes of buffer.
                    rundir.drop_file(old, checkpoint.REPLAY)

    def save(self, dest: Path, **info: Any) -> None:
        """Write the remembered state as the snapshot ``dest``, signals held off meanwhile."""
        b = self.boundary
        if checkpoint.REPLAY in b.files:  # its size, stated (buffer_in_snapshots)
            info = {"replay_bytes": len(b.files[checkpoint.REPLAY]), **info}
        with deferred_signals():
            rundir.write_snapshot(dest, b.files, b.steps, {"wall_time": b.wall_time, **info})

    def _on_step(self) -> bool:
        if self.diverged_at is not None:
            return False
        # Off-policy, a stop waits for the next rollout's start, whose state is then saved.
        return not (self.halted and (self.current or not self.lazy))


def _manifest_entry(path: Path, key: str, default: Any) -> Any:
    import json

    try:
        return json.loads((path / rundir.MANIFEST).read_text()).get(key, default)
    except (OSError, ValueError):
        return default


class GridEval(BaseCallback):
    """The periodic evaluation at every multiple of ``eval.freq`` env steps (absolute steps,
    so a resumed run stays on the grid): the one evaluation loop of agents.evaluate and the
    benchmarks (:func:`agents.episodes.periodic_evaluation`, the same seeded episodes each
    time) on the policy as it is, with the training statistics as they are. Writes
    ``eval/evaluations.npz`` atomically, in SB3's EvalCallback layout (``timesteps``,
    ``results``, ``ep_lengths``), ``eval/mean_reward`` to TensorBoard, and the best model as the
    snapshot ``best_model/`` (its score in the manifest)."""

    def __init__(self, config: dict[str, Any], run_dir: Path, keeper: RunKeeper) -> None:
        super().__init__()
        self.config, self.freq, self.keeper = config, config["eval"]["freq"], keeper
        self.run_dir, self.final = run_dir, run_dir / "eval" / EVALUATIONS
        self.evaluations_timesteps: list[int] = []
        self.evaluations_results: list[list[float]] = []
        self.evaluations_length: list[list[int]] = []
        self.best_mean_reward = -np.inf

    def resume(self, log: tuple[list[Any], list[Any], list[Any]], best: float | None) -> None:
        """Continue the evaluation log (cut back to the snapshot) and its best score."""
        self.evaluations_timesteps, self.evaluations_results, self.evaluations_length = log
        scores = [float(np.mean(r)) for r in self.evaluations_results]
        scores += [] if best is None else [best]
        if scores:
            self.best_mean_reward = max(scores)

    def _on_step(self) -> bool:
        n_envs = self.training_env.num_envs
        if (
            self.keeper.halted
            or self.num_timesteps // self.freq <= (self.num_timesteps - n_envs) // self.freq
        ):
            return True
        from agents.episodes import periodic_evaluation
        from agents.sb3.agent import Agent

        agent = Agent(self.model, self.model.get_vec_normalize_env(), self.config)
        returns, lengths = periodic_evaluation(agent, self.config)
        self.evaluations_timesteps.append(int(self.num_timesteps))
        self.evaluations_results.append(returns)
        self.evaluations_length.append(lengths)
        self.final.parent.mkdir(parents=True, exist_ok=True)
        with deferred_signals():
            rundir.atomic_write(self.final, npz_log(self.evaluations_timesteps,
                                                     self.evaluations_results,
                                                     self.evaluations_length))  # fmt: skip
        mean = float(np.mean(returns))
        self.logger.record("eval/mean_reward", mean)
        self.logger.record("eval/mean_ep_length", float(np.mean(lengths)))
        self.logger.dump(self.num_timesteps)
        if mean > self.best_mean_reward:
            self.best_mean_reward = mean
            with deferred_signals():
                checkpoint.save(self.model, self.run_dir / rundir.BEST, info={"mean_reward": mean})
        self.keeper.evaluated = True
        return True


def npz_log(timesteps: list[int], results: list[Any], lengths: list[Any]) -> bytes:
    """The evaluation log as the bytes of an .npz file."""
    import io

    buffer = io.BytesIO()
    np.savez(buffer, timesteps=np.array(timesteps, dtype=np.int64), results=np.array(results),
             ep_lengths=np.array(lengths))  # fmt: skip
    return buffer.getvalue()


EVALUATIONS = "evaluations.npz"
