"""What the layers of agents/ exchange: the policy protocol every agent follows (a trained
SB3 or RLlib agent, the open-loop CPG) and the summary every backend's training returns.

A leaf, like agents.errors: typing only.
"""

from __future__ import annotations

from typing import Any, NotRequired, Protocol, TypedDict

import numpy as np

__all__ = ["Policy", "RunSummary", "start_episode"]


class Policy(Protocol):
    """What evaluation needs of an agent (a trained :class:`~agents.sb3.agent.Agent`, an
    :class:`~agents.rllib.agent.RLlibAgent` or the open-loop one): the env it acts in and
    ``act(obs) -> action``."""

    env_id: str
    env_kwargs: dict[str, Any]

    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray: ...


def start_episode(agent: Any) -> None:
    """Tell ``agent`` that a new episode begins, if it keeps a state across steps (a recurrent
    policy's ``reset``); every episode loop calls this after ``env.reset``."""
    reset = getattr(agent, "reset", None)
    if callable(reset):
        reset()


class RunSummary(TypedDict):
    """What one training session returns (train.py prints it as its last line)."""

    run_dir: str
    timesteps: int
    requested_timesteps: int
    start_timesteps: int
    rollout_steps: int  # the trainer stops at the first multiple of this past the request
    wall_time_s: float
    last_eval: float | None
    interrupted: bool
    signal: NotRequired[str | None]  # SB3: SIGINT or SIGTERM when interrupted
    rollout_text: NotRequired[str]  # what rollout_steps counts, where it is not SB3's rollout
    env_runner_nodes: NotRequired[int]  # RLlib: nodes the env runners ran on
