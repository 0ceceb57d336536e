"""The registered robots: one table row per robot, and the factories that gymnasium.make calls.

``make_cpg(robot, **kwargs)`` builds the robot under CPG control; ``make_raw(robot, **kwargs)``
its raw-action twin (same model, reward and episode length, observation without the CPG part).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from gymnasium.envs.mujoco.swimmer_v5 import SwimmerEnv

from cpg_env.robots.ant import ANT_OPEN_LOOP, AntEnv, ant_cpg
from cpg_env.robots.half_cheetah import HALF_CHEETAH_CPG, HALF_CHEETAH_OPEN_LOOP, HalfCheetahEnv
from cpg_env.robots.swimmer import (
    SWIMMER5_CPG,
    SWIMMER5_OPEN_LOOP,
    SWIMMER_CPG,
    SWIMMER_OPEN_LOOP,
    SwimmerNEnv,
)
from cpg_env.wrappers import CPG_KWARGS, CPGAction

__all__ = ["ROBOTS", "Robot", "make_cpg", "make_raw"]


def _merge(defaults: dict) -> Callable[..., dict]:
    def cpg_kwargs(**overrides: Any) -> dict:
        return {**defaults, **overrides}

    return cpg_kwargs


@dataclass(frozen=True)
class Robot:
    """A registered robot: its raw env, the CPG settings it is wrapped with, and the fixed CPG
    inputs of its open-loop baseline (``env_kwargs`` there are passed to gymnasium.make)."""

    name: str
    env_class: type
    cpg_kwargs: Callable[..., dict]
    open_loop: dict
    env_kwargs: dict = field(default_factory=dict)
    max_episode_steps: int = 1000
    extra_cpg_keys: tuple[str, ...] = ()


ROBOTS = {
    robot.name: robot
    for robot in (
        Robot("Swimmer", SwimmerEnv, _merge(SWIMMER_CPG), SWIMMER_OPEN_LOOP),
        Robot("Swimmer5", SwimmerNEnv, _merge(SWIMMER5_CPG), SWIMMER5_OPEN_LOOP, {"n_joints": 5}),
        Robot("HalfCheetah", HalfCheetahEnv, _merge(HALF_CHEETAH_CPG), HALF_CHEETAH_OPEN_LOOP),
        Robot("Ant", AntEnv, ant_cpg, ANT_OPEN_LOOP, extra_cpg_keys=("gait",)),
    )
}


def _robot(name: str) -> Robot:
    if name not in ROBOTS:
        raise ValueError(f"robot must be one of {sorted(ROBOTS)}, got {name!r}")
    return ROBOTS[name]


def make_raw(robot: str, **env_kwargs: Any):
    """The raw-action twin: the robot's own env, actions are motor commands."""
    spec = _robot(robot)
    return spec.env_class(**{**spec.env_kwargs, **env_kwargs})


def make_cpg(robot: str, **kwargs: Any) -> CPGAction:
    """The robot under CPG control. CPGAction's keywords (and ``gait`` for the Ant) configure
    the CPG; every other keyword goes to the robot's env."""
    spec = _robot(robot)
    cpg_keys = set(CPG_KWARGS) | set(spec.extra_cpg_keys)
    cpg = {k: v for k, v in kwargs.items() if k in cpg_keys}
    env = {k: v for k, v in kwargs.items() if k not in cpg_keys}
    return CPGAction(make_raw(robot, **env), **spec.cpg_kwargs(**cpg))
