"""cpg-env: Central Pattern Generators as action spaces for Gymnasium MuJoCo robots.

Importing the package registers every robot of :data:`cpg_env.robots.ROBOTS` with Gymnasium:
``cpg_env/<Robot>-v0`` under CPG control and ``cpg_env/<Robot>Raw-v0``, its raw-action twin,
and for legged robots ``cpg_env/<Robot>Foot-v0`` under the foot-space CPG
(:mod:`cpg_env.foot_space`). ``gymnasium.make_vec`` of any of them returns its native vector
env (:mod:`cpg_env.vector`, :class:`cpg_env.vector.FootSpaceVectorEnv`).
It imports neither Stable-Baselines3 nor torch, nor MuJoCo (nor Gymnasium where that is not
installed: :mod:`cpg_env.deploy` runs on NumPy and onnxruntime alone): registration reads the light
table of :mod:`cpg_env.robots` (ids and entry points as strings), and the robots, the
wrappers and MuJoCo load when an env is made or when :class:`CPGAction` is first used.
"""

from __future__ import annotations

import importlib
from typing import Any

from cpg_env.cpg import CPG, BatchCPG
from cpg_env.robots import FOOT_SPACE_IDS, ROBOTS

try:
    from gymnasium.envs.registration import register, registry
except ImportError:  # a robot's computer running cpg_env.deploy alone: NumPy and onnxruntime
    register = registry = None  # type: ignore[assignment]

__all__ = [
    "CPG",
    "ROBOTS",
    "BatchCPG",
    "CPGAction",
    "ENV_IDS",
    "FOOT_SPACE_IDS",
    "MANY_QUADRUPEDS_ID",
    "RAW_ENV_IDS",
    "RAW_TWIN",
]

RAW_TWIN = {robot.env_id: robot.raw_env_id for robot in ROBOTS.values()}
ENV_IDS = tuple(RAW_TWIN)
RAW_ENV_IDS = tuple(RAW_TWIN.values())

for _robot in ROBOTS.values() if register is not None else ():
    _ids = [
        (_robot.env_id, "cpg_env.robots:make_cpg", "cpg_env.vector:make_cpg_vec"),
        (_robot.raw_env_id, "cpg_env.robots:make_raw", "cpg_env.vector:make_raw_vec"),
    ]
    if _robot.foot_env_id:
        _ids.append(
            (_robot.foot_env_id, "cpg_env.robots:make_foot", "cpg_env.vector:make_foot_vec")
        )
    for _id, _entry, _vector_entry in _ids:
        if _id not in registry:
            register(
                id=_id,
                entry_point=_entry,
                # gymnasium.make_vec builds the native batch (cpg_env.vector) by default
                vector_entry_point=_vector_entry,
                kwargs={"robot": _robot.name},
                max_episode_steps=_robot.max_episode_steps,
            )

# One foot-space policy for several quadrupeds (cpg_env.many_quadrupeds): not a robot of the
# table, the Go1, Spot and Barkour behind one observation and action space.
MANY_QUADRUPEDS_ID = "cpg_env/QuadrupedsFoot-v0"
if register is not None and MANY_QUADRUPEDS_ID not in registry:
    register(
        id=MANY_QUADRUPEDS_ID,
        entry_point="cpg_env.many_quadrupeds:ManyQuadrupedsFoot",
        max_episode_steps=1000,
    )

# Loaded on first use (PEP 562): the names that need MuJoCo, and the submodules as attributes.
_LAZY = {"CPGAction": "cpg_env.wrappers"}
_SUBMODULES = (
    "action_map",
    "foot_space",
    "many_quadrupeds",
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
