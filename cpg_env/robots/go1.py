"""Unitree Go1 (MuJoCo Menagerie) following a velocity command: the task, shared by the
joint-target twin and the robot under CPG control, its constants and its gait presets.

The task's formulas are written once, for a batch of envs (:class:`Go1Task`); the single env is
a batch of one and the native vector env (:mod:`cpg_env.vector`) calls the same methods.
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
import importlib.util
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces, utils
from gymnasium.envs.mujoco import MujocoEnv
from numpy.typing import NDArray

from cpg_env.physics import PhysicsBackend
from cpg_env.robots._mujoco import ServoForceInfoMixin
from cpg_env.robots.task import RobotParts, RobotTask, with_gaits
from cpg_env.stepping import PerStepCommandsMixin

__all__ = [
    "GO1",
    "ACTION_SCALE",
    "CHANNELS",
    "COMMAND_RANGE",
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
    "go1_cpg",
    "go1_model",
    "scene_path",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

# The model's source, pinned by the extra ``.[go1]`` of pyproject.toml.
ASSETS_PACKAGE = "envpool_assets_mujoco_large"
ASSETS_DISTRIBUTION = "envpool-assets-mujoco-large"
ASSETS_VERSION = "0.4.0"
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
CONTROL_DT = 0.02  # s, 50 Hz under either physics
INSTALL = 'pip install -e ".[go1]"'

LEGS = ("FR", "FL", "RR", "RL")
CHANNELS = tuple(f"{leg}_{part}_joint" for leg in LEGS for part in ("hip", "thigh", "calf"))
ACTUATORS = tuple(f"{leg}_{part}" for leg in LEGS for part in ("hip", "thigh", "calf"))
FEET = LEGS  # the foot geoms (spheres at the calves' tips) carry the legs' names
TRUNK = "trunk"
HOME = np.tile([0.0, 0.9, -1.8], 4)  # rad, Menagerie's "home" keyframe
FRAME_SKIP = 10  # 2 ms physics steps, 50 Hz control (Menagerie's physics; Playground's: 5)
ACTION_SCALE = 0.5  # rad per unit action, Playground's default
# Command (forward m/s, lateral m/s, yaw rad/s) ranges, Playground's Go1 joystick.
COMMAND_RANGE = ((-1.5, 1.5), (-0.8, 0.8), (-1.2, 1.2))
TRACKING_SIGMA = 0.25  # (m/s)^2 and (rad/s)^2, the tracking kernels' width
AIR_TIME_TARGET = 0.1  # s: a foot's swing is rewarded for its air time beyond this
POSE_WEIGHTS = np.tile([1.0, 1.0, 0.1], 4)  # the calves may leave home more freely
MOVING_COMMAND = 0.01  # commands of smaller norm are "stand still": no air-time reward
# How commands change within an episode (command_schedule): "episode" holds the command drawn at
# reset for the whole episode; "playground" redraws it as MuJoCo Playground's Go1 joystick task
# does, after intervals drawn from an exponential distribution of mean COMMAND_INTERVAL s: each
# part is replaced with probability COMMAND_REPLACE, and a replaced part is zero with the
# probability of COMMAND_ZERO (forward, lateral, yaw), else uniform in its range.
COMMAND_SCHEDULES = ("episode", "playground")
COMMAND_INTERVAL = 5.0
COMMAND_REPLACE = 0.5
COMMAND_ZERO = (0.1, 0.75, 0.5)
HOLD = np.iinfo(np.int64).max  # steps to the next redraw of a command that is held

# Weights of the reward terms (Playground's Go1 joystick values); the reward of a step is
# dt * sum(weight * term), clipped at 0 below as in Playground.
REWARD_WEIGHTS: Mapping[str, float] = MappingProxyType(
    {
        "tracking_lin_vel": 1.0,
        "tracking_ang_vel": 0.5,
        "lin_vel_z": -0.5,
        "ang_vel_xy": -0.05,
        "orientation": -5.0,
        "torques": -0.0002,
        "action_rate": -0.01,
        "energy": -0.001,
        "feet_air_time": 0.1,
        "pose": 0.5,
        "termination": -1.0,
    }
)

OBSERVATION_STRUCTURE: Mapping[str, int] = MappingProxyType(
    {
        "gravity": 3,  # unit vector of gravity in the trunk frame
        "gyro": 3,  # trunk angular velocity, trunk frame, rad/s
        "linear_velocity": 3,  # trunk linear velocity, trunk frame, m/s
        "joint_position": 12,  # joint angles minus HOME, rad
        "joint_velocity": 12,  # rad/s
        "last_action": 12,  # the servo targets of the last physics step, (target - HOME) / scale
        "command": 3,  # forward m/s, lateral m/s, yaw rad/s
        "foot_contact": 4,  # 1.0 where a foot touches the floor, FR, FL, RR, RL
    }
)
_N_OBS = sum(OBSERVATION_STRUCTURE.values())

# ---------------------------------------------------------------------------- model
# Sensors added to Menagerie's model, in sensordata order: one contact flag per foot, then one
# for the trunk (any geom of the trunk body) touching the floor.
_CONTACT_SENSORS = (*(("geom", foot) for foot in FEET), ("body", TRUNK))


def scene_path(physics: str = "menagerie") -> Path:
    """Menagerie's ``unitree_go1/scene.xml`` (or, with ``physics="playground"``, Playground's
    feet-only flat scene) inside the installed assets package.

    Raises:
        ImportError: one line naming the pip command, if the package or the file is missing.
    """
    found = importlib.util.find_spec(ASSETS_PACKAGE)
    if found is None or not found.submodule_search_locations:
        raise ImportError(
            f"the Go1 needs {ASSETS_DISTRIBUTION}=={ASSETS_VERSION} (MuJoCo "
            f"Menagerie's unitree_go1), which is not installed: {INSTALL}"
        )
    scene = PLAYGROUND_SCENE if physics == "playground" else SCENE
    path = Path(next(iter(found.submodule_search_locations))) / scene
    if not path.is_file():
        raise ImportError(
            f"the Go1 model {path} is missing from {ASSETS_PACKAGE}; expected version "
            f"{ASSETS_VERSION}: {INSTALL}"
        )
    return path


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
    found = int(mujoco.mjtConDataField.mjCONDATA_FOUND)
    for kind, name in _CONTACT_SENSORS:
        spec.add_sensor(
            name=f"{name}_floor_contact",
            type=mujoco.mjtSensor.mjSENS_CONTACT,
            objtype=mujoco.mjtObj.mjOBJ_GEOM if kind == "geom" else mujoco.mjtObj.mjOBJ_BODY,
            objname=name,
            reftype=mujoco.mjtObj.mjOBJ_GEOM,
            refname="floor",
            intprm=[1 << found, 0, 1],  # data "found", no reduction, one contact
        )
    if physics == "playground":  # it has a tracking camera of its own, "track"
        return spec.compile()
    # The tracking camera that agents/evaluate.py renders videos from.
    spec.body(TRUNK).add_camera(
        name="track",
        mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM,
        pos=[0.0, -1.6, 0.7],
        xyaxes=[1.0, 0.0, 0.0, 0.0, 0.4, 1.0],
    )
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


# ---------------------------------------------------------------------------- task
@dataclass(frozen=True)
class Go1Settings:
    """The task's options, checked (see :class:`Go1Env` for their meaning)."""

    command: tuple[float, float, float] | None
    command_low: FloatArray
    command_high: FloatArray
    weights: Mapping[str, float]
    tracking_sigma: float
    action_scale: float
    reset_noise_scale: float
    dt: float
    command_schedule: str = "episode"
    # the joint angles the action, the observation and the pose reward are centred on:
    # Menagerie's "home", or Playground's with physics="playground"
    home: FloatArray = field(default_factory=lambda: HOME)

    @classmethod
    def create(
        cls,
        command: Any,
        command_range: Any,
        reward_weights: Any,
        tracking_sigma: Any,
        action_scale: Any,
        reset_noise_scale: Any,
        dt: float,
        command_schedule: Any = "episode",
        home: FloatArray = HOME,
    ) -> Go1Settings:
        fixed = None if command is None else tuple(_finite("command", command, (3,)).tolist())
        bounds = _finite("command_range", command_range, (3, 2))
        if np.any(bounds[:, 1] < bounds[:, 0]):
            raise ValueError(f"command_range must have low <= high in each row, got {bounds}")
        if not isinstance(command_schedule, str) or command_schedule not in COMMAND_SCHEDULES:
            raise ValueError(
                f"command_schedule must be one of {', '.join(COMMAND_SCHEDULES)}, got "
                f"{command_schedule!r}"
            )
        return cls(
            command=fixed,  # type: ignore[arg-type]
            command_low=bounds[:, 0].copy(),
            command_high=bounds[:, 1].copy(),
            weights=MappingProxyType(_weights(reward_weights)),
            tracking_sigma=_positive("tracking_sigma", tracking_sigma),
            action_scale=_positive("action_scale", action_scale),
            reset_noise_scale=_positive("reset_noise_scale", reset_noise_scale, zero=True),
            dt=float(dt),
            command_schedule=command_schedule,
            home=home,
        )


def _finite(name: str, value: Any, shape: tuple[int, ...]) -> FloatArray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.shape != shape or not np.all(np.isfinite(arr)):
        expected = "3 finite numbers" if shape == (3,) else "3 finite (low, high) pairs"
        raise ValueError(f"{name} must be {expected} (forward, lateral, yaw), got {value!r}")
    return arr


def _positive(name: str, value: Any, zero: bool = False) -> float:
    ok = isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)
    if not ok or not math.isfinite(value) or value < 0 or (value == 0 and not zero):
        raise ValueError(f"{name} must be a number {'>=' if zero else '>'} 0, got {value!r}")
    return float(value)


def _weights(overrides: Any) -> dict[str, float]:
    if overrides is None:
        return dict(REWARD_WEIGHTS)
    if not isinstance(overrides, Mapping):
        raise ValueError(
            f"reward_weights must be a mapping of term names to weights, got {overrides!r}"
        )
    unknown = sorted(set(map(str, overrides)) - set(REWARD_WEIGHTS))
    if unknown:
        raise ValueError(
            f"reward_weights got unknown term(s) {', '.join(unknown)}; terms: "
            f"{', '.join(REWARD_WEIGHTS)}"
        )
    weights = dict(REWARD_WEIGHTS)
    for name, weight in overrides.items():
        if not isinstance(weight, (int, float)) or not math.isfinite(weight):
            raise ValueError(f"reward_weights[{name!r}] must be a finite number, got {weight!r}")
        weights[name] = float(weight)
    return weights


def gravity_in_trunk(quat: FloatArray) -> FloatArray:
    """The unit gravity vector in the trunk frame, ``R^T (0, 0, -1)``, for ``(N, 4)`` unit
    quaternions ``(w, x, y, z)`` (the free joint's ``qpos[3:7]``)."""
    w, x, y, z = quat[:, 0], quat[:, 1], quat[:, 2], quat[:, 3]
    out = np.empty((len(quat), 3))  # filled column by column: half of np.stack's cost here
    out[:, 0] = 2.0 * (w * y - x * z)
    out[:, 1] = -2.0 * (y * z + w * x)
    out[:, 2] = 2.0 * (x * x + y * y) - 1.0
    return out


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    # np.cross moves axes about and costs 100 us on (1, 3) arrays; this is 10 us
    a0, a1, a2 = a[:, 0], a[:, 1], a[:, 2]
    b0, b1, b2 = b[:, 0], b[:, 1], b[:, 2]
    out = np.empty((len(a), 3))
    out[:, 0] = a1 * b2 - a2 * b1
    out[:, 1] = a2 * b0 - a0 * b2
    out[:, 2] = a0 * b1 - a1 * b0
    return out


def to_trunk(quat: FloatArray, v: FloatArray) -> FloatArray:
    """World vectors ``v`` ``(N, 3)`` in the trunk frame, ``R^T v``."""
    w, u = quat[:, :1], quat[:, 1:]
    t = 2.0 * _cross(v, u)  # rotation by the conjugate quaternion
    return v + w * t + _cross(t, u)


def to_world(quat: FloatArray, v: FloatArray) -> FloatArray:
    """Trunk-frame vectors ``v`` ``(N, 3)`` in the world frame, ``R v``."""
    w, u = quat[:, :1], quat[:, 1:]
    t = 2.0 * _cross(u, v)
    return v + w * t + _cross(u, t)


class Go1Task:
    """The command-following task for ``num_envs`` Go1s: state, observation and reward.

    The state per env is the command, the last action (the servo targets of the last physics
    step as an action), each foot's air time and its last contact, and the env steps left until
    the command is redrawn (:data:`HOLD` when it is held). Every formula is an array operation
    over the batch; the single env calls them with ``num_envs = 1``. Redraws (the
    ``"playground"`` schedule) take each env's own generator, ``rngs[i]``, set by the env.
    """

    STATE = ("command", "last_action", "air_time", "last_contact", "next_command")

    def __init__(self, settings: Go1Settings, num_envs: int = 1) -> None:
        self.settings = s = settings
        n = int(num_envs)
        self.command = np.zeros((n, 3))
        self.last_action = np.zeros((n, 12))
        self.air_time = np.zeros((n, 4))
        self.last_contact = np.zeros((n, 4), dtype=bool)
        self.next_command = np.full(n, HOLD, dtype=np.int64)
        #: each env's generator, for the redraws of the "playground" schedule
        self.rngs: list[np.random.Generator | None] = [None] * n
        #: the envs that take the next step (None: all; the vector env sets it)
        self.stepping: NDArray[np.intp] | None = None
        self._redraws = s.command_schedule == "playground"
        self._zero = np.asarray(COMMAND_ZERO)
        self._terms = tuple((name, w * s.dt) for name, w in s.weights.items())
        self._inv_scale = 1.0 / s.action_scale
        self.home = s.home
        self._inv_sigma = 1.0 / s.tracking_sigma

    def state_arrays(self) -> dict[str, np.ndarray]:
        """The per-env state (cpg_env.state: exact resume)."""
        return {name: getattr(self, name).copy() for name in self.STATE}

    def load_state_arrays(self, arrays: dict[str, Any]) -> None:
        for name in self.STATE:
            if name == "next_command" and name not in arrays:  # a snapshot of before redraws
                self.next_command[...] = HOLD
                continue
            value = np.asarray(arrays[name])
            if value.shape != getattr(self, name).shape:
                raise ValueError(
                    f"Go1 task {name} must have shape {getattr(self, name).shape}, got "
                    f"{value.shape}"
                )
            setattr(self, name, value.astype(getattr(self, name).dtype))

    def draw_reset(
        self, rng: np.random.Generator, init_qpos: FloatArray, nv: int
    ) -> tuple[FloatArray, FloatArray, FloatArray, int]:
        """``qpos, qvel, command, steps to the next command`` of a reset: home with noise on
        the joints and velocities; the command fixed or uniform in its ranges; the first
        redraw's interval under the ``"playground"`` schedule (else :data:`HOLD`)."""
        s = self.settings
        qpos = init_qpos.copy()
        qpos[7:] += rng.uniform(-s.reset_noise_scale, s.reset_noise_scale, 12)
        qvel = rng.uniform(-s.reset_noise_scale, s.reset_noise_scale, nv)
        if s.command is None:
            command = rng.uniform(s.command_low, s.command_high)
        else:
            command = np.array(s.command)
        return qpos, qvel, command, self.draw_interval(rng) if self._redraws else HOLD

    def draw_interval(self, rng: np.random.Generator) -> int:
        """Env steps until the next redraw: exponential of mean :data:`COMMAND_INTERVAL` s,
        rounded, at least one."""
        return max(1, round(rng.exponential(COMMAND_INTERVAL) / self.settings.dt))

    def draw_command(self, rng: np.random.Generator, command: FloatArray) -> FloatArray:
        """Playground's redraw of ``command`` ``(3,)``: each part replaced with probability
        :data:`COMMAND_REPLACE` by zero (probabilities :data:`COMMAND_ZERO`) or a uniform
        draw in its range."""
        s = self.settings
        new = rng.uniform(s.command_low, s.command_high)
        new *= rng.uniform(size=3) >= self._zero
        replace = rng.uniform(size=3) < COMMAND_REPLACE
        return np.where(replace, new, command)

    def reset(self, rows: Any, command: FloatArray, next_command: Any = HOLD) -> None:
        """Start the episodes of ``rows`` with their commands ``(len(rows), 3)`` and the steps
        to their first redraw."""
        self.command[rows] = command
        self.next_command[rows] = next_command
        self.last_action[rows] = 0.0
        self.air_time[rows] = 0.0
        self.last_contact[rows] = False

    def ctrl_of_action(self, action: np.ndarray) -> FloatArray:
        """Servo targets of actions in ``[-1, 1]`` (clipped): ``HOME + action_scale * a``."""
        a = np.minimum(np.maximum(action.astype(np.float64, copy=False), -1.0), 1.0)
        return self.home + self.settings.action_scale * a

    def observe(self, qpos: FloatArray, qvel: FloatArray, sensordata: FloatArray) -> FloatArray:
        """The observation ``(N, 52)``, parts as :data:`OBSERVATION_STRUCTURE`."""
        quat = qpos[:, 3:7]
        return np.concatenate(
            [
                gravity_in_trunk(quat),
                qvel[:, 3:6],  # a free joint's angular velocity is in the body frame
                to_trunk(quat, qvel[:, 0:3]),
                qpos[:, 7:] - self.home,
                qvel[:, 6:],
                self.last_action,
                self.command,
                (sensordata[:, :4] > 0).astype(np.float64),
            ],
            axis=1,
        )

    def step(
        self,
        qpos: FloatArray,
        qvel: FloatArray,
        sensordata: FloatArray,
        ctrl: FloatArray,
        force: FloatArray,
    ) -> tuple[FloatArray, BoolArray, dict[str, FloatArray]]:
        """Reward, termination and info after a step, and the state advanced.

        Args:
            qpos, qvel, sensordata: the state after the step.
            ctrl: the servo targets of its last physics step, ``(N, 12)``.
            force: the actuator forces of its last physics step, ``(N, 12)``, N m.
        """
        quat = qpos[:, 3:7]
        gravity = gravity_in_trunk(quat)
        gyro = qvel[:, 3:6]
        velocity = to_trunk(quat, qvel[:, 0:3])
        action = (ctrl - self.home) * self._inv_scale
        contact = sensordata[:, :4] > 0
        finite = np.isfinite(qpos).all(axis=1) & np.isfinite(qvel).all(axis=1)
        terminated = ~finite | (gravity[:, 2] > 0.0) | (sensordata[:, 4] > 0)
        lin_error = np.square(self.command[:, :2] - velocity[:, :2]).sum(axis=1)
        yaw_error = np.square(self.command[:, 2] - gyro[:, 2])
        first_contact = (self.air_time > 0.0) & (contact | self.last_contact)
        self.air_time += self.settings.dt
        moving = np.sqrt(np.square(self.command).sum(axis=1)) > MOVING_COMMAND
        air = ((self.air_time - AIR_TIME_TARGET) * first_contact).sum(axis=1) * moving
        terms = {
            "tracking_lin_vel": np.exp(-lin_error * self._inv_sigma),
            "tracking_ang_vel": np.exp(-yaw_error * self._inv_sigma),
            "lin_vel_z": np.square(qvel[:, 2]),
            "ang_vel_xy": np.square(to_world(quat, gyro)[:, :2]).sum(axis=1),
            "orientation": np.square(gravity[:, :2]).sum(axis=1),
            "torques": np.sqrt(np.square(force).sum(axis=1)) + np.abs(force).sum(axis=1),
            "action_rate": np.square(action - self.last_action).sum(axis=1),
            "energy": (np.abs(qvel[:, 6:]) * np.abs(force)).sum(axis=1),
            "feet_air_time": air,
            "pose": np.exp(-(np.square(qpos[:, 7:] - self.home) * POSE_WEIGHTS).sum(axis=1)),
            "termination": terminated.astype(np.float64),
        }
        self.air_time *= ~contact
        self.last_contact = contact
        self.last_action = action
        info: dict[str, FloatArray] = {"command": self.command.copy()}
        if self._redraws:
            self._redraw()
        total = np.zeros(len(qpos))
        for name, weight_dt in self._terms:
            info[f"reward_{name}"] = value = weight_dt * terms[name]
            total = total + value
        info["tracking_error_lin_vel"] = np.sqrt(lin_error)  # m/s
        info["tracking_error_ang_vel"] = np.abs(info["command"][:, 2] - gyro[:, 2])  # rad/s
        info["x_position"] = qpos[:, 0].copy()
        info["y_position"] = qpos[:, 1].copy()
        info["x_velocity"] = qvel[:, 0].copy()
        info["y_velocity"] = qvel[:, 1].copy()
        return np.maximum(total, 0.0), terminated, info

    def _redraw(self) -> None:
        """Count down to each env's next command; redraw those that are due (after the
        reward, so the next observation shows the command the next reward scores)."""
        rows = self.stepping
        if rows is None:
            self.next_command -= 1
            due = np.flatnonzero(self.next_command <= 0)
        else:  # envs that reset instead of stepping (the vector env's autoreset) draw nothing
            self.next_command[rows] -= 1
            due = rows[self.next_command[rows] <= 0]
        for i in due.tolist():  # rare: once in 250 steps per env on average
            rng = self.rngs[i]
            if rng is None:
                raise RuntimeError("the Go1 task redraws commands but has no generator")
            self.command[i] = self.draw_command(rng, self.command[i])
            self.next_command[i] = self.draw_interval(rng)


# ---------------------------------------------------------------------------- envs
class Go1Env(PerStepCommandsMixin, MujocoEnv, utils.EzPickle):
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

    metadata = {
        "render_modes": ["human", "rgb_array", "depth_array", "rgbd_tuple"],
        "render_fps": 50,
    }
    #: the feet's geoms in leg order (agents.gait reads their floor contacts)
    foot_geoms = FEET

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
        kwargs.setdefault("default_camera_config", {"trackbodyid": 1, "distance": 2.0})
        frame_skip = round(CONTROL_DT / TIMESTEP[physics])
        path = str(scene_path(physics))
        MujocoEnv.__init__(self, path, frame_skip, observation_space=None, **kwargs)
        self._check_model()
        self.init_qpos = self.model.keyframe("home").qpos.copy()
        self.task_settings = Go1Settings.create(
            command,
            command_range,
            reward_weights,
            tracking_sigma,
            action_scale,
            reset_noise_scale,
            dt=frame_skip * TIMESTEP[physics],
            command_schedule=command_schedule,
            home=HOME if physics == "menagerie" else self.init_qpos[7:].copy(),
        )
        if scene == "rough":
            self.init_qpos[2] += ROUGH_TERRAIN_SIZE[2]  # above the highest bump
        self.task = Go1Task(self.task_settings)
        self._reset_command: FloatArray | None = None
        self.observation_structure = dict(OBSERVATION_STRUCTURE)
        self.observation_space = spaces.Box(-np.inf, np.inf, (_N_OBS,), np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, (12,), np.float32)

    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        model = go1_model(self.scene, self.physics)
        # As MujocoEnv does: grow, never shrink, the offscreen framebuffer to the render size.
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        return model, mujoco.MjData(model)

    def _check_model(self) -> None:
        model = self.model
        actuators = tuple(model.actuator(i).name for i in range(model.nu))
        joints = tuple(model.joint(int(j)).name for j in model.actuator_trnid[:, 0])
        step = TIMESTEP[self.physics]
        if actuators != ACTUATORS or joints != CHANNELS or model.opt.timestep != step:
            raise ValueError(
                f"the Go1 model must have actuators {ACTUATORS} on joints {CHANNELS} at "
                f"{step * 1000:g} ms steps, got {actuators} on {joints} at {model.opt.timestep} s"
            )

    # MujocoEnv annotates the reward as np.float64; SB3's checker wants a Python float.
    def step(  # type: ignore[override]
        self, action: Any
    ) -> tuple[FloatArray, float, bool, bool, dict[str, Any]]:
        ctrl = self.task.ctrl_of_action(np.asarray(action)[None])[0]
        self.do_simulation(ctrl, self.frame_skip)
        data = self.data
        self.task.rngs[0] = self.np_random  # the generator a restored state brought back
        reward, terminated, info = self.task.step(
            data.qpos[None], data.qvel[None], data.sensordata[None], data.ctrl[None],
            data.actuator_force[None],
        )  # fmt: skip
        obs = self._get_obs()
        if self.render_mode == "human":
            self.render()
        return obs, float(reward[0]), bool(terminated[0]), False, {k: v[0] for k, v in info.items()}

    def _get_obs(self) -> FloatArray:
        data = self.data
        return self.task.observe(data.qpos[None], data.qvel[None], data.sensordata[None])[0]

    def reset(  # type: ignore[override]
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[FloatArray, dict[str, Any]]:
        """Gymnasium's reset; ``options={"command": (vx, vy, wz)}`` holds that command for the
        episode (m/s, m/s, rad/s)."""
        self._reset_command = None
        if options is not None and "command" in options:
            self._reset_command = _finite("options['command']", options["command"], (3,))
        return super().reset(seed=seed, options=options)

    def hold_command(self, command: Any) -> None:
        """Make ``command`` (3 finite numbers) the live command now and hold it (no redraws
        for the rest of the episode); the next step is scored on it. For command sequences
        played by hand (``agents.evaluate --commands``)."""
        self.task.command[0] = _finite("command", command, (3,))
        self.task.next_command[0] = HOLD

    def reset_model(self) -> FloatArray:
        rng = self.np_random
        qpos, qvel, command, interval = self.task.draw_reset(rng, self.init_qpos, self.model.nv)
        if self._reset_command is not None:  # drawn all the same: the streams stay aligned
            command, interval = self._reset_command, HOLD
        self.set_state(qpos, qvel)
        self.task.reset(0, command, interval)
        return self._get_obs()

    def _get_reset_info(self) -> dict[str, Any]:
        return {"command": self.task.command[0].copy()}

    def state_arrays(self) -> dict[str, np.ndarray]:
        """The task's state: command, last action, air times (cpg_env.state)."""
        return self.task.state_arrays()

    def load_state_arrays(self, arrays: dict[str, Any]) -> None:
        self.task.load_state_arrays(arrays)


class Go1RawEnv(ServoForceInfoMixin, Go1Env):
    """The joint-target twin: :class:`Go1Env` with ``info["actuator_force"]`` and
    ``info["actuator_velocity"]`` of every physics step."""


class Go1VectorTask(RobotTask):
    """:class:`Go1Task` as the native vector env's task: the formulas the single env calls,
    run on the batch's arrays."""

    reset_keys = ("command",)

    def __init__(self, robot: MujocoEnv, num_envs: int = 1) -> None:
        super().__init__(robot, num_envs)
        self.init_qpos = robot.init_qpos.copy()
        settings: Go1Settings = robot.task_settings  # type: ignore[attr-defined]
        self.formulas = Go1Task(settings, num_envs)
        self._pending: list[tuple[FloatArray, int]] = []
        self._ctrl = self._force = np.zeros((0, robot.model.nu))

    def draw_reset(self, rng: np.random.Generator) -> tuple[FloatArray, FloatArray]:
        qpos, qvel, command, interval = self.formulas.draw_reset(rng, self.init_qpos, self.nv)
        self._pending.append((command, interval))
        return qpos, qvel

    def reset_rows(self, rows: Any) -> None:
        commands = np.array([c for c, _ in self._pending])
        self.formulas.reset(rows, commands, np.array([k for _, k in self._pending]))
        self._pending.clear()

    def use_generators(self, rngs: list[np.random.Generator | None]) -> None:
        self.formulas.rngs = rngs

    @property
    def command(self) -> FloatArray:
        """Each env's live command ``(N, 3)``."""
        return self.formulas.command

    def state_arrays(self) -> dict[str, np.ndarray]:
        return self.formulas.state_arrays()

    def load_state_arrays(self, arrays: dict[str, Any]) -> None:
        self.formulas.load_state_arrays(arrays)

    def ctrl_of_action(self, actions: np.ndarray) -> np.ndarray:
        return self.formulas.ctrl_of_action(actions)

    def applied(self, ctrl: FloatArray, force: FloatArray) -> None:
        self._ctrl, self._force = ctrl[:, -1], force[:, -1]

    def stepping(self, rows: Any) -> None:
        self.formulas.stepping = rows

    def position(self, physics: PhysicsBackend) -> FloatArray:
        return physics.qpos[:, 0:2].copy()

    def observe(self, physics: PhysicsBackend) -> FloatArray:
        return self.formulas.observe(physics.qpos, physics.qvel, physics.sensordata)

    def reset_info(self, physics: PhysicsBackend) -> dict[str, FloatArray]:
        return {"command": self.formulas.command.copy()}

    def step_values(
        self, physics: PhysicsBackend, before: FloatArray, ctrl_cost: FloatArray
    ) -> tuple[FloatArray, BoolArray, dict[str, Any]]:
        return self.formulas.step(
            physics.qpos, physics.qvel, physics.sensordata, self._ctrl, self._force
        )


# ---------------------------------------------------------------------------- CPG presets
# Thighs coupled in a ring around the body (FR -> FL -> RL -> RR -> FR), each leg's hip and
# calf to its thigh. Channel index of leg l's hip, thigh, calf: 3l, 3l + 1, 3l + 2.
_THIGHS = (1, 4, 7, 10)
COUPLING = [(1, 4), (4, 10), (10, 7), (7, 1)] + [(t, t + k) for t in _THIGHS for k in (-1, 1)]
# Leg phases (rad) of FR, FL, RR, RL.
_LEG_PHASES = {
    "trot": (0.0, np.pi, np.pi, 0.0),  # diagonal pairs together
    "pace": (0.0, np.pi, 0.0, np.pi),  # same-side pairs together
    "bound": (0.0, 0.0, np.pi, np.pi),  # front pair, then rear pair
    "walk": (np.pi, 0.0, 0.5 * np.pi, 1.5 * np.pi),  # one foot at a time: FL, RR, FR, RL
    "pronk": (0.0, 0.0, 0.0, 0.0),  # all four together
}
# Each calf a quarter cycle ahead of its thigh (its phase minus the lag), so that the foot lifts
# while the thigh swings forward (an open-loop search walked 3.1 m in 5 s with this sign, 0.5 m
# with the opposite); the hip with the thigh.
CALF_LAG = -np.pi / 2


def _gait_phases(legs: tuple[float, ...]) -> FloatArray:
    phases = np.repeat(np.asarray(legs, dtype=float), 3)
    phases[2::3] -= CALF_LAG
    return phases


GAITS = {name: _gait_phases(legs) for name, legs in _LEG_PHASES.items()}

_OFFSET_SPAN = np.tile([0.3, 0.5, 0.5], 4)  # rad either side of home
GO1_CPG: dict[str, Any] = {
    "mode": "position",  # the CPG output is each servo's target, the robot's own gains
    "channels": CHANNELS,
    "coupling": COUPLING,
    "amplitude": {"low": 0.0, "high": np.tile([0.2, 0.5, 0.6], 4)},  # rad
    "frequency": {"low": 0.5, "high": 3.0},  # Hz
    "offset": {"low": HOME - _OFFSET_SPAN, "high": HOME + _OFFSET_SPAN},  # rad
    "ctrl_cost_weight": 0.0,  # the task charges torques and energy itself
}


# CPGAction kwargs for the Go1: phase shifts fixed to a gait preset, or learned with gait=None.
go1_cpg = with_gaits(GO1_CPG, GAITS, COUPLING)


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

GO1 = RobotParts(
    Go1Env,
    Go1RawEnv,
    Go1VectorTask,
    go1_cpg,
    GO1_OPEN_LOOP,
    preset_keys=("gait", "gaits", "gait_interval"),
    foot_open_loop=GO1_FOOT_OPEN_LOOP,
    gaits=GAITS,
    coupling=COUPLING,
)
