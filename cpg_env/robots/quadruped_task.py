"""The quadrupeds' velocity-command task, written once for a batch of envs: its settings, its
constants (MuJoCo Playground's Go1 joystick terms, weights and command schedule), the formulas
(:class:`QuadrupedTask`, written for the Go1 first; the single env is a batch of one) and
their wrapper for the native vector env (:class:`QuadrupedVectorTask`). No model here: the
shared env is :mod:`cpg_env.robots.quadruped`; :mod:`cpg_env.robots.go1` (which re-exports all
of this) and :mod:`cpg_env.robots.spot` have the robots, their envs and their CPG presets. A
robot changes the task's settings (home, command ranges, action scale), not its formulas.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np
from gymnasium.envs.mujoco import MujocoEnv
from numpy.typing import NDArray

from cpg_env.physics import PhysicsBackend
from cpg_env.robots.task import RobotTask

__all__ = [
    "COMMAND_RANGE",
    "HOLD",
    "HOME",
    "OBSERVATION_STRUCTURE",
    "REWARD_WEIGHTS",
    "QuadrupedSettings",
    "QuadrupedTask",
    "QuadrupedVectorTask",
    "gravity_in_trunk",
    "to_trunk",
    "to_world",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

HOME = np.tile([0.0, 0.9, -1.8], 4)  # rad, Menagerie's "home" keyframe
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


# ---------------------------------------------------------------------------- task
@dataclass(frozen=True)
class QuadrupedSettings:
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
    ) -> QuadrupedSettings:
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


class QuadrupedTask:
    """The command-following task for ``num_envs`` Go1s: state, observation and reward.

    The state per env is the command, the last action (the servo targets of the last physics
    step as an action), each foot's air time and its last contact, and the env steps left until
    the command is redrawn (:data:`HOLD` when it is held). Every formula is an array operation
    over the batch; the single env calls them with ``num_envs = 1``. Redraws (the
    ``"playground"`` schedule) take each env's own generator, ``rngs[i]``, set by the env.
    """

    STATE = ("command", "last_action", "air_time", "last_contact", "next_command")

    def __init__(self, settings: QuadrupedSettings, num_envs: int = 1) -> None:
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


class QuadrupedVectorTask(RobotTask):
    """:class:`QuadrupedTask` as the native vector env's task: the formulas the single env calls,
    run on the batch's arrays."""

    reset_keys = ("command",)

    def __init__(self, robot: MujocoEnv, num_envs: int = 1) -> None:
        super().__init__(robot, num_envs)
        self.init_qpos = robot.init_qpos.copy()
        settings: QuadrupedSettings = robot.task_settings  # type: ignore[attr-defined]
        self.formulas = QuadrupedTask(settings, num_envs)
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
