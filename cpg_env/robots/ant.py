"""Ant: Gymnasium's Ant-v5 quadruped with its eight hinges as CPG channels and gait presets.

Channels follow the joints, leg by leg: hip_1, ankle_1, hip_2, ankle_2, hip_3, ankle_3, hip_4,
ankle_4. The actuators run in another order (hip_4, ankle_4, hip_1, ankle_1, hip_2, ankle_2,
hip_3, ankle_3); the wrapper maps channels to actuators by joint name. Legs, by where their
hips sit (the Ant walks along +x): 1 front left (+x, +y), 2 back left, 3 back right,
4 front right. (The XML's body names "front_right_leg" and "back_leg" do not match this.)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium.envs.mujoco import MujocoEnv, ant_v5
from numpy.typing import NDArray

from cpg_env.physics import FloatArray, PhysicsBackend
from cpg_env.robots._mujoco import ActuatorForceInfoMixin, QuietModelMixin
from cpg_env.robots.task import RobotParts, V5Settings, V5SettingsMixin, V5Task, with_gaits
from cpg_env.stepping import PerStepCommandsMixin

__all__ = [
    "ANT",
    "ANT_CPG",
    "ANT_OPEN_LOOP",
    "CHANNELS",
    "COUPLING",
    "GAITS",
    "AntEnv",
    "AntRawEnv",
    "AntSettings",
    "AntTask",
    "ant_cpg",
]

CHANNELS = ("hip_1", "ankle_1", "hip_2", "ankle_2", "hip_3", "ankle_3", "hip_4", "ankle_4")
HIPS = (0, 2, 4, 6)
# Hips coupled in a ring around the body (1 -> 2 -> 3 -> 4 -> 1), each ankle to its hip.
COUPLING = [(0, 2), (2, 4), (4, 6), (6, 0), (0, 1), (2, 3), (4, 5), (6, 7)]

# Hip phases (rad) of legs 1..4: front left, back left, back right, front right.
_HIP_PHASES = {
    "trot": (0.0, np.pi, 0.0, np.pi),  # diagonal pairs together
    "pace": (0.0, 0.0, np.pi, np.pi),  # same-side pairs together
    "bound": (0.0, np.pi, np.pi, 0.0),  # front pair, then back pair
    "walk": (0.0, 1.5 * np.pi, 0.5 * np.pi, np.pi),  # one leg at a time: FL, BR, FR, BL
}
ANKLE_LAG = np.pi / 2  # each ankle a quarter cycle behind its hip


def _gait_phases(hips) -> np.ndarray:
    phases = np.empty(8)
    phases[list(HIPS)] = hips
    phases[[h + 1 for h in HIPS]] = np.asarray(hips) - ANKLE_LAG
    return phases


GAITS = {name: _gait_phases(hips) for name, hips in _HIP_PHASES.items()}


# Ant-v5's one light shines straight down; where it grazes the torso and the legs, at the
# outlines the side-on tracking camera sees, their own shadows land on them as dark speckles
# (shadow acne). Lit from the camera's side at 45 degrees, those grazing outlines face away.
LIGHT_DIR = np.array([0.0, 1.0, -1.0]) / np.sqrt(2.0)


@dataclass(frozen=True)
class AntSettings(V5Settings):
    """Ant-v5's settings beyond those of every v5 robot."""

    main_body: int  # the body whose x-y position is tracked
    contact_cost_weight: float
    healthy_reward: float
    terminate_when_unhealthy: bool
    healthy_z_range: tuple[float, float]
    contact_force_range: tuple[float, float]
    include_cfrc_ext_in_observation: bool


class AntEnv(PerStepCommandsMixin, V5SettingsMixin, QuietModelMixin, ant_v5.AntEnv):
    """Ant-v5 exactly, compiled through :func:`cpg_env.robots._mujoco.load_model`; only its
    light's direction differs (:data:`LIGHT_DIR`), which the physics never reads."""

    #: the feet (the legs' last capsules) in leg order: front left, back left, back right,
    #: front right (agents.gait reads their floor contacts)
    foot_geoms = ("left_ankle_geom", "right_ankle_geom", "third_ankle_geom", "fourth_ankle_geom")

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.model.light_dir[0] = LIGHT_DIR

    @property
    def task_settings(self) -> AntSettings:
        low, high = self._contact_force_range
        z_low, z_high = self._healthy_z_range
        return AntSettings(
            **vars(super().task_settings),
            main_body=int(self.model.body(self._main_body).id),
            contact_cost_weight=float(self._contact_cost_weight),
            healthy_reward=float(self._healthy_reward),
            terminate_when_unhealthy=bool(self._terminate_when_unhealthy),
            healthy_z_range=(float(z_low), float(z_high)),
            contact_force_range=(float(low), float(high)),
            include_cfrc_ext_in_observation=bool(self._include_cfrc_ext_in_observation),
        )


class AntTask(V5Task):
    """Ant-v5 for a batch: forward speed of the main body, survival reward, contact cost on
    ``cfrc_ext``, termination when unhealthy."""

    uses_cfrc_ext = True
    reset_keys = ("x_position", "y_position", "distance_from_origin")

    def __init__(self, robot: MujocoEnv, num_envs: int = 1) -> None:
        super().__init__(robot, num_envs)
        s: AntSettings = robot.task_settings  # type: ignore[attr-defined]
        self.main_body = s.main_body
        self.contact_weight = s.contact_cost_weight
        self.healthy_weight = s.healthy_reward
        self.terminate = s.terminate_when_unhealthy
        self.z_range = s.healthy_z_range
        self.force_low, self.force_high = s.contact_force_range
        self.cfrc_in_obs = s.include_cfrc_ext_in_observation

    def position(self, physics: PhysicsBackend) -> FloatArray:
        return physics.xpos[:, self.main_body, :2].copy()

    def _contact_forces(self, physics: PhysicsBackend) -> FloatArray:
        return np.clip(physics.cfrc_ext, self.force_low, self.force_high)

    def observe(self, physics: PhysicsBackend) -> FloatArray:
        qpos = physics.qpos[:, 2:] if self.exclude_xy else physics.qpos
        parts = [qpos, physics.qvel]
        if self.cfrc_in_obs:
            parts.append(self._contact_forces(physics)[:, 1:].reshape(len(qpos), -1))
        return np.concatenate(parts, axis=1)

    def step_values(
        self, physics: PhysicsBackend, before: FloatArray, ctrl_cost: FloatArray
    ) -> tuple[FloatArray, NDArray[np.bool_], dict[str, Any]]:
        qpos, qvel = physics.qpos, physics.qvel
        velocity = (self.position(physics) - before) / self.dt
        finite = np.isfinite(qpos).all(axis=1) & np.isfinite(qvel).all(axis=1)
        z = qpos[:, 2]
        healthy = finite & (self.z_range[0] <= z) & (z <= self.z_range[1])
        forward = velocity[:, 0] * self.forward_weight
        survive = healthy * self.healthy_weight
        contact = self.contact_weight * np.square(self._contact_forces(physics)).sum(axis=(1, 2))
        reward = forward + survive - (ctrl_cost + contact)
        info = {
            "x_position": qpos[:, 0].copy(),
            "y_position": qpos[:, 1].copy(),
            "distance_from_origin": np.linalg.norm(qpos[:, 0:2], axis=1),
            "x_velocity": velocity[:, 0],
            "y_velocity": velocity[:, 1],
            "reward_forward": forward,
            "reward_ctrl": -ctrl_cost,
            "reward_contact": -contact,
            "reward_survive": survive,
        }
        return reward, ~healthy & self.terminate, info


class AntRawEnv(ActuatorForceInfoMixin, AntEnv):
    """The raw twin: :class:`AntEnv` with ``info["actuator_force"]``."""


ANT_CPG = {
    "mode": "position",
    "channels": CHANNELS,
    "coupling": COUPLING,
    "amplitude": {"low": 0.0, "high": 0.6},  # rad
    "frequency": {"low": 0.5, "high": 3.0},  # Hz
    # offsets span each joint's range: hips +-30 deg, ankles 30..70 deg (legs 1, 4) or
    # -70..-30 deg (legs 2, 3)
    "offset": {
        "low": np.array([-0.5, 0.5, -0.5, -1.2, -0.5, -1.2, -0.5, 0.5]),
        "high": np.array([0.5, 1.2, 0.5, -0.5, 0.5, -0.5, 0.5, 1.2]),
    },
    # Position mode: over 120 random fixed settings each (`python benchmarks/presets.py ant
    # --samples 120 [--set mode=torque]`), the median one-episode return was 970 in position
    # mode (the Ant stays up) and -648 in torque mode (it falls over).
    "kp": 60.0,  # N m / rad
    "kd": 5.0,  # N m s / rad
}


# CPGAction kwargs for the Ant: phase shifts fixed to a gait preset, or learned with gait=None.
ant_cpg = with_gaits(ANT_CPG, GAITS, COUPLING)


# The best of 400 random fixed settings with the default gains, in a pace (`python
# benchmarks/presets.py ant --samples 400 --set gait=pace`, seed 0): 1268 over the evaluation
# episodes, of which up to 1000 is the reward for staying up.
ANT_OPEN_LOOP = {
    "make_kwargs": {"gait": "pace"},
    "amplitude": [0.361, 0.445, 0.283, 0.381, 0.539, 0.354, 0.419, 0.116],
    "frequency": 0.696,
    "offset": [0.453, 0.628, -0.187, -0.915, 0.317, -0.992, -0.343, 0.799],
}

ANT = RobotParts(
    AntEnv,
    AntRawEnv,
    AntTask,
    ant_cpg,
    ANT_OPEN_LOOP,
    preset_keys=("gait", "gaits", "gait_interval"),
    gaits=GAITS,
    coupling=COUPLING,
)
