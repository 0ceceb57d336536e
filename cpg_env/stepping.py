"""One command per physics step: how the CPG layers (:class:`~cpg_env.CPGAction`,
:class:`~cpg_env.foot_space.FootSpaceCPG`) step a MuJoCo robot whose own ``step`` holds one
``ctrl`` over its ``frame_skip`` physics steps.

A layer owns three buffers of ``(frame_skip, nu)``: the commands of the next env step, which it
writes before calling the robot's ``step``, and the actuator forces and velocities of each
physics step, which it reads after. :func:`drive` hands them to the robot: a registered robot
plays them in Gymnasium's stepping hook, ``MujocoEnv._step_mujoco_simulation(ctrl, n_frames)``
(:class:`PerStepCommandsMixin`); a foreign env wrapped by hand gets its ``do_simulation``
replaced on the instance, the one way into an env that offers no hook.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
from gymnasium.envs.mujoco import MujocoEnv
from numpy.typing import NDArray

__all__ = ["PerStepCommandsMixin", "drive", "play_commands"]

FloatArray = NDArray[np.float64]
Buffers = tuple[FloatArray, FloatArray, FloatArray]


def play_commands(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    commands: FloatArray,
    forces: FloatArray,
    velocities: FloatArray,
) -> None:
    """One ``mj_step`` per row of ``commands``, each step's ``actuator_force`` and
    ``actuator_velocity`` into the rows of ``forces`` and ``velocities``; then
    ``mj_rnePostConstraint``, as Gymnasium's stepping ends (``cfrc_ext``)."""
    ctrl, force, velocity = data.ctrl, data.actuator_force, data.actuator_velocity
    for command, applied, moved in zip(commands, forces, velocities, strict=True):
        ctrl[:] = command
        mujoco.mj_step(model, data)
        applied[:] = force
        moved[:] = velocity
    mujoco.mj_rnePostConstraint(model, data)


class PerStepCommandsMixin:
    """For the registered robots (put it before ``MujocoEnv`` in the bases): Gymnasium's
    stepping hook plays the commands of the buffers :meth:`attach_commands` was given, one per
    physics step; until then, Gymnasium's own stepping (one ``ctrl`` held)."""

    model: mujoco.MjModel
    data: mujoco.MjData
    _per_step: Buffers | None = None

    @property
    def commands_attached(self) -> bool:
        """Whether a CPG layer drives the physics."""
        return self._per_step is not None

    def attach_commands(
        self, commands: FloatArray, forces: FloatArray, velocities: FloatArray
    ) -> None:
        """Play ``commands`` at every env step from now on, recording into the others."""
        self._per_step = (commands, forces, velocities)

    def _step_mujoco_simulation(self, ctrl: Any, n_frames: int) -> None:
        if self._per_step is None:
            super()._step_mujoco_simulation(ctrl, n_frames)  # type: ignore[misc]
            return
        play_commands(self.model, self.data, *self._per_step)


def drive(
    robot: MujocoEnv, commands: FloatArray, forces: FloatArray, velocities: FloatArray
) -> None:
    """Make ``robot`` play ``commands`` (see the module docstring): through its stepping hook
    if it is a :class:`PerStepCommandsMixin`, else by replacing ``do_simulation`` on it."""
    if isinstance(robot, PerStepCommandsMixin):
        robot.attach_commands(commands, forces, velocities)
        return
    model, data = robot.model, robot.data

    def do_simulation(ctrl: Any, n_frames: int) -> None:
        play_commands(model, data, commands, forces, velocities)

    robot.do_simulation = do_simulation  # type: ignore[method-assign]
