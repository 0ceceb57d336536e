"""The mechanics of the native vector envs (:mod:`cpg_env.vector`): :class:`RobotVectorEnv`,
the base of the raw, CPG and foot-space vector envs, with seeding, autoreset, reset masks, the
time limit and info masks; the physics is :mod:`cpg_env.physics`, the formulas the robots'
tasks (:class:`~cpg_env.robots.task.RobotTask`).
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

from cpg_env.cpg import BatchCPG
from cpg_env.physics import FloatArray, IntArray, MujocoBatchBackend, PhysicsBackend
from cpg_env.robots import ROBOTS, Robot
from cpg_env.robots.task import RobotTask
from cpg_env.state import generator_from_text, generator_text

__all__ = ["RobotVectorEnv", "pop_num_threads"]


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
