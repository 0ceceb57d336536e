"""The foot-space CPG's formulas that need neither MuJoCo nor Gymnasium: CPG-RL's foot
trajectory (:class:`FootTrajectory`), the command prior (:class:`CommandPrior`), the gaits'
phase patterns, and the maps from a CPG state to the observation and from a command to the CPG's
inputs. :class:`cpg_env.foot_space.FootSpaceCPG` (the env) and :class:`cpg_env.deploy.Controller`
(the runtime on a robot) both run them, so a robot computes what the env computed, bit for bit.
Equations and defaults: docs/foot_space.md.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cpg_env.cpg import nearest_shifts

__all__ = [
    "COMMAND_PRIOR",
    "DUTY_FACTOR",
    "GAITS",
    "LEG_COUPLING",
    "QUADRUPED_LEGS",
    "CommandPrior",
    "FootTrajectory",
    "foot_features",
    "prior_inputs",
]

FloatArray = NDArray[np.float64]
TWO_PI = 2.0 * np.pi

QUADRUPED_LEGS = ("FR", "FL", "RR", "RL")
# Leg phases (rad) of FR, FL, RR, RL, the phase of a leg being where its swing starts. The same
# patterns as the Go1's joint-space presets (cpg_env.robots.go1, its thighs' phases).
GAITS: Mapping[str, tuple[float, float, float, float]] = {
    "trot": (0.0, np.pi, np.pi, 0.0),  # diagonal pairs together
    "pace": (0.0, np.pi, 0.0, np.pi),  # same-side pairs together
    "bound": (0.0, 0.0, np.pi, np.pi),  # front pair, then rear pair
    "walk": (np.pi, 0.0, 0.5 * np.pi, 1.5 * np.pi),  # one foot at a time: FL, RR, FR, RL
    "pronk": (0.0, 0.0, 0.0, 0.0),  # all four together
}
# A tree (FR-FL, FR-RR, FL-RL): every set of phase shifts on it is consistent, learned ones too.
LEG_COUPLING = ((0, 1), (0, 2), (1, 3))


@dataclass(frozen=True)
class FootTrajectory:
    """CPG-RL's map from an oscillator's amplitude ``r`` and phase ``theta`` to a foot target.

    Relative to the nominal foot position ``(x0, y0, -body_height)`` (in the trunk frame, from the
    leg's abduction joint)::

        x = x0 - step_length (r - 1) cos(theta) cos(psi)
        y = y0 - step_length (r - 1) cos(theta) sin(psi)
        z = -body_height + ground_clearance sin(theta)      where sin(theta) > 0 (swing)
            -body_height + ground_penetration sin(theta)    elsewhere (stance)

    so ``r`` in ``[1, 2]`` sets the step from zero to ``2 step_length`` long; the foot moves
    forward in swing and back in stance, along the trunk's x axis (``psi = 0``, CPG-RL's
    forward step) or, with a step direction ``psi`` per leg, along ``(cos psi, sin psi)``:
    ``psi = pi/2`` steps to the left, opposite directions of the left and right legs turn.
    Lengths in m, angles in rad.

    Attributes:
        step_length: CPG-RL's ``d_step``, the largest half step.
        body_height: CPG-RL's ``h``, the foot's nominal depth below the hip.
        ground_clearance: ``g_c``, the swing foot's highest rise above nominal.
        ground_penetration: ``g_p``, the stance foot's deepest push below nominal.
        nominal_xy: ``(legs, 2)`` foot positions ``(x0, y0)`` relative to the abduction joints.
        linear_stance: the command prior's stance (:class:`CommandPrior`): in stance
            (``theta mod 2 pi`` in ``[pi, 2 pi)``) the foot moves along the step at constant
            speed, ``x = x0 + step_length (r - 1) (3 - 2 theta / pi) cos(psi)`` (and ``y``),
            instead of ``- step_length (r - 1) cos(theta) cos(psi)``; the swing is unchanged.
        lift_step: with ``> 0``, the rise and the push of every foot are scaled by
            ``clip(max over legs of step_length (r - 1) / lift_step, 0, 1)``: with zero steps the
            feet stay on the ground, so a robot whose steps are zero stands (m).
    """

    step_length: float
    body_height: float
    ground_clearance: float
    ground_penetration: float
    nominal_xy: FloatArray
    linear_stance: bool = False
    lift_step: float = 0.0

    def targets(
        self,
        r: FloatArray,
        theta: FloatArray,
        hip: FloatArray,
        direction: FloatArray | None = None,
    ) -> FloatArray:
        """Foot targets ``(..., legs, 3)`` in the trunk frame of ``r``, ``theta`` ``(..., legs)``
        and the legs' abduction joints ``hip`` ``(legs, 3)``; ``direction``: each leg's step
        direction ``psi`` ``(..., legs)``, or None for steps along x."""
        sin = np.sin(theta)
        rise = np.where(sin > 0.0, self.ground_clearance, self.ground_penetration) * sin
        if self.linear_stance:
            phase = np.mod(theta, TWO_PI)
            # the step's position in [-1, 1]: -cos(theta) in swing, linear in phase in stance
            along = np.where(phase < np.pi, -np.cos(theta), 3.0 - phase * (2.0 / np.pi))
            step = -self.step_length * (r - 1.0) * along
        else:
            step = self.step_length * (r - 1.0) * np.cos(theta)
        if self.lift_step > 0.0:
            half = self.step_length * (r - 1.0).max(axis=-1, keepdims=True)
            rise = rise * np.clip(half * (1.0 / self.lift_step), 0.0, 1.0)
        out = np.empty((*r.shape, 3))
        if direction is None:
            out[..., 0] = hip[:, 0] + self.nominal_xy[:, 0] - step
            out[..., 1] = hip[:, 1] + self.nominal_xy[:, 1]
        else:
            out[..., 0] = hip[:, 0] + self.nominal_xy[:, 0] - step * np.cos(direction)
            out[..., 1] = hip[:, 1] + self.nominal_xy[:, 1] - step * np.sin(direction)
        out[..., 2] = hip[:, 2] - self.body_height + rise
        return out


# The command prior's defaults (docs/foot_space.md): a trot at a fixed 3 Hz whose half steps
# stay inside an ellipse of 0.09 m forward, 0.06 m backward and 0.04 m sideways; the feet lift
# fully from half steps of 1 cm; the policy's corrections reach 4 cm per half-step component
# and 1 Hz of frequency.
COMMAND_PRIOR: Mapping[str, float] = {
    "frequency": 3.0,
    "step_forward": 0.09,
    "step_backward": 0.06,
    "step_lateral": 0.04,
    "lift_step": 0.01,
    "correction_step": 0.04,
    "correction_frequency": 1.0,
}
# The stance's share of a cycle in CPG-RL's trajectory (stance where sin(theta) <= 0).
DUTY_FACTOR = 0.5


@dataclass(frozen=True)
class CommandPrior:
    """A gait that follows a velocity command open loop: each leg's half step from the
    planar velocity that the commanded trunk motion gives at its nominal foot.

    For a command ``(vx, vy, wz)`` (trunk frame; m/s, m/s, rad/s) and a leg whose nominal
    foot lies at ``(x_i, y_i)`` from the trunk's origin, ``v_i = (vx - wz y_i, vy + wz x_i)``.
    A stance foot that stays on the ground moves at ``-v_i`` in the trunk frame; with the
    linear stance of :class:`FootTrajectory` it covers ``2 |h|`` in ``duty / f`` s, so the half
    step is ``h_i = duty v_i / (2 f)``. All legs' half steps are scaled by one factor
    ``k <= 1``, the largest that keeps every one inside the ellipse of semi-axes
    ``step_forward`` (``h_x >= 0``) or ``step_backward`` and ``step_lateral``, so that a too
    fast command gives the same motion slower. The CPG's inputs of a half step ``h`` (plus the
    policy's correction) are ``mu = 1 + |h| / step_length`` and ``psi = atan2(h_y, h_x)``;
    the frequency is fixed, ``frequency`` Hz (plus the correction). Zero command: zero steps.

    Attributes:
        frequency: the gait's frequency, Hz, the same at every speed.
        step_forward, step_backward, step_lateral: the ellipse's semi-axes, m.
        lift_step: :attr:`FootTrajectory.lift_step`, m.
        correction_step: the largest correction of each half-step component, m.
        correction_frequency: the largest correction of each leg's frequency, Hz.
        reference_xy: ``(legs, 2)`` nominal feet relative to the trunk's origin, m.
        duty: the stance's share of a cycle (CPG-RL's trajectory: 0.5).
    """

    frequency: float
    step_forward: float
    step_backward: float
    step_lateral: float
    lift_step: float
    correction_step: float
    correction_frequency: float
    reference_xy: FloatArray
    duty: float = DUTY_FACTOR

    @classmethod
    def create(cls, spec: Mapping[str, Any] | bool, reference_xy: FloatArray) -> CommandPrior:
        """From ``True`` (the defaults, :data:`COMMAND_PRIOR`) or a mapping that overrides
        some of them; every value checked."""
        given: Mapping[str, Any] = {} if spec is True else spec  # type: ignore[assignment]
        if not isinstance(given, Mapping):
            raise ValueError(
                f"command_prior must be True or a mapping of {', '.join(COMMAND_PRIOR)}, "
                f"got {spec!r}"
            )
        unknown = sorted(set(map(str, given)) - set(COMMAND_PRIOR))
        if unknown:
            raise ValueError(
                f"command_prior got unknown key(s) {', '.join(unknown)}; keys: "
                f"{', '.join(COMMAND_PRIOR)}"
            )
        values = {**COMMAND_PRIOR, **given}
        for name, value in values.items():
            ok = isinstance(value, (int, float)) and not isinstance(value, bool)
            positive = name.startswith(("freq", "step"))  # the others may be zero
            if not ok or not np.isfinite(value) or value < 0 or (value == 0 and positive):
                raise ValueError(
                    f"command_prior[{name!r}] must be a finite number "
                    f"{'> 0' if positive else '>= 0'}, got {value!r}"
                )
        return cls(**{k: float(v) for k, v in values.items()}, reference_xy=reference_xy)

    def leg_velocities(self, command: FloatArray) -> FloatArray:
        """``v_i`` ``(..., legs, 2)`` of commands ``(..., 3)``."""
        x, y = self.reference_xy[:, 0], self.reference_xy[:, 1]
        vx, vy, wz = command[..., 0:1], command[..., 1:2], command[..., 2:3]
        out = np.empty((*command.shape[:-1], len(x), 2))
        out[..., 0] = vx - wz * y
        out[..., 1] = vy + wz * x
        return out

    def half_steps(self, command: FloatArray) -> FloatArray:
        """The prior's half steps ``h_i`` ``(..., legs, 2)`` (trunk frame, m) of commands
        ``(..., 3)``, scaled together into the step ellipse."""
        h = self.leg_velocities(command) * (self.duty / (2.0 * self.frequency))
        reach = np.where(h[..., 0] >= 0.0, self.step_forward, self.step_backward)
        size = np.sqrt(np.square(h[..., 0] / reach) + np.square(h[..., 1] / self.step_lateral))
        scale = 1.0 / np.maximum(size.max(axis=-1, keepdims=True), 1.0)
        return h * scale[..., None]


def foot_features(state: FloatArray, feature_scale: FloatArray, steers: bool) -> FloatArray:
    """The observation's CPG part of foot-space CPG states ``(..., 5n)``: ``r`` and ``r'``
    times ``feature_scale`` ``(2n,)``, ``sin(theta)``, ``cos(theta)`` (and ``psi`` when the legs
    steer)."""
    n = state.shape[-1] // 5
    theta = state[..., :n]
    amplitudes = np.concatenate([state[..., n : 2 * n], state[..., 3 * n : 4 * n]], axis=-1)
    parts = [amplitudes * feature_scale, np.sin(theta), np.cos(theta)]
    if steers:
        parts.append(state[..., 2 * n : 3 * n])
    return np.concatenate(parts, axis=-1)


def prior_inputs(
    prior: CommandPrior,
    step_length: float,
    phase_shifts: FloatArray,
    command: FloatArray,
    corrections: FloatArray | None,
    direction: FloatArray | None = None,
) -> FloatArray:
    """The CPG's inputs ``(N, 3n + m)``, laid out ``[omega | dp | R | offset]``, of the prior at
    commands ``(N, 3)``: ``omega`` of ``frequency + df``, the gait's ``phase_shifts`` ``(m,)``
    (or each env's, ``(N, m)``),
    ``mu = 1 + |h| / step_length`` and ``psi = atan2(h_y, h_x)`` of
    ``h = half_steps(command) + dh``; ``corrections``: clipped actions ``(N, 3n)``,
    ``[step_x | step_y | frequency]`` per leg in ``[-1, 1]``, or None (the joint-target twin:
    the prior alone); ``direction``: the CPG's step-direction states ``(N, n)``, or None (at a
    reset). Given them, each ``psi`` is taken modulo 2 pi nearest to its leg's state
    (:func:`cpg_env.cpg.nearest_shifts`), so the critically damped direction turns the short
    way: a step that points backward (``psi`` near pi) would otherwise turn through forward
    whenever a small correction flipped ``h_y``'s sign (``atan2`` jumps from pi to -pi)."""
    n = prior.reference_xy.shape[0]
    m = phase_shifts.shape[-1]
    h = prior.half_steps(command)
    f = np.full((len(command), n), prior.frequency)
    if corrections is not None:
        # corrections [step_x | step_y | ...] as (N, n, 2): a reshape, no copy
        steps = corrections[:, : 2 * n].reshape(len(command), 2, n).transpose(0, 2, 1)
        h = h + prior.correction_step * steps
        f = np.maximum(f + prior.correction_frequency * corrections[:, 2 * n :], 0.0)
    u = np.empty((len(command), 3 * n + m))
    u[:, :n] = TWO_PI * f
    u[:, n : n + m] = phase_shifts
    u[:, n + m : 2 * n + m] = 1.0 + np.sqrt(np.square(h).sum(axis=-1)) / step_length
    psi = np.arctan2(h[..., 1], h[..., 0])
    u[:, 2 * n + m :] = psi if direction is None else nearest_shifts(psi, direction)
    return u
