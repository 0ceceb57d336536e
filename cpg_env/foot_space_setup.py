"""How :class:`cpg_env.foot_space.FootSpaceCPG` is built: its settings checked and turned into
the legs' servos, the command prior, the gait command, the affine map from action to CPG inputs
and the observation's layout. A mixin of the layer (its set-up, run once); the layer's module
has the formulas and the stepping that run every step.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.envs.mujoco import MujocoEnv
from numpy.typing import ArrayLike, NDArray

from cpg_env.action_map import SERVO, ActionBlock, actuator_kinds
from cpg_env.cpg import CPG, phase_shifts_for
from cpg_env.foot_trajectory import GAITS, LEG_COUPLING, CommandPrior, FootTrajectory
from cpg_env.gait_command import HOLD, GaitSchedule
from cpg_env.legs import Legs

__all__ = ["AMPLITUDE", "FREQUENCY", "FootSpaceSetup"]

FloatArray = NDArray[np.float64]

AMPLITUDE = {"low": 1.0, "high": 2.0}  # CPG-RL's mu
FREQUENCY = {"low": 0.0, "high": 6.0}  # Hz


def _range(name: str, spec: Any, size: int) -> tuple[FloatArray, FloatArray]:
    """A learned input's ``{"low", "high"}`` as ``size`` values each, checked."""
    if not isinstance(spec, Mapping) or set(spec) != {"low", "high"}:
        raise ValueError(f"{name} must be a range {{'low': ..., 'high': ...}}, got {spec!r}")
    low, high = (
        np.broadcast_to(np.asarray(spec[k], dtype=float), (size,)).copy() for k in ("low", "high")
    )
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))) or np.any(high < low):
        raise ValueError(f"{name} must have finite low <= high, got {low} and {high}")
    return low, high


def _rate(name: str, value: Any) -> float:
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not value > 0:
        raise ValueError(f"{name} must be a number > 0 (1/s), got {value!r}")
    return float(value)


def _length(name: str, value: Any) -> float:
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not value >= 0:
        raise ValueError(f"{name} must be a number >= 0 (m), got {value!r}")
    return float(value)


class FootSpaceSetup:
    """The set-up methods of :class:`~cpg_env.foot_space.FootSpaceCPG` (which sets the
    attributes below before calling them)."""

    legs: Legs
    cpg: CPG
    prior: CommandPrior | None
    trajectory: FootTrajectory
    residual_scale: float | None
    servos: NDArray[np.intp]
    steers: bool
    gait_schedule: GaitSchedule | None
    u0: FloatArray
    U: FloatArray
    # the wrapper's spaces (gymnasium types them on Env); set here
    action_space: Any
    observation_space: Any

    def _leg_servos(self, model: mujoco.MjModel) -> NDArray[np.intp]:
        """Actuator of each leg joint, ``(legs * 3,)`` in leg order; each must be a servo."""
        joint_actuator = {int(model.actuator_trnid[i, 0]): i for i in range(model.nu)}
        kinds = actuator_kinds(model)
        out = []
        for leg in self.legs.geometries:
            if len(leg.joints) != 3:
                raise ValueError(f"leg {leg.name}: its LegGeometry must name its 3 joints")
            for name in leg.joints:
                act = joint_actuator.get(model.joint(name).id)
                if act is None or kinds[act] != SERVO:
                    got = "no actuator" if act is None else f"a {kinds[act]}"
                    raise ValueError(
                        f"leg {leg.name}: joint {name!r} needs a position servo, got {got}"
                    )
                out.append(act)
        return np.array(out)

    def _nominal_xy(self, nominal_xy: ArrayLike | None) -> FloatArray:
        n = len(self.legs.names)
        if nominal_xy is None:
            return np.stack([np.zeros(n), self.legs.side * self.legs.hip_offset], axis=1)
        arr = np.asarray(nominal_xy, dtype=float)
        if arr.shape not in ((2,), (n, 2)) or not np.all(np.isfinite(arr)):
            raise ValueError(f"nominal_xy must be finite, (2,) or ({n}, 2), got {nominal_xy!r}")
        return np.broadcast_to(arr, (n, 2)).copy()

    def _build_prior(
        self,
        robot: MujocoEnv,
        spec: Mapping[str, Any] | bool | None,
        joint_residual: float | None,
        nominal: FloatArray,
        *ranges: Any,
    ) -> CommandPrior | None:
        if joint_residual is not None and (spec is None or spec is False):
            raise ValueError(
                "joint_residual (the joint-target twin around the prior) needs command_prior"
            )
        if spec is None or spec is False:
            return None
        if any(r is not None for r in ranges):
            raise ValueError(
                "command_prior sets the steps itself: amplitude, frequency and step_direction "
                f"must be None with it, got {ranges}"
            )
        if joint_residual is not None and not (
            isinstance(joint_residual, (int, float)) and not isinstance(joint_residual, bool)
            and np.isfinite(joint_residual) and joint_residual > 0
        ):  # fmt: skip
            raise ValueError(f"joint_residual must be a number > 0 (rad), got {joint_residual!r}")
        task: Any = getattr(robot, "task", None)
        if np.shape(getattr(task, "command", None)) != (1, 3):  # type: ignore[arg-type]
            raise ValueError(
                f"command_prior needs a robot with a velocity command, got {type(robot).__name__}"
            )
        #: the robot's task, whose ``command`` ``(1, 3)`` is the live command
        self._task: Any = task
        reference = self.legs.hip[:, :2] + nominal
        return CommandPrior.create(spec, reference)

    def _build_gaits(
        self, gaits: Sequence[str] | None, interval: float | None, gait: str | None,
        control_dt: float,
    ) -> GaitSchedule | None:  # fmt: skip
        if gaits is None:
            if interval is not None:
                raise ValueError(f"gait_interval needs gaits, got gait_interval={interval!r}")
            return None
        if gait is None or self.cpg.n != 4:
            raise ValueError(
                "gaits (the gait as part of the command) needs a gait of the four legs' "
                f"{sorted(GAITS)}, not learned phase shifts; got gait={gait!r}"
            )
        schedule = GaitSchedule(gaits, GAITS, LEG_COUPLING, interval, control_dt)
        if gait not in schedule.gaits:
            raise ValueError(f"gait must be one of gaits {list(schedule.gaits)}, got {gait!r}")
        schedule.reset([0], [schedule.position(gait)], [HOLD])  # until the first reset
        return schedule

    def _build_prior_action(self) -> None:
        """The action of the prior: corrections ``[step_x | step_y | frequency]`` per leg,
        or the joint-target twin's residuals."""
        prior, n = self.prior, self.cpg.n
        assert prior is not None
        if self.residual_scale is not None:
            k = len(self.servos)
            blocks = [ActionBlock("joint_residual", 0, k, np.full(k, -self.residual_scale),
                                  np.full(k, self.residual_scale))]  # fmt: skip
        else:
            step, freq = prior.correction_step, prior.correction_frequency
            blocks = [
                ActionBlock("step_x", 0, n, np.full(n, -step), np.full(n, step)),
                ActionBlock("step_y", n, n, np.full(n, -step), np.full(n, step)),
                ActionBlock("frequency", 2 * n, n, np.full(n, -freq), np.full(n, freq)),
            ]
        self._layout = blocks
        self.action_layout = tuple((b.name, b.low, b.high) for b in blocks)
        size = sum(b.size for b in blocks)
        self.action_space = spaces.Box(-1.0, 1.0, (size,), np.float32)
        # The observation scales r by the largest amplitude: mu of the largest half step.
        largest = max(prior.step_forward, prior.step_backward, prior.step_lateral)
        self._amp_high = 1.0 + (largest + np.sqrt(2.0) * prior.correction_step) / (
            self.trajectory.step_length
        )
        slices = self.cpg.input_slices
        self._prior_dp = self.u0[slices["dp"]].copy()

    def _build_action(
        self,
        gait: str | None,
        amplitude: Mapping[str, Any] | None,
        frequency: Any,
        step_direction: Mapping[str, Any] | None,
    ) -> None:
        """The affine map from action to the CPG's inputs, ``u = u0 + action @ U``."""
        n, m = self.cpg.n, self.cpg.m
        slices = self.cpg.input_slices
        amp = _range("amplitude", AMPLITUDE if amplitude is None else amplitude, n)
        freq = _range("frequency", FREQUENCY if frequency is None else frequency, n)
        blocks = [
            ("amplitude", slices["R"], *amp, 1.0),
            ("frequency", slices["omega"], *freq, 2 * np.pi),  # Hz to rad/s
        ]
        u0 = np.zeros(slices["offset"].stop)
        if gait is None:
            blocks.append(("phase_shift", slices["dp"], np.full(m, -np.pi), np.full(m, np.pi), 1.0))
        elif gait in GAITS and n == 4:
            u0[slices["dp"]] = phase_shifts_for(GAITS[gait], [list(p) for p in LEG_COUPLING])
        else:
            raise ValueError(
                f"gait must be one of {sorted(GAITS)} (four legs) or None, got {gait!r}"
            )
        if step_direction is not None:
            psi = _range("step_direction", step_direction, n)
            if np.any(psi[0] < -np.pi) or np.any(psi[1] > np.pi):
                raise ValueError(f"step_direction must lie in [-pi, pi], got {step_direction!r}")
            blocks.append(("step_direction", slices["offset"], *psi, 1.0))
        low, high = np.concatenate([b[2] for b in blocks]), np.concatenate([b[3] for b in blocks])
        if np.any(low[:n] < 0):
            raise ValueError(f"amplitude['low'] must be >= 0, got {low[:n]}")
        columns = np.concatenate([np.arange(u0.size)[where] for _, where, *_ in blocks])
        scale = np.concatenate([np.full(b[2].size, b[4]) for b in blocks])
        #: the CPG's inputs of an action are ``u0 + clip(action, -1, 1) @ U``; ``u_reset`` those
        #: of a reset (the vector env reads all three)
        self.U = np.zeros((low.size, u0.size))
        self.U[np.arange(low.size), columns] = (high - low) / 2 * scale
        u0[columns] = (high + low) / 2 * scale
        self.u0 = u0
        self.u_reset = u0.copy()
        self.u_reset[slices["R"]] = 1.0  # start at zero step length: r = 1, r' = 0
        starts = np.cumsum([0] + [b[2].size for b in blocks])
        self._layout = [
            ActionBlock(name, int(start), b_low.size, b_low, b_high)
            for (name, _, b_low, b_high, _), start in zip(blocks, starts, strict=False)
        ]
        #: ``(name, low, high)`` of each learned input, in action order
        self.action_layout = tuple((b.name, b.low, b.high) for b in self._layout)
        self.action_space = spaces.Box(-1.0, 1.0, (low.size,), np.float32)
        self._amp_high = max(float(high[:n].max()), 1e-9)

    def _build_observation(self, base: spaces.Space) -> None:
        if not isinstance(base, spaces.Box) or len(base.shape) != 1:
            raise ValueError(f"the robot's observation space must be a 1-d Box, got {base}")
        n = self.cpg.n
        #: scales of ``r`` and ``r'`` in the observation
        self.feature_scale = np.concatenate(
            [np.full(n, 1.0 / self._amp_high), np.full(n, 2.0 / (self._amp_high * self.cpg.a))]
        )
        k = (5 if self.steers else 4) * n
        g = 0 if self.gait_schedule is None else len(self.gait_schedule.gaits)
        self.observation_space = spaces.Box(
            np.concatenate([np.broadcast_to(base.low, base.shape), np.full(k, -np.inf),
                            np.zeros(g)]),
            np.concatenate([np.broadcast_to(base.high, base.shape), np.full(k, np.inf),
                            np.ones(g)]),
            dtype=np.float64,
        )  # fmt: skip
        self.observation_structure = {
            "robot": int(base.shape[0]),
            "amplitude": n,
            "amplitude_rate": n,
            "sin_phase": n,
            "cos_phase": n,
            **({"step_direction": n} if self.steers else {}),
            **({"gait_command": g} if g else {}),
        }
