"""Humanoid: Gymnasium's Humanoid-v5, a 3-d biped with 17 hinge motors, all of them CPG channels.

Channels, in actuator order: abdomen_y, abdomen_z, abdomen_x; right_hip_x, right_hip_z,
right_hip_y, right_knee; the same four on the left; right_shoulder1, right_shoulder2,
right_elbow; the same three on the left. The task is Humanoid-v5's: forward speed of the centre
of mass, a survival reward while the torso is between 1 and 2 m high, a control cost and a
clipped contact cost on ``cfrc_ext``; the observation holds ``cinert``, ``cvel``,
``qfrc_actuator`` and ``cfrc_ext`` beside the joint state, which the native vector env reads
through :meth:`~cpg_env.physics.PhysicsBackend.field`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium.envs.mujoco import MujocoEnv, humanoid_v5
from gymnasium.spaces import Box
from numpy.typing import NDArray

from cpg_env.physics import FloatArray, PhysicsBackend
from cpg_env.robots._mujoco import ActuatorForceInfoMixin
from cpg_env.robots.task import RobotParts, V5Settings, V5SettingsMixin, V5Task, with_defaults
from cpg_env.stepping import PerStepCommandsMixin

__all__ = [
    "CHANNELS",
    "COUPLING",
    "HUMANOID",
    "HUMANOID_CPG",
    "HUMANOID_OPEN_LOOP",
    "HumanoidEnv",
    "HumanoidRawEnv",
    "HumanoidSettings",
    "HumanoidTask",
]

CHANNELS = (
    "abdomen_y", "abdomen_z", "abdomen_x",
    "right_hip_x", "right_hip_z", "right_hip_y", "right_knee",
    "left_hip_x", "left_hip_z", "left_hip_y", "left_knee",
    "right_shoulder1", "right_shoulder2", "right_elbow",
    "left_shoulder1", "left_shoulder2", "left_elbow",
)  # fmt: skip
# A tree rooted at the two hip pitches (right_hip_y 5, left_hip_y 9, coupled to each other):
# each leg's other joints to its hip pitch; each arm to the opposite leg's hip pitch (the arm
# swings with the other leg); the abdomen to the right hip pitch. 16 pairs, each with a learned
# phase shift.
COUPLING = [
    (5, 9),
    (5, 6), (5, 3), (5, 4), (9, 10), (9, 7), (9, 8),
    (9, 11), (11, 12), (11, 13), (5, 14), (14, 15), (14, 16),
    (5, 0), (0, 1), (0, 2),
]  # fmt: skip


@dataclass(frozen=True)
class HumanoidSettings(V5Settings):
    """Humanoid-v5's settings beyond those of every v5 robot."""

    contact_cost_weight: float
    contact_cost_range: tuple[float, float]
    healthy_reward: float
    terminate_when_unhealthy: bool
    healthy_z_range: tuple[float, float]
    body_mass: FloatArray
    observe: tuple[bool, bool, bool, bool]  # cinert, cvel, qfrc_actuator, cfrc_ext


class HumanoidEnv(PerStepCommandsMixin, V5SettingsMixin, humanoid_v5.HumanoidEnv):
    """Humanoid-v5 exactly, stepping one command per physics step when a CPG drives it.

    Humanoid-v5 charges its control cost on ``data.ctrl``, not on the action: under a CPG
    layer that is a servo target (rad) and the layer charges the applied forces itself, so
    the robot's own term is zero there, as every other robot's is at the layer's zero action.
    """

    def control_cost(self, action: Any) -> float:
        if self.commands_attached:
            return 0.0
        return float(super().control_cost(action))

    @property
    def task_settings(self) -> HumanoidSettings:
        low, high = self._contact_cost_range
        z_low, z_high = self._healthy_z_range
        return HumanoidSettings(
            **vars(super().task_settings),
            contact_cost_weight=float(self._contact_cost_weight),
            contact_cost_range=(float(low), float(high)),
            healthy_reward=float(self._healthy_reward),
            terminate_when_unhealthy=bool(self._terminate_when_unhealthy),
            healthy_z_range=(float(z_low), float(z_high)),
            body_mass=self.model.body_mass.copy(),
            observe=(
                bool(self._include_cinert_in_observation),
                bool(self._include_cvel_in_observation),
                bool(self._include_qfrc_actuator_in_observation),
                bool(self._include_cfrc_ext_in_observation),
            ),
        )


class HumanoidRawEnv(ActuatorForceInfoMixin, HumanoidEnv):
    """The raw twin: :class:`HumanoidEnv` with ``info["actuator_force"]`` and its action
    normalised to ``[-1, 1]``: ``ctrl = 0.4 * action``, the motors' range (Humanoid-v5's own
    action space is ``[-0.4, 0.4]``, which SB3 warns against; its reward charges ``ctrl``, so
    the twin is Humanoid-v5 stepped with ``0.4 * action``)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        low, high = self.model.actuator_ctrlrange.T.copy()
        self.ctrl_mid, self.ctrl_half = (high + low) / 2.0, (high - low) / 2.0
        self.action_space = Box(-1.0, 1.0, (self.model.nu,), np.float32)

    def step(self, action: Any) -> Any:
        ctrl = self.ctrl_mid + self.ctrl_half * np.asarray(action, dtype=np.float64)
        return super().step(ctrl)


class HumanoidTask(V5Task):
    """Humanoid-v5 for a batch: forward speed of the centre of mass (``xipos`` weighted by the
    bodies' masses), survival while healthy (strict bounds), contact cost clipped to its range,
    termination when unhealthy; reset noise uniform on ``qpos`` and ``qvel``."""

    uses_cfrc_ext = True
    fields = ("xipos", "cinert", "cvel", "qfrc_actuator", "ten_length", "ten_velocity")
    reset_keys = ("x_position", "y_position", "tendon_length", "tendon_velocity",
                  "distance_from_origin")  # fmt: skip

    def __init__(self, robot: MujocoEnv, num_envs: int = 1) -> None:
        super().__init__(robot, num_envs)
        s: HumanoidSettings = robot.task_settings  # type: ignore[attr-defined]
        self.contact_weight = s.contact_cost_weight
        self.contact_low, self.contact_high = s.contact_cost_range
        self.healthy_weight = s.healthy_reward
        self.terminate = s.terminate_when_unhealthy
        self.z_range = s.healthy_z_range
        self.mass_share = s.body_mass / s.body_mass.sum()
        self.observed = s.observe
        self.ctrl_cost_weight = s.ctrl_cost_weight
        low, high = robot.model.actuator_ctrlrange.T
        self.ctrl_mid, self.ctrl_half = (high + low) / 2.0, (high - low) / 2.0

    def draw_reset(self, rng: np.random.Generator) -> tuple[FloatArray, FloatArray]:
        qpos = self.init_qpos + rng.uniform(-self.noise, self.noise, size=self.nq)
        qvel = self.init_qvel + rng.uniform(-self.noise, self.noise, size=self.nv)
        return qpos, qvel

    def ctrl_of_action(self, actions: np.ndarray) -> np.ndarray:
        """The raw twin's ``ctrl``: its ``[-1, 1]`` action scaled into the motors' range."""
        return self.ctrl_mid + self.ctrl_half * actions.astype(np.float64)

    def raw_control_cost(self, actions: np.ndarray) -> FloatArray:
        # Humanoid-v5 squares data.ctrl, not the action
        return self.ctrl_cost_weight * np.square(self.ctrl_of_action(actions)).sum(axis=1)

    def position(self, physics: PhysicsBackend) -> FloatArray:
        return np.einsum("b,nbj->nj", self.mass_share, physics.field("xipos"))[:, :2]

    def observe(self, physics: PhysicsBackend) -> FloatArray:
        n = physics.num_envs
        qpos = physics.qpos[:, 2:] if self.exclude_xy else physics.qpos
        parts = [qpos, physics.qvel]
        cinert, cvel, qfrc, cfrc = self.observed
        if cinert:
            parts.append(physics.field("cinert")[:, 1:].reshape(n, -1))
        if cvel:
            parts.append(physics.field("cvel")[:, 1:].reshape(n, -1))
        if qfrc:
            parts.append(physics.field("qfrc_actuator")[:, 6:])
        if cfrc:
            parts.append(physics.cfrc_ext[:, 1:].reshape(n, -1))
        return np.concatenate(parts, axis=1)

    def reset_info(self, physics: PhysicsBackend) -> dict[str, FloatArray]:
        qpos = physics.qpos
        return {
            "x_position": qpos[:, 0].copy(),
            "y_position": qpos[:, 1].copy(),
            "tendon_length": physics.field("ten_length").copy(),
            "tendon_velocity": physics.field("ten_velocity").copy(),
            "distance_from_origin": np.linalg.norm(qpos[:, 0:2], axis=1),
        }

    def step_values(
        self, physics: PhysicsBackend, before: FloatArray, ctrl_cost: FloatArray
    ) -> tuple[FloatArray, NDArray[np.bool_], dict[str, Any]]:
        qpos = physics.qpos
        velocity = (self.position(physics) - before) / self.dt
        z = qpos[:, 2]
        healthy = (self.z_range[0] < z) & (z < self.z_range[1])
        forward = self.forward_weight * velocity[:, 0]
        survive = healthy * self.healthy_weight
        contact = self.contact_weight * np.square(physics.cfrc_ext).sum(axis=(1, 2))
        contact = np.clip(contact, self.contact_low, self.contact_high)
        info = {
            **self.reset_info(physics),
            "x_velocity": velocity[:, 0],
            "y_velocity": velocity[:, 1],
            "reward_survive": survive,
            "reward_forward": forward,
            "reward_ctrl": -ctrl_cost,
            "reward_contact": -contact,
        }
        reward = forward + survive - (ctrl_cost + contact)
        return reward, ~healthy & self.terminate, info


# Position mode: PD servos at the CPG's targets. The motors' torque limits (gear x 0.4) are
# 40 N m (abdomen, hip roll and yaw), 120 (hip pitch), 80 (knee), 10 (arms); each kp is that
# limit over 0.25 rad, so a servo saturates a quarter radian from its target, kd a tenth of kp.
_LIMIT = np.array([40, 40, 40, 40, 40, 120, 80, 40, 40, 120, 80, 10, 10, 10, 10, 10, 10.0])
# offset ranges (deg), channel by channel
_OFFSET_DEG = np.array([
    [-40, -20, -20, -20, -30, -60, -90, -20, -30, -60, -90, -60, -60, -60, -45, -45, -60],
    [20, 20, 20, 5, 20, 20, -2, 5, 20, 20, -2, 45, 45, 45, 60, 60, 45],
], dtype=float)  # fmt: skip
HUMANOID_CPG = {
    "mode": "position",
    "channels": CHANNELS,
    "coupling": COUPLING,
    # amplitudes (rad): hips' pitch and knees swing most, the trunk and the hips' roll least
    "amplitude": {
        "low": 0.0,
        "high": np.array(
            [0.2, 0.2, 0.2, 0.2, 0.2, 0.6, 0.6, 0.2, 0.2, 0.6, 0.6, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
        ),
    },
    "frequency": {"low": 0.5, "high": 2.5},  # Hz (a human's stride: about 1 Hz walking)
    "phase_shift": {"low": -np.pi, "high": np.pi},  # rad
    # offsets inside each joint's range, around the standing pose (all joints at 0)
    "offset": {"low": np.radians(_OFFSET_DEG[0]), "high": np.radians(_OFFSET_DEG[1])},
    "kp": _LIMIT / 0.25,  # N m / rad
    "kd": _LIMIT / 2.5,  # N m s / rad
}

# The best of 100 random fixed settings (`python benchmarks/presets.py humanoid --samples 100`,
# seed 0; median one-episode return 314): 458 over the 10 evaluation episodes, against 197 for
# Humanoid-v5 at zero torque. It stays up about 90 steps (1.4 s) and falls, as every fixed
# setting does (400 samples found none better over 10 episodes): a biped needs feedback.
HUMANOID_OPEN_LOOP: dict[str, Any] = {
    "amplitude": [0.171404, 0.171666, 0.127745, 0.152571, 0.15803, 0.298576, 0.099033,
                  0.078309, 0.136422, 0.444204, 0.066872, 0.058176, 0.167724, 0.491453,
                  0.070085, 0.021865, 0.10116],
    "frequency": 1.990956,
    "phase_shift": [2.778682, -2.924021, -2.662837, 1.605353, -0.40964, -2.210813, 1.994894,
                    -2.402732, -0.263332, -1.701401, 2.220792, -0.353487, 2.78315, 1.092106,
                    -2.28829, -0.117349],
    "offset": [0.17573, -0.251383, 0.197446, 0.086771, -0.290232, -0.791831, -0.575643,
               -0.302682, 0.167248, -0.796053, -0.692843, -0.996416, -0.6933, 0.227975,
               0.330781, -0.526454, -0.698761],
}  # fmt: skip

HUMANOID = RobotParts(
    HumanoidEnv,
    HumanoidRawEnv,
    HumanoidTask,
    with_defaults(HUMANOID_CPG),
    HUMANOID_OPEN_LOOP,
)
