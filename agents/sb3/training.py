"""SB3 training (PPO or another algorithm, agents.sb3.algorithms) of one config into one run
directory, fresh or resumed, that survives kills.

The run directory (agents.rundir) gets ``config.yaml`` (the resolved config and package
versions), the snapshots ``model/`` and ``best_model/``, ``checkpoints/step_<N>/``,
``eval/evaluations.npz``, ``monitor/`` CSVs and ``tb/<ALGO>_<k>/`` TensorBoard logs (one
folder per session). Every snapshot holds the state at the start of a rollout (after an
update): the weights, the optimizers, the VecNormalize statistics and the step counter of one
moment, and, for envs in this process, the generators and the envs mid-episode
(agents.sb3.rollout_state), and an off-policy algorithm's replay buffer, so that a resumed run
continues exactly as the run that never stopped.

PPO takes that state at every rollout's start (every few thousand steps). An off-policy
algorithm's rollout is ``train_freq`` steps, often one, so it takes it only where a snapshot
is due (a checkpoint, a stop, the end): a stop asked for inside a rollout ends training at the
next rollout's start, after its update.
"""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import configure
from stable_baselines3.common.utils import set_random_seed
from stable_baselines3.common.vec_env import VecEnv, VecMonitor

from agents import rundir
from agents.errors import ConfigError, SnapshotError
from agents.interrupt import StopRequest
from agents.progress import DEFAULT_EVERY_S, progress_mode
from agents.protocols import RunSummary
from agents.rundir import Snapshot, load_run_config, write_config
from agents.sb3 import checkpoint, rollout_state
from agents.sb3.algorithms import algo_of
from agents.sb3.callbacks import (
    EVALUATIONS,
    GridEval,
    LogStdSchedule,
    PrintProgress,
    RunKeeper,
    boundary_of,
    npz_log,
)
from agents.sb3.envs import make_training_env
from agents.sb3.model import make_model
from agents.threads import set_torch_threads

__all__ = ["resume_run", "start_run", "train"]

SIGNALS = (signal.SIGINT, signal.SIGTERM)


def read_evaluations(path: Path, upto: int | None) -> tuple[list[Any], list[Any], list[Any]]:
    """The evaluation log at ``path`` (empty if absent), cut to the evaluations at or before
    ``upto`` env steps; a damaged file is a :class:`SnapshotError` naming it."""
    if not path.is_file():
        return [], [], []
    try:
        with np.load(path, allow_pickle=False) as old:
            steps, results, lengths = old["timesteps"], old["results"], old["ep_lengths"]
            keep = slice(None) if upto is None else steps <= upto
            return (
                [int(t) for t in steps[keep]],
                [list(r) for r in results[keep]],
                [list(r) for r in lengths[keep]],
            )
    except Exception as err:  # zipfile, ValueError, KeyError, EOFError ...: all damage
        raise SnapshotError(
            f"{path} is damaged ({type(err).__name__}); move it aside to resume without it"
        ) from None


def cut_logs(run_dir: Path, steps: int, wall_time: float | None) -> tuple[list[Any], ...]:
    """Cut a run's logs back to a snapshot of ``steps`` env steps taken at ``wall_time``: the
    evaluation log to the evaluations at or before ``steps``, each monitor CSV to the
    episodes that ended by ``wall_time`` (its rows carry no step count). Returns the log."""
    path = run_dir / "eval" / EVALUATIONS
    log = read_evaluations(path, steps)
    if path.is_file():
        rundir.atomic_write(path, npz_log(log[0], log[1], log[2]))
    if wall_time is not None:
        for csv in sorted((run_dir / "monitor").glob("*.monitor.csv")):
            rundir.atomic_write(csv, _cut_monitor(csv.read_text(), wall_time))
    return log


def _cut_monitor(text: str, wall_time: float) -> str:
    """A monitor CSV without the rows of episodes that ended after ``wall_time`` (and a
    last row cut short by a kill)."""
    import json

    lines = text.splitlines(keepends=True)
    try:
        t_start = float(json.loads(lines[0][1:])["t_start"])
    except (IndexError, ValueError, KeyError):
        return text
    kept = lines[:2]
    for line in lines[2:]:
        fields = line.rstrip("\n").split(",")
        try:
            if not line.endswith("\n") or t_start + float(fields[2]) > wall_time:
                break
        except (IndexError, ValueError):
            break
        kept.append(line)
    return "".join(kept)


def _continue_monitor_clocks(venv: VecEnv, monitor_dir: Path) -> None:
    """Appended monitor rows count time from the file's ``t_start``, as the earlier rows do
    (SB3 would count from the new session's start under the old header)."""
    import json

    inner: Any = getattr(venv, "venv", venv)
    for csv in monitor_dir.glob("*.monitor.csv"):
        try:
            t_start = float(json.loads(csv.read_text().split("\n", 1)[0][1:])["t_start"])
        except (ValueError, KeyError, IndexError, OSError):
            continue
        if isinstance(inner, VecMonitor):
            inner.t_start = t_start
        elif csv.name.split(".")[0].isdigit() and int(csv.name.split(".")[0]) < inner.num_envs:
            inner.set_attr("t_start", t_start, indices=[int(csv.name.split(".")[0])])


def _tensorboard(model: BaseAlgorithm, run_dir: Path) -> Path:
    """A new ``tb/<ALGO>_<k>`` (``PPO_1``, ``SAC_2``) for this session (TensorBoard cannot cut
    a log back; a resumed session's curve starts at the step it resumed from, in its own
    folder)."""
    tb, name = run_dir / "tb", type(model).__name__
    prefix = f"{name}_"
    taken = [
        int(p.name[len(prefix) :]) for p in tb.glob(f"{prefix}*") if p.name[len(prefix) :].isdigit()
    ]
    folder = tb / f"{prefix}{max(taken, default=0) + 1}"
    model.set_logger(configure(str(folder), ["tensorboard"]))
    return folder


def _notice(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def start_run(
    config: dict[str, Any],
    run_dir: str | Path,
    *,
    progress_bar: bool = True,
    progress_every_s: float = DEFAULT_EVERY_S,
) -> RunSummary:
    """Train a fresh agent (the config's ``algo``) on ``config`` into the new (or empty)
    ``run_dir``.

    Writes ``config`` with the package versions to ``run_dir/config.yaml`` first. Returns the
    summary of :func:`resume_run`. Ctrl-C or SIGTERM saves the model and its statistics
    before returning, with ``summary["interrupted"]`` set (and ``summary["signal"]``).
    ``progress_bar``: a progress bar on a terminal, a line every ``progress_every_s`` seconds
    elsewhere (agents.progress). The run directory is locked meanwhile (agents.rundir).
    """
    run_dir = Path(run_dir)
    rundir.check_fresh(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    with rundir.locked(run_dir):
        rundir.check_fresh(run_dir)
        write_config(config, run_dir)
        set_torch_threads(config["torch_threads"])
        set_random_seed(config["seed"])
        venv = make_training_env(config, monitor_dir=run_dir / "monitor")
        model = make_model(config, venv)
        return _learn(model, config, run_dir, ([], [], []), None, (progress_bar, progress_every_s))


def resume_run(
    run_dir: str | Path,
    *,
    total_timesteps: int | None = None,
    torch_threads: int | None = None,
    progress_bar: bool = True,
    progress_every_s: float = DEFAULT_EVERY_S,
    trust_pickle: bool = False,
) -> RunSummary:
    """Continue the run in ``run_dir`` up to ``total_timesteps`` (default: its config's).

    Continues from the newest complete snapshot (``model/``, or the latest checkpoint if
    that is newer, or ``model/`` is missing or damaged; one line on stderr says which), with
    the same timestep counter and statistics; the evaluation log and the monitor CSVs are
    cut back to that snapshot and continued. A run killed before its first save starts
    again from step 0. A new ``total_timesteps`` or ``torch_threads`` is recorded in
    ``config.yaml``. ``trust_pickle``: load the ``model.zip`` and ``vecnormalize.pkl`` of an
    older cpg-env (pickles, which can run any code).
    """
    run_dir = Path(run_dir)
    config = load_run_config(run_dir)
    if total_timesteps is not None:
        config["total_timesteps"] = int(total_timesteps)
    if torch_threads is not None:
        config["torch_threads"] = int(torch_threads)
    progress = (progress_bar, progress_every_s)
    with rundir.locked(run_dir):
        snapshot = _resume_source(run_dir, trust_pickle)
        write_config(config, run_dir)
        set_torch_threads(config["torch_threads"])
        set_random_seed(config["seed"])
        monitor = run_dir / "monitor"
        if isinstance(snapshot, str):
            return _resume_pickled(run_dir, config, progress)
        if snapshot is None:
            (run_dir / "eval" / EVALUATIONS).unlink(missing_ok=True)
            venv = make_training_env(config, monitor_dir=monitor)
            return _learn(make_model(config, venv), config, run_dir, ([], [], []), None, progress)
        wall_time = snapshot.manifest.get("wall_time")
        log = cut_logs(run_dir, snapshot.steps, wall_time)
        venv = make_training_env(config, monitor_dir=monitor, append=True)
        _continue_monitor_clocks(venv, monitor)
        model = make_model(config, venv)
        checkpoint.restore(model, snapshot.path)
        _restore_rollout(model, snapshot)
        _restore_replay(model, config, snapshot)
        best = _best_score(run_dir)
        return _learn(model, config, run_dir, log, best, progress)


def _resume_source(run_dir: Path, trust_pickle: bool) -> Snapshot | str | None:
    """The snapshot to continue from (said on stderr), ``"pickle"`` for a trusted older
    run, or ``None`` where nothing was saved yet."""
    try:
        snapshot, skipped = rundir.find_snapshot(run_dir)
    except SnapshotError:
        if trust_pickle and all((run_dir / n).is_file() for n in rundir.LEGACY[:1]):
            _notice(f"resuming from {run_dir / 'model.zip'} (pickle, trusted)")
            return "pickle"
        places = [p for p in rundir.snapshots(run_dir) if p.exists()]
        if places or any((run_dir / n).is_file() for n in rundir.LEGACY):
            raise
        _notice(f"{run_dir}: no model was saved yet (killed early?); training from step 0")
        return None
    where = snapshot.path.relative_to(run_dir)
    also = f"; skipped {skipped[0]}" if skipped else ""
    _notice(f"resuming from {where}/ at {snapshot.steps} steps{also}")
    return snapshot


def _restore_rollout(model: BaseAlgorithm, snapshot: Snapshot) -> None:
    """Continue the snapshot's rollout exactly, where it has its state; else say why not."""
    arrays = checkpoint.read_rollout(snapshot.path)
    if arrays is not None:
        try:
            rollout_state.apply(model, arrays)
        except (KeyError, ValueError, TypeError) as err:
            raise SnapshotError(
                f"{snapshot.path / checkpoint.ROLLOUT} does not fit the run's envs: {err}"
            ) from None
        return
    venv = model.get_env()
    why = None if venv is None else rollout_state.why_not_exact(venv)
    reason = why or "the snapshot holds no rollout state (an older cpg-env or step 0)"
    _notice(f"resume is not exact: {reason}; the envs start new episodes")


def _restore_replay(model: BaseAlgorithm, config: dict[str, Any], snapshot: Snapshot) -> None:
    """An off-policy run's replay buffer back from the snapshot; where the snapshot has none
    (``buffer_in_snapshots: false``), the policy refills it before updates resume."""
    if getattr(model, "replay_buffer", None) is None:
        return
    arrays = checkpoint.read_replay(snapshot.path)
    if arrays is not None:
        try:
            checkpoint.load_replay(model, arrays)
        except (KeyError, ValueError, TypeError) as err:
            raise SnapshotError(f"{snapshot.path / checkpoint.REPLAY}: {err}") from None
        return
    section = config[config["algo"]]
    refill = max(int(section.get("learning_starts", 100)), int(section.get("batch_size", 256)))
    if checkpoint.REPLAY in snapshot.manifest.get("dropped", []):
        why = "an older checkpoint: its buffer went when a newer one was written"
    elif not config["buffer_in_snapshots"]:
        why = "buffer_in_snapshots: false"
    else:
        why = "an older cpg-env"
    _notice(
        f"resume is not exact: the snapshot holds no replay buffer ({why}); the policy "
        f"refills it for {refill} steps before updates resume"
    )
    algorithm: Any = model
    algorithm.learning_starts = model.num_timesteps + refill
    sample = algorithm._sample_action  # noqa: SLF001  the policy's actions, not warm-up's random ones
    algorithm._sample_action = lambda _starts, *args, **kwargs: sample(0, *args, **kwargs)  # noqa: SLF001


def _best_score(run_dir: Path) -> float | None:
    try:
        best = rundir.read_snapshot(run_dir / rundir.BEST)[0]
    except SnapshotError:
        return None
    score = best.manifest.get("mean_reward")
    return None if score is None else float(score)


def _resume_pickled(
    run_dir: Path, config: dict[str, Any], progress: tuple[bool, float]
) -> RunSummary:
    """Continue a run of an older cpg-env from its pickles (trusted); saved as snapshots."""
    stats = run_dir / "vecnormalize.pkl" if config["normalize"] else None
    if stats is not None and not stats.is_file():
        raise ConfigError(f"cannot resume {run_dir}: no vecnormalize.pkl")
    venv = make_training_env(config, monitor_dir=run_dir / "monitor", stats=stats, append=True)
    from stable_baselines3 import PPO

    model = PPO.load(run_dir / "model.zip", env=venv, device=config["device"])
    log = cut_logs(run_dir, model.num_timesteps, None)
    return _learn(model, config, run_dir, log, None, progress)


def train(
    config: dict[str, Any] | None,
    run_dir: str | Path,
    *,
    resume: bool = False,
    total_timesteps: int | None = None,
    progress_bar: bool = True,
) -> RunSummary:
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


def _learn(
    model: BaseAlgorithm,
    config: dict[str, Any],
    run_dir: Path,
    log: tuple[list[Any], ...],
    best: float | None,
    progress: tuple[bool, float],
) -> RunSummary:
    """Learn up to the config's ``total_timesteps``, save, and sum up (the shared step)."""
    replay = not algo_of(config).on_policy and config["buffer_in_snapshots"]
    keeper = RunKeeper(config, run_dir, boundary_of(model, replay))
    evaluation = GridEval(config, run_dir, keeper)
    evaluation.resume((log[0], log[1], log[2]), best)
    callbacks: list[BaseCallback] = [keeper, evaluation]
    if config["log_std_schedule"]:
        callbacks.append(LogStdSchedule(config["log_std_schedule"]))
    mode = progress_mode(progress[0])
    if mode == "lines":
        callbacks.append(PrintProgress(config["total_timesteps"], evaluation, progress[1]))
    _tensorboard(model, run_dir)
    venv = model.get_env()
    start_steps = model.num_timesteps
    remaining = config["total_timesteps"] - start_steps
    start = time.perf_counter()
    try:
        with StopRequest(SIGNALS) as stop:
            keeper.stop = stop
            try:
                if remaining > 0:
                    model.learn(
                        remaining,
                        callback=callbacks,
                        progress_bar=mode == "bar",
                        reset_num_timesteps=False,
                    )
            except KeyboardInterrupt:  # a second Ctrl-C: stopped at once, saved all the same
                stop.requested, stop.signum = True, stop.signum or signal.SIGINT
            try:
                keeper.save(run_dir / rundir.MODEL)
            except KeyboardInterrupt:  # one that came during the save, once it was complete
                stop.requested, stop.signum = True, stop.signum or signal.SIGINT
    finally:
        model.logger.close()
        if venv is not None:
            venv.close()
    if keeper.diverged_at is not None:
        algo = algo_of(config)
        smaller = f"{algo.name}.learning_rate" + (
            f" or {algo.name}.max_grad_norm" if algo.on_policy else ""
        )
        raise ConfigError(
            f"training diverged: a policy parameter turned NaN or infinite in the update before "
            f"step {keeper.diverged_at}; model/ keeps the last good one, at step "
            f"{keeper.boundary.steps} (try a smaller {smaller})"
        )
    results = evaluation.evaluations_results
    signum = stop.signum if stop.requested else None
    summary: RunSummary = {
        "run_dir": str(run_dir),
        "timesteps": int(keeper.boundary.steps),
        "requested_timesteps": int(config["total_timesteps"]),
        "start_timesteps": int(start_steps),
        # SB3 collects whole rollouts, so it stops at the first multiple of this at or past
        # the requested count.
        "rollout_steps": _rollout_steps(model),
        "wall_time_s": time.perf_counter() - start,
        "last_eval": None if not results else float(np.mean(results[-1])),
        "interrupted": stop.requested,
        "signal": None if signum is None else signal.Signals(signum).name,
    }
    if not algo_of(config).on_policy:
        summary["rollout_text"] = f"{type(model).__name__} collects train_freq x n_envs steps"
    return summary


def _rollout_steps(model: BaseAlgorithm) -> int:
    """Env steps per rollout (summed over envs): PPO's ``n_steps``, an off-policy algorithm's
    ``train_freq`` in steps (1 for a frequency in episodes)."""
    n_steps = getattr(model, "n_steps", None)
    freq = getattr(model, "train_freq", None)
    if freq is not None:
        unit = getattr(freq.unit, "value", "step")
        return int((freq.frequency if unit == "step" else 1) * model.n_envs)
    return int((n_steps or 1) * model.n_envs)
