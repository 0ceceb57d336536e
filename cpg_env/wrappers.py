"""The Gymnasium layer: a wrapper that lets a policy drive a MuJoCo robot through a CPG.

The policy sets CPG targets (amplitudes, frequency, phase shifts, offsets) once per env step;
the CPG advances at every MuJoCo substep, so each ``mj_step`` gets its own smooth command.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.envs.mujoco import MujocoEnv

from cpg_env.cpg import CPG

__all__ = ["CPG_KWARGS", "MODES", "PARAMETERS", "ActionBlock", "CPGAction", "actuator_kinds"]

MODES = ("position", "torque")
PARAMETERS = ("amplitude", "frequency", "phase_shift", "offset")


class _Input(NamedTuple):
    """One of the four CPG inputs: its name here, its block of the CPG's input vector, and the
    factor from the constructor's unit to the CPG's (Hz to rad/s for the frequency)."""

    name: str
    cpg_key: str
    scale: float


_INPUTS = (
    _Input("amplitude", "R", 1.0),
    _Input("frequency", "omega", 2.0 * np.pi),
    _Input("phase_shift", "dp", 1.0),
    _Input("offset", "offset", 1.0),
)


class ActionBlock(NamedTuple):
    """One learned input's part of the action: ``action[start : start + size]`` maps affinely
    from ``[-1, 1]`` onto ``[low, high]`` (arrays of ``size`` values, constructor units)."""

    name: str
    start: int
    size: int
    low: np.ndarray
    high: np.ndarray


def _is_learned(spec: Any) -> bool:
    return isinstance(spec, Mapping)


def _values(name: str, value: Any, size: int) -> np.ndarray:
    """``value`` as ``size`` finite floats (a scalar is repeated), or a ValueError."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number or {size} numbers, got {value!r}") from None
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        raise ValueError(f"{name} must be a number or {size} numbers, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr}")
    return arr


MOTOR, SERVO = "motor", "servo"


def actuator_kinds(model: mujoco.MjModel) -> np.ndarray:
    """Each actuator's kind, ``"motor"`` or ``"servo"``, or a ValueError naming the first that
    is neither.

    A motor has a fixed gain and no bias (force ``gain * ctrl``). A servo is a MuJoCo
    ``position`` actuator, or a ``general`` one with the same parameters: fixed gain ``kp``,
    affine bias ``-kp * q - kd * q'`` (``biasprm = (0, -kp, -kd)``), no activation dynamics and
    gear 1, so that ``ctrl`` is the joint-angle target in rad. Both must drive hinge joints.
    """
    kinds = np.empty(model.nu, dtype=object)
    for i in range(model.nu):
        joint = int(model.actuator_trnid[i, 0])
        gain, bias = model.actuator_gainprm[i], model.actuator_biasprm[i]
        hinge = (
            model.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_JOINT
            and model.jnt_type[joint] == mujoco.mjtJoint.mjJNT_HINGE
            and model.actuator_gaintype[i] == mujoco.mjtGain.mjGAIN_FIXED
        )
        if hinge and model.actuator_biastype[i] == mujoco.mjtBias.mjBIAS_NONE:
            kinds[i] = MOTOR
        elif (
            hinge
            and model.actuator_biastype[i] == mujoco.mjtBias.mjBIAS_AFFINE
            and model.actuator_dyntype[i] == mujoco.mjtDyn.mjDYN_NONE
            and gain[0] > 0
            and bias[0] == 0
            and bias[1] == -gain[0]
            and bias[2] <= 0
            and np.array_equal(model.actuator_gear[i], [1, 0, 0, 0, 0, 0])
        ):
            kinds[i] = SERVO
        else:
            raise ValueError(f"actuator {_describe(model, i)} is not supported: {_SUPPORTED}")
    return kinds


_SUPPORTED = (
    "CPGAction drives motors (fixed gain, no bias) and position servos (fixed gain kp, "
    "affine bias (0, -kp, -kd), no dynamics, gear 1) on hinge joints"
)


def _describe(model: mujoco.MjModel, i: int) -> str:
    joint = int(model.actuator_trnid[i, 0])
    trn = mujoco.mjtTrn(model.actuator_trntype[i]).name
    on = ""
    if model.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_JOINT:
        on = f" on {mujoco.mjtJoint(model.jnt_type[joint]).name} joint {model.joint(joint).name!r}"
    return (
        f"{i} ({model.actuator(i).name!r}: {trn}{on}, "
        f"{mujoco.mjtGain(model.actuator_gaintype[i]).name} gain "
        f"{model.actuator_gainprm[i, :3].tolist()}, "
        f"{mujoco.mjtBias(model.actuator_biastype[i]).name} bias "
        f"{model.actuator_biasprm[i, :3].tolist()}, "
        f"{mujoco.mjtDyn(model.actuator_dyntype[i]).name} dynamics, "
        f"gear {model.actuator_gear[i, 0]:g})"
    )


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
        ctrl_cost_weight: weight of the control cost; default the env's ``_ctrl_cost_weight``.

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
        ctrl_cost_weight: float | None = None,
    ) -> None:
        # Pickles as its constructor call (Gymnasium's MuJoCo envs do the same): a copy is a
        # fresh env with the same settings, its model converted again.
        settings = {k: v for k, v in locals().items() if k in CPG_KWARGS}
        gym.utils.EzPickle.__init__(self, env, ctrl_cost_weight=ctrl_cost_weight, **settings)
        super().__init__(env)
        robot = self._check_robot(env, mode, amplitude, frequency)
        self.mode = mode
        model = robot.model
        self._model, self._data = model, robot.data
        self._frame_skip = int(robot.frame_skip)
        self._set_channels(model, channels)
        self.ctrl_cost_weight = self._ctrl_cost_weight(robot, ctrl_cost_weight)

        n = self.n_channels
        self.cpg = CPG(
            n, R=0.0, omega=0.0, mu=mu, a=a, b=b, dt=float(model.opt.timestep), coupling=coupling
        )
        specs = {"amplitude": amplitude, "frequency": frequency, "phase_shift": phase_shift}
        specs["offset"] = offset
        sizes = {"amplitude": n, "frequency": n if per_channel_frequency else 1}
        sizes.update(phase_shift=self.cpg.m, offset=n)
        bounds = self._build_input_map(specs, sizes)
        self.action_space = spaces.Box(-1.0, 1.0, (self._U.shape[0],), np.float32)
        self._build_observation(env.observation_space, bounds["amplitude"], bounds["offset"])

        self._init_phase = init_phase
        if not (isinstance(init_phase, str) and init_phase == "random"):
            self._init_phase = _values("init_phase", init_phase, n)
        self._take_over_robot(robot, kp, kd)
        self._check_physical_ranges(model)

    # ------------------------------------------------------------------ set-up
    def _check_physical_ranges(self, model: mujoco.MjModel) -> None:
        """Every value the CPG inputs can take (fixed, or anywhere in a learned range) within
        physical bounds: a frequency in (0, Nyquist of the physics rate) Hz; an amplitude no
        wider than the joint's range (position mode, rad) or 2 (torque mode, half ctrlranges);
        an offset within the joint's range, with 10 % of its width to spare (the Ant's ankle
        preset sits just past a limit), or within [-1, 1] in torque mode."""
        spread = np.abs(self._U).sum(axis=0)
        low, high = self._u0 - spread, self._u0 + spread
        slices = self.cpg.input_slices
        nyquist = 0.5 / float(model.opt.timestep)
        f_low = low[slices["omega"]] / (2 * np.pi)
        f_high = high[slices["omega"]] / (2 * np.pi)
        if np.any(f_low <= 0) or np.any(f_high >= nyquist):
            raise ValueError(
                f"frequency must lie in (0, {nyquist:g}) Hz (below the Nyquist limit of the "
                f"physics rate), got {f_low.min():g} .. {f_high.max():g} Hz"
            )
        n = self.n_channels
        if self.mode == "torque":
            lo, hi, margin, what = -np.ones(n), np.ones(n), np.zeros(n), "[-1, 1] (torque mode)"
        else:
            joints = model.actuator_trnid[self.actuators, 0]
            limited = model.jnt_limited[joints].astype(bool)
            lo = np.where(limited, model.jnt_range[joints, 0], -np.inf)
            hi = np.where(limited, model.jnt_range[joints, 1], np.inf)
            margin, what = np.where(limited, 0.1 * (hi - lo), 0.0), "the joint's range (rad)"
        r_high, o_low, o_high = high[slices["R"]], low[slices["offset"]], high[slices["offset"]]
        bad = np.flatnonzero((r_high > hi - lo) | (o_low < lo - margin) | (o_high > hi + margin))
        if bad.size:
            c = int(bad[0])
            raise ValueError(
                f"channel {self.channels[c]}: amplitude up to {r_high[c]:g} and offset "
                f"{o_low[c]:g} .. {o_high[c]:g} must stay within {what} [{lo[c]:g}, {hi[c]:g}]"
            )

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

    def _set_channels(self, model: mujoco.MjModel, channels: Sequence[str] | None) -> None:
        self.actuators = self._channel_actuators(model, channels)
        #: per channel: "motor" or "servo" (a position servo of the model, see actuator_kinds)
        self.actuator_kinds = tuple(actuator_kinds(model)[self.actuators].tolist())
        self.channels = tuple(
            model.joint(int(model.actuator_trnid[i, 0])).name for i in self.actuators
        )
        n = len(self.actuators)
        self.n_channels = n
        # Commands are written to data.ctrl in actuator order; channel c drives actuator
        # self.actuators[c], so the inverse permutation takes CPG outputs into actuator order.
        order = np.empty(n, dtype=int)
        order[self.actuators] = np.arange(n)
        self._to_actuator_order = None if np.all(order == np.arange(n)) else order

    def _build_input_map(
        self, specs: dict[str, Any], sizes: dict[str, int]
    ) -> dict[str, np.ndarray]:
        """The affine map from action to CPG inputs, ``u = u0 + action @ U``, and the layout.

        Returns the largest magnitude each input can take, per CPG element (for scaling the
        observation).
        """
        slices = self.cpg.input_slices
        width = slices["offset"].stop
        u0 = np.zeros(width)
        rows: list[np.ndarray] = []
        blocks: list[ActionBlock] = []
        bounds: dict[str, np.ndarray] = {}
        for name, cpg_key, scale in _INPUTS:
            spec, size = specs[name], sizes[name]
            idx = np.arange(slices[cpg_key].start, slices[cpg_key].stop)
            if _is_learned(spec):
                low, high = self._learned_range(name, spec, size)
                # A shared frequency is one action entry driving every channel's omega.
                repeat = idx.size // size if size else 0
                block = np.zeros((size, width))
                block[np.arange(size).repeat(repeat), idx] = np.repeat(
                    (high - low) / 2 * scale, repeat
                )
                u0[idx] = np.repeat((high + low) / 2 * scale, repeat)
                if size:
                    rows.append(block)
                    start = sum(b.size for b in blocks)
                    blocks.append(ActionBlock(name, start, size, low, high))
                bound = np.repeat(np.maximum(np.abs(low), np.abs(high)), repeat)
            else:
                value = _values(name, spec, idx.size)
                if name == "amplitude" and np.any(value < 0):
                    raise ValueError(f"amplitude must be >= 0, got {value}")
                u0[idx] = value * scale
                bound = np.abs(value)
            bounds[name] = bound
        if not blocks:
            raise ValueError("at least one of amplitude, frequency, phase_shift, offset is learned")
        self.action_layout: tuple[ActionBlock, ...] = tuple(blocks)
        self._u0, self._U = u0, np.vstack(rows)
        return bounds

    @staticmethod
    def _learned_range(name: str, spec: Mapping, size: int) -> tuple[np.ndarray, np.ndarray]:
        if set(spec) != {"low", "high"}:
            raise ValueError(
                f"{name} must be a value or a range {{'low': ..., 'high': ...}}, "
                f"got keys {sorted(map(str, spec))}"
            )
        low = _values(f"{name}['low']", spec["low"], size)
        high = _values(f"{name}['high']", spec["high"], size)
        if np.any(high < low):
            raise ValueError(f"{name}: high must be >= low, got {low} and {high}")
        if name == "amplitude" and np.any(low < 0):
            raise ValueError(f"amplitude['low'] must be >= 0, got {low}")
        return low, high

    def _build_observation(
        self, base: spaces.Space, amp_bound: np.ndarray, off_bound: np.ndarray
    ) -> None:
        """The robot's observation, then the CPG features (see :attr:`observation_structure`)."""
        if not isinstance(base, spaces.Box) or len(base.shape) != 1:
            raise ValueError(f"the robot's observation space must be a 1-d Box, got {base}")
        n = self.n_channels
        amp_scale = np.where(amp_bound > 0, amp_bound, 1.0)
        off_scale = np.where(off_bound > 0, off_bound, 1.0)
        # State layout [phi | r | delta | r' | delta']: scale everything after phi to O(1).
        self._feature_scale = 1.0 / np.concatenate(
            [amp_scale, off_scale, amp_scale * self.cpg.a / 2, off_scale * self.cpg.b / 2]
        )
        self._features = np.empty(6 * n)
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

    def _take_over_robot(self, robot: MujocoEnv, kp: Any, kd: Any) -> None:
        """Make the CPG drive the robot's physics; the one place where the robot is changed.

        Position mode turns the motors into PD servos of the model itself, so that MuJoCo
        applies the PD law at every physics step; torque mode keeps the motors and scales the
        CPG output into their ctrlrange. Either way ``do_simulation`` is replaced: Gymnasium's
        holds one ``ctrl`` over all ``frame_skip`` physics steps, while the CPG gives each
        physics step its own command (:meth:`_do_simulation`). The robot's own ``step`` then
        computes observation, reward and termination as it always does.
        """
        model = robot.model
        if self.mode == "position":
            self._make_servos(model, kp, kd)
        else:
            kinds = zip(self.channels, self.actuator_kinds, strict=True)
            servos = [channel for channel, kind in kinds if kind == SERVO]
            if servos:
                raise ValueError(
                    f"torque mode needs motors, got position servos on {', '.join(servos)}; "
                    "use mode='position' (the CPG output is then each servo's target)"
                )
            if not np.all(model.actuator_ctrllimited[self.actuators]):
                raise ValueError("torque mode needs ctrllimited actuators (a ctrlrange to scale)")
            ctrl_range = model.actuator_ctrlrange[self.actuators]
            self._ctrl_mid = ctrl_range.mean(axis=1)
            self._ctrl_half = (ctrl_range[:, 1] - ctrl_range[:, 0]) / 2
        self._zero_action = np.zeros(model.nu)
        self._commands = np.zeros((self._frame_skip, model.nu))
        self._forces = np.zeros((self._frame_skip, model.nu))
        self._velocities = np.zeros((self._frame_skip, model.nu))
        self._ctrl, self._actuator_force = self._data.ctrl, self._data.actuator_force
        self._actuator_velocity = self._data.actuator_velocity
        robot.do_simulation = self._do_simulation  # type: ignore[method-assign]

    @staticmethod
    def _channel_actuators(model: mujoco.MjModel, channels: Sequence[str] | None) -> np.ndarray:
        actuator_kinds(model)  # every actuator a motor or a servo, else a ValueError
        joint_of = {model.joint(int(model.actuator_trnid[i, 0])).name: i for i in range(model.nu)}
        if channels is None:
            return np.arange(model.nu)
        channels = list(channels)
        unknown = [c for c in channels if c not in joint_of]
        if unknown or sorted(channels) != sorted(joint_of) or len(set(channels)) != len(channels):
            raise ValueError(
                f"channels must name each actuated joint once, got {channels}; "
                f"actuated joints are {sorted(joint_of)}"
            )
        return np.array([joint_of[c] for c in channels])

    def _make_servos(self, model: mujoco.MjModel, kp: Any, kd: Any) -> None:
        """Motors become PD servos with gains kp, kd; the model's own servos keep their gains
        and force limits, unless kp or kd is given."""
        servo = np.array([kind == SERVO for kind in self.actuator_kinds])
        if (kp is None or kd is None) and not servo.all():
            raise ValueError("position mode needs PD gains kp and kd")
        act = self.actuators
        own_kp = model.actuator_gainprm[act, 0].copy()
        own_kd = -model.actuator_biasprm[act, 2]
        kp = own_kp if kp is None else _values("kp", kp, self.n_channels)
        kd = own_kd if kd is None else _values("kd", kd, self.n_channels)
        if np.any(kp <= 0) or np.any(kd < 0):
            raise ValueError(f"kp must be > 0 and kd >= 0, got kp={kp}, kd={kd}")
        self.kp, self.kd = kp, kd
        if servo.any():
            # A servo's force is kp * ctrl - kp * q - kd * q' (gear 1): the target is ctrl.
            model.actuator_gainprm[act[servo], 0] = kp[servo]
            model.actuator_biasprm[act[servo], 1] = -kp[servo]
            model.actuator_biasprm[act[servo], 2] = -kd[servo]
        if not servo.all():
            motor = ~servo
            self._motors_to_servos(model, act[motor] if servo.any() else act, kp[motor], kd[motor])

    @staticmethod
    def _motors_to_servos(model: mujoco.MjModel, act: np.ndarray, kp: Any, kd: Any) -> None:
        gear = model.actuator_gear[act, 0]
        joints = model.actuator_trnid[act, 0]
        # Actuator force = gain * ctrl + bias1 * length + bias2 * velocity, with length
        # = gear * q for a joint transmission; the joint torque is gear * force.
        model.actuator_forcerange[act] = model.actuator_ctrlrange[act]
        model.actuator_forcelimited[act] = 1
        model.actuator_gaintype[act] = mujoco.mjtGain.mjGAIN_FIXED
        model.actuator_biastype[act] = mujoco.mjtBias.mjBIAS_AFFINE
        model.actuator_gainprm[act, :] = 0.0
        model.actuator_gainprm[act, 0] = kp / gear
        model.actuator_biasprm[act, :] = 0.0
        model.actuator_biasprm[act, 1] = -kp / gear**2
        model.actuator_biasprm[act, 2] = -kd / gear**2
        limited = model.jnt_limited[joints].astype(bool)
        model.actuator_ctrllimited[act] = limited
        model.actuator_ctrlrange[act[limited]] = model.jnt_range[joints[limited]]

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
        learned = {block.name: block for block in self.action_layout}
        unknown = sorted(set(values) - set(learned))
        if unknown:
            raise ValueError(f"{unknown} are not learned inputs; learned: {sorted(learned)}")
        parts = []
        for name, _, size, low, high in self.action_layout:
            if name not in values:
                parts.append(np.zeros(size))
                continue
            value = _values(name, values[name], size)
            if np.any(value < low) or np.any(value > high):
                raise ValueError(f"{name} must lie in [{low}, {high}], got {value}")
            half = (high - low) / 2
            parts.append(
                np.divide(value - (high + low) / 2, half, out=np.zeros(size), where=half > 0)
            )
        return np.concatenate(parts).astype(np.float32)

    # ------------------------------------------------------------------ stepping
    def _do_simulation(self, ctrl: np.ndarray, n_frames: int) -> None:
        """Stands in for the robot's ``do_simulation``: one command per physics step."""
        model, data = self._model, self._data
        ctrl, force, velocity = self._ctrl, self._actuator_force, self._actuator_velocity
        rows = zip(self._commands, self._forces, self._velocities, strict=True)
        for command, applied, moved in rows:
            ctrl[:] = command
            mujoco.mj_step(model, data)
            applied[:] = force
            moved[:] = velocity
        mujoco.mj_rnePostConstraint(model, data)

    def _observation(self, obs: np.ndarray, z: np.ndarray) -> np.ndarray:
        """The robot's observation followed by the CPG features of the state ``z``."""
        n, f = self.n_channels, self._features
        np.sin(z[:n], out=f[:n])
        np.cos(z[:n], out=f[n : 2 * n])
        np.multiply(z[n:], self._feature_scale, out=f[2 * n :])
        return np.concatenate([obs, f])

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        action = np.asarray(action, dtype=np.float64)
        if action.shape != self.action_space.shape:
            raise ValueError(
                f"action must have shape {self.action_space.shape}, got {action.shape}"
            )
        if not math.isfinite(action.sum()) and not np.isfinite(action).all():
            bad = np.flatnonzero(~np.isfinite(action)).tolist()
            raise ValueError(f"action must be finite, got {action[bad].tolist()} at {bad}")
        action = np.minimum(np.maximum(action, -1.0), 1.0)  # np.clip costs 3x more here
        self.cpg.set_inputs(self._u0 + action @ self._U, validate=False)
        x = self.cpg.rollout(self._frame_skip)
        commands = x
        if self.mode == "torque":  # MuJoCo clamps ctrl to the ctrlrange itself
            commands = self._ctrl_mid + self._ctrl_half * x
        if self._to_actuator_order is not None:
            commands = commands[:, self._to_actuator_order]
        self._commands[:] = commands

        obs, reward, terminated, truncated, info = self.env.step(self._zero_action)
        forces = self._forces.ravel()
        ctrl_cost = self.ctrl_cost_weight * float(forces @ forces) / self._frame_skip
        reward = float(reward) - ctrl_cost
        info["reward_ctrl"] = -ctrl_cost
        info["actuator_force"] = self._forces.copy()
        info["actuator_velocity"] = self._velocities.copy()
        info["cpg_output"] = x
        info["cpg_state"] = state = self.cpg.state[0]
        return self._observation(obs, state), reward, terminated, truncated, info

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        if isinstance(self._init_phase, str):
            phase = self.np_random.uniform(0.0, 2.0 * np.pi, self.n_channels)
        else:
            phase = self._init_phase
        self.cpg.set_inputs(self._u0, validate=False)
        self.cpg.reset(phase, at_rest=True)
        info["cpg_state"] = state = self.cpg.state[0]
        return self._observation(obs, state), info


# The keywords that configure the CPG layer: CPGAction's own, but the robot and its reward
# weight (``ctrl_cost_weight`` is the robot's keyword, which the wrapper reads from it).
CPG_KWARGS = tuple(
    name
    for name in inspect.signature(CPGAction.__init__).parameters
    if name not in ("self", "env", "ctrl_cost_weight")
)
