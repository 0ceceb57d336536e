"""Native vector envs: ``num_envs`` copies of a registered robot stepped as one batch.

``gymnasium.make_vec("cpg_env/Ant-v0", num_envs=N)`` returns a :class:`CPGVectorEnv` (a raw
twin's id a :class:`RawVectorEnv`, a foot-space id a :class:`FootSpaceVectorEnv`): one
:class:`~cpg_env.BatchCPG` computes the commands of every physics step of every env in one call,
a :class:`PhysicsBackend` runs the physics of all envs on a thread pool, and observations,
rewards, terminations and info come from array formulas over the batch (the robot's
:class:`~cpg_env.robots.task.RobotTask`, in its robot's module, named by its registry row). Env
``i`` is the single env of the same id and keywords seeded with ``seed + i``, step for step and
bit for bit in its physics.

The VectorEnv mechanics (seeding, autoreset, reset masks, the time limit, info masks) are
:mod:`cpg_env.vector_base`'s; here are the three kinds of env, each mapping actions to the
commands of every physics step (:mod:`cpg_env.action_map`, the foot-space layer's own formulas).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cpg_env.action_map import force_cost
from cpg_env.cpg import BatchCPG
from cpg_env.gait_command import GaitSchedule
from cpg_env.physics import FloatArray, IntArray, MujocoBatchBackend, PhysicsBackend
from cpg_env.robots import ROBOTS, make_cpg, make_foot, make_raw
from cpg_env.robots.task import RobotTask
from cpg_env.vector_base import RobotVectorEnv, _part, _unknown, pop_num_threads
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
    "pop_num_threads",
]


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
        rest = self.action_map.rest_offset
        self.cpg.reset(np.array(extra), at_rest=True, rows=rows, rest_offset=rest)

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
            direction = self.cpg.delta
            self._inputs[:] = layer.prior_inputs(self._command(), clipped, shifts, direction)
        self.cpg.set_inputs(self._inputs, validate=False)
        # (as the single env's rollout: the phases and amplitudes bit for bit)
        self._states = self.cpg.rollout_states(self.frame_skip).transpose(1, 0, 2)
        if layer.prior is not None:
            self.cpg.wrap_offsets()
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
