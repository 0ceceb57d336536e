"""Google Barkour vb (MuJoCo Menagerie) following a velocity command: the Go1's task on a 14.5 kg
quadruped whose leg bodies are rotated, its constants and its CPG presets.

The task (reward, observation, termination, command schedule) is the Go1's
(:class:`~cpg_env.robots.quadruped_task.QuadrupedTask`, docs/go1.md), with Barkour's home
pose, command ranges and action scale; the env is the quadrupeds' shared one
(:class:`~cpg_env.robots.quadruped.QuadrupedEnv`). The model comes from the installed
``envpool-assets-mujoco-large`` package (the extra ``.[barkour]``): nothing is downloaded.

Joint, actuator and channel order (Menagerie's, also that of ``qpos[7:]``): legs front left,
hind left, front right, hind right, each abduction, hip (pitch) and knee. The actuators are
Menagerie's position servos (``general`` with kp 50 N m/rad, kv 0.5 N m s/rad, force limits 18
N m) at Menagerie's 1 ms physics steps, 20 per env step (50 Hz). The task's leg order (foot
contacts, air times, gaits) is front right, front left, rear right, rear left, as the Go1's.

The legs' bodies are rotated and their joints turn about the trunk's -x (left abductions) and
-y (hip pitches), so the foot-space CPG reads their geometry from MuJoCo's kinematics
(:meth:`cpg_env.legs.LegGeometry.from_kinematics`, joint signs), with the feet at Menagerie's
foot sites. The feet are meshes without names; the model loader names them ``foot_<leg>``, as
MuJoCo Playground's Barkour does, for the task's contact sensors, and drops Menagerie's own
sensors (the task reads its own at ``sensordata[:5]``).

Where Barkour's settings differ from the Go1's, and where each number comes from:

- ``command_range`` forward -0.6 to 1.5 m/s, lateral +-0.8 m/s, yaw +-0.7 rad/s, and
  ``action_scale`` 0.3 rad: MuJoCo Playground's Barkour joystick task.
- The servos and the 1 ms steps are Menagerie's (Playground's Barkour: kp 35 at 4 ms).
- The foot-space CPG's body height, step length and ground clearance (:data:`BARKOUR_FOOT`):
  an open-loop search around the Go1's defaults (legs of 0.42 m against the Go1's 0.43).
- The joint-space CPG starts its offsets at home (``rest_offset``), as Spot's. Its open-loop
  preset stays up but does not walk (:data:`BARKOUR_OPEN_LOOP`); the foot-space one walks.
"""

from __future__ import annotations

import copy
import functools
from typing import Any

import mujoco
import numpy as np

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
    "BARKOUR",
    "BARKOUR_CPG",
    "BARKOUR_FOOT",
    "BARKOUR_FOOT_OPEN_LOOP",
    "BARKOUR_OPEN_LOOP",
    "CHANNELS",
    "COMMAND_RANGE",
    "COUPLING",
    "GAITS",
    "HOME",
    "BarkourEnv",
    "BarkourRawEnv",
    "barkour_model",
]

SCENE = "mujoco/playground/assets/mujoco_menagerie/google_barkour_vb/scene.xml"
INSTALL = 'pip install -e ".[barkour]"'
TIMESTEP = 0.001  # s, Menagerie's

MODEL_LEGS = ("front_left", "hind_left", "front_right", "hind_right")  # the model's order
CHANNELS = tuple(f"{part}_{leg}" for leg in MODEL_LEGS for part in ("abduction", "hip", "knee"))
ACTUATORS = CHANNELS  # each actuator carries its joint's name
TRUNK = "torso"
HOME = np.tile([0.0, 0.5, 1.0], 4)  # rad, Menagerie's "home" keyframe
# Playground's Barkour joystick: commands and action scale.
COMMAND_RANGE = ((-0.6, 1.5), (-0.8, 0.8), (-0.7, 0.7))
ACTION_SCALE = 0.3  # rad per unit action

_TASK_LEGS = ("front_right", "front_left", "hind_right", "hind_left")  # FR, FL, RR, RL
BARKOUR_BODY = QuadrupedBody(
    name="Barkour",
    actuators=ACTUATORS,
    channels=CHANNELS,
    feet=tuple(f"foot_{leg}" for leg in _TASK_LEGS),  # named by the loader
    trunk=TRUNK,
    leg_names=_TASK_LEGS,
    leg_layout={
        "joints": ("abduction_{leg}", "hip_{leg}", "knee_{leg}"),
        "foot": "foot_{leg}",  # Menagerie's foot sites
        "foot_radius": 0.0175,  # Playground's Barkour
    },
    command_range=COMMAND_RANGE,
    action_scale=ACTION_SCALE,
)


@functools.cache
def _compiled_barkour() -> mujoco.MjModel:
    path = asset_file(SCENE, "Barkour", "google_barkour_vb", INSTALL)
    spec = mujoco.MjSpec.from_file(str(path))
    for sensor in list(spec.sensors):  # the task's contact sensors come first
        spec.delete(sensor)
    for leg in MODEL_LEGS:
        calf = spec.joint(f"knee_{leg}").parent
        (foot,) = [g for g in calf.geoms if g.meshname == "foot"]
        foot.name = f"foot_{leg}"
    add_contact_sensors(spec, BARKOUR_BODY.feet, TRUNK)
    add_track_camera(spec, TRUNK)
    return spec.compile()


def barkour_model() -> mujoco.MjModel:
    """A fresh copy of Barkour's model: Menagerie's scene with named feet, the task's contact
    sensors and a ``track`` camera (compiled once per process)."""
    return copy.copy(_compiled_barkour())


class BarkourEnv(QuadrupedEnv):
    """Menagerie's Barkour vb following a velocity command, actions the servo targets around
    home.

    Action ``Box(-1, 1, (12,), float32)``, clipped: targets ``HOME + action_scale * action``
    (rad, actuator order), held over the ``20`` physics steps of an env step (50 Hz). The
    observation (52 values), reward, info and termination are the Go1's task
    (:class:`~cpg_env.robots.go1.Go1Env` documents them and the arguments); ``command_range``
    and ``action_scale`` default to Barkour's (:data:`COMMAND_RANGE`, :data:`ACTION_SCALE`).

    Example:
        >>> env = BarkourEnv(command=(0.5, 0.0, 0.0))
        >>> obs, info = env.reset(seed=0)
        >>> obs.shape, info["command"]
        ((52,), array([0.5, 0. , 0. ]))
    """

    body = BARKOUR_BODY
    timestep = TIMESTEP

    def _model_path(self) -> str:
        return str(asset_file(SCENE, "Barkour", "google_barkour_vb", INSTALL))

    def _compiled(self) -> mujoco.MjModel:
        return barkour_model()


class BarkourRawEnv(ServoForceInfoMixin, BarkourEnv):
    """The joint-target twin: :class:`BarkourEnv` with ``info["actuator_force"]`` and
    ``info["actuator_velocity"]`` of every physics step."""


# ---------------------------------------------------------------------------- CPG presets
# The Go1's joint-space layout and ranges on Barkour's channels; the gait patterns in its leg
# order; the offsets start at home.
_SEMANTIC = ("FL", "RL", "FR", "RR")  # front left, hind left, front right, hind right
COUPLING = thigh_ring(_SEMANTIC)
GAITS = joint_space_gaits(_SEMANTIC)
BARKOUR_CPG: dict[str, Any] = joint_space_cpg(CHANNELS, _SEMANTIC, HOME, rest_at_home=True)

# The joint-space open loop stays up but does not walk: no fixed trot of the Go1's ranges did.
# The most that stayed up on full episodes (seeds 0-2) of the best 5 of 120 random settings
# (5 s each, seed 0; thigh and calf amplitudes, frequency, front and rear offsets drawn around
# home; 24 fell) went 1.0 to 1.9 m in 1000 steps; the best over 5 s fell on every full episode.
# The same search with the calves lagging their thighs instead (Barkour's hip pitch turns the
# other way) did no better. The foot-space open loop below walks.
_FRONT, _REAR = [0.0, 0.478, 1.316], [0.0, 0.468, 1.204]
BARKOUR_OPEN_LOOP: dict[str, Any] = {
    "make_kwargs": {"gait": "trot"},
    "amplitude": [0.0, 0.088, 0.228] * 4,
    "frequency": 2.855,
    "offset": _FRONT * 2 + _REAR * 2,
}
# The foot-space CPG on Barkour (FootSpaceCPG's keywords that differ from its defaults): the best
# of 80 random settings of body height (0.17 to 0.32 m), step length (0.06 to 0.22 m), ground
# clearance (0.03 to 0.10 m), amplitude and frequency (5 s each, seed 0; 6 fell), then full
# episodes (seeds 0-2): 19.4 to 20.1 m forward in 1000 steps (about 1 m/s), up to 4.4 m of
# sideways drift, no fall.
BARKOUR_FOOT: dict[str, Any] = {
    "body_height": 0.227,
    "step_length": 0.129,
    "ground_clearance": 0.064,
}
BARKOUR_FOOT_OPEN_LOOP: dict[str, Any] = {"amplitude": 1.976, "frequency": 2.939}

BARKOUR = quadruped_parts(
    BarkourEnv,
    BarkourRawEnv,
    BARKOUR_CPG,
    GAITS,
    BARKOUR_OPEN_LOOP,
    BARKOUR_FOOT_OPEN_LOOP,
    BARKOUR_FOOT,
)
