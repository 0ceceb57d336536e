"""The Gymnasium layer: a wrapper that lets a policy drive a MuJoCo robot through a CPG.

The policy sets CPG targets (amplitudes, frequency, phase shifts, offsets) once per env step;
the CPG advances at every MuJoCo substep, so each ``mj_step`` gets its own smooth command.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.envs.mujoco import MujocoEnv

from cpg_env.action_map import (
    MODES,
    PARAMETERS,
    ActionBlock,
    ActionMap,
    actuator_kinds,
    channel_actuators,
    force_cost,
)
from cpg_env.cpg import CPG
from cpg_env.gait_command import HOLD, GaitSchedule, held_gait, start_episode
from cpg_env.stepping import drive

__all__ = [
    "CPG_KWARGS",
    "MODES",
    "PARAMETERS",
    "ActionBlock",
    "ActionMap",
    "CPGAction",
    "actuator_kinds",
]


def _cpg_layer(env: gym.Env) -> gym.Env | None:
    while isinstance(env, gym.Wrapper):
        if isinstance(env, CPGAction):
            return env
        env = env.env
    return None


class CPGAction(gym.Wrapper, gym.utils.EzPickle):
    """Replace a MuJoCo robot's torque actions by the targets of a CPG, one channel per actuator.

    Each of the four CPG inputs is either **learned**, given as ``{"low": lo, "high": hi}``
    (the policy's action in ``[-1, 1]`` maps affinely onto ``[lo, hi]``), or **fixed**, given
    as a number or one value per element. The action is ``Box(-1, 1, (k,), float32)`` laid out
    as ``[amplitudes (n) | frequency (1, or n) | phase shifts (m) | offsets (n)]``, each block
    present only when learned (:attr:`action_layout` lists the blocks).

    Output modes:

    * ``"position"``: the CPG output is a joint-angle target in rad. Every motor becomes a
      PD servo, ``torque = clip(kp (target - q) - kd q', gear * ctrlrange)``, which MuJoCo
      evaluates at every physics step (the motor's gain and bias parameters are set so; the
      torque limit is the motor's own). A robot's own position servos (MuJoCo ``position``
      actuators, or ``general`` ones with the same affine bias) get the target as their
      ``ctrl`` at every physics step and keep their gains and force limits; ``kp`` and ``kd``,
      if given, replace their gains.
    * ``"torque"``: the CPG output, nominally in ``[-1, 1]``, is scaled into the actuator's
      ``ctrlrange`` (``ctrl = mid + half_width * x``, clipped); motors only.

    Reward: the robot's own step is called with a zero action, so it charges no control cost,
    and the wrapper charges ``ctrl_cost_weight * mean over substeps of sum(force ** 2)`` on the
    actuator forces actually applied (in the units of the raw action), so a CPG robot and its
    raw twin pay for the same thing. ``info["reward_ctrl"]`` is replaced accordingly.

    Observation: the robot's observation followed by the CPG state, ``sin(phi)``,
    ``cos(phi)``, and amplitudes, offsets and their rates divided by their largest values;
    :attr:`observation_structure` gives the size of each part, in order.

    info: the robot's, plus ``actuator_force`` and ``actuator_velocity`` (the actuator forces
    applied at each physics step and the actuator velocities after it, ``(frame_skip, nu)`` in
    actuator order, the force in the raw action's unit; the raw twins report the same keys),
    ``cpg_output`` (the CPG output at each physics step, channel order)
    and ``cpg_state`` (``[phi | r | delta | r' | delta']``).

    Requirements on ``env``: a Gymnasium ``MujocoEnv`` whose ``step`` drives the physics through
    ``do_simulation`` (all of Gymnasium's MuJoCo envs do), whose actuators are motors
    (``gaintype`` fixed, no bias) or position servos on hinge joints (:func:`actuator_kinds`;
    any other actuator is refused by name), and whose reward charges its control cost on
    the action (v5 ``ctrl_cost_weight``; pass ``ctrl_cost_weight`` for other envs). The wrapper
    takes the physics stepping over (it replaces ``do_simulation`` on the unwrapped env) and, in
    position mode, changes the actuators of the env's own model into servos.

    Args:
        env: the robot.
        channels: joint names in channel order (default: actuator order); channel i drives the
            actuator of ``channels[i]``.
        mode: ``"position"`` or ``"torque"``.
        amplitude: per channel; rad in position mode, fraction of the half ctrlrange in torque
            mode.
        frequency: Hz; shared by all channels unless ``per_channel_frequency``.
        phase_shift: rad, one per coupled pair (``phi_i - phi_j``).
        offset: per channel, same unit as ``amplitude``.
        coupling: ``"chain"`` or a list of ``(i, j)`` channel pairs.
        mu, a, b: phase, amplitude and offset convergence rates in 1/s (``b`` defaults to
            ``a``). At ``a = 10`` a new amplitude is 90 % reached in 0.8 s; faster rates follow
            the policy sooner but turn its changes into sharper commands.
        kp, kd: PD gains per channel (N m / rad and N m s / rad), position mode; needed for
            motors, optional for servos (default: the servo's own).
        init_phase: ``"random"`` (uniform in [0, 2 pi) from the env's ``np_random``) or fixed
            phases in rad.
        rest_offset: where each channel's offset state starts at reset (one value or one per
            channel, the outputs' unit); None starts it at 0, so that the outputs ramp up from 0
            to the offset targets. In position mode, the robot's standing pose keeps the first
            servo targets where the robot stands (Spot: without it, the targets drop from home
            to straight legs at reset and its 500 N m/rad servos throw it up).
        ctrl_cost_weight: weight of the control cost; default the env's ``_ctrl_cost_weight``.
        gait_command: the gait as part of the command, made by the robot's ``gaits`` keyword
            (:func:`cpg_env.robots.task.with_gaits`): ``gaits`` (names), ``patterns`` (each
            one's channel phases), ``interval`` (mean s between redraws, or None) and ``gait``
            (the one in force until the first reset). Its one-hot ends the observation; see
            :meth:`set_gait`.

    Example:
        >>> import gymnasium as gym
        >>> env = gym.make("Swimmer-v5")   # keep gym.make's wrappers: the 1000-step limit
        >>> env = CPGAction(env, amplitude={"low": 0, "high": 1},
        ...                 frequency={"low": 0.2, "high": 1.0}, phase_shift=1.0, offset=0.0,
        ...                 kp=20.0, kd=2.0)
        >>> env.action_space
        Box(-1.0, 1.0, (3,), float32)
        >>> [block.name for block in env.action_layout]
        ['amplitude', 'frequency']
        >>> obs, info = env.reset(seed=0)
        >>> obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        >>> info["actuator_force"].shape   # (frame_skip, n_actuators): one per mj_step
        (4, 2)
    """

    def __init__(
        self,
        env: gym.Env,
        *,
        channels: Sequence[str] | None = None,
        mode: str = "position",
        amplitude: Any = None,
        frequency: Any = None,
        phase_shift: Any = 0.0,
        offset: Any = 0.0,
        per_channel_frequency: bool = False,
        coupling: Any = "chain",
        mu: float = 2.0,
        a: float = 10.0,
        b: float | None = None,
        kp: Any = None,
        kd: Any = None,
        init_phase: Any = "random",
        rest_offset: Any = None,
        ctrl_cost_weight: float | None = None,
        gait_command: Mapping[str, Any] | None = None,
    ) -> None:
        # Pickles as its constructor call (Gymnasium's MuJoCo envs do the same): a copy is a
        # fresh env with the same settings, its model converted again.
        settings = {k: v for k, v in locals().items() if k in CPG_KWARGS}
        gym.utils.EzPickle.__init__(
            self, env, ctrl_cost_weight=ctrl_cost_weight, gait_command=gait_command, **settings
        )
        super().__init__(env)
        robot = self._check_robot(env, mode, amplitude, frequency)
        self.mode = mode
        model = robot.model
        self._model, self._data = model, robot.data
        self._frame_skip = int(robot.frame_skip)
        actuators = channel_actuators(model, channels)
        self.ctrl_cost_weight = self._ctrl_cost_weight(robot, ctrl_cost_weight)
        self.cpg = CPG(
            len(actuators), R=0.0, omega=0.0, mu=mu, a=a, b=b, dt=float(model.opt.timestep),
            coupling=coupling,
        )  # fmt: skip
        #: the map from actions to CPG inputs and from CPG outputs to ``ctrl`` (which, in
        #: position mode, has turned the model's motors into servos)
        self.action_map = amap = ActionMap(
            model, self.cpg, actuators, mode=mode, amplitude=amplitude, frequency=frequency,
            phase_shift=phase_shift, offset=offset, per_channel_frequency=per_channel_frequency,
            kp=kp, kd=kd, init_phase=init_phase, rest_offset=rest_offset,
        )  # fmt: skip
        self.actuators, self.channels = amap.actuators, amap.channels
        self.n_channels = amap.n_channels
        #: per channel: "motor" or "servo" (a position servo of the model, see actuator_kinds)
        self.actuator_kinds = amap.actuator_kinds
        self.action_layout: tuple[ActionBlock, ...] = amap.layout
        if mode == "position":
            self.kp, self.kd = amap.kp, amap.kd
        self.action_space = spaces.Box(-1.0, 1.0, (amap.U.shape[0],), np.float32)
        #: the gait command's schedule (None without ``gaits``), and its live gait's name
        self.gait_schedule: GaitSchedule | None = None
        self.gait: str | None = None
        if gait_command is not None:
            self._build_gait_command(gait_command, float(robot.dt))
        self._build_observation(env.observation_space)
        self._take_over_robot(robot)

    # ------------------------------------------------------------------ set-up
    @staticmethod
    def _check_robot(env: gym.Env, mode: str, amplitude: Any, frequency: Any) -> MujocoEnv:
        robot = env.unwrapped
        if not isinstance(robot, MujocoEnv):
            raise ValueError(f"env must be a Gymnasium MujocoEnv, got {type(robot).__name__}")
        if _cpg_layer(env) is not None:
            raise ValueError(
                "env is already under CPG control (it contains a CPGAction); wrap the robot "
                "itself, e.g. its raw twin cpg_env/<Robot>Raw-v0"
            )
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        if amplitude is None or frequency is None:
            raise ValueError("amplitude and frequency must be given (a value or {low, high})")
        return robot

    @staticmethod
    def _ctrl_cost_weight(robot: MujocoEnv, weight: float | None) -> float:
        if weight is None:
            weight = getattr(robot, "_ctrl_cost_weight", None)
            if weight is None:
                raise ValueError(
                    f"{type(robot).__name__} has no _ctrl_cost_weight: pass ctrl_cost_weight"
                )
        return float(weight)

    def _build_observation(self, base: spaces.Space) -> None:
        """The robot's observation, then the CPG features (see :attr:`observation_structure`)."""
        if not isinstance(base, spaces.Box) or len(base.shape) != 1:
            raise ValueError(f"the robot's observation space must be a 1-d Box, got {base}")
        n = self.n_channels
        feat_low = np.concatenate([-np.ones(2 * n), np.full(4 * n, -np.inf)])
        self.observation_space = spaces.Box(
            np.concatenate([np.broadcast_to(base.low, base.shape), feat_low]),
            np.concatenate([np.broadcast_to(base.high, base.shape), -feat_low]),
            dtype=np.float64,
        )
        self.observation_structure = {
            "robot": int(base.shape[0]),
            "sin_phase": n,
            "cos_phase": n,
            "amplitude": n,
            "offset": n,
            "amplitude_rate": n,
            "offset_rate": n,
        }
        if self.gait_schedule is not None:
            g = len(self.gait_schedule.gaits)
            self.observation_space = spaces.Box(
                np.concatenate([self.observation_space.low, np.zeros(g)]),
                np.concatenate([self.observation_space.high, np.ones(g)]),
                dtype=np.float64,
            )
            self.observation_structure["gait_command"] = g

    def _build_gait_command(self, spec: Mapping[str, Any], control_dt: float) -> None:
        if any(block.name == "phase_shift" for block in self.action_layout):
            raise ValueError(
                "gaits (the gait as part of the command) needs fixed phase shifts (a gait), "
                "not learned ones"
            )
        pairs = [tuple(int(i) for i in p) for p in self.cpg.pairs]
        schedule = GaitSchedule(
            spec["gaits"], spec["patterns"], pairs, spec.get("interval"), control_dt,
            nearest=False,  # the shifts as given: a coupling's cycles must sum to zero
        )  # fmt: skip
        schedule.reset([0], [schedule.position(spec["gait"])], [HOLD])  # until the first reset
        self.gait_schedule = schedule
        self._follow_schedule()

    def _follow_schedule(self) -> None:
        """Run the gait command's live gait: its name and target phase shifts."""
        schedule = self.gait_schedule
        assert schedule is not None
        self.gait = schedule.gaits[schedule.index[0]]
        self.action_map.u0[self.cpg.input_slices["dp"]] = schedule.shifts[0]

    def _take_over_robot(self, robot: MujocoEnv) -> None:
        """Make the CPG drive the robot's physics: Gymnasium holds one ``ctrl`` over all
        ``frame_skip`` physics steps, while the CPG gives each physics step its own command
        (:func:`cpg_env.stepping.drive`: a registered robot plays them in Gymnasium's stepping
        hook). The robot's own ``step`` then computes observation, reward and termination as
        it always does.
        """
        model = robot.model
        self._zero_action = np.zeros(model.nu)
        self._commands = np.zeros((self._frame_skip, model.nu))
        self._forces = np.zeros((self._frame_skip, model.nu))
        self._velocities = np.zeros((self._frame_skip, model.nu))
        drive(robot, self._commands, self._forces, self._velocities)

    def action_for(self, **values: Any) -> np.ndarray:
        """The action that sets the learned inputs to the given values (others at mid-range).

        Values are in the units of the constructor (rad, Hz), one number or one per element,
        and must lie in their ranges. This is how an open-loop gait is written as a policy.

        Example:
            >>> import gymnasium as gym, cpg_env
            >>> env = gym.make("cpg_env/Swimmer-v0")
            >>> action_for = env.get_wrapper_attr("action_for")
            >>> action_for(amplitude=1.125, frequency=0.65, phase_shift=np.pi / 4, offset=0.0)
            array([0.5 , 0.5 , 0.  , 0.25, 0.  , 0.  ], dtype=float32)
        """
        return self.action_map.action_for(**values)

    # ------------------------------------------------------------------ stepping
    def _observation(self, obs: np.ndarray, z: np.ndarray) -> np.ndarray:
        """The robot's observation followed by the CPG features of the state ``z`` (and the
        gait command's one-hot)."""
        if self.gait_schedule is None:
            return np.concatenate([obs, self.action_map.features(z)])
        return np.concatenate([obs, self.action_map.features(z), self.gait_schedule.one_hot()[0]])

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        action = np.asarray(action, dtype=np.float64)
        if action.shape != self.action_space.shape:
            raise ValueError(
                f"action must have shape {self.action_space.shape}, got {action.shape}"
            )
        if not math.isfinite(action.sum()) and not np.isfinite(action).all():
            bad = np.flatnonzero(~np.isfinite(action)).tolist()
            raise ValueError(f"action must be finite, got {action[bad].tolist()} at {bad}")
        self.cpg.set_inputs(self.action_map.inputs(action), validate=False)
        x = self.cpg.rollout(self._frame_skip)
        self._commands[:] = self.action_map.commands(x)

        obs, reward, terminated, truncated, info = self.env.step(self._zero_action)
        ctrl_cost = float(force_cost(self.ctrl_cost_weight, self._forces))
        reward = float(reward) - ctrl_cost
        info["reward_ctrl"] = -ctrl_cost
        info["actuator_force"] = self._forces.copy()
        info["actuator_velocity"] = self._velocities.copy()
        info["cpg_output"] = x
        info["cpg_state"] = state = self.cpg.state[0]
        schedule = self.gait_schedule
        if schedule is not None:
            info["gait"] = int(schedule.index[0])  # the gait this step ran
            if schedule.tick([self.env.unwrapped.np_random]).size:
                self._follow_schedule()
        return self._observation(obs, state), reward, terminated, truncated, info

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        schedule = self.gait_schedule
        held, options = held_gait(schedule, options)
        obs, info = self.env.reset(seed=seed, options=options)
        if schedule is not None:
            info["gait"] = start_episode(schedule, self.np_random, held)
            self._follow_schedule()
        phase = self.action_map.draw_phase(self.np_random)
        self.cpg.set_inputs(self.action_map.u0, validate=False)
        self.cpg.reset(phase, at_rest=True, rest_offset=self.action_map.rest_offset)
        info["cpg_state"] = state = self.cpg.state[0]
        return self._observation(obs, state), info

    def set_phase_shift(self, phase_shift: Any) -> None:
        """New fixed phase shifts (rad, one per coupled pair, or one for all) from the next
        step on: a gait switched at run time. The coupling carries the phases there smoothly,
        with no jump in any output: the lags converge at ``mu`` times the eigenvalues of the
        coupling graph's ``B^T B`` (docs/cpg.md, Phases). The values are taken as given: on a
        coupling with cycles (the Go1's ring) shifts must sum to zero around each cycle, so
        they are not moved by 2 pi one by one. Learned phase shifts (an action block) are the
        policy's and are refused. The new value is not part of the
        constructor's settings (a pickled copy, and an exact resume, start from those).

        Example:
            >>> import gymnasium as gym, cpg_env
            >>> from cpg_env.cpg import phase_shifts_for
            >>> from cpg_env.robots import go1
            >>> env = gym.make("cpg_env/Go1-v0")   # a trot
            >>> pace = phase_shifts_for(go1.GAITS["pace"], go1.COUPLING)
            >>> env.get_wrapper_attr("set_phase_shift")(pace)
        """
        if any(block.name == "phase_shift" for block in self.action_layout):
            raise ValueError(
                "the phase shifts are learned here (an action block): the policy sets them"
            )
        if self.gait_schedule is not None:
            raise ValueError(
                "the gait is part of the command here (gaits): switch it with set_gait, one of "
                f"{list(self.gait_schedule.gaits)}"
            )
        where = self.cpg.input_slices["dp"]
        values = np.asarray(phase_shift, dtype=float)
        size = where.stop - where.start
        if values.ndim == 0:
            values = np.full(size, float(values))
        if values.shape != (size,) or not np.all(np.isfinite(values)):
            raise ValueError(
                f"phase_shift must be {size} finite values (one per coupled pair), got "
                f"{np.asarray(phase_shift).tolist()}"
            )
        self.action_map.u0[where] = values

    def set_gait(self, gait: str) -> None:
        """With ``gaits`` (the gait as part of the command): run ``gait``, one of them, from
        the next step on, held for the rest of the episode (no redraws). Its phase shifts
        become the CPG's targets and the coupling carries the channels there smoothly, as
        :meth:`set_phase_shift` does; the observation's one-hot shows it from the next step.

        Example:
            >>> import gymnasium as gym, cpg_env
            >>> env = gym.make("cpg_env/Go1-v0", gaits=["trot", "walk"])
            >>> env.get_wrapper_attr("set_gait")("walk")
            >>> env.get_wrapper_attr("gait")
            'walk'
        """
        schedule = self.gait_schedule
        if schedule is None:
            raise ValueError(
                "set_gait needs an env made with gaits (the gait as part of the command); "
                "without, switch the phase shifts with set_phase_shift"
            )
        schedule.switch(0, schedule.position(gait), hold=True)
        self._follow_schedule()

    def state_arrays(self) -> dict[str, np.ndarray]:
        """The CPG's state and inputs, and the gait command's (cpg_env.state: exact resume)."""
        arrays = self.cpg.state_arrays()
        if self.gait_schedule is not None:
            arrays.update({f"gait.{k}": v for k, v in self.gait_schedule.state_arrays().items()})
        return arrays

    def load_state_arrays(self, arrays: dict[str, Any]) -> None:
        self.cpg.load_state_arrays(arrays)
        if self.gait_schedule is not None:
            self.gait_schedule.load_state_arrays(
                {k[5:]: v for k, v in arrays.items() if k[:5] == "gait."}
            )
            self._follow_schedule()


# The keywords that configure the CPG layer: CPGAction's own, but the robot, its reward weight
# (``ctrl_cost_weight`` is the robot's keyword, which the wrapper reads from it) and the gait
# command (made from the robot's own ``gaits`` and ``gait_interval`` keywords).
CPG_KWARGS = tuple(
    name
    for name in inspect.signature(CPGAction.__init__).parameters
    if name not in ("self", "env", "ctrl_cost_weight", "gait_command")
)
