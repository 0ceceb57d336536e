"""cpg-env: Central Pattern Generators as action spaces for Gymnasium MuJoCo robots.

Importing the package registers every robot of :data:`cpg_env.robots.ROBOTS` with Gymnasium:
``cpg_env/<Robot>-v0`` under CPG control and ``cpg_env/<Robot>Raw-v0``, its raw-action twin.
``gymnasium.make_vec`` of any of them returns the native vector env of :mod:`cpg_env.vector`.
It imports neither Stable-Baselines3 nor torch, nor MuJoCo: registration reads the light
table of :mod:`cpg_env.robots` (ids and entry points as strings), and the robots, the
wrappers and MuJoCo load when an env is made or when :class:`CPGAction` is first used.
"""

from __future__ import annotations

import importlib
from typing import Any

from gymnasium.envs.registration import register, registry

from cpg_env.cpg import CPG, BatchCPG
from cpg_env.robots import FOOT_SPACE_IDS, ROBOTS

__all__ = ["CPG", "BatchCPG", "ENV_IDS", "RAW_ENV_IDS", "RAW_TWIN", "ROBOTS", "CPGAction"]

RAW_TWIN = {robot.env_id: robot.raw_env_id for robot in ROBOTS.values()}
ENV_IDS = tuple(RAW_TWIN)
RAW_ENV_IDS = tuple(RAW_TWIN.values())

for _robot in ROBOTS.values():
    for _id, _entry in ((_robot.env_id, "make_cpg"), (_robot.raw_env_id, "make_raw")):
        if _id not in registry:
            register(
                id=_id,
                entry_point=f"cpg_env.robots:{_entry}",
                # gymnasium.make_vec builds the native batch (cpg_env.vector) by default
                vector_entry_point=f"cpg_env.vector:{_entry}_vec",
                kwargs={"robot": _robot.name},
                max_episode_steps=_robot.max_episode_steps,
            )

# The foot-space CPG's ids (cpg_env.foot_space), with their native vector envs; no raw twin of
# their own.
for _id, (_entry, _vector_entry, _steps) in FOOT_SPACE_IDS.items():
    if _id not in registry:
        register(
            id=_id,
            entry_point=_entry,
            vector_entry_point=_vector_entry,
            max_episode_steps=_steps,
        )

# Loaded on first use (PEP 562): the names that need MuJoCo, and the submodules as attributes.
_LAZY = {"CPGAction": "cpg_env.wrappers"}
_SUBMODULES = (
    "action_map",
    "foot_space",
    "legs",
    "physics",
    "state",
    "stepping",
    "vector",
    "wrappers",
)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    if name in _SUBMODULES:
        return importlib.import_module(f"cpg_env.{name}")
    raise AttributeError(f"module 'cpg_env' has no attribute {name!r}")
