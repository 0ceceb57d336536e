"""The registered robots: one table (:data:`ROBOTS`) that registration, agents, benchmarks and
tests all read, and the factories that ``gymnasium.make`` calls.

``make_cpg(robot, **kwargs)`` builds the robot under CPG control; ``make_raw(robot, **kwargs)``
its raw-action twin (same model, reward and episode length, observation without the CPG part);
``make_foot(robot, **kwargs)`` a legged robot under the foot-space CPG (cpg_env.foot_space).

This module is light: a row names its robot's module and the :class:`RobotParts` in it
(``"cpg_env.robots.ant:ANT"``), which load, with MuJoCo, when first used. Adding a robot is
its module (env, raw twin, task, CPG presets, parts) and one row here.
"""

from __future__ import annotations

import functools
import importlib
import inspect
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from gymnasium.envs.mujoco import MujocoEnv

    from cpg_env.foot_space import FootSpaceCPG
    from cpg_env.robots.task import RobotParts, RobotTask
    from cpg_env.wrappers import CPGAction

__all__ = [
    "FOOT_SPACE_IDS",
    "ROBOTS",
    "Robot",
    "UnknownKeywordError",
    "make_cpg",
    "make_foot",
    "make_raw",
    "robot_for",
]

# MujocoEnv arguments that each robot sets itself and a user cannot pass.
_FIXED_MUJOCO_ARGS = ("model_path", "frame_skip", "observation_space")


class UnknownKeywordError(ValueError):
    """A keyword that neither the robot nor the CPG layer takes.

    A ValueError rather than Python's TypeError: ``gymnasium.make`` rewrites TypeErrors of an
    env's constructor into a longer message that shows the registry's internal keywords.
    """


@functools.cache
def _load(parts: str) -> RobotParts:
    module, _, name = parts.partition(":")
    loaded: RobotParts = getattr(importlib.import_module(module), name)
    return loaded


@dataclass(frozen=True)
class Robot:
    """A registered robot.

    Attributes:
        name: the id's stem: ``cpg_env/<name>-v0`` and the twin ``cpg_env/<name>Raw-v0``.
        key: lower-case name of its configs (``configs/<key>_cpg.yaml``, ``<key>_raw.yaml``)
            and of its benchmark results.
        parts: ``"module:NAME"`` of its :class:`~cpg_env.robots.task.RobotParts`, whose
            fields (below) it shows as its own.
        robot_kwargs: keywords the robot's class always gets (Swimmer5: ``n_joints=5``).
        max_episode_steps: truncation of its ids.
        foot_space: whether it also has ``cpg_env/<name>Foot-v0``, the robot's ``env_class``
            under the foot-space CPG (:class:`~cpg_env.foot_space.FootSpaceCPG`; hip-thigh-calf
            legs FR, FL, RR, RL on position servos), twinned by the same raw id.

    From its parts:
        env_class: the robot's env, wrapped by :class:`~cpg_env.CPGAction`.
        raw_class: the raw twin (``env_class`` that also reports ``info["actuator_force"]``).
        task: the robot's formulas for a batch, which the native vector env runs
            (:class:`~cpg_env.robots.task.RobotTask`, built from an ``env_class`` instance).
        cpg_settings: ``(**overrides) -> CPGAction keywords``, the robot's CPG defaults.
        open_loop: fixed CPG inputs (rad, Hz) of the open-loop baseline; its ``make_kwargs``
            go to ``gymnasium.make``.
        preset_keys: keywords of ``cpg_settings`` beyond CPGAction's (the Ant's ``gait``).
        foot_open_loop: the foot-space open loop's fixed inputs (by name, for ``action_for``).
        foot_kwargs: the foot-space CPG's keywords that differ from its defaults on this robot
            (body height, step length, ...); a user's keywords override them.
        gaits, coupling: the joint-space CPG's gait presets (channel phases by name) and the
            coupling they are on; ``gait_phase_shifts(name)`` gives a preset's phase shifts.
    """

    name: str
    key: str
    parts: str
    robot_kwargs: dict[str, Any] = field(default_factory=dict)
    max_episode_steps: int = 1000
    foot_space: bool = False

    @property
    def env_id(self) -> str:
        return f"cpg_env/{self.name}-v0"

    @property
    def raw_env_id(self) -> str:
        return f"cpg_env/{self.name}Raw-v0"

    @property
    def foot_env_id(self) -> str | None:
        return f"cpg_env/{self.name}Foot-v0" if self.foot_space else None

    @property
    def env_class(self) -> type[MujocoEnv]:
        return _load(self.parts).env_class

    @property
    def raw_class(self) -> type[MujocoEnv]:
        return _load(self.parts).raw_class

    @property
    def task(self) -> type[RobotTask]:
        return _load(self.parts).task

    @property
    def cpg_settings(self) -> Callable[..., dict[str, Any]]:
        return _load(self.parts).cpg_settings

    @property
    def open_loop(self) -> dict[str, Any]:
        return _load(self.parts).open_loop

    @property
    def preset_keys(self) -> tuple[str, ...]:
        return _load(self.parts).preset_keys

    @property
    def foot_open_loop(self) -> dict[str, Any] | None:
        return _load(self.parts).foot_open_loop

    @property
    def foot_kwargs(self) -> dict[str, Any]:
        return dict(_load(self.parts).foot_kwargs)

    @property
    def gaits(self) -> tuple[str, ...]:
        """The joint-space CPG's gait presets, by name (none for robots without)."""
        return tuple(_load(self.parts).gaits or ())

    def gait_phase_shifts(self, gait: str) -> Any:
        """The joint-space CPG's phase shifts of the preset ``gait``."""
        return _load(self.parts).gait_phase_shifts(gait)

    def robot_keywords(self) -> tuple[str, ...]:
        """Keywords the robot's env takes: its classes' own, then MujocoEnv's (render_mode...)."""
        from gymnasium.envs.mujoco import MujocoEnv

        names: list[str] = []
        refused = getattr(self.env_class, "refused_keywords", ())
        for cls in self.env_class.__mro__:
            if "__init__" not in vars(cls):
                continue
            for p in inspect.signature(vars(cls)["__init__"]).parameters.values():
                if p.kind in (p.VAR_KEYWORD, p.VAR_POSITIONAL) or p.name == "self":
                    continue
                if cls is MujocoEnv and p.name in _FIXED_MUJOCO_ARGS:
                    continue
                if p.name not in names and p.name not in refused:
                    names.append(p.name)
            if cls is MujocoEnv:
                break
        return tuple(names)

    def cpg_keywords(self) -> tuple[str, ...]:
        from cpg_env.wrappers import CPG_KWARGS

        return (*CPG_KWARGS, *self.preset_keys)


ROBOTS: dict[str, Robot] = {
    robot.name: robot
    for robot in (
        Robot("Swimmer", "swimmer", "cpg_env.robots.swimmer:SWIMMER"),
        Robot("Swimmer5", "swimmer5", "cpg_env.robots.swimmer:SWIMMER5", {"n_joints": 5}),
        Robot("HalfCheetah", "halfcheetah", "cpg_env.robots.half_cheetah:HALF_CHEETAH"),
        Robot("Ant", "ant", "cpg_env.robots.ant:ANT"),
        Robot("Go1", "go1", "cpg_env.robots.go1:GO1", foot_space=True),
        Robot("Hopper", "hopper", "cpg_env.robots.hopper:HOPPER"),
        Robot("Walker2d", "walker2d", "cpg_env.robots.walker2d:WALKER2D"),
        Robot("Humanoid", "humanoid", "cpg_env.robots.humanoid:HUMANOID"),
        Robot("Spot", "spot", "cpg_env.robots.spot:SPOT", foot_space=True),
        Robot("Barkour", "barkour", "cpg_env.robots.barkour:BARKOUR", foot_space=True),
    )
}

# The foot-space CPG's ids, one per robot with ``foot_space``.
FOOT_SPACE_IDS: tuple[str, ...] = tuple(r.foot_env_id for r in ROBOTS.values() if r.foot_env_id)


def _robot(name: str) -> Robot:
    if name not in ROBOTS:
        raise ValueError(f"robot must be one of {sorted(ROBOTS)}, got {name!r}")
    return ROBOTS[name]


def robot_for(env_id: str) -> Robot:
    """The robot of a CPG id, a foot-space id or a raw twin's id (a ``cpg_env:`` module prefix
    is allowed).

    Example:
        >>> robot_for("cpg_env:cpg_env/AntRaw-v0").env_id
        'cpg_env/Ant-v0'
    """
    bare = env_id.split(":", 1)[-1]
    for robot in ROBOTS.values():
        if bare in (robot.env_id, robot.raw_env_id, robot.foot_env_id):
            return robot
    known = [i for r in ROBOTS.values() for i in (r.env_id, r.raw_env_id, r.foot_env_id) if i]
    raise ValueError(f"env id must be one of {', '.join(known)}, got {env_id!r}")


def _check_keywords(
    env_id: str, spec: Robot, given: dict[str, Any], layer: tuple[str, ...] = ()
) -> None:
    """Refuse keywords that are neither the robot's nor those of its CPG ``layer``."""
    unknown = sorted(set(given) - {*spec.robot_keywords(), *layer})
    if unknown:
        robot_words = ", ".join(spec.robot_keywords())
        cpg_words = f"; CPG keywords: {', '.join(layer)}" if layer else ""
        raise UnknownKeywordError(
            f"{env_id} got unknown keyword(s) {', '.join(unknown)}; robot keywords: "
            f"{robot_words}{cpg_words}"
        )


def make_raw(robot: str, **kwargs: Any) -> MujocoEnv:
    """The raw-action twin: the robot's own env, actions are motor commands."""
    spec = _robot(robot)
    _check_keywords(spec.raw_env_id, spec, kwargs)
    return spec.raw_class(**{**spec.robot_kwargs, **kwargs})


def make_cpg(robot: str, **kwargs: Any) -> CPGAction:
    """The robot under CPG control. CPGAction's keywords (and the robot's preset keys, such as
    the Ant's ``gait``) configure the CPG; the robot's own keywords go to its env."""
    from cpg_env.wrappers import CPGAction

    spec = _robot(robot)
    cpg_keys = spec.cpg_keywords()
    _check_keywords(spec.env_id, spec, kwargs, cpg_keys)
    cpg = {k: v for k, v in kwargs.items() if k in cpg_keys}
    env = {k: v for k, v in kwargs.items() if k not in cpg_keys}
    return CPGAction(spec.env_class(**{**spec.robot_kwargs, **env}), **spec.cpg_settings(**cpg))


def make_foot(robot: str, **kwargs: Any) -> FootSpaceCPG:
    """The robot (its ``env_class``: same reward, termination and observation) under the
    foot-space CPG. :class:`~cpg_env.foot_space.FootSpaceCPG`'s keywords configure the CPG, the
    robot's own go to its env."""
    from cpg_env.foot_space import FOOT_SPACE_KWARGS, FootSpaceCPG

    spec = _robot(robot)
    if spec.foot_env_id is None:
        with_foot = [r.name for r in ROBOTS.values() if r.foot_space]
        raise ValueError(f"robot must be one with a foot-space CPG, {with_foot}, got {robot!r}")
    _check_keywords(spec.foot_env_id, spec, kwargs, FOOT_SPACE_KWARGS)
    layer = {**spec.foot_kwargs, **{k: v for k, v in kwargs.items() if k in FOOT_SPACE_KWARGS}}
    env = {k: v for k, v in kwargs.items() if k not in FOOT_SPACE_KWARGS}
    return FootSpaceCPG(spec.env_class(**{**spec.robot_kwargs, **env}), **layer)
