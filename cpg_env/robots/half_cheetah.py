"""HalfCheetah: Gymnasium's HalfCheetah-v5, compiled without MuJoCo's deprecation warning.

Six channels, in actuator order, which is also the joint order: bthigh, bshin, bfoot, fthigh,
fshin, ffoot (back leg hip to foot, then front leg). Gears 120, 90, 60, 120, 60, 30.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.envs.mujoco import half_cheetah_v5
from numpy.typing import NDArray

from cpg_env.physics import FloatArray, PhysicsBackend
from cpg_env.robots._mujoco import ActuatorForceInfoMixin, QuietModelMixin
from cpg_env.robots.task import RobotParts, V5SettingsMixin, V5Task, with_defaults
from cpg_env.stepping import PerStepCommandsMixin

__all__ = [
    "HALF_CHEETAH",
    "CHANNELS",
    "HALF_CHEETAH_CPG",
    "HALF_CHEETAH_OPEN_LOOP",
    "HalfCheetahEnv",
    "HalfCheetahRawEnv",
    "HalfCheetahTask",
]

CHANNELS = ("bthigh", "bshin", "bfoot", "fthigh", "fshin", "ffoot")


class HalfCheetahEnv(
    PerStepCommandsMixin, V5SettingsMixin, QuietModelMixin, half_cheetah_v5.HalfCheetahEnv
):
    """HalfCheetah-v5 exactly, but its ``settotalmass`` is applied after compiling.

    MuJoCo 4 warns about ``<compiler settotalmass>`` and writes ``MUJOCO_LOG.TXT``; the model
    compiled here is identical field by field (see ``cpg_env.robots._mujoco``).
    """


class HalfCheetahRawEnv(ActuatorForceInfoMixin, HalfCheetahEnv):
    """The raw twin: :class:`HalfCheetahEnv` with ``info["actuator_force"]``."""


class HalfCheetahTask(V5Task):
    """HalfCheetah-v5 for a batch: forward speed of the root, no termination."""

    reset_keys = ("x_position",)

    def position(self, physics: PhysicsBackend) -> FloatArray:
        return physics.qpos[:, 0:1].copy()

    def observe(self, physics: PhysicsBackend) -> FloatArray:
        qpos = physics.qpos[:, 1:] if self.exclude_xy else physics.qpos
        return np.concatenate([qpos, physics.qvel], axis=1)

    def step_values(
        self, physics: PhysicsBackend, before: FloatArray, ctrl_cost: FloatArray
    ) -> tuple[FloatArray, NDArray[np.bool_], dict[str, Any]]:
        after = physics.qpos[:, 0]
        velocity = (after - before[:, 0]) / self.dt
        forward = self.forward_weight * velocity
        info = {
            "x_position": after.copy(),
            "x_velocity": velocity,
            "reward_forward": forward,
            "reward_ctrl": -ctrl_cost,
        }
        return forward - ctrl_cost, np.zeros(len(forward), bool), info


# Chain coupling back thigh -> ... -> front foot, one learned phase shift per neighbour pair.
# Torque mode, chosen by open-loop search (`python benchmarks/presets.py halfcheetah`, 150 random
# fixed settings each): the best setting scored 1423 over 10 episodes in torque mode and 875 in
# position mode (`--set mode=position --gains 0.5 8`: PD gains 0.5x to 8x the joint stiffness).
HALF_CHEETAH_CPG = {
    "mode": "torque",
    "channels": CHANNELS,
    "amplitude": {"low": 0.0, "high": 1.0},  # fraction of the half ctrlrange
    "frequency": {"low": 0.5, "high": 3.0},  # Hz
    "phase_shift": {"low": -np.pi, "high": np.pi},  # rad
    "offset": {"low": -0.5, "high": 0.5},  # fraction of the half ctrlrange
}

# The best of that torque-mode search (seed 0), to 6 decimals: HalfCheetah's open-loop gait is
# sensitive, rounded to 3 decimals the same setting scores about 1260 instead of 1420.
HALF_CHEETAH_OPEN_LOOP = {
    "amplitude": [0.983335, 0.837047, 0.778248, 0.88849, 0.631492, 0.356365],
    "frequency": 1.820706,
    "phase_shift": [-1.718449, 1.743861, -2.072958, 0.485049, 0.22556],
    "offset": [0.171903, 0.260487, -0.390172, 0.124941, -0.086044, 0.114201],
}

HALF_CHEETAH = RobotParts(
    HalfCheetahEnv,
    HalfCheetahRawEnv,
    HalfCheetahTask,
    with_defaults(HALF_CHEETAH_CPG),
    HALF_CHEETAH_OPEN_LOOP,
)
