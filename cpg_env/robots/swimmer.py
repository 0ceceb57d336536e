"""N-joint MuJoCo swimmer, a generalisation of Gymnasium's ``Swimmer-v5``.

The swimmer is a chain of ``n_joints + 1`` capsules (length 1, radius 0.1, density 1000) in the
same viscous fluid as Gymnasium's ``swimmer.xml`` (density 4000, viscosity 0.1, RK4, timestep
0.01), joined by hinges with a +-100 degree range, each driven by a motor with gear 150 and
``ctrlrange`` [-1, 1]. With ``n_joints=2`` the model is physically identical to
``swimmer.xml``.
"""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np
from gymnasium import utils
from gymnasium.envs.mujoco import swimmer_v5
from numpy.typing import NDArray

from cpg_env.physics import FloatArray, PhysicsBackend
from cpg_env.robots._mujoco import ActuatorForceInfoMixin, QuietModelMixin
from cpg_env.robots.task import RobotParts, V5SettingsMixin, V5Task, with_defaults
from cpg_env.stepping import PerStepCommandsMixin

__all__ = [
    "SWIMMER",
    "SWIMMER5",
    "SWIMMER5_CPG",
    "SWIMMER5_OPEN_LOOP",
    "SWIMMER_CPG",
    "SWIMMER_OPEN_LOOP",
    "SwimmerEnv",
    "SwimmerNEnv",
    "SwimmerNRawEnv",
    "SwimmerRawEnv",
    "SwimmerTask",
    "swimmer_xml",
]

_HEADER = """\
<mujoco model="swimmer{n}">
  <compiler angle="degree" inertiafromgeom="true"/>
  <option density="4000" integrator="RK4" timestep="0.01" viscosity="0.1"/>
  <default>
    <geom conaffinity="0" condim="1" contype="0" material="geom" rgba="0.8 0.6 .4 1"/>
    <joint armature="0.1"/>
  </default>
  <asset>
    <texture builtin="gradient" height="100" rgb1="1 1 1" rgb2="0 0 0" type="skybox" width="100"/>
    <texture builtin="flat" height="1278" mark="cross" markrgb="1 1 1" name="texgeom"
      random="0.01" rgb1="0.8 0.6 0.4" rgb2="0.8 0.6 0.4" type="cube" width="127"/>
    <texture builtin="checker" height="100" name="texplane" rgb1="0 0 0" rgb2="0.8 0.8 0.8"
      type="2d" width="100"/>
    <material name="MatPlane" reflectance="0.5" shininess="1" specular="1" texrepeat="30 30"
      texture="texplane"/>
    <material name="geom" texture="texgeom" texuniform="true"/>
  </asset>
  <worldbody>
    <light cutoff="100" diffuse="1 1 1" dir="-0 0 -1.3" directional="true" exponent="1"
      pos="0 0 1.3" specular=".1 .1 .1"/>
    <geom condim="3" material="MatPlane" name="floor" pos="0 0 -0.1" rgba="0.8 0.9 0.8 1"
      size="40 40 0.1" type="plane"/>
    <body name="torso" pos="0 0 0">
      <camera name="track" mode="trackcom" pos="0 -3 3" xyaxes="1 0 0 0 1 1"/>
      <geom density="1000" fromto="1.5 0 0 0.5 0 0" size="0.1" type="capsule"/>
      <joint axis="1 0 0" name="slider1" pos="0 0 0" type="slide"/>
      <joint axis="0 1 0" name="slider2" pos="0 0 0" type="slide"/>
      <joint axis="0 0 1" name="free_body_rot" pos="0 0 0" type="hinge"/>
"""

_LINK = """\
{indent}<body name="link{i}" pos="{x} 0 0">
{indent}  <geom density="1000" fromto="0 0 0 -1 0 0" size="0.1" type="capsule"/>
{indent}  <joint axis="0 0 1" limited="true" name="motor{i}_rot" pos="0 0 0" range="-100 100"
{indent}    type="hinge"/>
"""

_MOTOR = (
    '    <motor name="motor{i}_rot" ctrllimited="true" ctrlrange="-1 1" gear="150.0"'
    ' joint="motor{i}_rot"/>\n'
)


def swimmer_xml(n_joints: int) -> str:
    """Returns the MJCF of a swimmer with ``n_joints`` actuated hinges (``n_joints + 1`` links).

    Bodies are ``torso``, ``link1``, ..., ``link{n_joints}``; the unactuated root joints are
    ``slider1``, ``slider2`` and ``free_body_rot`` (as in Gymnasium's ``swimmer.xml``), followed
    by the hinges ``motor1_rot``, ..., ``motor{n_joints}_rot`` from head to tail. Actuator ``i``
    (also named ``motor{i}_rot``) drives hinge ``i``, so actuators are in joint order.

    Args:
        n_joints: Number of actuated hinges; at least 1.

    Returns:
        The MJCF text.

    Raises:
        TypeError: If ``n_joints`` is not an integer.
        ValueError: If ``n_joints`` is less than 1.
    """
    if isinstance(n_joints, bool) or not isinstance(n_joints, numbers.Integral):
        raise TypeError(f"n_joints must be an int, got {n_joints!r}")
    n = int(n_joints)
    if n < 1:
        raise ValueError(f"n_joints must be >= 1, got {n}")
    parts = [_HEADER.format(n=n)]
    for i in range(1, n + 1):
        x = "0.5" if i == 1 else "-1"
        parts.append(_LINK.format(indent="  " * (i + 2), i=i, x=x))
    parts.extend(f"{'  ' * (i + 2)}</body>\n" for i in range(n, 0, -1))
    parts.append("    </body>\n  </worldbody>\n  <actuator>\n")
    parts.extend(_MOTOR.format(i=i) for i in range(1, n + 1))
    parts.append("  </actuator>\n</mujoco>\n")
    return "".join(parts)


class SwimmerEnv(PerStepCommandsMixin, V5SettingsMixin, swimmer_v5.SwimmerEnv):
    """Gymnasium's ``Swimmer-v5`` exactly, with its settings for :class:`SwimmerTask`."""


class SwimmerNEnv(QuietModelMixin, SwimmerEnv):
    """Gymnasium's ``Swimmer-v5`` with ``n_joints`` actuated joints instead of 2.

    Everything but the model is inherited from ``SwimmerEnv`` (every keyword of it is taken):
    the observation is ``qpos[2:]`` followed by ``qvel``, of size ``2 * n_joints + 4``; the
    reward is ``forward_reward_weight * x_velocity - ctrl_cost_weight * sum(action**2)``; the
    action space is ``Box(-1, 1, (n_joints,))``. The model is compiled from
    :func:`swimmer_xml` in memory. Episodes never terminate; ``gymnasium.make`` truncates them
    at 1000 steps, as for ``Swimmer-v5``.

    Raises:
        TypeError: If ``n_joints`` is not an integer, or ``xml_file`` is given.
        ValueError: If ``n_joints`` is less than 1.
    """

    refused_keywords = ("xml_file",)

    def __init__(self, n_joints: int = 5, **kwargs: Any) -> None:
        if "xml_file" in kwargs:
            raise TypeError("SwimmerNEnv builds its own model; xml_file is not accepted")
        self._xml = swimmer_xml(n_joints)
        self.n_joints = int(n_joints)
        # MujocoEnv wants an existing file; the model is compiled from self._xml instead.
        super().__init__(xml_file="swimmer.xml", **kwargs)
        # Pickle as this class's own constructor call (SwimmerEnv recorded its own).
        utils.EzPickle.__init__(self, n_joints=n_joints, **kwargs)

    def _mjcf(self) -> str:
        return self._xml


class SwimmerRawEnv(ActuatorForceInfoMixin, SwimmerEnv):
    """The raw twin of Swimmer-v5: Gymnasium's ``SwimmerEnv`` with ``info["actuator_force"]``."""


class SwimmerNRawEnv(ActuatorForceInfoMixin, SwimmerNEnv):
    """The raw twin of the N-joint swimmer: :class:`SwimmerNEnv` with ``info["actuator_force"]``."""


class SwimmerTask(V5Task):
    """Swimmer-v5 (and the N-joint swimmer) for a batch: forward speed of the front tip, no
    termination."""

    reset_keys = ("x_position", "y_position", "distance_from_origin")

    def draw_reset(self, rng: np.random.Generator) -> tuple[FloatArray, FloatArray]:
        qpos = self.init_qpos + rng.uniform(-self.noise, self.noise, size=self.nq)
        qvel = self.init_qvel + rng.uniform(-self.noise, self.noise, size=self.nv)
        return qpos, qvel

    def position(self, physics: PhysicsBackend) -> FloatArray:
        return physics.qpos[:, 0:2].copy()

    def observe(self, physics: PhysicsBackend) -> FloatArray:
        qpos = physics.qpos[:, 2:] if self.exclude_xy else physics.qpos
        return np.concatenate([qpos, physics.qvel], axis=1)

    def step_values(
        self, physics: PhysicsBackend, before: FloatArray, ctrl_cost: FloatArray
    ) -> tuple[FloatArray, NDArray[np.bool_], dict[str, Any]]:
        after = physics.qpos[:, 0:2]
        velocity = (after - before) / self.dt
        forward = self.forward_weight * velocity[:, 0]
        info = {
            "x_position": after[:, 0].copy(),
            "y_position": after[:, 1].copy(),
            "distance_from_origin": np.linalg.norm(after, axis=1),
            "x_velocity": velocity[:, 0],
            "y_velocity": velocity[:, 1],
            "reward_forward": forward,
            "reward_ctrl": -ctrl_cost,
        }
        return forward - ctrl_cost, np.zeros(len(forward), bool), info


# CPG settings of the swimmers (CPGAction kwargs). Position mode: with these PD gains a hand-set
# travelling wave scores about 350 on Swimmer-v5 and 470 on the 5-joint swimmer with no learning,
# against about 210 and 250 for the best torque-mode wave. Stiffer gains score a little more
# open loop (355 and 500 at kp 800 and 2000) but turn target changes into torque jumps twice as
# large; mu and a trade how fast targets are reached against how smooth the commands are.
SWIMMER_CPG = {
    "mode": "position",
    "amplitude": {"low": 0.0, "high": 1.5},  # rad
    "frequency": {"low": 0.1, "high": 1.2},  # Hz
    "phase_shift": {"low": -np.pi, "high": np.pi},  # rad, phi_i - phi_(i+1), head to tail
    "offset": {"low": -0.5, "high": 0.5},  # rad
    "kp": 400.0,  # N m / rad
    "kd": 40.0,  # N m s / rad
}
SWIMMER5_CPG = {**SWIMMER_CPG, "amplitude": {"low": 0.0, "high": 1.3}, "kd": 20.0}

# Travelling waves for the open-loop baseline (values in the units above), the best of a grid
# over amplitude, frequency and lag (`python benchmarks/presets.py swimmer --set offset=0.0
# --grid amplitude=0.8:1.5:8 --grid frequency=0.4:1.0:7 --grid phase_shift=0.2:1.6:8 --top 10`;
# swimmer5 with amplitude 0.6:1.3:8, phase_shift 0.6:1.6:6): 348 on Swimmer and 472 on Swimmer5
# over the evaluation episodes.
SWIMMER_OPEN_LOOP = {"amplitude": 1.2, "frequency": 0.7, "phase_shift": 0.6, "offset": 0.0}
SWIMMER5_OPEN_LOOP = {"amplitude": 1.0, "frequency": 0.7, "phase_shift": 1.4, "offset": 0.0}

SWIMMER = RobotParts(
    SwimmerEnv, SwimmerRawEnv, SwimmerTask, with_defaults(SWIMMER_CPG), SWIMMER_OPEN_LOOP
)
SWIMMER5 = RobotParts(
    SwimmerNEnv, SwimmerNRawEnv, SwimmerTask, with_defaults(SWIMMER5_CPG), SWIMMER5_OPEN_LOOP
)
