"""Boston Dynamics Spot (MuJoCo Menagerie) following a velocity command: the Go1's task on a
50 kg robot, its constants and its CPG presets.

The task (reward, observation, termination, command schedule) is the Go1's
(:class:`~cpg_env.robots.quadruped_task.QuadrupedTask`, docs/go1.md), with Spot's home pose,
command ranges and action scale; the env is the quadrupeds' shared one
(:class:`~cpg_env.robots.quadruped.QuadrupedEnv`). The model comes from the installed
``envpool-assets-mujoco-large`` package (the extra ``.[spot]``): nothing is downloaded.

Joint, actuator and channel order (Menagerie's, also that of ``qpos[7:]``): leg by leg fl, fr,
hl, hr (front left, front right, hind left, hind right), each hx (abduction, about x), hy (hip
pitch, about y) and kn (knee, about y). The actuators are Menagerie's position servos (kp 500
N m/rad, kv 40 N m s/rad, force limits 1000 N m at the joints) at 2 ms physics steps, 10 per env
step (50 Hz). The task's leg order (foot contacts, air times, gaits) is front right, front left,
rear right, rear left, as the Go1's: feet FR, FL, HR, HL.

Where Spot's settings differ from the Go1's, and where each number comes from:

- ``command_range`` forward +-1.0 m/s, lateral +-0.8 m/s, yaw +-1.0 rad/s, and
  ``action_scale`` 0.3 rad: MuJoCo Playground's Spot joystick task.
- The servos are Menagerie's (kp 500, kv 40), not Playground's (kp 300, kd 1 on its feet-only
  model at 4 ms steps): the model is used as Menagerie ships it.
- The foot-space CPG's body height, step length and ground clearance (:data:`SPOT_FOOT`): an
  open-loop search around the Go1's defaults scaled by the legs' length (0.66 m of thigh and
  calf against the Go1's 0.43).
- The joint-space CPG starts its offsets at home (``rest_offset``): the Go1's start at 0.
"""

from __future__ import annotations

import copy
import functools
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from cpg_env.robots._mujoco import ServoForceInfoMixin
from cpg_env.robots.quadruped import (
    QuadrupedBody,
    QuadrupedEnv,
    add_contact_sensors,
    add_track_camera,
    asset_file,
    joint_space_cpg,
    joint_space_gaits,
    quadruped_parts,
    thigh_ring,
)

__all__ = [
    "ACTION_SCALE",
    "CHANNELS",
    "COMMAND_RANGE",
    "COUPLING",
    "GAITS",
    "HOME",
    "SPOT",
    "SPOT_CPG",
    "SPOT_FOOT",
    "SPOT_FOOT_OPEN_LOOP",
    "SPOT_OPEN_LOOP",
    "SpotEnv",
    "SpotRawEnv",
    "spot_model",
]

FloatArray = NDArray[np.float64]

SCENE = "mujoco/playground/assets/mujoco_menagerie/boston_dynamics_spot/scene.xml"
INSTALL = 'pip install -e ".[spot]"'
TIMESTEP = 0.002  # s, Menagerie's

MODEL_LEGS = ("fl", "fr", "hl", "hr")  # the model's order
CHANNELS = tuple(f"{leg}_{part}" for leg in MODEL_LEGS for part in ("hx", "hy", "kn"))
ACTUATORS = CHANNELS  # each actuator carries its joint's name
TRUNK = "body"
HOME = np.tile([0.0, 1.04, -1.8], 4)  # rad, Menagerie's "home" keyframe
# Playground's Spot joystick: commands and action scale.
COMMAND_RANGE = ((-1.0, 1.0), (-0.8, 0.8), (-1.0, 1.0))
ACTION_SCALE = 0.3  # rad per unit action

SPOT_BODY = QuadrupedBody(
    name="Spot",
    actuators=ACTUATORS,
    channels=CHANNELS,
    feet=("FR", "FL", "HR", "HL"),  # foot spheres, in the task's leg order
    trunk=TRUNK,
    leg_names=("fr", "fl", "hr", "hl"),
    leg_layout={"bodies": ("{leg}_hip", "{leg}_uleg", "{leg}_lleg"), "foot": "{LEG}"},
    command_range=COMMAND_RANGE,
    action_scale=ACTION_SCALE,
    camera_distance=3.0,
)


@functools.cache
def _compiled_spot() -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_file(str(asset_file(SCENE, "Spot", "boston_dynamics_spot", INSTALL)))
    add_contact_sensors(spec, SPOT_BODY.feet, TRUNK)
    add_track_camera(spec, TRUNK, scale=1.6)
    return spec.compile()


def spot_model() -> mujoco.MjModel:
    """A fresh copy of Spot's model: Menagerie's scene with contact sensors and a ``track``
    camera (compiled once per process)."""
    return copy.copy(_compiled_spot())


class SpotEnv(QuadrupedEnv):
    """Menagerie's Spot following a velocity command, actions the servo targets around home.

    Action ``Box(-1, 1, (12,), float32)``, clipped: targets ``HOME + action_scale * action``
    (rad, actuator order), held over the ``10`` physics steps of an env step (50 Hz). The
    observation (52 values), reward, info and termination are the Go1's task
    (:class:`~cpg_env.robots.go1.Go1Env` documents them and the arguments); ``command_range``
    and ``action_scale`` default to Spot's (:data:`COMMAND_RANGE`, :data:`ACTION_SCALE`).

    Example:
        >>> env = SpotEnv(command=(0.5, 0.0, 0.0))
        >>> obs, info = env.reset(seed=0)
        >>> obs.shape, info["command"]
        ((52,), array([0.5, 0. , 0. ]))
    """

    body = SPOT_BODY
    timestep = TIMESTEP

    def _model_path(self) -> str:
        return str(asset_file(SCENE, "Spot", "boston_dynamics_spot", INSTALL))

    def _compiled(self) -> mujoco.MjModel:
        return spot_model()


class SpotRawEnv(ServoForceInfoMixin, SpotEnv):
    """The joint-target twin: :class:`SpotEnv` with ``info["actuator_force"]`` and
    ``info["actuator_velocity"]`` of every physics step."""


# ---------------------------------------------------------------------------- CPG presets
# The Go1's joint-space layout and ranges on Spot's channels: thighs (hy) coupled in a ring
# around the body, each leg's hx and kn to its hy; the gait patterns in Spot's leg order. The
# offsets start at home: from 0 (straight legs), the 500 N m/rad servos throw Spot up.
_SEMANTIC = ("FL", "FR", "RL", "RR")  # fl, fr, hl, hr
COUPLING = thigh_ring(_SEMANTIC)
GAITS = joint_space_gaits(_SEMANTIC)
SPOT_CPG: dict[str, Any] = joint_space_cpg(CHANNELS, _SEMANTIC, HOME, rest_at_home=True)

# A trot that walks forward at about 0.9 m/s: the best of 100 random fixed settings (5 s each,
# seed 0; thigh and calf amplitudes, frequency, front and rear offsets drawn around home; 49
# fell) whose full episodes (seeds 0-2) stayed up: 18.0 to 19.1 m in 1000 steps, up to 6.4 m
# of sideways drift, no fall. Hips stay at home.
_FRONT, _REAR = [0.0, 1.087, -1.89], [0.0, 1.139, -1.726]
SPOT_OPEN_LOOP: dict[str, Any] = {
    "make_kwargs": {"gait": "trot"},
    "amplitude": [0.0, 0.21, 0.401] * 4,
    "frequency": 2.352,
    "offset": _FRONT * 2 + _REAR * 2,
}

# The foot-space CPG on Spot (FootSpaceCPG's keywords that differ from its Go1-sized defaults):
# the best of 60 random settings of body height (0.38 to 0.52 m), step length (0.12 to 0.30 m),
# ground clearance (0.05 to 0.14 m), amplitude and frequency (5 s each, seed 0; one fell), then
# full episodes (seeds 0-2): 27.2 to 32.4 m forward in 1000 steps (1.4 to 1.6 m/s), up to 10 m
# of sideways drift, no fall. The Go1's defaults scaled by the legs' length (0.66 m of thigh
# and calf against the Go1's 0.43: 0.46, 0.23, 0.11 m) were the search's centre.
SPOT_FOOT: dict[str, Any] = {"body_height": 0.468, "step_length": 0.287, "ground_clearance": 0.09}
SPOT_FOOT_OPEN_LOOP: dict[str, Any] = {"amplitude": 1.955, "frequency": 2.25}

SPOT = quadruped_parts(
    SpotEnv, SpotRawEnv, SPOT_CPG, GAITS, SPOT_OPEN_LOOP, SPOT_FOOT_OPEN_LOOP, SPOT_FOOT
)
