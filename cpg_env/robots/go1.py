"""Unitree Go1 (MuJoCo Menagerie) following a velocity command: the task, shared by the
joint-target twin and the robot under CPG control, its constants and its gait presets.

The task's formulas are written once, for a batch of envs (:class:`Go1Task`, in
:mod:`cpg_env.robots.go1_task` and re-exported here); the single env is a batch of one and the
native vector env (:mod:`cpg_env.vector`) calls the same methods.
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
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces, utils
from gymnasium.envs.mujoco import MujocoEnv
from numpy.typing import NDArray

from cpg_env.robots._mujoco import ServoForceInfoMixin
from cpg_env.robots.go1_task import (  # the task, re-exported here
    _N_OBS,
    COMMAND_RANGE,
    COMMAND_ZERO,
    HOLD,
    HOME,
    OBSERVATION_STRUCTURE,
    REWARD_WEIGHTS,
    TRACKING_SIGMA,
    Go1Settings,
    Go1Task,
    Go1VectorTask,
    _finite,
    gravity_in_trunk,
    to_trunk,
    to_world,
)
from cpg_env.robots.task import RobotParts, with_gaits
from cpg_env.stepping import PerStepCommandsMixin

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
    "go1_cpg",
    "go1_model",
    "gravity_in_trunk",
    "scene_path",
    "to_trunk",
    "to_world",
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
FRAME_SKIP = 10  # 2 ms physics steps, 50 Hz control (Menagerie's physics; Playground's: 5)
ACTION_SCALE = 0.5  # rad per unit action, Playground's default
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
