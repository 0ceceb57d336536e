"""What every quadruped under the velocity-command task shares: the env (:class:`QuadrupedEnv`,
which a robot's module subclasses with its :class:`QuadrupedBody`), the model edits the task
needs (foot and trunk contact sensors, a tracking camera) and the joint-space CPG's presets for
any leg order.

The task itself (reward, observation, command schedule) is
:class:`~cpg_env.robots.quadruped_task.QuadrupedTask`, written for the Go1 first and the same
for every quadruped with hip-thigh-calf legs; a robot changes its settings (home pose, command
ranges, action scale), not its formulas.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import mujoco
import numpy as np
from gymnasium import spaces, utils
from gymnasium.envs.mujoco import MujocoEnv
from numpy.typing import NDArray

from cpg_env.foot_trajectory import GAITS as LEG_GAITS
from cpg_env.foot_trajectory import QUADRUPED_LEGS
from cpg_env.robots.quadruped_task import (
    _N_OBS,
    COMMAND_RANGE,
    HOLD,
    OBSERVATION_STRUCTURE,
    TRACKING_SIGMA,
    QuadrupedSettings,
    QuadrupedTask,
    QuadrupedVectorTask,
    _finite,
)
from cpg_env.robots.task import RobotParts, with_gaits
from cpg_env.stepping import PerStepCommandsMixin

__all__ = [
    "CALF_LAG",
    "QuadrupedBody",
    "QuadrupedEnv",
    "add_contact_sensors",
    "asset_file",
    "add_track_camera",
    "joint_space_cpg",
    "joint_space_gaits",
    "quadruped_parts",
    "thigh_ring",
]

FloatArray = NDArray[np.float64]

CONTROL_DT = 0.02  # s, 50 Hz, every quadruped's env step

# The models' source: MuJoCo Menagerie's robots (and Playground's) in this pinned package, with
# their licences; nothing is downloaded.
ASSETS_PACKAGE = "envpool_assets_mujoco_large"
ASSETS_DISTRIBUTION = "envpool-assets-mujoco-large"
ASSETS_VERSION = "0.4.0"


def asset_file(
    relative: str, robot: str, model: str, install: str, package: str = ASSETS_PACKAGE
) -> Path:
    """The file ``relative`` inside the installed assets ``package``.

    Raises:
        ImportError: one line naming ``install`` (the pip command), if the package or the file
            is missing; ``robot`` and ``model`` (Menagerie's folder) name what needed it.
    """
    found = importlib.util.find_spec(package)
    if found is None or not found.submodule_search_locations:
        raise ImportError(
            f"the {robot} needs {ASSETS_DISTRIBUTION}=={ASSETS_VERSION} (MuJoCo "
            f"Menagerie's {model}), which is not installed: {install}"
        )
    path = Path(next(iter(found.submodule_search_locations))) / relative
    if not path.is_file():
        raise ImportError(
            f"the {robot} model {path} is missing from {package}; expected version "
            f"{ASSETS_VERSION}: {install}"
        )
    return path


@dataclass(frozen=True)
class QuadrupedBody:
    """A quadruped's constants that the shared env reads.

    Attributes:
        name: the robot's name in messages.
        actuators: actuator names, in the model's order (the action's and ``ctrl``'s).
        channels: the joint of each actuator (also the order of ``qpos[7:]``).
        feet: the foot geoms in the task's leg order (front right, front left, rear right, rear
            left: the contact flags, the air times and agents.gait's footfalls).
        trunk: the trunk body (its floor contact terminates the episode).
        leg_names: the legs' names for :meth:`cpg_env.legs.Legs.from_model`, in the foot-space
            CPG's leg order (front right, front left, rear right, rear left).
        leg_layout: the body and foot names' formats for ``Legs.from_model`` (its ``bodies``
            and ``foot``).
        command_range: the task's default ``(low, high)`` per command part.
        action_scale: the task's default rad of servo target per unit action.
        camera_distance: the viewer's distance to the trunk, m.
    """

    name: str
    actuators: tuple[str, ...]
    channels: tuple[str, ...]
    feet: tuple[str, ...]
    trunk: str
    leg_names: tuple[str, ...]
    leg_layout: dict[str, Any]
    command_range: Any = COMMAND_RANGE
    action_scale: float = 0.5
    camera_distance: float = 2.0


def add_contact_sensors(spec: mujoco.MjSpec, feet: Sequence[str], trunk: str) -> None:
    """Sensors the task reads at ``sensordata[:5]``: one floor-contact flag per foot geom, then
    one for the trunk body (any of its geoms) touching the floor."""
    found = int(mujoco.mjtConDataField.mjCONDATA_FOUND)
    for kind, name in (*(("geom", foot) for foot in feet), ("body", trunk)):
        spec.add_sensor(
            name=f"{name}_floor_contact",
            type=mujoco.mjtSensor.mjSENS_CONTACT,
            objtype=mujoco.mjtObj.mjOBJ_GEOM if kind == "geom" else mujoco.mjtObj.mjOBJ_BODY,
            objname=name,
            reftype=mujoco.mjtObj.mjOBJ_GEOM,
            refname="floor",
            intprm=[1 << found, 0, 1],  # data "found", no reduction, one contact
        )


def add_track_camera(spec: mujoco.MjSpec, trunk: str, scale: float = 1.0) -> None:
    """The ``track`` camera that agents.evaluate renders videos from: behind the robot's left
    side, following its centre of mass; ``scale`` its distance (1 for the Go1's size). A model
    with a ``track`` camera of its own (Barkour's) keeps it."""
    if any(camera.name == "track" for camera in spec.cameras):
        return
    spec.body(trunk).add_camera(
        name="track",
        mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM,
        pos=[0.0, -1.6 * scale, 0.7 * scale],
        xyaxes=[1.0, 0.0, 0.0, 0.0, 0.4, 1.0],
    )


# ---------------------------------------------------------------------------- joint-space CPG
# Each calf a quarter cycle ahead of its thigh (its phase minus the lag), so that the foot lifts
# while the thigh swings forward (on the Go1, an open-loop search walked 3.1 m in 5 s with this
# sign, 0.5 m with the opposite); the hip with the thigh.
CALF_LAG = -np.pi / 2


def _leg_index(order: Sequence[str]) -> dict[str, int]:
    known = set(QUADRUPED_LEGS)
    if sorted(order) != sorted(known):
        raise ValueError(f"order must name the legs {QUADRUPED_LEGS} once each, got {order!r}")
    return {leg: i for i, leg in enumerate(order)}


def joint_space_gaits(order: Sequence[str]) -> dict[str, FloatArray]:
    """The joint-space CPG's gait presets (channel phases, rad) of a quadruped whose channels
    are hip, thigh, calf per leg, its legs in ``order`` (names of
    :data:`~cpg_env.foot_trajectory.QUADRUPED_LEGS`: ``("FL", "FR", "RL", "RR")`` for a model
    that lists front left first). The leg patterns are the foot-space layer's
    (:data:`~cpg_env.foot_trajectory.GAITS`), each calf a quarter cycle ahead of its thigh."""
    _leg_index(order)
    out = {}
    for name, pattern in LEG_GAITS.items():
        by_leg = dict(zip(QUADRUPED_LEGS, pattern, strict=True))
        phases = np.repeat(np.array([by_leg[leg] for leg in order], dtype=float), 3)
        phases[2::3] -= CALF_LAG
        out[name] = phases
    return out


def thigh_ring(order: Sequence[str]) -> list[tuple[int, int]]:
    """The joint-space CPG's coupling: thighs in a ring around the body (FR -> FL -> RL -> RR
    -> FR), each leg's hip and calf to its thigh; channels hip, thigh, calf per leg in
    ``order``."""
    index = _leg_index(order)
    ring = [3 * index[leg] + 1 for leg in ("FR", "FL", "RL", "RR")]
    pairs = [(ring[k], ring[(k + 1) % 4]) for k in range(4)]
    thighs = sorted(ring)
    return pairs + [(t, t + k) for t in thighs for k in (-1, 1)]


def joint_space_cpg(
    channels: Sequence[str], order: Sequence[str], home: FloatArray, rest_at_home: bool = False
) -> dict[str, Any]:
    """CPGAction's keywords of a quadruped's joint-space CPG (the Go1's ranges): 12 channels,
    hip, thigh, calf per leg in ``order``, on the robot's own servos, coupled by
    :func:`thigh_ring`; amplitudes up to 0.2, 0.5 and 0.6 rad, 0.5 to 3 Hz, offsets 0.3, 0.5
    and 0.5 rad either side of ``home``; with ``rest_at_home`` the offsets start at home at
    reset (CPGAction's ``rest_offset``), else at 0."""
    span = np.tile([0.3, 0.5, 0.5], 4)  # rad either side of home
    out: dict[str, Any] = {
        "mode": "position",  # the CPG output is each servo's target, the robot's own gains
        "channels": tuple(channels),
        "coupling": thigh_ring(order),
        "amplitude": {"low": 0.0, "high": np.tile([0.2, 0.5, 0.6], 4)},  # rad
        "frequency": {"low": 0.5, "high": 3.0},  # Hz
        "offset": {"low": home - span, "high": home + span},  # rad
        "ctrl_cost_weight": 0.0,  # the task charges torques and energy itself
    }
    if rest_at_home:
        out["rest_offset"] = home
    return out


def quadruped_parts(
    env_class: type[MujocoEnv],
    raw_class: type[MujocoEnv],
    cpg: Mapping[str, Any],
    gaits: Mapping[str, Any],
    open_loop: dict[str, Any],
    foot_open_loop: dict[str, Any],
    foot_kwargs: Mapping[str, Any] | None = None,
) -> RobotParts:
    """A quadruped's :class:`~cpg_env.robots.task.RobotParts`: the shared task, the joint-space
    CPG's defaults ``cpg`` with its gait presets on its coupling (``gait``, ``gaits`` and
    ``gait_interval`` keywords), the open-loop presets of both layers and the foot-space CPG's
    keywords that differ on this robot."""
    coupling = cpg["coupling"]
    return RobotParts(
        env_class,
        raw_class,
        QuadrupedVectorTask,
        with_gaits(cpg, gaits, coupling),
        open_loop,
        preset_keys=("gait", "gaits", "gait_interval"),
        foot_open_loop=foot_open_loop,
        foot_kwargs=dict(foot_kwargs or {}),
        gaits=gaits,
        coupling=coupling,
    )


# ---------------------------------------------------------------------------- env
class QuadrupedEnv(PerStepCommandsMixin, MujocoEnv, utils.EzPickle):
    """A quadruped following a velocity command, actions the servo targets around home; the
    robot's module subclasses it with its :attr:`body` and its model (:meth:`_compiled`). See
    :class:`cpg_env.robots.go1.Go1Env` for the task's action, observation, reward and options.
    """

    metadata = {
        "render_modes": ["human", "rgb_array", "depth_array", "rgbd_tuple"],
        "render_fps": 50,
    }
    body: ClassVar[QuadrupedBody]

    @property
    def foot_geoms(self) -> tuple[str, ...]:
        """The feet's geoms in leg order (agents.gait reads their floor contacts)."""
        return self.body.feet

    @property
    def leg_names(self) -> tuple[str, ...]:
        """The legs for the foot-space CPG (:class:`cpg_env.foot_space.FootSpaceCPG`)."""
        return self.body.leg_names

    @property
    def leg_layout(self) -> dict[str, Any]:
        return dict(self.body.leg_layout)

    def __init__(
        self,
        command: Any = None,
        command_range: Any = None,
        reward_weights: Mapping[str, float] | None = None,
        tracking_sigma: float = TRACKING_SIGMA,
        action_scale: float | None = None,
        reset_noise_scale: float = 0.1,
        command_schedule: str = "episode",
        **kwargs: Any,
    ) -> None:
        """The task's options (:class:`~cpg_env.robots.go1.Go1Env` documents them); None for
        ``command_range`` and ``action_scale`` takes the robot's (:attr:`body`)."""
        utils.EzPickle.__init__(
            self,
            command,
            command_range,
            reward_weights,
            tracking_sigma,
            action_scale,
            reset_noise_scale,
            command_schedule,
            **kwargs,
        )
        body = self.body
        task = (
            command,
            body.command_range if command_range is None else command_range,
            reward_weights,
            tracking_sigma,
            body.action_scale if action_scale is None else action_scale,
            reset_noise_scale,
            command_schedule,
        )
        self._setup(self._model_path(), self.timestep, task, **kwargs)

    #: the physics step the model runs at, s
    timestep: ClassVar[float] = 0.002

    def _model_path(self) -> str:
        """The model file MujocoEnv is given (it compiles :meth:`_compiled` instead)."""
        raise NotImplementedError

    def _compiled(self) -> mujoco.MjModel:
        """A fresh copy of the robot's model, with :func:`add_contact_sensors` applied."""
        raise NotImplementedError

    def _setup(
        self, model_path: str, timestep: float, task: tuple[Any, ...], **kwargs: Any
    ) -> None:
        """MujocoEnv's set-up at 50 Hz control, the model checked, the task built from
        ``task``, :class:`~cpg_env.robots.quadruped_task.QuadrupedSettings`' arguments (command,
        command_range, reward_weights, tracking_sigma, action_scale, reset_noise_scale,
        command_schedule), centred on the model's ``home`` keyframe."""
        kwargs.setdefault(
            "default_camera_config", {"trackbodyid": 1, "distance": self.body.camera_distance}
        )
        frame_skip = round(CONTROL_DT / timestep)
        MujocoEnv.__init__(self, model_path, frame_skip, observation_space=None, **kwargs)
        self._check_model(timestep)
        self.init_qpos = self.model.keyframe("home").qpos.copy()
        command, command_range, weights, sigma, scale, noise, schedule = task
        self.task_settings = QuadrupedSettings.create(
            command,
            command_range,
            weights,
            sigma,
            scale,
            noise,
            dt=frame_skip * timestep,
            command_schedule=schedule,
            home=self.init_qpos[7:].copy(),
        )
        self.task = QuadrupedTask(self.task_settings)
        self._reset_command: FloatArray | None = None
        self.observation_structure = dict(OBSERVATION_STRUCTURE)
        self.observation_space = spaces.Box(-np.inf, np.inf, (_N_OBS,), np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, (self.model.nu,), np.float32)

    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        model = self._compiled()
        # As MujocoEnv does: grow, never shrink, the offscreen framebuffer to the render size.
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        return model, mujoco.MjData(model)

    def _check_model(self, timestep: float) -> None:
        model, body = self.model, self.body
        actuators = tuple(model.actuator(i).name for i in range(model.nu))
        joints = tuple(model.joint(int(j)).name for j in model.actuator_trnid[:, 0])
        if actuators != body.actuators or joints != body.channels or model.opt.timestep != timestep:
            raise ValueError(
                f"the {body.name} model must have actuators {body.actuators} on joints "
                f"{body.channels} at {timestep * 1000:g} ms steps, got {actuators} on {joints} at "
                f"{model.opt.timestep} s"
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
