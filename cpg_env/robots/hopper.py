"""Hopper: Gymnasium's Hopper-v5, a one-legged planar hopper, its three hinges as CPG channels.

Channels, in joint (and actuator) order: thigh_joint, leg_joint, foot_joint (hip, knee and
ankle, gears 200). The task is Hopper-v5's: forward speed, a survival reward while healthy
(torso height, torso angle and every other state within their ranges), and the episode ends
when unhealthy. :class:`PlanarTask` holds the formulas Walker2d shares.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium.envs.mujoco import MujocoEnv, hopper_v5
from numpy.typing import NDArray

from cpg_env.physics import FloatArray, PhysicsBackend
from cpg_env.robots._mujoco import ActuatorForceInfoMixin
from cpg_env.robots.task import RobotParts, V5Settings, V5SettingsMixin, V5Task, with_defaults
from cpg_env.stepping import PerStepCommandsMixin

__all__ = [
    "CHANNELS",
    "HOPPER",
    "HOPPER_CPG",
    "HOPPER_OPEN_LOOP",
    "HopperEnv",
    "HopperRawEnv",
    "HopperTask",
    "PlanarSettings",
    "PlanarSettingsMixin",
    "PlanarTask",
]

CHANNELS = ("thigh_joint", "leg_joint", "foot_joint")
VELOCITY_CLIP = 10.0  # the observation's qvel, clipped as Hopper-v5 and Walker2d-v5 do


@dataclass(frozen=True)
class PlanarSettings(V5Settings):
    """Hopper-v5's and Walker2d-v5's settings beyond those of every v5 robot (a range of
    None: Walker2d has no state range)."""

    healthy_reward: float
    terminate_when_unhealthy: bool
    healthy_z_range: tuple[float, float]
    healthy_angle_range: tuple[float, float]
    healthy_state_range: tuple[float, float] | None


class PlanarSettingsMixin(V5SettingsMixin):
    """:attr:`task_settings` of Hopper-v5 and Walker2d-v5."""

    @property
    def task_settings(self) -> PlanarSettings:
        state = getattr(self, "_healthy_state_range", None)
        z_low, z_high = self._healthy_z_range  # type: ignore[attr-defined]
        a_low, a_high = self._healthy_angle_range  # type: ignore[attr-defined]
        return PlanarSettings(
            **vars(super().task_settings),
            healthy_reward=float(self._healthy_reward),  # type: ignore[attr-defined]
            terminate_when_unhealthy=bool(self._terminate_when_unhealthy),  # type: ignore[attr-defined]
            healthy_z_range=(float(z_low), float(z_high)),
            healthy_angle_range=(float(a_low), float(a_high)),
            healthy_state_range=None if state is None else (float(state[0]), float(state[1])),
        )


class PlanarTask(V5Task):
    """Hopper-v5 and Walker2d-v5 for a batch: forward speed of the root, the survival reward
    while healthy (strict inequalities, as Gymnasium's), termination when unhealthy; reset
    noise uniform on ``qpos`` and ``qvel``; observation ``qpos[1:]`` and ``clip(qvel, -10,
    10)``."""

    reset_keys = ("x_position", "z_distance_from_origin")

    def __init__(self, robot: MujocoEnv, num_envs: int = 1) -> None:
        super().__init__(robot, num_envs)
        s: PlanarSettings = robot.task_settings  # type: ignore[attr-defined]
        self.healthy_weight = s.healthy_reward
        self.terminate = s.terminate_when_unhealthy
        self.z_range, self.angle_range = s.healthy_z_range, s.healthy_angle_range
        self.state_range = s.healthy_state_range

    def draw_reset(self, rng: np.random.Generator) -> tuple[FloatArray, FloatArray]:
        qpos = self.init_qpos + rng.uniform(-self.noise, self.noise, size=self.nq)
        qvel = self.init_qvel + rng.uniform(-self.noise, self.noise, size=self.nv)
        return qpos, qvel

    def position(self, physics: PhysicsBackend) -> FloatArray:
        return physics.qpos[:, 0:1].copy()

    def observe(self, physics: PhysicsBackend) -> FloatArray:
        qpos = physics.qpos[:, 1:] if self.exclude_xy else physics.qpos
        return np.concatenate([qpos, np.clip(physics.qvel, -VELOCITY_CLIP, VELOCITY_CLIP)],
                              axis=1)  # fmt: skip

    def reset_info(self, physics: PhysicsBackend) -> dict[str, FloatArray]:
        qpos = physics.qpos
        return {
            "x_position": qpos[:, 0].copy(),
            "z_distance_from_origin": qpos[:, 1] - self.init_qpos[1],
        }

    def healthy(self, qpos: FloatArray, qvel: FloatArray) -> NDArray[np.bool_]:
        z, angle = qpos[:, 1], qpos[:, 2]
        ok = (self.z_range[0] < z) & (z < self.z_range[1])
        ok &= (self.angle_range[0] < angle) & (angle < self.angle_range[1])
        if self.state_range is not None:
            state = np.concatenate([qpos, qvel], axis=1)[:, 2:]
            low, high = self.state_range
            ok &= ((low < state) & (state < high)).all(axis=1)
        return ok

    def step_values(
        self, physics: PhysicsBackend, before: FloatArray, ctrl_cost: FloatArray
    ) -> tuple[FloatArray, NDArray[np.bool_], dict[str, Any]]:
        qpos, qvel = physics.qpos, physics.qvel
        velocity = (qpos[:, 0] - before[:, 0]) / self.dt
        healthy = self.healthy(qpos, qvel)
        forward = self.forward_weight * velocity
        survive = healthy * self.healthy_weight
        info = {
            "x_position": qpos[:, 0].copy(),
            "z_distance_from_origin": qpos[:, 1] - self.init_qpos[1],
            "x_velocity": velocity,
            "reward_forward": forward,
            "reward_ctrl": -ctrl_cost,
            "reward_survive": survive,
        }
        return forward + survive - ctrl_cost, ~healthy & self.terminate, info


class HopperEnv(PerStepCommandsMixin, PlanarSettingsMixin, hopper_v5.HopperEnv):
    """Hopper-v5 exactly, stepping one command per physics step when a CPG drives it."""


class HopperRawEnv(ActuatorForceInfoMixin, HopperEnv):
    """The raw twin: :class:`HopperEnv` with ``info["actuator_force"]``."""


class HopperTask(PlanarTask):
    """Hopper-v5 for a batch (:class:`PlanarTask` with its state range)."""


# Chain coupling thigh -> leg -> foot, one learned phase shift per pair; position mode (PD
# servos at the CPG's targets), as the Ant's, which holds the joints where the CPG puts them.
HOPPER_CPG = {
    "mode": "position",
    "channels": CHANNELS,
    "amplitude": {"low": 0.0, "high": 0.8},  # rad
    "frequency": {"low": 0.5, "high": 4.0},  # Hz
    "phase_shift": {"low": -np.pi, "high": np.pi},  # rad
    # offsets within each joint's range: thigh and leg [-150, 0] deg, foot [-45, 45] deg
    "offset": {"low": np.array([-1.0, -1.0, -0.5]), "high": np.array([0.2, 0.2, 0.5])},
    "kp": 100.0,  # N m / rad
    "kd": 10.0,  # N m s / rad
}

# The best of 100 random fixed settings (`python benchmarks/presets.py hopper --samples 100`,
# seed 0; median one-episode return 39.9): 176 over the 10 evaluation episodes. It hops for
# about 150 steps and falls; with the PD gains searched too (`--gains 0.3 3`, 150 samples) the
# best scored 193, so the gains stay. No fixed setting keeps a hopper up: it needs feedback.
HOPPER_OPEN_LOOP: dict[str, Any] = {
    "amplitude": [0.795934, 0.252755, 0.14617],
    "frequency": 3.580343,
    "phase_shift": [1.962461, 1.05488],
    "offset": [0.150096, 0.110857, 0.248249],
}

HOPPER = RobotParts(
    HopperEnv,
    HopperRawEnv,
    HopperTask,
    with_defaults(HOPPER_CPG),
    HOPPER_OPEN_LOOP,
)
