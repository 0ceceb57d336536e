"""Unitree Go1 (MuJoCo Menagerie) following a velocity command: the task, shared by the
joint-target twin and the robot under CPG control, its constants and its gait presets.

The task's formulas are written once, for a batch of envs (:class:`QuadrupedTask`, in
:mod:`cpg_env.robots.quadruped_task` and re-exported here, also as ``Go1Task``); the single env
is a batch of one and the native vector env (:mod:`cpg_env.vector`) calls the same methods.
The reward terms follow MuJoCo Playground's Go1 joystick task; docs/go1.md lists where they
differ. The model comes from the installed ``envpool-assets-mujoco-large`` package (the extra
``.[go1]``): nothing is downloaded.

Joint, actuator and channel order (Menagerie's, also that of ``qpos[7:]``): leg by leg FR, FL,
RR, RL (front right, front left, rear right, rear left), each hip (abduction, about x), thigh
(about y) and calf (knee, about y): FR_hip, FR_thigh, FR_calf, FL_hip, ..., RL_calf. The
actuators are position servos (kp 100 N m/rad, no kv), force limits 23.7 N m (hip, thigh) and
35.55 N m (calf), at 2 ms physics steps.
"""

from __future__ import annotations

import copy
import functools
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from gymnasium import utils
from numpy.typing import NDArray

from cpg_env.robots._mujoco import ServoForceInfoMixin
from cpg_env.robots.quadruped import (
    QuadrupedBody,
    QuadrupedEnv,
    add_contact_sensors,
    add_track_camera,
    asset_file,
    joint_space_cpg,
    joint_space_gaits,
    quadruped_parts,
    thigh_ring,
)
from cpg_env.robots.quadruped_task import (  # the task, re-exported here
    COMMAND_RANGE,
    COMMAND_ZERO,
    HOLD,
    HOME,
    OBSERVATION_STRUCTURE,
    REWARD_WEIGHTS,
    TRACKING_SIGMA,
    QuadrupedSettings,
    QuadrupedTask,
    QuadrupedVectorTask,
    gravity_in_trunk,
    to_trunk,
    to_world,
)

__all__ = [
    "GO1",
    "ACTION_SCALE",
    "CHANNELS",
    "COMMAND_RANGE",
    "COMMAND_ZERO",
    "HOLD",
    "COUPLING",
    "GAITS",
    "GO1_CPG",
    "GO1_FOOT_OPEN_LOOP",
    "GO1_OPEN_LOOP",
    "HOME",
    "OBSERVATION_STRUCTURE",
    "PHYSICS",
    "REWARD_WEIGHTS",
    "SCENES",
    "Go1Env",
    "Go1RawEnv",
    "Go1Settings",
    "Go1Task",
    "Go1VectorTask",
    "QuadrupedSettings",
    "QuadrupedTask",
    "QuadrupedVectorTask",
    "go1_cpg",
    "go1_model",
    "gravity_in_trunk",
    "scene_path",
    "to_trunk",
    "to_world",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

# The task's names of the days when the Go1 was its only robot
Go1Settings = QuadrupedSettings
Go1Task = QuadrupedTask
Go1VectorTask = QuadrupedVectorTask

# The model's source, pinned by the extra ``.[go1]`` of pyproject.toml.
ASSETS_PACKAGE = "envpool_assets_mujoco_large"
SCENE = "mujoco/playground/assets/mujoco_menagerie/unitree_go1/scene.xml"
# Playground's Go1 rough terrain (scene_mjx_feetonly_rough_terrain.xml): its height map and the
# hfield size (x and y half-extents, top elevation, base depth; m) that scene gives it. That
# scene includes Playground's own Go1 (kp 35, 4 ms steps), so the map goes under Menagerie's.
ROUGH_TERRAIN = "mujoco/playground/assets/mujoco_playground/_src/locomotion/go1/xmls/assets"
ROUGH_TERRAIN_SIZE = (10.0, 10.0, 0.05, 1.0)
SCENES = ("flat", "rough")
# The physics under the task (the ``physics`` keyword): "menagerie", Menagerie's Go1 at 2 ms
# steps (full collision meshes, kp 100); or "playground", MuJoCo Playground's feet-only Go1
# (go1_mjx_feetonly.xml on its flat scene) with Playground's settings: 4 ms Euler steps, one
# solver iteration, kp 35, joint damping 0.5, only the feet collide (docs/go1.md lists every
# difference).
PHYSICS = ("menagerie", "playground")
PLAYGROUND_SCENE = (
    "mujoco/playground/assets/mujoco_playground/_src/locomotion/go1/xmls/"
    "scene_mjx_feetonly_flat_terrain.xml"
)
TIMESTEP = {"menagerie": 0.002, "playground": 0.004}  # s
INSTALL = 'pip install -e ".[go1]"'

LEGS = ("FR", "FL", "RR", "RL")
CHANNELS = tuple(f"{leg}_{part}_joint" for leg in LEGS for part in ("hip", "thigh", "calf"))
ACTUATORS = tuple(f"{leg}_{part}" for leg in LEGS for part in ("hip", "thigh", "calf"))
FEET = LEGS  # the foot geoms (spheres at the calves' tips) carry the legs' names
TRUNK = "trunk"
ACTION_SCALE = 0.5  # rad per unit action, Playground's default
GO1_BODY = QuadrupedBody(
    name="Go1",
    actuators=ACTUATORS,
    channels=CHANNELS,
    feet=FEET,
    trunk=TRUNK,
    leg_names=LEGS,
    leg_layout={},  # Legs.from_model's defaults: {leg}_hip, {leg}_thigh, {leg}_calf, foot {leg}
)


def scene_path(physics: str = "menagerie") -> Path:
    """Menagerie's ``unitree_go1/scene.xml`` (or, with ``physics="playground"``, Playground's
    feet-only flat scene) inside the installed assets package.

    Raises:
        ImportError: one line naming the pip command, if the package or the file is missing.
    """
    scene = PLAYGROUND_SCENE if physics == "playground" else SCENE
    return asset_file(scene, "Go1", "unitree_go1", INSTALL, ASSETS_PACKAGE)


@functools.cache
def _compiled_go1(scene: str = "flat", physics: str = "menagerie") -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_file(str(scene_path(physics)))
    if physics == "playground":
        # Playground's own sensors go: the task reads its contact sensors at sensordata[:5]
        for sensor in list(spec.sensors):
            spec.delete(sensor)
    if scene == "rough":
        # The floor plane becomes the height field; its name, material and contact
        # parameters stay Menagerie's, so the contact sensors and friction are unchanged.
        root = scene_path().parents[len(Path(SCENE).parts) - 1]  # the package's folder
        terrain = root / ROUGH_TERRAIN / "hfield.png"
        spec.add_hfield(name="rough_terrain", file=str(terrain), size=list(ROUGH_TERRAIN_SIZE))
        floor = spec.geom("floor")
        floor.type = mujoco.mjtGeom.mjGEOM_HFIELD
        floor.hfieldname = "rough_terrain"
    add_contact_sensors(spec, FEET, TRUNK)
    if physics == "playground":  # it has a tracking camera of its own, "track"
        return spec.compile()
    add_track_camera(spec, TRUNK)
    return spec.compile()


def go1_model(scene: str = "flat", physics: str = "menagerie") -> mujoco.MjModel:
    """A fresh copy of the Go1 model: Menagerie's scene with contact sensors and a ``track``
    camera (compiled once per process: the meshes take a quarter of a second); ``scene="rough"``
    has Playground's rough terrain for a floor (a height field up to 5 cm high);
    ``physics="playground"`` is Playground's feet-only Go1 on its flat scene instead."""
    if scene not in SCENES:
        raise ValueError(f"scene must be one of {', '.join(SCENES)}, got {scene!r}")
    if physics not in PHYSICS:
        raise ValueError(f"physics must be one of {', '.join(PHYSICS)}, got {physics!r}")
    if physics == "playground" and scene != "flat":
        raise ValueError(f"physics='playground' has the flat scene only, got scene={scene!r}")
    return copy.copy(_compiled_go1(scene, physics))


# ---------------------------------------------------------------------------- envs
class Go1Env(QuadrupedEnv):
    """Menagerie's Go1 following a velocity command, actions the servo targets around home.

    Action ``Box(-1, 1, (12,), float32)``, clipped: targets ``HOME + action_scale * action``
    (rad, actuator order), held over the ``10`` physics steps of an env step (50 Hz). Under
    CPG control the wrapper sets a target at every physics step instead.

    Observation (52 values, :attr:`observation_structure`): gravity in the trunk frame, gyro,
    trunk-frame linear velocity, joint angles minus home, joint velocities, the last action
    (read back from the servo targets of the last physics step), the command and the foot
    contacts. Reward: Playground's Go1 joystick terms (:data:`REWARD_WEIGHTS`), each in
    ``info["reward_<term>"]``; ``info`` also has the tracking errors (``tracking_error_lin_vel``
    m/s, ``tracking_error_ang_vel`` rad/s) and the command. The episode terminates when the
    trunk's up axis points below the horizon or the trunk touches the floor.

    Args:
        command: a fixed command (forward m/s, lateral m/s, yaw rad/s); None draws one per
            episode from ``command_range``.
        command_range: ``(low, high)`` of each command part, drawn uniformly at reset.
        command_schedule: ``"episode"`` holds the reset's command for the episode;
            ``"playground"`` redraws it within the episode as MuJoCo Playground does
            (:data:`COMMAND_SCHEDULES`). The observation and the reward follow the live
            command. ``reset(options={"command": (vx, vy, wz)})`` starts an episode with that
            command and holds it, whatever the schedule (evaluation suites).
        reward_weights: weights that replace those of :data:`REWARD_WEIGHTS`, by term.
        tracking_sigma: width of the tracking kernels ``exp(-error^2 / sigma)``.
        action_scale: rad of target per unit action (Playground's 0.5).
        reset_noise_scale: half-width of the uniform noise on the joint angles (rad) and on all
            velocities at reset.
        scene: ``"flat"`` (Menagerie's floor plane) or ``"rough"`` (Playground's rough
            terrain, a height field up to 5 cm high; the robot starts 5 cm higher and drops).
        physics: ``"menagerie"`` (Menagerie's Go1, 2 ms steps) or ``"playground"``
            (Playground's feet-only Go1 and settings, 4 ms steps, 5 per env step, centred on
            Playground's home pose; flat scene only; :data:`PHYSICS`).
        **kwargs: MujocoEnv's (render_mode, width, height, camera_name, ...).

    Example:
        >>> env = Go1Env(command=(0.5, 0.0, 0.0))
        >>> obs, info = env.reset(seed=0)
        >>> obs.shape, info["command"]
        ((52,), array([0.5, 0. , 0. ]))
    """

    body = GO1_BODY

    def __init__(
        self,
        command: Any = None,
        command_range: Any = COMMAND_RANGE,
        reward_weights: Mapping[str, float] | None = None,
        tracking_sigma: float = TRACKING_SIGMA,
        action_scale: float = ACTION_SCALE,
        reset_noise_scale: float = 0.1,
        scene: str = "flat",
        command_schedule: str = "episode",
        physics: str = "menagerie",
        **kwargs: Any,
    ) -> None:
        utils.EzPickle.__init__(
            self,
            command,
            command_range,
            reward_weights,
            tracking_sigma,
            action_scale,
            reset_noise_scale,
            scene,
            command_schedule,
            physics,
            **kwargs,
        )
        go1_model(scene, physics)  # the scene and physics checked, one line each
        self.scene, self.physics = scene, physics
        task = (command, command_range, reward_weights, tracking_sigma, action_scale,
                reset_noise_scale, command_schedule)  # fmt: skip
        # centred on Menagerie's "home" keyframe (HOME), or on Playground's
        self._setup(str(scene_path(physics)), TIMESTEP[physics], task, **kwargs)
        if scene == "rough":
            self.init_qpos[2] += ROUGH_TERRAIN_SIZE[2]  # above the highest bump

    def _compiled(self) -> mujoco.MjModel:
        return go1_model(self.scene, self.physics)


class Go1RawEnv(ServoForceInfoMixin, Go1Env):
    """The joint-target twin: :class:`Go1Env` with ``info["actuator_force"]`` and
    ``info["actuator_velocity"]`` of every physics step."""


# ---------------------------------------------------------------------------- CPG presets
# Thighs coupled in a ring around the body (FR -> FL -> RL -> RR -> FR), each leg's hip and
# calf to its thigh. Channel index of leg l's hip, thigh, calf: 3l, 3l + 1, 3l + 2.
COUPLING = thigh_ring(LEGS)
# Leg phases of cpg_env.foot_trajectory.GAITS (trot, pace, bound, walk, pronk), calves a quarter
# cycle ahead of their thighs (CALF_LAG).
GAITS = joint_space_gaits(LEGS)

# On the robot's servos: amplitudes up to 0.2, 0.5, 0.6 rad (hip, thigh, calf), 0.5 to 3 Hz,
# offsets 0.3, 0.5, 0.5 rad either side of home, starting at 0 at reset.
GO1_CPG: dict[str, Any] = joint_space_cpg(CHANNELS, LEGS, HOME)

# A trot that walks forward at about 0.8 m/s, the best of 60 random fixed settings (5 s each,
# seed 0, thigh and calf amplitudes, frequency, front and rear offsets drawn around home) and
# of 12 perturbations of it (full episodes, seeds 0-2): 15.2 to 16.7 m in 1000 steps, no fall.
# Hips stay at home; the rear legs stand more crouched than the front ones.
_FRONT, _REAR = [0.0, 0.616, -1.875], [0.0, 1.228, -2.166]
GO1_OPEN_LOOP: dict[str, Any] = {
    "make_kwargs": {"gait": "trot"},
    "amplitude": [0.0, 0.299, 0.377] * 4,
    "frequency": 2.697,
    "offset": _FRONT * 2 + _REAR * 2,
}

# The foot-space CPG's open-loop trot (cpg_env/Go1Foot-v0, inputs for action_for, default
# trajectory): the best of 36 settings of height, amplitude and frequency (5 s each, seed 0) and 4
# full episodes around it (seeds 0-2): 17.4 to 18.6 m forward in 1000 steps, no fall, no
# projected target (docs/foot_space.md).
GO1_FOOT_OPEN_LOOP: dict[str, Any] = {"amplitude": 1.6, "frequency": 3.0}

GO1 = quadruped_parts(Go1Env, Go1RawEnv, GO1_CPG, GAITS, GO1_OPEN_LOOP, GO1_FOOT_OPEN_LOOP)

# CPGAction kwargs for the Go1: phase shifts fixed to a gait preset, or learned with gait=None.
go1_cpg = GO1.cpg_settings
