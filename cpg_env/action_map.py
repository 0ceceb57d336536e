"""From a policy's action to the actuators' commands: the map a CPG robot's single env
(:class:`~cpg_env.CPGAction`) and its native vector env (:mod:`cpg_env.vector`) both own.

An :class:`ActionMap` holds, for one robot under CPG control, the affine map from actions in
``[-1, 1]`` to the CPG's inputs (``u = u0 + action @ U``, laid out as :attr:`ActionMap.layout`),
the scale of the CPG features in the observation, and the map from CPG outputs to ``ctrl``
(servo targets in position mode, a scaled torque in torque mode, in actuator order). Building
one checks every setting against the model and, in position mode, turns the model's motors
into PD servos: it is the one place where a robot's model is changed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import mujoco
import numpy as np
from numpy.typing import NDArray

from cpg_env.cpg import CPG

__all__ = [
    "MODES",
    "MOTOR",
    "PARAMETERS",
    "SERVO",
    "ActionBlock",
    "ActionMap",
    "action_for",
    "actuator_kinds",
    "channel_actuators",
    "force_cost",
]

FloatArray = NDArray[np.float64]

MODES = ("position", "torque")
PARAMETERS = ("amplitude", "frequency", "phase_shift", "offset")


def force_cost(weight: float, forces: FloatArray) -> FloatArray:
    """The CPG robots' control cost: ``weight`` times the mean over an env step's physics steps
    of the sum of squared actuator forces, of ``forces`` ``(..., frame_skip, nu)`` (in the raw
    action's unit, so a CPG robot and its raw twin pay for the same thing); shape ``(...)``.

    Example:
        >>> float(force_cost(0.5, np.array([[1.0, 2.0], [3.0, 0.0]])))   # 0.5 * (5 + 9) / 2
        3.5
    """
    return weight * np.einsum("...kj,...kj->...", forces, forces) / forces.shape[-2]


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


def action_for(layout: Sequence[ActionBlock], values: Mapping[str, Any]) -> np.ndarray:
    """The action of a ``layout`` that sets the named blocks to ``values`` (one number or one
    per element, in the blocks' units, within their ranges) and the others to mid-range: how a
    fixed (open-loop) setting is written as a policy's action. float32, as the action space."""
    learned = [block.name for block in layout]
    unknown = sorted(set(values) - set(learned))
    if unknown:
        raise ValueError(f"{unknown} are not learned inputs; learned: {sorted(learned)}")
    parts = []
    for name, _, size, low, high in layout:
        if name not in values:
            parts.append(np.zeros(size))
            continue
        value = _values(name, values[name], size)
        if np.any(value < low) or np.any(value > high):
            raise ValueError(f"{name} must lie in [{low}, {high}], got {value}")
        half = (high - low) / 2
        parts.append(np.divide(value - (high + low) / 2, half, out=np.zeros(size), where=half > 0))
    return np.concatenate(parts).astype(np.float32)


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


def channel_actuators(model: mujoco.MjModel, channels: Sequence[str] | None) -> np.ndarray:
    """The actuator of each channel, ``channels`` naming joints (None: actuator order); a
    ValueError if an actuator is neither motor nor servo or the names are not each actuated
    joint once."""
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


class ActionMap:
    """Actions to CPG inputs, CPG state to observation features, CPG outputs to ``ctrl``.

    Built from the settings of :class:`~cpg_env.CPGAction` (see there for their meaning and
    units) against the robot's model and its CPG (whose input slices, pair count and rates
    it reads). Every method takes one env's arrays or a batch's (a leading ``N`` axis) and
    computes the same numbers for each row.

    Attributes:
        mode: ``"position"`` or ``"torque"``.
        actuators: the actuator of each channel.
        actuator_kinds: per channel, ``"motor"`` or ``"servo"`` (before any conversion).
        channels: the joint of each channel.
        layout: the learned blocks of the action, in order.
        u0, U: ``u = u0 + clip(action, -1, 1) @ U``, the CPG's input vector.
        feature_scale: factors of the CPG state after the phases, ``[r | delta | r' | delta']``.
        ctrl_mid, ctrl_half: torque mode: ``ctrl = ctrl_mid + ctrl_half * x`` (else None).
        actuator_order: the permutation from channel to actuator order (None: the same).
        init_phase: ``"random"`` or the fixed phases of a reset, rad.
        rest_offset: the offset states of a reset, per channel (None: zero).
        kp, kd: position mode: the servos' gains per channel (else None).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        cpg: CPG,
        actuators: np.ndarray,
        *,
        mode: str,
        amplitude: Any,
        frequency: Any,
        phase_shift: Any,
        offset: Any,
        per_channel_frequency: bool,
        kp: Any,
        kd: Any,
        init_phase: Any,
        rest_offset: Any = None,
    ) -> None:
        self.mode = mode
        self.actuators = actuators
        self.actuator_kinds = tuple(actuator_kinds(model)[actuators].tolist())
        self.channels = tuple(model.joint(int(model.actuator_trnid[i, 0])).name for i in actuators)
        self.n_channels = n = len(actuators)
        self.actuator_order = self._actuator_order(actuators)
        specs = {"amplitude": amplitude, "frequency": frequency, "phase_shift": phase_shift}
        specs["offset"] = offset
        sizes = {"amplitude": n, "frequency": n if per_channel_frequency else 1}
        sizes.update(phase_shift=cpg.m, offset=n)
        self.layout, self.u0, self.U, bounds = _input_map(cpg, specs, sizes)
        self.feature_scale = _feature_scale(bounds["amplitude"], bounds["offset"], cpg)
        self.init_phase = init_phase
        if not (isinstance(init_phase, str) and init_phase == "random"):
            self.init_phase = _values("init_phase", init_phase, n)
        self.rest_offset: FloatArray | None = None
        if rest_offset is not None:
            self.rest_offset = _values("rest_offset", rest_offset, n)
        self.kp: FloatArray | None = None
        self.kd: FloatArray | None = None
        self.ctrl_mid: FloatArray | None = None
        self.ctrl_half: FloatArray | None = None
        if mode == "position":
            self._make_servos(model, kp, kd)
        else:
            self._torque_scale(model)
        self._check_physical_ranges(model, cpg)

    # ------------------------------------------------------------------ the maps
    def inputs(self, action: np.ndarray) -> FloatArray:
        """The CPG inputs of float64 actions ``(k,)`` or ``(N, k)``, clipped to ``[-1, 1]``."""
        a = np.minimum(np.maximum(action, -1.0), 1.0)  # np.clip costs 3x more here
        if a.ndim == 1:
            return self.u0 + a @ self.U
        # One (1, k) @ (k, w) product per env: the single env's vector-matrix product, bit
        # for bit (one (N, k) @ (k, w) product rounds differently).
        return self.u0 + np.matmul(a[:, None, :], self.U)[:, 0]

    def commands(self, x: FloatArray) -> FloatArray:
        """``ctrl`` of CPG outputs ``x`` (``(..., n)``, channel order), in actuator order.
        MuJoCo clamps ``ctrl`` to the ctrlrange itself."""
        out = x
        if self.ctrl_mid is not None and self.ctrl_half is not None:
            out = self.ctrl_mid + self.ctrl_half * x
        return out if self.actuator_order is None else out[..., self.actuator_order]

    def features(self, state: FloatArray) -> FloatArray:
        """The observation's CPG part of states ``(..., 5 n)``: ``sin(phi)``, ``cos(phi)``,
        then the rest of the state times :attr:`feature_scale`."""
        n = self.n_channels
        phi = state[..., :n]
        return np.concatenate(
            [np.sin(phi), np.cos(phi), state[..., n:] * self.feature_scale], axis=-1
        )

    def draw_phase(self, rng: np.random.Generator) -> FloatArray:
        """The phases of a reset: uniform in ``[0, 2 pi)`` from ``rng``, or the fixed ones."""
        if isinstance(self.init_phase, str):
            return rng.uniform(0.0, 2.0 * np.pi, self.n_channels)
        return self.init_phase

    def action_for(self, **values: Any) -> np.ndarray:
        """The action that sets the learned inputs to the given values (others at mid-range),
        in the constructor's units, one number or one per element, within their ranges."""
        return action_for(self.layout, values)

    # ------------------------------------------------------------------ set-up
    @staticmethod
    def _actuator_order(actuators: np.ndarray) -> np.ndarray | None:
        # Commands are written to data.ctrl in actuator order; channel c drives actuator
        # actuators[c], so the inverse permutation takes CPG outputs into actuator order.
        n = len(actuators)
        order = np.empty(n, dtype=int)
        order[actuators] = np.arange(n)
        return None if np.all(order == np.arange(n)) else order

    def _torque_scale(self, model: mujoco.MjModel) -> None:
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
        self.ctrl_mid = ctrl_range.mean(axis=1)
        self.ctrl_half = (ctrl_range[:, 1] - ctrl_range[:, 0]) / 2

    def _make_servos(self, model: mujoco.MjModel, kp: Any, kd: Any) -> None:
        """Motors become PD servos with gains kp, kd, which MuJoCo evaluates at every physics
        step; the model's own servos keep their gains and force limits, unless kp or kd is
        given."""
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
            _motors_to_servos(model, act[motor] if servo.any() else act, kp[motor], kd[motor])

    def _check_physical_ranges(self, model: mujoco.MjModel, cpg: CPG) -> None:
        """Every value the CPG inputs can take (fixed, or anywhere in a learned range) within
        physical bounds: a frequency in (0, Nyquist of the physics rate) Hz; an amplitude no
        wider than the joint's range (position mode, rad) or 2 (torque mode, half ctrlranges);
        an offset within the joint's range, with 10 % of its width to spare (the Ant's ankle
        preset sits just past a limit), or within [-1, 1] in torque mode."""
        spread = np.abs(self.U).sum(axis=0)
        low, high = self.u0 - spread, self.u0 + spread
        slices = cpg.input_slices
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


def _input_map(
    cpg: CPG, specs: dict[str, Any], sizes: dict[str, int]
) -> tuple[tuple[ActionBlock, ...], FloatArray, FloatArray, dict[str, FloatArray]]:
    """The layout and the affine map ``u = u0 + action @ U``; and the largest magnitude each
    input can take, per CPG element (for scaling the observation)."""
    slices = cpg.input_slices
    width = slices["offset"].stop
    u0 = np.zeros(width)
    rows: list[np.ndarray] = []
    blocks: list[ActionBlock] = []
    bounds: dict[str, np.ndarray] = {}
    for name, cpg_key, scale in _INPUTS:
        spec, size = specs[name], sizes[name]
        idx = np.arange(slices[cpg_key].start, slices[cpg_key].stop)
        if _is_learned(spec):
            low, high = _learned_range(name, spec, size)
            # A shared frequency is one action entry driving every channel's omega.
            repeat = idx.size // size if size else 0
            block = np.zeros((size, width))
            block[np.arange(size).repeat(repeat), idx] = np.repeat((high - low) / 2 * scale, repeat)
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
    return tuple(blocks), u0, np.vstack(rows), bounds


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


def _feature_scale(amp_bound: np.ndarray, off_bound: np.ndarray, cpg: CPG) -> FloatArray:
    """State layout ``[phi | r | delta | r' | delta']``: everything after phi scaled to O(1)."""
    amp_scale = np.where(amp_bound > 0, amp_bound, 1.0)
    off_scale = np.where(off_bound > 0, off_bound, 1.0)
    return 1.0 / np.concatenate(
        [amp_scale, off_scale, amp_scale * cpg.a / 2, off_scale * cpg.b / 2]
    )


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
