"""The one table of training backends (``backend:`` in a config): how train.py starts and
resumes a run and how a trained agent is loaded back, for each backend. Every consumer
(train.py, ``python -m agents.evaluate``, the benchmarks) dispatches through it. A backend's
subpackage is imported on first use, so that ``--help`` and config errors answer without
loading torch or Ray.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from agents.config import CHOICES
from agents.progress import DEFAULT_EVERY_S
from agents.protocols import Policy, RunSummary
from agents.rundir import load_run_config

__all__ = ["BACKENDS", "Backend", "RunOptions", "backend_of", "load_agent"]


@dataclass(frozen=True)
class RunOptions:
    """How one training session runs (train.py's options; a backend ignores what it has no
    use for)."""

    progress_bar: bool = True  # a bar on a terminal, else progress lines (agents.progress)
    progress_every_s: float = DEFAULT_EVERY_S  # SB3: progress lines at most this often
    total_timesteps: int | None = None  # resume: the new total
    torch_threads: int | None = None  # resume: the new torch_threads
    trust_pickle: bool = False  # SB3 resume: load the pickles of an older cpg-env
    ray_address: str | None = None  # RLlib: the cluster to join (default: a local instance)
    overrides: dict[str, Any] | None = None  # RLlib resume: rllib keys to change (fan-out)


@dataclass(frozen=True)
class Backend:
    """One row of :data:`BACKENDS`."""

    name: str
    start: Callable[[dict[str, Any], Path, RunOptions], RunSummary]
    resume: Callable[[Path, RunOptions], RunSummary]
    load: Callable[[Path, bool, str, bool], Policy]  # run_dir, best, device, trust_pickle


def _sb3_start(config: dict[str, Any], run_dir: Path, options: RunOptions) -> RunSummary:
    from agents.sb3.training import start_run

    return start_run(
        config,
        run_dir,
        progress_bar=options.progress_bar,
        progress_every_s=options.progress_every_s,
    )


def _sb3_resume(run_dir: Path, options: RunOptions) -> RunSummary:
    from agents.sb3.training import resume_run

    return resume_run(
        run_dir,
        total_timesteps=options.total_timesteps,
        torch_threads=options.torch_threads,
        progress_bar=options.progress_bar,
        progress_every_s=options.progress_every_s,
        trust_pickle=options.trust_pickle,
    )


def _sb3_load(run_dir: Path, best: bool, device: str, trust_pickle: bool) -> Policy:
    from agents.sb3.agent import load_agent as load_sb3_agent

    return load_sb3_agent(run_dir, best=best, device=device, trust_pickle=trust_pickle)


def _rllib_start(config: dict[str, Any], run_dir: Path, options: RunOptions) -> RunSummary:
    from agents.rllib.training import start_run

    return start_run(
        config, run_dir, ray_address=options.ray_address, progress_bar=options.progress_bar
    )


def _rllib_resume(run_dir: Path, options: RunOptions) -> RunSummary:
    from agents.rllib.training import resume_run

    return resume_run(
        run_dir,
        total_timesteps=options.total_timesteps,
        overrides=options.overrides,
        torch_threads=options.torch_threads,
        ray_address=options.ray_address,
        progress_bar=options.progress_bar,
    )


def _rllib_load(run_dir: Path, best: bool, device: str, trust_pickle: bool) -> Policy:
    from agents.rllib.agent import load_rllib_agent

    return load_rllib_agent(run_dir, best=best, device=device)


BACKENDS: dict[str, Backend] = {
    "sb3": Backend("sb3", _sb3_start, _sb3_resume, _sb3_load),  # Stable-Baselines3
    "rllib": Backend("rllib", _rllib_start, _rllib_resume, _rllib_load),  # Ray RLlib
}
assert tuple(BACKENDS) == CHOICES["backend"], "the config's backend choices are this table's"


def backend_of(config: dict[str, Any]) -> Backend:
    """The backend a (validated) config trains with."""
    return BACKENDS[config["backend"]]


def load_agent(
    run_dir: str | Path, best: bool = False, device: str = "cpu", *, trust_pickle: bool = False
) -> Policy:
    """The trained agent of a run directory of either backend: of an SB3 run its newest
    complete snapshot (``model/``, or the latest checkpoint if that is missing or damaged;
    with ``best``, ``best_model/``) with its frozen statistics, nothing unpickled unless
    ``trust_pickle`` (:func:`agents.sb3.agent.load_agent`); of an RLlib run its
    ``checkpoint/`` (or ``best_checkpoint/``) with its observation filter
    (:func:`agents.rllib.agent.load_rllib_agent`)."""
    run_dir = Path(run_dir)
    return backend_of(load_run_config(run_dir)).load(run_dir, best, device, trust_pickle)
