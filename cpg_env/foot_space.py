"""The foot-space CPG of CPG-RL (Bellegarda and Ijspeert, RA-L 2022): one oscillator per leg
whose amplitude and phase draw that foot's trajectory, turned into joint targets by the legs'
inverse kinematics at every physics step. Equations, defaults and their sources, and what
differs from the paper: docs/foot_space.md.

:class:`FootSpaceCPG` wraps any MuJoCo legged robot with hip-thigh-calf legs on position servos
(:mod:`cpg_env.legs`). A registered robot whose row says ``foot_space``
(:data:`cpg_env.robots.ROBOTS`) has an id under it, built by :func:`cpg_env.robots.make_foot`:
``cpg_env/Go1Foot-v0`` is the Go1's velocity command task under it, and
:class:`cpg_env.vector.FootSpaceVectorEnv` its native vector env.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.mujoco import MujocoEnv
from numpy.typing import ArrayLike, NDArray

from cpg_env.action_map import action_for
from cpg_env.cpg import CPG, nearest_shifts, phase_shifts_for, phases_for_shifts
from cpg_env.foot_space_setup import FootSpaceSetup, _length, _rate
from cpg_env.foot_trajectory import (
    COMMAND_PRIOR,
    DUTY_FACTOR,
    GAITS,
    LEG_COUPLING,
    QUADRUPED_LEGS,
    CommandPrior,
    FootTrajectory,
    foot_features,
    prior_inputs,
)
from cpg_env.gait_command import held_gait, start_episode
from cpg_env.legs import Legs
from cpg_env.stepping import drive

# The formulas live in cpg_env.foot_trajectory (no MuJoCo, no Gymnasium: the robot's runtime
# runs them too); their names are this module's as well.
__all__ = [
    "COMMAND_PRIOR",
    "DUTY_FACTOR",
    "FOOT_SPACE_KWARGS",
    "GAITS",
    "LEG_COUPLING",
    "QUADRUPED_LEGS",
    "CommandPrior",
    "FootSpaceCPG",
    "FootTrajectory",
]

FloatArray = NDArray[np.float64]


class FootSpaceCPG(FootSpaceSetup, gym.Wrapper, gym.utils.EzPickle):
    """Drive a legged MuJoCo robot through CPG-RL's foot-space CPG: one oscillator per leg.

    The action ``Box(-1, 1, (k,), float32)`` is ``[amplitude (legs) | frequency (legs) | phase
    shifts (3, only with gait=None) | step directions (legs, only with a step_direction
    range)]``, each mapped affinely from ``[-1, 1]`` onto its range and held over the env step.
    A step direction is the target of its leg's CPG offset channel, so a foot's step turns
    smoothly (critically damped at ``direction_rate``) when the policy changes it. At every
    physics step the oscillators advance exactly (one :class:`~cpg_env.CPG` of ``legs``
    channels: ``r'' = a (a/4 (mu - r) - r')`` and ``theta' = 2 pi f`` plus the phase coupling),
    :class:`FootTrajectory` gives each foot's target, the legs' analytic IK
    (:class:`~cpg_env.legs.Legs`) its joint angles, and these are the targets of the robot's own
    position servos.

    Observation: the robot's, then ``r / amplitude_high``, ``r' / (a/2 amplitude_high)``,
    ``sin(theta)`` and ``cos(theta)`` (and the step directions ``psi``, rad, when learned), one
    per leg each (:attr:`observation_structure`).
    info: the robot's, plus ``ik_projected`` (how many foot targets of this step, over physics
    steps and legs, were out of reach and projected onto the workspace), ``foot_target``
    ``(frame_skip, legs, 3)`` (trunk frame, m), ``actuator_force`` and ``actuator_velocity``
    ``(frame_skip, nu)`` (what agents.evaluate's energy numbers need) and ``cpg_state``
    ``[theta | r | r']`` (``| psi`` when learned). The robot's step is called with a zero
    action and its reward kept: the robot must charge no cost on the action itself (the Go1's
    task charges the applied torques).

    Args:
        env: the robot: a Gymnasium ``MujocoEnv`` that steps through ``do_simulation``, with a
            position servo on every leg joint.
        legs: the legs' names (read by :meth:`Legs.from_model`, with the body and foot names'
            formats of the robot's ``leg_layout`` where it has one) or a :class:`Legs`; None
            takes the robot's ``leg_names`` (:data:`QUADRUPED_LEGS` if it has none).
        gait: a phase pattern of :data:`GAITS` (four legs FR, FL, RR, RL), or None to learn
            the phase shifts of :data:`LEG_COUPLING` in ``[-pi, pi]``.
        amplitude: range of CPG-RL's ``mu``, the amplitude target (dimensionless).
        frequency: range of each leg's frequency ``f``, Hz.
        step_length, body_height, ground_clearance, ground_penetration: :class:`FootTrajectory`,
            m. (``body_height``, not ``height``: ``height`` is the robot's render height.)
        nominal_xy: ``(x0, y0)`` per leg or for all, m, relative to the abduction joint;
            default ``(0, +-hip_offset)``, each foot under its thigh joint.
        amplitude_rate: ``a``, 1/s.
        coupling_rate: the phase coupling's rate, 1/s (:class:`~cpg_env.CPG`'s ``mu``).
        step_direction: None (steps along the trunk's x axis, as CPG-RL's forward gait), or a
            range ``{"low", "high"}`` in ``[-pi, pi]`` (rad, one for all legs or one per leg)
            of each leg's learned step direction ``psi``: lateral steps and turning.
        direction_rate: the step direction's rate ``b``, 1/s (critically damped).
        init_phase: ``"random"``: the gait's phases plus one offset uniform in ``[0, 2 pi)``
            (each leg's own with gait=None) from the env's ``np_random``; or fixed phases, rad.
        gaits: the gait as part of the command (:mod:`cpg_env.gait_command`): the names of
            :data:`GAITS` it chooses from (``gait`` must be one of them). Each reset draws one
            uniformly (``reset(options={"gait": name})`` holds one); the observation ends with
            its one-hot (``gait_command``), ``info["gait"]`` is the index the step ran.
        gait_interval: with ``gaits``, the mean time between redraws of the gait within an
            episode (s, exponentially distributed; a redraw is uniform over ``gaits``, so it
            may keep the gait); None holds the reset's gait for the episode.

    Example:
        >>> import gymnasium as gym, cpg_env
        >>> env = gym.make("cpg_env/Go1Foot-v0")
        >>> env.action_space
        Box(-1.0, 1.0, (8,), float32)
        >>> obs, info = env.reset(seed=0)
        >>> obs.shape   # the Go1's 52 values, then r, r', sin and cos of the 4 oscillators
        (68,)
        >>> obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        >>> info["foot_target"].shape, info["ik_projected"]
        ((10, 4, 3), 0)
    """

    def __init__(
        self,
        env: gym.Env,
        *,
        legs: Sequence[str] | Legs | None = None,
        gait: str | None = "trot",
        amplitude: Mapping[str, Any] | None = None,
        frequency: Mapping[str, Any] | None = None,
        step_length: float = 0.15,
        body_height: float = 0.30,
        ground_clearance: float = 0.07,
        ground_penetration: float = 0.01,
        nominal_xy: ArrayLike | None = None,
        amplitude_rate: float = 150.0,
        coupling_rate: float = 5.0,
        step_direction: Mapping[str, Any] | None = None,
        direction_rate: float = 50.0,
        init_phase: Any = "random",
        command_prior: Mapping[str, Any] | bool | None = None,
        joint_residual: float | None = None,
        gaits: Sequence[str] | None = None,
        gait_interval: float | None = None,
    ) -> None:
        settings = {k: v for k, v in locals().items() if k in FOOT_SPACE_KWARGS}
        gym.utils.EzPickle.__init__(self, env, **settings)
        super().__init__(env)
        robot = env.unwrapped
        if not isinstance(robot, MujocoEnv):
            raise ValueError(f"env must be a Gymnasium MujocoEnv, got {type(robot).__name__}")
        self._model, self._data = robot.model, robot.data
        self._frame_skip = int(robot.frame_skip)
        if legs is None:
            legs = tuple(getattr(robot, "leg_names", QUADRUPED_LEGS))
        if not isinstance(legs, Legs):
            legs = Legs.from_model(robot.model, legs, **getattr(robot, "leg_layout", {}))
        self.legs = legs
        n = len(self.legs.names)
        #: the actuator of each leg joint, in leg order
        self.servos = self._leg_servos(robot.model)
        nominal = self._nominal_xy(nominal_xy)
        #: the command prior (None: the policy sets the CPG's inputs itself)
        self.prior = self._build_prior(
            robot, command_prior, joint_residual, nominal, amplitude, frequency, step_direction
        )
        self.trajectory = FootTrajectory(
            _length("step_length", step_length),
            _length("body_height", body_height),
            _length("ground_clearance", ground_clearance),
            _length("ground_penetration", ground_penetration),
            nominal,
            linear_stance=self.prior is not None,
            lift_step=0.0 if self.prior is None else self.prior.lift_step,
        )
        coupling = [list(pair) for pair in LEG_COUPLING[: n - 1]] if n == 4 else "chain"
        dt = float(robot.model.opt.timestep)
        rates = {
            "mu": coupling_rate,
            "a": amplitude_rate,
            "b": _rate("direction_rate", direction_rate),
        }
        self.cpg = CPG(n, R=1.0, omega=0.0, **rates, dt=dt, coupling=coupling)
        if self.prior is not None and gait is None:
            raise ValueError(
                "command_prior runs a fixed gait (its action has no phase shifts): make it with "
                f"a gait of {sorted(GAITS)}, got gait=None"
            )
        self.gait = gait
        #: whether each leg's step direction is a CPG input (the CPG's offsets are the
        #: directions): learned, or set by the command prior
        self.steers = step_direction is not None or self.prior is not None
        #: rad of servo target per unit action of the joint-target twin around the prior
        self.residual_scale = joint_residual
        self._build_action(gait, amplitude, frequency, step_direction)
        if self.prior is not None:
            self._build_prior_action()
        #: the gait as part of the command (None: the gait is fixed, or set by set_gait)
        self.gait_schedule = self._build_gaits(gaits, gait_interval, gait, dt * self._frame_skip)
        self._build_observation(env.observation_space)
        self._init_phase = init_phase
        if not (isinstance(init_phase, str) and init_phase == "random"):
            self._init_phase = np.broadcast_to(np.asarray(init_phase, dtype=float), (n,)).copy()
        self._zero_action = np.zeros(tuple(env.action_space.shape or ()))
        self._commands = np.zeros((self._frame_skip, robot.model.nu))
        self._forces = np.zeros((self._frame_skip, robot.model.nu))
        self._velocities = np.zeros((self._frame_skip, robot.model.nu))
        self._states = np.zeros((self._frame_skip, 5 * n))
        drive(robot, self._commands, self._forces, self._velocities)

    # ------------------------------------------------------------------ set-up
    def prior_inputs(
        self,
        command: FloatArray,
        actions: FloatArray,
        shifts: FloatArray | None = None,
        direction: FloatArray | None = None,
    ) -> FloatArray:
        """The CPG's inputs ``(N, 3n + m)`` of the prior at commands ``(N, 3)`` with clipped
        actions ``(N, k)`` (their corrections; none for the joint-target twin):
        :func:`cpg_env.foot_trajectory.prior_inputs`; ``shifts``: each env's target phase
        shifts ``(N, m)`` (a gait command's), else the layer's gait's; ``direction``: the
        CPG's step-direction states ``(N, n)`` (None at a reset)."""
        assert self.prior is not None
        corrections = None if self.residual_scale is not None else actions
        dp = self._prior_dp if shifts is None else shifts
        step = self.trajectory.step_length
        return prior_inputs(self.prior, step, dp, command, corrections, direction)

    def reset_inputs(self, command: FloatArray, shifts: FloatArray | None = None) -> FloatArray:
        """The CPG's inputs at a reset ``(N, 3n + m)``: zero steps (``mu = 1``) in the prior's
        directions at ``command`` ``(N, 3)``, or :attr:`u_reset` without the prior; with
        ``shifts`` ``(N, m)``, those target phase shifts."""
        if self.prior is None:
            u = np.broadcast_to(self.u_reset, (len(command), self.u_reset.size)).copy()
            if shifts is not None:
                u[:, self.cpg.input_slices["dp"]] = shifts
            return u
        size = int(np.prod(self.action_space.shape or (0,)))
        u = self.prior_inputs(command, np.zeros((len(command), size)), shifts)
        u[:, self.cpg.input_slices["R"]] = 1.0
        return u

    # ------------------------------------------------------------------ formulas
    # Each takes CPG states (..., 5n), so the native vector env runs the same ones over a batch.
    def foot_targets(self, states: FloatArray) -> FloatArray:
        """Foot targets ``(..., legs, 3)`` (trunk frame, m) of CPG states ``(..., 5n)``."""
        n = self.cpg.n
        direction = states[..., 2 * n : 3 * n] if self.steers else None
        return self.trajectory.targets(
            states[..., n : 2 * n], states[..., :n], self.legs.hip, direction
        )

    def features(self, state: FloatArray) -> FloatArray:
        """The observation's CPG part of states ``(..., 5n)``: ``r`` and ``r'`` scaled,
        ``sin(theta)``, ``cos(theta)`` (and ``psi`` when learned)."""
        return foot_features(state, self.feature_scale, self.steers)

    def cpg_info(self, state: FloatArray) -> FloatArray:
        """``info["cpg_state"]`` of states ``(..., 5n)``: ``[theta | r | r']`` (``| psi``)."""
        n = self.cpg.n
        parts = [state[..., :n], state[..., n : 2 * n], state[..., 3 * n : 4 * n]]
        if self.steers:
            parts.append(state[..., 2 * n : 3 * n])
        return np.concatenate(parts, axis=-1)

    # ------------------------------------------------------------------ stepping
    def _commands_of_cpg(self) -> int:
        """Advance the CPG over one env step; servo targets of every physics step into
        ``self._commands``; return how many foot targets were projected."""
        self._states = self.cpg.rollout_states(self._frame_skip)
        self._targets = self.foot_targets(self._states)
        q, projected = self.legs.ik(self._targets)
        self._commands[:, self.servos] = q.reshape(self._frame_skip, -1)
        return int(projected.sum())

    @property
    def servo_targets(self) -> FloatArray:
        """The servo targets of the last step's physics steps ``(frame_skip, nu)`` (actuator
        order; a copy)."""
        return self._commands.copy()

    def _observation(self, obs: np.ndarray, state: FloatArray) -> FloatArray:
        if self.gait_schedule is None:
            return np.concatenate([obs, self.features(state)])
        return np.concatenate([obs, self.features(state), self.gait_schedule.one_hot()[0]])

    def _follow_schedule(self) -> None:
        """Run the gait command's live gait: its name and target phase shifts."""
        schedule = self.gait_schedule
        assert schedule is not None
        self.gait = schedule.gaits[schedule.index[0]]
        self._use_shifts(schedule.shifts[0])

    def _use_shifts(self, dp: FloatArray) -> None:
        """Make ``dp`` the CPG's target phase shifts (the live gait's) from the next step."""
        where = self.cpg.input_slices["dp"]
        self.u0[where] = dp
        self.u_reset[where] = dp
        if self.prior is not None:
            self._prior_dp = dp.copy()

    def step(self, action: Any) -> tuple[FloatArray, float, bool, bool, dict[str, Any]]:
        action = np.asarray(action, dtype=np.float64)
        if action.shape != self.action_space.shape or not np.all(np.isfinite(action)):
            raise ValueError(
                f"action must be {self.action_space.shape} finite values, got {action!r}"
            )
        action = np.minimum(np.maximum(action, -1.0), 1.0)
        if self.prior is None:
            self.cpg.set_inputs(self.u0 + action @ self.U, validate=False)
            projected = self._commands_of_cpg()
        else:
            u = self.prior_inputs(self._task.command, action[None], direction=self.cpg.delta.T)
            self.cpg.set_inputs(u[0], validate=False)
            projected = self._commands_of_cpg()
            self.cpg.wrap_offsets()  # the directions' states stay within [-pi, pi)
            if self.residual_scale is not None:
                self._commands[:, self.servos] += self.residual_scale * action
        obs, reward, terminated, truncated, info = self.env.step(self._zero_action)
        # with the prior, the state after its directions' wrap (the vector env's and the
        # deploy runtime's); else the rollout's last, the same state
        state = self._states[-1] if self.prior is None else self.cpg.state[0]
        schedule = self.gait_schedule
        if schedule is not None:
            info["gait"] = int(schedule.index[0])  # the gait this step ran
            if schedule.tick([self.env.unwrapped.np_random]).size:
                self._follow_schedule()
        info["ik_projected"] = projected
        info["foot_target"] = self._targets
        info["actuator_force"] = self._forces.copy()
        info["actuator_velocity"] = self._velocities.copy()
        info["cpg_state"] = self.cpg_info(state)
        return self._observation(obs, state), float(reward), terminated, truncated, info

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[FloatArray, dict[str, Any]]:
        schedule = self.gait_schedule
        held, options = held_gait(schedule, options)
        obs, info = self.env.reset(seed=seed, options=options)
        index = None
        if schedule is not None:
            index = info["gait"] = start_episode(schedule, self.np_random, held)
            self._follow_schedule()
        phase = self.draw_phase(self.np_random, index)
        if self.prior is None:
            self.cpg.set_inputs(self.u_reset, validate=False)
        else:
            self.cpg.set_inputs(self.reset_inputs(self._task.command)[0], validate=False)
        self.cpg.reset(phase)
        state = self.cpg.state[0]
        info["cpg_state"] = self.cpg_info(state)
        return self._observation(obs, state), info

    def draw_phase(self, rng: np.random.Generator, gait: int | None = None) -> FloatArray:
        """The phases of a reset, drawn after the robot's own reset noise (and the gait
        command's draw: ``gait``, its index in :attr:`gait_schedule`)."""
        n = self.cpg.n
        if not isinstance(self._init_phase, str):
            return np.asarray(self._init_phase)
        if self.gait is None:
            return rng.uniform(0.0, 2.0 * np.pi, n)
        if gait is not None and self.gait_schedule is not None:
            return self.gait_schedule.patterns[gait] + rng.uniform(0.0, 2.0 * np.pi)
        pattern = np.asarray(GAITS[self.gait])
        shifts = self.u0[self.cpg.input_slices["dp"]]
        if not np.array_equal(shifts, phase_shifts_for(pattern, [list(p) for p in LEG_COUPLING])):
            # a switched gait's shifts (within pi of the last ones): start the legs at lags
            # equal to them, so that the coupling starts at rest
            pattern = phases_for_shifts(shifts, [list(p) for p in LEG_COUPLING], pattern[0])
        return pattern + rng.uniform(0.0, 2.0 * np.pi)

    def state_arrays(self) -> dict[str, np.ndarray]:
        """The CPG's state and inputs, and the gait command's (cpg_env.state: exact
        resume)."""
        arrays = self.cpg.state_arrays()
        if self.gait_schedule is not None:
            arrays.update({f"gait.{k}": v for k, v in self.gait_schedule.state_arrays().items()})
        return arrays

    def load_state_arrays(self, arrays: dict[str, Any]) -> None:
        self.cpg.load_state_arrays(arrays)
        schedule = self.gait_schedule
        if schedule is not None:
            schedule.load_state_arrays({k[5:]: v for k, v in arrays.items() if k[:5] == "gait."})
            self._follow_schedule()

    def set_gait(self, gait: str) -> None:
        """Switch to the phase pattern ``gait`` of :data:`GAITS` from the next step on.

        Its phase shifts become the CPG's targets; the coupling carries the legs' phases there
        smoothly, with no jump in any foot or servo target: the lags converge at
        ``coupling_rate`` times the eigenvalues of the legs' tree (``B^T B``: 0.59, 2 and
        3.41), so at the default 5/s the slowest mode has a time constant of 0.34 s, 95 % of
        the way in about 1 s (docs/cpg.md, Phases). Amplitudes, frequencies and step
        directions are left as they are; resets draw the new pattern's phases. Each new shift
        is taken modulo 2 pi nearest to the current one (:func:`cpg_env.cpg.nearest_shifts`),
        so that no leg turns a whole extra cycle to get there. ``gait=None``
        layers learn their phase shifts and have no pattern to switch (a ValueError names the
        choices). Without ``gaits`` the switch is not part of the constructor's settings: a
        pickled copy, and an exact resume, start from the constructor's gait. With ``gaits``
        the gait is part of the command: it must be one of them, shows in the observation
        from the next step, is held for the rest of the episode (no redraws) and is part of
        the env's state.

        Example:
            >>> import gymnasium as gym, cpg_env
            >>> env = gym.make("cpg_env/Go1Foot-v0")
            >>> env.get_wrapper_attr("set_gait")("pace")
            >>> env.get_wrapper_attr("gait")
            'pace'
        """
        if self.gait is None:
            raise ValueError(
                "gait=None learns the phase shifts (they are the policy's action): there is no "
                f"pattern to switch; make the env with a gait of {sorted(GAITS)} to switch gaits"
            )
        schedule = self.gait_schedule
        if schedule is not None:
            schedule.switch(0, schedule.position(gait), hold=True)
            self._follow_schedule()
            return
        if not isinstance(gait, str) or gait not in GAITS:
            raise ValueError(f"gait must be one of {sorted(GAITS)}, got {gait!r}")
        where = self.cpg.input_slices["dp"]
        dp = nearest_shifts(phase_shifts_for(GAITS[gait], [list(p) for p in LEG_COUPLING]),
                            self.u0[where])  # fmt: skip
        self._use_shifts(dp)
        self.gait = gait

    def action_for(self, **values: Any) -> np.ndarray:
        """The action that sets the learned inputs to the given values (others mid-range), in
        the constructor's units (mu, Hz, rad): how an open-loop gait is written as a policy."""
        return action_for(self._layout, values)


# The keywords of the foot-space layer: FootSpaceCPG's own, but the robot.
FOOT_SPACE_KWARGS = tuple(
    name
    for name in inspect.signature(FootSpaceCPG.__init__).parameters
    if name not in ("self", "env")
)
