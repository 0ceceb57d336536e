"""What a robot's module provides: its :class:`RobotParts`, which its registry row names, and its
task, :class:`RobotTask` to the native vector env: :class:`RobotTask`, its reward, termination,
observation and reset distribution written as array formulas over a batch of envs.

Each robot's module defines its task beside its Gymnasium env (``SwimmerTask`` beside
``SwimmerEnv``, ...), and its registry row (:data:`cpg_env.robots.ROBOTS`) names it; the vector
env builds it from the single env's instance, whose ``task_settings`` it reads. The tasks of
Gymnasium's v5 robots (:class:`V5Task`) mirror the robot's own ``step`` formula for formula:
env ``i`` of the vector env equals the single env (``tests/cpg_env/test_vector.py``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from gymnasium.envs.mujoco import MujocoEnv
from numpy.typing import NDArray

from cpg_env.cpg import phase_shifts_for
from cpg_env.physics import FloatArray, IntArray, PhysicsBackend

__all__ = [
    "RobotParts",
    "RobotTask",
    "V5Settings",
    "V5SettingsMixin",
    "V5Task",
    "with_defaults",
    "with_gaits",
]


class RobotTask:
    """A robot's observation, reward, termination and info, written for a batch of envs.

    Built from an instance of the robot's single env (its settings: reward weights, reset
    noise, observation options) for ``num_envs`` envs; every formula is an array operation
    over the batch, reading the physics only through a :class:`~cpg_env.physics.PhysicsBackend`.
    """

    #: whether the formulas read ``cfrc_ext``
    uses_cfrc_ext = False
    #: further ``MjData`` fields the formulas read (``PhysicsBackend.field``)
    fields: tuple[str, ...] = ()
    #: info keys of a reset, in the single env's order
    reset_keys: tuple[str, ...] = ()
    #: the raw twin's control cost weight (``weight * sum(action ** 2)``)
    ctrl_cost_weight = 0.0
    nq: int
    nv: int

    def __init__(self, robot: MujocoEnv, num_envs: int = 1) -> None:
        self.nq, self.nv = robot.model.nq, robot.model.nv

    def draw_reset(self, rng: np.random.Generator) -> tuple[FloatArray, FloatArray]:
        """``qpos, qvel`` of a reset, from the same draws as the robot's ``reset_model``."""
        raise NotImplementedError

    def reset_rows(self, rows: IntArray) -> None:
        """After the physics of ``rows`` was reset to the states of their ``draw_reset``
        (in that order): the task's own state, for robots that keep one."""

    def use_generators(self, rngs: list[np.random.Generator | None]) -> None:
        """The vector env's list of per-env generators (the same list, kept current), for
        tasks that draw within an episode (the Go1's command redraws)."""

    def state_arrays(self) -> dict[str, np.ndarray]:
        """The task's own per-env state (cpg_env.state: exact resume); none by default."""
        return {}

    def load_state_arrays(self, arrays: dict[str, Any]) -> None:
        """Put :meth:`state_arrays` back."""

    def position(self, physics: PhysicsBackend) -> FloatArray:
        """What the forward velocity is the rate of, ``(N, 2)`` or ``(N, 1)``."""
        raise NotImplementedError

    def ctrl_of_action(self, actions: np.ndarray) -> np.ndarray:
        """The raw twin's ``ctrl`` for its actions (the robot's ``step`` maps them so)."""
        return actions

    def raw_control_cost(self, actions: np.ndarray) -> FloatArray:
        """The raw twin's control cost, as the robot charges it: ``weight * sum(action ** 2)``
        in the action's own precision (``float32`` actions, a ``float32`` cost)."""
        return self.ctrl_cost_weight * np.square(actions).sum(axis=1)

    def applied(self, ctrl: FloatArray, force: FloatArray) -> None:
        """The commands and forces ``(N, frame_skip, nu)`` of the step about to be scored,
        for robots whose reward reads them."""

    def stepping(self, rows: IntArray | None) -> None:
        """The envs that take the step about to be scored (None: all); the others reset
        instead (the vector env's autoreset step), so a task that draws within an episode
        must not draw for them: their single envs take no step there."""

    def observe(self, physics: PhysicsBackend) -> FloatArray:
        raise NotImplementedError

    def reset_info(self, physics: PhysicsBackend) -> dict[str, FloatArray]:
        qpos = physics.qpos
        info = {"x_position": qpos[:, 0].copy()}
        if "y_position" in self.reset_keys:
            info["y_position"] = qpos[:, 1].copy()
            info["distance_from_origin"] = np.linalg.norm(qpos[:, :2], axis=1)
        return info

    def step_values(
        self, physics: PhysicsBackend, before: FloatArray, ctrl_cost: FloatArray
    ) -> tuple[FloatArray, NDArray[np.bool_], dict[str, Any]]:
        """Reward, termination and info of an env step, given the tracked position before it
        and the control cost of each env."""
        raise NotImplementedError


@dataclass(frozen=True)
class V5Settings:
    """The settings every Gymnasium v5 locomotion robot's formulas read, from its instance."""

    dt: float
    init_qpos: FloatArray
    init_qvel: FloatArray
    reset_noise_scale: float
    forward_reward_weight: float
    ctrl_cost_weight: float
    exclude_current_positions_from_observation: bool


class V5SettingsMixin:
    """For subclasses of Gymnasium's v5 robots: :attr:`task_settings`, the constructor's
    settings that Gymnasium keeps in private attributes, read in one place."""

    dt: float
    init_qpos: FloatArray
    init_qvel: FloatArray

    @property
    def task_settings(self) -> V5Settings:
        return V5Settings(
            dt=float(self.dt),
            init_qpos=self.init_qpos.copy(),
            init_qvel=self.init_qvel.copy(),
            reset_noise_scale=float(self._reset_noise_scale),  # type: ignore[attr-defined]
            forward_reward_weight=float(self._forward_reward_weight),  # type: ignore[attr-defined]
            ctrl_cost_weight=float(self._ctrl_cost_weight),  # type: ignore[attr-defined]
            exclude_current_positions_from_observation=bool(
                self._exclude_current_positions_from_observation  # type: ignore[attr-defined]
            ),
        )


class V5Task(RobotTask):
    """A Gymnasium v5 robot's task: its settings, and the reset noise of Ant-v5 and
    HalfCheetah-v5 (uniform on ``qpos``, normal on ``qvel``)."""

    def __init__(self, robot: MujocoEnv, num_envs: int = 1) -> None:
        super().__init__(robot, num_envs)
        settings: V5Settings = robot.task_settings  # type: ignore[attr-defined]
        self.settings = settings
        self.dt = settings.dt
        self.init_qpos, self.init_qvel = settings.init_qpos, settings.init_qvel
        self.noise = settings.reset_noise_scale
        self.forward_weight = settings.forward_reward_weight
        self.ctrl_cost_weight = settings.ctrl_cost_weight
        self.exclude_xy = settings.exclude_current_positions_from_observation

    def draw_reset(self, rng: np.random.Generator) -> tuple[FloatArray, FloatArray]:
        qpos = self.init_qpos + rng.uniform(-self.noise, self.noise, size=self.nq)
        qvel = self.init_qvel + self.noise * rng.standard_normal(self.nv)
        return qpos, qvel


@dataclass(frozen=True)
class RobotParts:
    """What a robot's module gives the registry (:class:`cpg_env.robots.Robot` shows these
    fields as its own; see there for their meaning)."""

    env_class: type[MujocoEnv]
    raw_class: type[MujocoEnv]
    task: type[RobotTask]
    cpg_settings: Callable[..., dict[str, Any]]
    open_loop: dict[str, Any]
    preset_keys: tuple[str, ...] = ()
    foot_open_loop: dict[str, Any] | None = None
    # the foot-space CPG's keywords that differ from FootSpaceCPG's defaults on this robot
    # (a larger robot's body height and step length); a user's keywords override them
    foot_kwargs: Mapping[str, Any] = field(default_factory=dict)
    # the joint-space CPG's gait presets: channel phases by name, on this coupling's pairs
    gaits: Mapping[str, Any] | None = None
    coupling: Sequence[Sequence[int]] = ()

    def gait_phase_shifts(self, gait: str) -> FloatArray:
        """The joint-space CPG's phase shifts of the preset ``gait`` (CPGAction's
        ``set_phase_shift`` takes them at run time); a ValueError names the presets."""
        if not self.gaits or gait not in self.gaits:
            names = sorted(self.gaits or ())
            raise ValueError(f"gait must be one of {names}, got {gait!r}")
        return phase_shifts_for(self.gaits[gait], self.coupling)


def with_gaits(
    defaults: Mapping[str, Any],
    presets: Mapping[str, Any],
    coupling: Sequence[Sequence[int]],
) -> Callable[..., dict[str, Any]]:
    """``cpg_settings`` of a robot with gait presets: ``defaults`` with the phase shifts of
    ``gait`` (a name of ``presets``, channel phases in rad, on ``coupling``'s pairs), or learned
    in ``[-pi, pi]`` with ``gait=None``; then the overrides. ``gaits=[names]`` (and
    ``gait_interval``, s) make the gait part of the command (CPGAction's ``gait_command``):
    ``gait`` is the one in force until the first reset, which draws one of them."""

    def cpg_settings(
        gait: str | None = "trot",
        gaits: Sequence[str] | None = None,
        gait_interval: float | None = None,
        **overrides: Any,
    ) -> dict[str, Any]:
        phase_shift: Any
        if gait is None:
            phase_shift = {"low": -np.pi, "high": np.pi}
        elif gait in presets:
            phase_shift = phase_shifts_for(presets[gait], coupling)
        else:
            raise ValueError(f"gait must be one of {sorted(presets)} or None, got {gait!r}")
        out = {**defaults, "phase_shift": phase_shift, **overrides}
        if gaits is None:
            if gait_interval is not None:
                raise ValueError(f"gait_interval needs gaits, got gait_interval={gait_interval!r}")
            return out
        if gait is None:
            raise ValueError(
                "gaits (the gait as part of the command) needs a gait of "
                f"{sorted(presets)}, not learned phase shifts; got gait=None"
            )
        if not isinstance(gaits, str) and isinstance(gaits, Sequence) and gait not in gaits:
            raise ValueError(f"gait must be one of gaits {list(gaits)}, got {gait!r}")
        out["gait_command"] = {
            "gaits": gaits, "patterns": dict(presets), "interval": gait_interval, "gait": gait,
        }  # fmt: skip
        return out

    return cpg_settings


def with_defaults(defaults: Mapping[str, Any]) -> Callable[..., dict[str, Any]]:
    """``cpg_settings`` of a robot without presets: ``defaults`` updated by the overrides."""

    def cpg_settings(**overrides: Any) -> dict[str, Any]:
        return {**defaults, **overrides}

    return cpg_settings
