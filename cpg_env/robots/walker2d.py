"""Walker2d: Gymnasium's Walker2d-v5, a planar biped, its six hinges as CPG channels.

Channels, in joint (and actuator) order: thigh_joint, leg_joint, foot_joint (the right leg's
hip, knee and ankle), then thigh_left_joint, leg_left_joint, foot_left_joint (gears 100). The
task is Walker2d-v5's (:class:`~cpg_env.robots.hopper.PlanarTask`, the Hopper's formulas
without a state range): forward speed, a survival reward while the torso's height is in
(0.8, 2) m and its angle in (-1, 1) rad, and the episode ends when it is not.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.envs.mujoco import walker2d_v5

from cpg_env.robots._mujoco import ActuatorForceInfoMixin
from cpg_env.robots.hopper import PlanarSettingsMixin, PlanarTask
from cpg_env.robots.task import RobotParts, with_defaults
from cpg_env.stepping import PerStepCommandsMixin

__all__ = [
    "CHANNELS",
    "WALKER2D",
    "WALKER2D_CPG",
    "WALKER2D_OPEN_LOOP",
    "Walker2dEnv",
    "Walker2dRawEnv",
    "Walker2dTask",
]

CHANNELS = (
    "thigh_joint", "leg_joint", "foot_joint", "thigh_left_joint", "leg_left_joint",
    "foot_left_joint",
)  # fmt: skip
# Each leg's knee and ankle to its hip, the two hips to each other: a tree.
COUPLING = [(0, 3), (0, 1), (1, 2), (3, 4), (4, 5)]


class Walker2dEnv(PerStepCommandsMixin, PlanarSettingsMixin, walker2d_v5.Walker2dEnv):
    """Walker2d-v5 exactly, stepping one command per physics step when a CPG drives it."""


class Walker2dRawEnv(ActuatorForceInfoMixin, Walker2dEnv):
    """The raw twin: :class:`Walker2dEnv` with ``info["actuator_force"]``."""


class Walker2dTask(PlanarTask):
    """Walker2d-v5 for a batch: the Hopper's formulas, without a state range (its settings
    say so)."""


# Position mode (PD servos at the CPG's targets), as the Hopper's.
WALKER2D_CPG = {
    "mode": "position",
    "channels": CHANNELS,
    "coupling": COUPLING,
    "amplitude": {"low": 0.0, "high": 0.8},  # rad
    "frequency": {"low": 0.5, "high": 3.0},  # Hz
    "phase_shift": {"low": -np.pi, "high": np.pi},  # rad
    # offsets within each joint's range: thighs and legs [-150, 0] deg, feet [-45, 45] deg
    "offset": {"low": np.tile([-1.0, -1.0, -0.5], 2), "high": np.tile([0.2, 0.2, 0.5], 2)},
    "kp": 100.0,  # N m / rad
    "kd": 10.0,  # N m s / rad
}

# The best of 100 random fixed settings (`python benchmarks/presets.py walker2d --samples 100`,
# seed 0; median one-episode return 26.7): 208 over the 10 evaluation episodes; it shuffles
# and falls. With the PD gains searched too (`--gains 0.3 3`, 150 samples) the best scored 455
# at 0.84 times these gains: still a fall, so the gains stay.
WALKER2D_OPEN_LOOP: dict[str, Any] = {
    "amplitude": [0.146135, 0.625665, 0.217375, 0.452604, 0.516812, 0.159742],
    "frequency": 0.586017,
    "phase_shift": [3.060121, 1.994221, -2.36433, 2.186356, -1.519713],
    "offset": [-0.703258, -0.07286, 0.257362, 0.015149, -0.836018, 0.247586],
}

WALKER2D = RobotParts(
    Walker2dEnv,
    Walker2dRawEnv,
    Walker2dTask,
    with_defaults(WALKER2D_CPG),
    WALKER2D_OPEN_LOOP,
)
