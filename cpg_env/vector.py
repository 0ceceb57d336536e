"""Native vector envs: ``num_envs`` copies of a registered robot stepped as one batch.

``gymnasium.make_vec("cpg_env/Ant-v0", num_envs=N)`` returns a :class:`CPGVectorEnv` (a raw
twin's id a :class:`RawVectorEnv`, a foot-space id a :class:`FootSpaceVectorEnv`): one
:class:`~cpg_env.BatchCPG` computes the commands of every physics step of every env in one call,
a :class:`PhysicsBackend` runs the physics of all envs on a thread pool, and observations,
rewards, terminations and info come from array formulas over the batch (the robot's
:class:`~cpg_env.robots.task.RobotTask`, in its robot's module, named by its registry row). Env
``i`` is the single env of the same id and keywords seeded with ``seed + i``, step for step and
bit for bit in its physics.

This module holds the VectorEnv mechanics only (seeding, autoreset, reset masks, the time
limit, info masks): the physics is :mod:`cpg_env.physics`, the map from actions to commands
:mod:`cpg_env.action_map` (and the foot-space layer's own formulas), the formulas the robots'
tasks.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.envs.mujoco import MujocoEnv
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from cpg_env.action_map import force_cost
from cpg_env.cpg import BatchCPG
from cpg_env.gait_command import GaitSchedule
from cpg_env.physics import FloatArray, IntArray, MujocoBatchBackend, PhysicsBackend
from cpg_env.robots import ROBOTS, Robot, make_cpg, make_foot, make_raw
from cpg_env.robots.task import RobotTask
from cpg_env.state import generator_from_text, generator_text
from cpg_env.wrappers import CPGAction

__all__ = [
    "CPGVectorEnv",
    "FootSpaceVectorEnv",
    "MujocoBatchBackend",
    "PhysicsBackend",
    "RawVectorEnv",
    "RobotTask",
    "RobotVectorEnv",
    "make_cpg_vec",
    "make_foot_vec",
    "make_raw_vec",
]


def _part(arrays: dict[str, Any], prefix: str) -> dict[str, Any]:
    return {k[len(prefix) :]: v for k, v in arrays.items() if k.startswith(prefix)}


def _masked(info: dict[str, Any], mask: NDArray[np.bool_]) -> dict[str, Any]:
    """Gymnasium's vector info layout: each key with its ``_key`` mask of the envs it has."""
    out: dict[str, Any] = {}
    for key, value in info.items():
        out[key] = value
        out[f"_{key}"] = mask.copy()
    return out


class RobotVectorEnv(VectorEnv):
    """What the CPG and raw vector envs share: physics, formulas, seeding, time limit, resets.

    Autoreset follows Gymnasium's default, ``AutoresetMode.NEXT_STEP``: the step after an
    env's episode ended resets that env and returns its first observation with reward 0,
    ``terminated`` and ``truncated`` False and the reset's info (its action is ignored).
    ``reset(seed=s)`` seeds env ``i`` with ``s + i``, as ``SyncVectorEnv``; a list gives each
    env its seed. ``options={"reset_mask": mask}`` resets only the envs of a boolean mask.
    Each env draws its reset noise from its own generator, as its single env does, so the
    noise loop runs over the envs being reset (once an episode), never in a plain step.
    """

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        spec: Robot,
        template: gym.Env,
        num_envs: int,
        max_episode_steps: int | None,
        num_threads: int,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)):
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs}")
        robot = template.unwrapped
        if not isinstance(robot, MujocoEnv):
            raise ValueError(f"expected a MuJoCo robot, got {type(robot).__name__}")
        self.num_envs = int(num_envs)
        self.max_episode_steps = max_episode_steps
        self.robot, self.robot_spec = robot, spec
        self.task: RobotTask = spec.task(robot, self.num_envs)
        self.frame_skip = int(robot.frame_skip)
        self.physics: PhysicsBackend = MujocoBatchBackend(
            robot.model,
            self.num_envs,
            self.frame_skip,
            num_threads=num_threads,
            cfrc_ext=self.task.uses_cfrc_ext,
            fields=self.task.fields,
        )
        self.single_observation_space = template.observation_space
        self.single_action_space = template.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        assert isinstance(self.single_action_space, spaces.Box)
        self._action_shape = (self.num_envs, *self.single_action_space.shape)
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self.task.use_generators(self._rngs)
        self._elapsed = np.zeros(self.num_envs, dtype=np.int64)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._before = self.task.position(self.physics)
        self._all = np.arange(self.num_envs)
        #: the batch of CPGs of a CPG env, which sets it (its state is part of state_arrays)
        self.cpg: BatchCPG | None = None

    # ---------------------------------------------------------------- state
    def state_arrays(self) -> dict[str, np.ndarray]:
        """Everything a step changes, as arrays (cpg_env.state: exact resume): the physics,
        the task's state, the CPG's, each env's generator, step count and pending autoreset."""
        arrays = {f"physics.{k}": v for k, v in self.physics.state_arrays().items()}
        arrays.update({f"task.{k}": v for k, v in self.task.state_arrays().items()})
        if self.cpg is not None:
            arrays.update({f"cpg.{k}": v for k, v in self.cpg.state_arrays().items()})
        arrays["rngs"] = np.array([str(generator_text(rng)) for rng in self._rngs])
        arrays["elapsed"] = self._elapsed.copy()
        arrays["autoreset"] = self._autoreset.copy()
        arrays["before"] = np.array(self._before)
        return arrays

    def load_state_arrays(self, arrays: dict[str, Any]) -> None:
        """Put :meth:`state_arrays` of a vector env of the same id, keywords and size back."""
        if np.shape(arrays["elapsed"]) != (self.num_envs,):
            raise ValueError(
                f"vector env state of {np.shape(arrays['elapsed'])} envs, this one has "
                f"{self.num_envs}"
            )
        self.physics.load_state_arrays(_part(arrays, "physics."))
        self.task.load_state_arrays(_part(arrays, "task."))
        if self.cpg is not None:
            self.cpg.load_state_arrays(_part(arrays, "cpg."))
        self._rngs[:] = [generator_from_text(text) for text in arrays["rngs"]]
        self._elapsed[...] = arrays["elapsed"]
        self._autoreset[...] = arrays["autoreset"]
        self._before = np.array(arrays["before"])

    # ---------------------------------------------------------------- checks
    def _check_actions(self, actions: Any) -> np.ndarray:
        """The actions as an array of the batch's shape, finite; else one ValueError."""
        arr = np.asarray(actions)
        if arr.dtype.kind != "f":
            arr = arr.astype(np.float64)
        if arr.shape != self._action_shape:
            raise ValueError(f"actions must have shape {self._action_shape}, got {arr.shape}")
        if not np.isfinite(arr.sum()) and not np.isfinite(arr).all():
            bad = np.argwhere(~np.isfinite(arr))
            raise ValueError(
                f"actions must be finite, got {arr[tuple(bad.T)].tolist()} at (env, index) "
                f"{[tuple(b) for b in bad.tolist()]}"
            )
        return arr

    def _seeds(self, seed: int | Sequence[int | None] | None) -> list[int | None]:
        if seed is None:
            return [None] * self.num_envs
        if isinstance(seed, (int, np.integer)):
            return [int(seed) + i for i in range(self.num_envs)]
        seeds = list(seed)
        if len(seeds) != self.num_envs:
            raise ValueError(f"seed must be an int or {self.num_envs} seeds, got {len(seeds)}")
        return seeds

    def _reset_mask(self, options: dict[str, Any] | None) -> NDArray[np.bool_] | None:
        if options is None or "reset_mask" not in options:
            return None
        mask = options["reset_mask"]
        if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_:
            raise ValueError(f"options['reset_mask'] must be a numpy bool array, got {mask!r}")
        if mask.shape != (self.num_envs,) or not mask.any():
            raise ValueError(
                f"options['reset_mask'] must have shape ({self.num_envs},) and a True value, "
                f"got {mask}"
            )
        return mask

    # ---------------------------------------------------------------- subclass hooks
    def commands(self, actions: np.ndarray) -> FloatArray:
        """Every env's actuator command at every physics step of one env step, ``(N,
        frame_skip, nu)``, from checked ``actions``; a CPG advances its state over the step.
        :meth:`step` calls it once, before the physics (public so that tools can time or
        inspect it)."""
        raise NotImplementedError

    # The hooks below are the subclass's part of a step and a reset.

    def _control_cost(self, actions: np.ndarray, force: FloatArray) -> FloatArray:
        raise NotImplementedError

    def _finish_step(
        self, obs: FloatArray, reward: FloatArray, info: dict[str, Any], force: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """The subclass's part of the observation, reward and info of a step."""
        return obs, reward

    def _draw_extra(self, rng: np.random.Generator) -> FloatArray | None:
        """What a reset draws after the robot's noise (the CPG's phases)."""
        return None

    def _after_task_step(self, info: dict[str, Any], stepping: IntArray | None) -> None:
        """After the task's reward and before the observation of a step (``stepping``: the
        envs that stepped, None for all): a gait command's redraws."""

    def _reset_extra(self, rows: IntArray, extra: list[FloatArray | None]) -> None:
        pass

    def _observation(self, obs: FloatArray) -> FloatArray:
        return obs

    def _extra_reset_info(self, info: dict[str, Any]) -> None:
        pass

    # ---------------------------------------------------------------- reset and step
    def _reset_rows(
        self, rows: IntArray, seeds: Sequence[int | None]
    ) -> tuple[FloatArray, dict[str, Any]]:
        """Reset the envs ``rows``; their observations and reset info, one row each."""
        qpos = np.empty((len(rows), self.task.nq))
        qvel = np.empty((len(rows), self.task.nv))
        extra: list[FloatArray | None] = []
        # One generator per env (its single env's stream); the draws cannot be batched.
        for j, (i, seed) in enumerate(zip(rows.tolist(), seeds, strict=True)):
            rng = self._rngs[i]
            if seed is not None or rng is None:
                rng, _ = seeding.np_random(seed)
                self._rngs[i] = rng
            qpos[j], qvel[j] = self.task.draw_reset(rng)
            extra.append(self._draw_extra(rng))
        self.physics.reset(rows, qpos, qvel)
        self.task.reset_rows(rows)
        self._reset_extra(rows, extra)
        self._elapsed[rows] = 0
        self._autoreset[rows] = False
        self._before[rows] = self.task.position(self.physics)[rows]
        obs = self._observation(self.task.observe(self.physics))[rows]
        info = self.task.reset_info(self.physics)
        self._extra_reset_info(info)
        return obs, {key: value[rows] for key, value in info.items()}

    def reset(
        self,
        *,
        seed: int | list[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[FloatArray, dict[str, Any]]:
        """Reset every env (or those of ``options["reset_mask"]``); env ``i`` gets ``seed + i``."""
        seeds = self._seeds(seed)
        mask = self._reset_mask(options)
        if seed is not None:
            self._np_random, self._np_random_seed = seeding.np_random(seeds[0])
        if mask is None:
            obs, info = self._reset_rows(self._all, seeds)
            return obs, _masked(info, np.ones(self.num_envs, bool))
        rows = np.flatnonzero(mask)
        row_obs, row_info = self._reset_rows(rows, [seeds[i] for i in rows])
        obs = self._observation(self.task.observe(self.physics))
        obs[rows] = row_obs
        masked: dict[str, Any] = {}
        for key, value in row_info.items():
            full = np.zeros((self.num_envs, *value.shape[1:]), value.dtype)
            full[rows] = value
            masked[key], masked[f"_{key}"] = full, mask.copy()
        return obs, masked

    def step(
        self, actions: Any
    ) -> tuple[FloatArray, FloatArray, NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]:
        """Step every env; envs whose episode ended at the last step are reset instead."""
        actions = self._check_actions(actions)
        resetting = self._autoreset.copy()
        stepping = np.flatnonzero(~resetting) if resetting.any() else None
        ctrl = self.commands(actions)
        if stepping is None:
            force = self.physics.step(None, ctrl)
        else:
            force = np.zeros((self.num_envs, *ctrl.shape[1:]))
            if stepping.size:
                force[stepping] = self.physics.step(stepping, ctrl[stepping])
        ctrl_cost = self._control_cost(actions, force)
        self.task.applied(ctrl, force)
        self.task.stepping(stepping)
        reward, terminated, info = self.task.step_values(self.physics, self._before, ctrl_cost)
        self._after_task_step(info, stepping)
        obs = self._observation(self.task.observe(self.physics))
        obs, reward = self._finish_step(obs, reward, info, force)
        info["actuator_velocity"] = self.physics.actuator_velocity.copy()
        self._before = self.task.position(self.physics)
        self._elapsed += 1
        limit = self.max_episode_steps
        truncated = self._elapsed >= limit if limit is not None else np.zeros_like(terminated)
        if stepping is None:
            self._autoreset = terminated | truncated
            return obs, reward, terminated, truncated, _masked(info, np.ones(self.num_envs, bool))
        return self._step_with_resets(obs, reward, terminated, truncated, info, resetting)

    def _step_with_resets(
        self,
        obs: FloatArray,
        reward: FloatArray,
        terminated: NDArray[np.bool_],
        truncated: NDArray[np.bool_],
        info: dict[str, Any],
        resetting: NDArray[np.bool_],
    ) -> tuple[FloatArray, FloatArray, NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]:
        """A step in which some envs reset (``resetting``): their rows take the reset's."""
        rows = np.flatnonzero(resetting)
        row_obs, row_info = self._reset_rows(rows, [None] * len(rows))
        obs[rows] = row_obs
        reward = np.asarray(reward, dtype=np.float64)
        reward[rows] = 0.0
        terminated[rows] = False
        truncated[rows] = False
        self._autoreset = terminated | truncated
        out: dict[str, Any] = {}
        for key, value in info.items():
            value = np.array(value)
            mask = ~resetting
            if key in row_info:
                value[rows] = row_info[key]
                mask = np.ones(self.num_envs, bool)
            else:
                value[rows] = 0
            out[key], out[f"_{key}"] = value, mask
        for key, value in row_info.items():
            if key not in info:
                full = np.zeros((self.num_envs, *value.shape[1:]), value.dtype)
                full[rows] = value
                out[key], out[f"_{key}"] = full, resetting.copy()
        return obs, reward, terminated, truncated, out


class RawVectorEnv(RobotVectorEnv):
    """A raw twin as a native vector env: actions are motor commands held over the env step.

    Each env equals ``gymnasium.make(raw_id)`` (seeded ``seed + i``): the same physics bit for
    bit, the control cost on the action as given (``float32`` actions give a ``float32``
    cost, as the single env's), ``info["actuator_force"]`` and
    ``info["actuator_velocity"]`` ``(N, frame_skip, nu)``.

    Example:
        >>> import gymnasium as gym, cpg_env
        >>> envs = gym.make_vec("cpg_env/SwimmerRaw-v0", num_envs=3)
        >>> obs, info = envs.reset(seed=0)
        >>> obs.shape, envs.single_observation_space.shape
        ((3, 8), (8,))
        >>> obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
        >>> info["actuator_force"].shape
        (3, 4, 2)
    """

    def __init__(
        self, num_envs: int, robot: str, max_episode_steps: int | None = None, **kwargs: Any
    ) -> None:
        num_threads = pop_num_threads(kwargs)
        spec = ROBOTS[robot] if robot in ROBOTS else _unknown(robot)
        template = make_raw(robot, **kwargs)
        super().__init__(spec, template, num_envs, max_episode_steps, num_threads)
        self._force_per_step = bool(getattr(self.robot, "force_per_physics_step", False))

    def commands(self, actions: np.ndarray) -> FloatArray:
        ctrl = self.task.ctrl_of_action(actions)
        return np.broadcast_to(ctrl[:, None, :], (self.num_envs, self.frame_skip, ctrl.shape[1]))

    def _control_cost(self, actions: np.ndarray, force: FloatArray) -> FloatArray:
        return self.task.raw_control_cost(actions)

    def _finish_step(
        self, obs: FloatArray, reward: FloatArray, info: dict[str, Any], force: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        if self._force_per_step:  # servos: as ServoForceInfoMixin reports it
            info["actuator_force"] = force.copy()
        else:  # the last physics step's force, repeated, as ActuatorForceInfoMixin reports it
            info["actuator_force"] = np.repeat(force[:, -1:], self.frame_skip, axis=1)
        return obs, reward


class CPGVectorEnv(RobotVectorEnv):
    """A CPG robot as a native vector env: one :class:`~cpg_env.BatchCPG` for all envs.

    Takes the keywords of ``gymnasium.make`` of the same id (the robot's and the CPG's), plus
    ``num_threads`` (physics threads; 0, the default, uses every core). Env ``i`` equals
    ``gymnasium.make(id, **kwargs)`` reset with ``seed + i``: commands and physics bit for bit
    (the CPG runs with ``exact=True``), observations, rewards and info to rounding.

    Example:
        >>> import gymnasium as gym, cpg_env
        >>> envs = gym.make_vec("cpg_env/Swimmer-v0", num_envs=4)
        >>> type(envs).__name__, envs.metadata["autoreset_mode"].name
        ('CPGVectorEnv', 'NEXT_STEP')
        >>> obs, info = envs.reset(seed=0)
        >>> obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
        >>> obs.shape, reward.shape, info["cpg_output"].shape
        ((4, 20), (4,), (4, 4, 2))
    """

    cpg: BatchCPG

    def __init__(
        self, num_envs: int, robot: str, max_episode_steps: int | None = None, **kwargs: Any
    ) -> None:
        num_threads = pop_num_threads(kwargs)
        spec = ROBOTS[robot] if robot in ROBOTS else _unknown(robot)
        template = make_cpg(robot, **kwargs)
        super().__init__(spec, template, num_envs, max_episode_steps, num_threads)
        assert isinstance(template, CPGAction)
        self._setup_cpg(template)

    def _setup_cpg(self, layer: CPGAction) -> None:
        """The single env's CPG settings and input map, for a batch (all precomputed)."""
        single = layer.cpg
        self.n_channels = n = layer.n_channels
        self.cpg = BatchCPG.like(single, self.num_envs, exact=True)
        # The single env's own map, not a copy of it, so that the two cannot drift.
        self.action_map = layer.action_map
        self._ctrl_weight = layer.ctrl_cost_weight
        self._cpg_output: FloatArray = np.zeros((self.num_envs, self.frame_skip, n))
        u0 = self.action_map.u0
        self.cpg.set_inputs(np.broadcast_to(u0, (self.num_envs, u0.size)))
        #: each env's gait command (None without the layer's ``gaits``)
        self.gait_schedule: GaitSchedule | None = None
        if layer.gait_schedule is not None:
            self.gait_schedule = layer.gait_schedule.resized(self.num_envs)
        self._gait_pending: list[tuple[int, int]] = []
        self._dp = single.input_slices["dp"]

    def commands(self, actions: np.ndarray) -> FloatArray:
        u = self.action_map.inputs(actions.astype(np.float64, copy=False))
        if self.gait_schedule is not None:  # each env's live gait (the single env's u0)
            u[:, self._dp] = self.gait_schedule.shifts
        self.cpg.set_inputs(u, validate=False)
        x = self.cpg.rollout(self.frame_skip).transpose(1, 0, 2)  # (N, k, n)
        self._cpg_output = x
        return np.ascontiguousarray(self.action_map.commands(x))

    def _control_cost(self, actions: np.ndarray, force: FloatArray) -> FloatArray:
        # The robot charges no control cost (it is stepped with a zero action); the CPG layer
        # charges the applied forces, mean over physics steps.
        return np.zeros(self.num_envs)

    def _finish_step(
        self, obs: FloatArray, reward: FloatArray, info: dict[str, Any], force: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        ctrl_cost = force_cost(self._ctrl_weight, force)
        info["reward_ctrl"] = -ctrl_cost
        info["actuator_force"] = force.copy()
        info["cpg_output"] = np.ascontiguousarray(self._cpg_output)
        info["cpg_state"] = self._state
        return obs, reward - ctrl_cost

    def _draw_extra(self, rng: np.random.Generator) -> FloatArray | None:
        if self.gait_schedule is not None:  # the gait first, as the single env draws
            self._gait_pending.append(self.gait_schedule.draw_reset(rng))
        return self.action_map.draw_phase(rng)

    def _reset_extra(self, rows: IntArray, extra: list[FloatArray | None]) -> None:
        if self.gait_schedule is not None:
            drawn = np.array(self._gait_pending, dtype=np.int64).reshape(-1, 2)
            self._gait_pending.clear()
            self.gait_schedule.reset(rows, drawn[:, 0], drawn[:, 1])
        self.cpg.reset(np.array(extra), at_rest=True, rows=rows)

    def _after_task_step(self, info: dict[str, Any], stepping: IntArray | None) -> None:
        if self.gait_schedule is not None:
            info["gait"] = self.gait_schedule.index.copy()  # the gait this step ran
            self.gait_schedule.tick(self._rngs, stepping)

    def _observation(self, obs: FloatArray) -> FloatArray:
        state = self._state = self.cpg.state
        if self.gait_schedule is None:
            return np.concatenate([obs, self.action_map.features(state)], axis=1)
        parts = [obs, self.action_map.features(state), self.gait_schedule.one_hot()]
        return np.concatenate(parts, axis=1)

    def _extra_reset_info(self, info: dict[str, Any]) -> None:
        info["cpg_state"] = self._state
        if self.gait_schedule is not None:
            info["gait"] = self.gait_schedule.index.copy()

    def state_arrays(self) -> dict[str, np.ndarray]:
        arrays = super().state_arrays()
        if self.gait_schedule is not None:
            arrays.update({f"gait.{k}": v for k, v in self.gait_schedule.state_arrays().items()})
        return arrays

    def load_state_arrays(self, arrays: dict[str, Any]) -> None:
        super().load_state_arrays(arrays)
        if self.gait_schedule is not None:
            self.gait_schedule.load_state_arrays(_part(arrays, "gait."))


class FootSpaceVectorEnv(RobotVectorEnv):
    """A foot-space id (``cpg_env/Go1Foot-v0``, :mod:`cpg_env.foot_space`) as a native vector
    env: one
    :class:`~cpg_env.BatchCPG` of one oscillator per leg per env, the foot trajectories and the
    legs' IK of every physics step of every env in one array expression each, the robot's
    physics on the batched backend.

    Env ``i`` equals ``gymnasium.make(id, **kwargs)`` reset with ``seed + i``: servo targets
    and physics bit for bit, observations, rewards and info to rounding. Takes the keywords of
    that id plus ``num_threads`` (physics threads; 0: every core).

    Example:
        >>> import gymnasium as gym, cpg_env
        >>> envs = gym.make_vec("cpg_env/Go1Foot-v0", num_envs=3)
        >>> obs, info = envs.reset(seed=0)
        >>> obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
        >>> obs.shape, info["foot_target"].shape
        ((3, 68), (3, 10, 4, 3))
    """

    cpg: BatchCPG

    def __init__(
        self, num_envs: int, robot: str, max_episode_steps: int | None = None, **kwargs: Any
    ) -> None:
        num_threads = pop_num_threads(kwargs)
        layer = make_foot(robot, **kwargs)
        super().__init__(ROBOTS[robot], layer, num_envs, max_episode_steps, num_threads)
        self.layer = layer
        single = layer.cpg
        self.cpg = BatchCPG.like(single, self.num_envs, exact=True)
        #: each env's gait command (None without the layer's ``gaits``)
        self.gait_schedule: GaitSchedule | None = None
        if layer.gait_schedule is not None:
            self.gait_schedule = layer.gait_schedule.resized(self.num_envs)
        self._gait_pending: list[tuple[int, int]] = []
        self._dp = single.input_slices["dp"]
        self._inputs = np.broadcast_to(layer.u_reset, (self.num_envs, layer.u0.size)).copy()
        self.cpg.set_inputs(self._inputs)
        self._states = np.zeros((self.num_envs, self.frame_skip, 5 * single.n))
        self._ctrl = np.zeros((self.num_envs, self.frame_skip, self.robot.model.nu))
        self._targets = np.zeros((self.num_envs, self.frame_skip, single.n, 3))
        self._projected = np.zeros(self.num_envs, dtype=np.int64)

    def commands(self, actions: np.ndarray) -> FloatArray:
        layer = self.layer
        clipped = np.minimum(np.maximum(actions.astype(np.float64, copy=False), -1.0), 1.0)
        gaits = self.gait_schedule
        if layer.prior is None:
            self._inputs[:] = layer.u0 + clipped @ layer.U
            if gaits is not None:
                self._inputs[:, self._dp] = gaits.shifts
        else:
            shifts = None if gaits is None else gaits.shifts
            self._inputs[:] = layer.prior_inputs(self._command(), clipped, shifts)
        self.cpg.set_inputs(self._inputs, validate=False)
        # (as the single env's rollout: the phases and amplitudes bit for bit)
        self._states = self.cpg.rollout_states(self.frame_skip).transpose(1, 0, 2)
        self._targets = layer.foot_targets(self._states)
        q, projected = layer.legs.ik(self._targets)
        self._ctrl[:, :, layer.servos] = q.reshape(self.num_envs, self.frame_skip, -1)
        if layer.residual_scale is not None:
            self._ctrl[:, :, layer.servos] += layer.residual_scale * clipped[:, None, :]
        self._projected = projected.sum(axis=(1, 2))
        return self._ctrl

    def _command(self) -> FloatArray:
        command: FloatArray = self.task.command  # type: ignore[attr-defined]
        return command

    def _control_cost(self, actions: np.ndarray, force: FloatArray) -> FloatArray:
        return np.zeros(self.num_envs)  # the Go1's task charges the applied torques itself

    def _finish_step(
        self, obs: FloatArray, reward: FloatArray, info: dict[str, Any], force: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        info["ik_projected"] = self._projected.copy()
        info["foot_target"] = self._targets
        info["actuator_force"] = force.copy()
        info["cpg_state"] = self.layer.cpg_info(self._states[:, -1])
        return obs, reward

    def _draw_extra(self, rng: np.random.Generator) -> FloatArray | None:
        if self.gait_schedule is None:
            return self.layer.draw_phase(rng)
        index, interval = self.gait_schedule.draw_reset(rng)
        self._gait_pending.append((index, interval))
        return self.layer.draw_phase(rng, index)

    def _reset_extra(self, rows: Any, extra: list[FloatArray | None]) -> None:
        gaits = self.gait_schedule
        shifts = None
        if gaits is not None:
            drawn = np.array(self._gait_pending, dtype=np.int64).reshape(-1, 2)
            self._gait_pending.clear()
            gaits.reset(rows, drawn[:, 0], drawn[:, 1])
            shifts = gaits.shifts[rows]
        if self.layer.prior is None and shifts is None:
            self._inputs[rows] = self.layer.u_reset
        else:
            self._inputs[rows] = self.layer.reset_inputs(self._command()[rows], shifts)
        self.cpg.set_inputs(self._inputs, validate=False)
        self.cpg.reset(np.array(extra), rows=rows)

    def _after_task_step(self, info: dict[str, Any], stepping: IntArray | None) -> None:
        if self.gait_schedule is not None:
            info["gait"] = self.gait_schedule.index.copy()  # the gait this step ran
            self.gait_schedule.tick(self._rngs, stepping)

    def _observation(self, obs: FloatArray) -> FloatArray:
        if self.gait_schedule is None:
            return np.concatenate([obs, self.layer.features(self.cpg.state)], axis=1)
        parts = [obs, self.layer.features(self.cpg.state), self.gait_schedule.one_hot()]
        return np.concatenate(parts, axis=1)

    def _extra_reset_info(self, info: dict[str, Any]) -> None:
        info["cpg_state"] = self.layer.cpg_info(self.cpg.state)
        if self.gait_schedule is not None:
            info["gait"] = self.gait_schedule.index.copy()

    def state_arrays(self) -> dict[str, np.ndarray]:
        arrays = {**super().state_arrays(), "inputs": self._inputs.copy()}
        if self.gait_schedule is not None:
            arrays.update({f"gait.{k}": v for k, v in self.gait_schedule.state_arrays().items()})
        return arrays

    def load_state_arrays(self, arrays: dict[str, Any]) -> None:
        super().load_state_arrays(arrays)
        self._inputs[...] = arrays["inputs"]
        if self.gait_schedule is not None:
            self.gait_schedule.load_state_arrays(_part(arrays, "gait."))


def pop_num_threads(kwargs: dict[str, Any]) -> int:
    """Take ``num_threads`` (physics threads, 0: every core; checked) out of a vector env's
    keywords; refuse ``render_mode`` (the native vector env does not render)."""
    value = kwargs.pop("num_threads", 0)
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ValueError(f"num_threads must be an integer >= 0 (0: every core), got {value!r}")
    if kwargs.get("render_mode") is not None:
        raise ValueError(
            f"the native vector env does not render, got render_mode={kwargs['render_mode']!r}; "
            "use gymnasium.make_vec(..., vectorization_mode='sync') to render"
        )
    return int(value)


def _unknown(robot: str) -> Robot:
    raise ValueError(f"robot must be one of {sorted(ROBOTS)}, got {robot!r}")


def make_cpg_vec(num_envs: int = 1, **kwargs: Any) -> CPGVectorEnv:
    """``vector_entry_point`` of the CPG ids (``robot`` comes from the registry's kwargs)."""
    return CPGVectorEnv(num_envs, **kwargs)


def make_raw_vec(num_envs: int = 1, **kwargs: Any) -> RawVectorEnv:
    """``vector_entry_point`` of the raw twins."""
    return RawVectorEnv(num_envs, **kwargs)


def make_foot_vec(num_envs: int = 1, **kwargs: Any) -> FootSpaceVectorEnv:
    """``vector_entry_point`` of the foot-space ids (``robot`` comes from the registry's
    kwargs)."""
    return FootSpaceVectorEnv(num_envs, **kwargs)
