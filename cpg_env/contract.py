"""The deploy contract of an env: everything a robot's computer needs to run a policy trained
in it, as plain data read from the env itself (never written by hand).

:func:`deploy_contract` walks a made env: its robot (model file and its hash, rates, joints,
actuators with the gains and limits they run with, home pose, observation layout) and its
action layer (a raw twin's map from action to ``ctrl``, a joint-space CPG's
:class:`~cpg_env.action_map.ActionMap`, a foot-space CPG's trajectory, IK geometry and command
prior). :mod:`agents.export` adds the policy's part and writes it as ``deploy.json``;
:class:`cpg_env.deploy.Controller` rebuilds the layer from it, bit for bit. Field by field:
docs/deploy.md.
"""

from __future__ import annotations

import hashlib
import re
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from cpg_env.deploy import FORMAT, FORMAT_VERSION, LAYER_KINDS
from cpg_env.foot_space import GAITS, FootSpaceCPG
from cpg_env.robots import robot_for
from cpg_env.wrappers import CPGAction

__all__ = ["deploy_contract", "layer_of", "model_files"]

# What each observation block of the registered robots holds (name: unit and meaning).
BLOCK_UNITS = {
    "qpos": "generalised positions less the skipped ones, qpos order (m, rad)",
    "qvel": "generalised velocities, qvel order (m/s, rad/s)",
    "cfrc_ext": "external contact forces and torques per body, clipped (N, N m)",
    "gravity": "unit vector of gravity in the trunk frame",
    "gyro": "trunk angular velocity, trunk frame (rad/s)",
    "linear_velocity": "trunk linear velocity, trunk frame (m/s)",
    "joint_position": "joint angles minus home, actuator order (rad)",
    "joint_velocity": "joint velocities, actuator order (rad/s)",
    "last_action": "servo targets of the last physics step: (target - home) / action_scale",
    "command": "commanded forward and lateral velocity and yaw rate (m/s, m/s, rad/s)",
    "foot_contact": "1.0 where a foot touches the ground, FR, FL, RR, RL",
    "sin_phase": "sin of each oscillator's phase (the controller's own state)",
    "cos_phase": "cos of each oscillator's phase (the controller's own state)",
    "amplitude": "oscillator amplitudes, scaled (the controller's own state)",
    "offset": "oscillator offsets, scaled (the controller's own state)",
    "amplitude_rate": "amplitude rates, scaled (the controller's own state)",
    "offset_rate": "offset rates, scaled (the controller's own state)",
    "step_direction": "each leg's step direction psi, rad (the controller's own state)",
    "gait_command": "one-hot of the commanded gait, in the order of the layer's "
    "gait_command.gaits (the controller's own state: Controller.set_gait)",
}


def _floats(x: Any) -> Any:
    """A NumPy value as JSON lists of Python floats (their repr round-trips bit for bit)."""
    return np.asarray(x, dtype=float).tolist()


def model_files(path: str | Path) -> dict[str, str]:
    """sha256 of a MuJoCo XML file and of every file it includes, recursively, by path
    relative to the first file's folder."""
    root = Path(path).resolve()
    out: dict[str, str] = {}
    todo = [root]
    while todo:
        file = todo.pop()
        key = str(file.relative_to(root.parent))
        if key in out:
            continue
        data = file.read_bytes()
        out[key] = hashlib.sha256(data).hexdigest()
        for name in re.findall(rb'<include\s+file="([^"]+)"', data):
            todo.append((file.parent / name.decode()).resolve())
    return out


def _package_of(path: Path) -> str | None:
    """``name version`` of the installed distribution a model file comes from, if any."""
    for name in ("envpool-assets-mujoco-large", "gymnasium"):
        module = name.replace("-", "_")
        if module in path.parts:
            try:
                return f"{name} {version(name)}"
            except PackageNotFoundError:
                return None
    return None


def _robot_part(robot: Any) -> dict[str, Any]:
    model = robot.model
    joints = [model.joint(int(j)).name for j in model.actuator_trnid[:, 0]]
    qposadr = model.jnt_qposadr[model.actuator_trnid[:, 0]]
    home = getattr(getattr(robot, "task_settings", None), "home", None)
    home = robot.init_qpos[qposadr] if home is None else home
    actuators = []
    for i in range(model.nu):
        gear = float(model.actuator_gear[i, 0])
        dof = int(model.jnt_dofadr[model.actuator_trnid[i, 0]])
        entry: dict[str, Any] = {
            "name": model.actuator(i).name,
            "joint": joints[i],
            "gear": gear,
            "ctrl_range": _floats(model.actuator_ctrlrange[i]),
            "ctrl_limited": bool(model.actuator_ctrllimited[i]),
            # the joint's own passive terms, which the gains were tuned with
            "joint_damping": float(model.dof_damping[dof]),
            "joint_armature": float(model.dof_armature[dof]),
            "joint_frictionloss": float(model.dof_frictionloss[dof]),
        }
        # every actuator is a motor or a position servo (CPGAction and FootSpaceCPG check it)
        if model.actuator_biastype[i] == mujoco.mjtBias.mjBIAS_AFFINE:
            # torque on the joint = kp (ctrl - q) - kd q', clamped to gear * force_range
            entry.update(
                kind="position servo",
                kp=float(model.actuator_gainprm[i, 0]) * gear,
                kd=-float(model.actuator_biasprm[i, 2]) * gear * gear + 0.0,  # no -0.0
                torque_limit=_floats(gear * model.actuator_forcerange[i]),
                torque_limited=bool(model.actuator_forcelimited[i]),
            )
        else:  # torque on the joint = gear * ctrl
            entry.update(kind="motor", gain=float(model.actuator_gainprm[i, 0]))
        actuators.append(entry)
    path = Path(robot.fullpath)
    return {
        "model": {
            "file": path.name,
            "package": _package_of(path),
            "sha256": model_files(path)[path.name],
            "files": model_files(path),
        },
        "physics_dt": float(model.opt.timestep),
        "frame_skip": int(robot.frame_skip),
        "control_dt": float(model.opt.timestep) * int(robot.frame_skip),
        "joints": joints,
        "home": _floats(home),
        "actuators": actuators,
    }


def _blocks(structure: dict[str, int], source: str) -> list[dict[str, Any]]:
    out, start = [], 0
    for name, size in structure.items():
        if name.startswith("skipped"):
            continue
        unit = BLOCK_UNITS.get(name, "see the robot's documentation")
        out.append({"name": name, "start": start, "size": int(size), "source": source,
                    "unit": unit})  # fmt: skip
        start += int(size)
    return out


def _observation_part(env: gym.Env, layer: gym.Env | None, robot: Any) -> dict[str, Any]:
    size = int(np.prod(env.observation_space.shape or ()))
    robot_size = int(np.prod(robot.observation_space.shape))
    robot_blocks = _blocks(getattr(robot, "observation_structure", {}), "robot")
    if sum(b["size"] for b in robot_blocks) != robot_size:
        robot_blocks = [{"name": "robot", "start": 0, "size": robot_size, "source": "robot",
                         "unit": "see the robot's documentation"}]  # fmt: skip
    structure = dict(getattr(layer, "observation_structure", {"robot": robot_size}))
    structure.pop("robot", None)
    cpg_blocks = _blocks(structure, "controller")
    for block in cpg_blocks:
        block["start"] += robot_size
    command = next((b for b in robot_blocks if b["name"] == "command"), None)
    return {
        "size": size,
        "robot_size": robot_size,
        "blocks": robot_blocks + cpg_blocks,
        "command": None if command is None else {"start": command["start"], "size": 3},
    }


def _cpg_settings(cpg: Any) -> dict[str, Any]:
    return {
        "n": int(cpg.n),
        "mu": _floats(cpg.mu),
        "a": _floats(cpg.a),
        "b": _floats(cpg.b),
        "dt": float(cpg.dt),
        "coupling": [[int(i), int(j)] for i, j in cpg.pairs],
    }


def _action_blocks(layout: Any) -> list[dict[str, Any]]:
    return [
        {
            "name": b.name,
            "start": int(b.start),
            "size": int(b.size),
            "low": _floats(b.low),
            "high": _floats(b.high),
        }  # fmt: skip
        for b in layout
    ]


def _raw_layer(robot: Any, n_actions: int) -> dict[str, Any]:
    """The raw twin's ``ctrl`` of an action, probed from the robot's own map (affine per
    element, checked at random actions)."""
    task = robot_for(robot.spec.id if robot.spec else "").task(robot, 1)
    ctrl = task.ctrl_of_action
    zero = np.asarray(ctrl(np.zeros((1, n_actions))), dtype=float)[0]
    scale = np.asarray(ctrl(np.ones((1, n_actions))), dtype=float)[0] - zero
    probe = np.random.default_rng(0).uniform(-1, 1, (8, n_actions))
    if not np.allclose(np.asarray(ctrl(probe), dtype=float), zero + scale * probe, atol=1e-12):
        raise ValueError(f"{robot.spec.id}: the raw action's map to ctrl is not affine")
    low = np.broadcast_to(robot.action_space.low, (n_actions,))
    high = np.broadcast_to(robot.action_space.high, (n_actions,))
    return {
        "kind": "raw",
        "ctrl_offset": _floats(zero),
        "ctrl_scale": _floats(scale),
        "clip": _floats(np.stack([low, high], axis=1)),
        "action_blocks": [
            {
                "name": "ctrl",
                "start": 0,
                "size": n_actions,
                "low": _floats(low),
                "high": _floats(high),
            }
        ],  # fmt: skip
    }


def _joint_layer(layer: CPGAction) -> dict[str, Any]:
    amap = layer.action_map
    init = amap.init_phase
    out: dict[str, Any] = {
        "kind": "joint_cpg",
        "mode": amap.mode,
        "channels": list(amap.channels),
        "cpg": _cpg_settings(layer.cpg),
        "u0": _floats(amap.u0),
        "U": _floats(amap.U),
        "feature_scale": _floats(amap.feature_scale),
        "ctrl_mid": None if amap.ctrl_mid is None else _floats(amap.ctrl_mid),
        "ctrl_half": None if amap.ctrl_half is None else _floats(amap.ctrl_half),
        "actuator_order": None if amap.actuator_order is None else amap.actuator_order.tolist(),
        "init_phase": {"kind": "uniform", "phases": None}
        if isinstance(init, str)
        else {"kind": "fixed", "phases": _floats(init)},
        "rest_offset": None if amap.rest_offset is None else _floats(amap.rest_offset),
        "action_blocks": _action_blocks(amap.layout),
        "gait": layer.gait,
        "gait_command": None,
    }
    schedule = layer.gait_schedule
    if schedule is not None:  # each gait's phase shifts on the coupling, as given
        out["gait_command"] = {
            "gaits": list(schedule.gaits), "shifts": _floats(schedule.base),
            "patterns": _floats(schedule.patterns),
        }  # fmt: skip
    return out


def _foot_layer(layer: FootSpaceCPG) -> dict[str, Any]:
    legs = [
        {
            "name": g.name,
            "hip": _floats(g.hip),
            "hip_offset": g.hip_offset,
            "side": g.side,
            "thigh": g.thigh,
            "calf": g.calf,
            "foot_radius": g.foot_radius,
            "ranges": _floats(g.ranges),
            "joints": list(g.joints),
            "thigh_angle": g.thigh_angle,
            "calf_angle": g.calf_angle,
            "signs": list(g.signs),
        }  # fmt: skip
        for g in layer.legs.geometries
    ]
    t, prior = layer.trajectory, layer.prior
    init: Any = layer._init_phase  # noqa: SLF001  the reset's rule, which the runtime repeats
    if not isinstance(init, str):
        phase = {"kind": "fixed", "phases": _floats(init)}
    elif layer.gait is None:
        phase = {"kind": "uniform", "phases": None}
    else:
        phase = {"kind": "pattern", "phases": _floats(GAITS[layer.gait])}
    out: dict[str, Any] = {
        "kind": "foot_cpg",
        "gait": layer.gait,
        "cpg": _cpg_settings(layer.cpg),
        "legs": legs,
        "servos": layer.servos.tolist(),
        "trajectory": {
            "step_length": t.step_length,
            "body_height": t.body_height,
            "ground_clearance": t.ground_clearance,
            "ground_penetration": t.ground_penetration,
            "nominal_xy": _floats(t.nominal_xy),
            "linear_stance": t.linear_stance,
            "lift_step": t.lift_step,
        },  # fmt: skip
        "steers": bool(layer.steers),
        "u0": _floats(layer.u0),
        "U": _floats(layer.U),
        "u_reset": _floats(layer.u_reset),
        "feature_scale": _floats(layer.feature_scale),
        "init_phase": phase,
        "prior": None,
        "joint_residual": layer.residual_scale,
        "action_blocks": _action_blocks(layer._layout),  # noqa: SLF001  the blocks' ranges
        "gait_command": None,
    }
    schedule = layer.gait_schedule
    if schedule is not None:  # each gait's phase shifts on the legs' coupling, and its phases
        out["gait_command"] = {
            "gaits": list(schedule.gaits), "shifts": _floats(schedule.base),
            "patterns": _floats(schedule.patterns),
        }  # fmt: skip
    if prior is not None:
        out["prior"] = {
            "frequency": prior.frequency, "step_forward": prior.step_forward,
            "step_backward": prior.step_backward, "step_lateral": prior.step_lateral,
            "lift_step": prior.lift_step, "correction_step": prior.correction_step,
            "correction_frequency": prior.correction_frequency,
            "reference_xy": _floats(prior.reference_xy), "duty": prior.duty,
            "phase_shifts": _floats(layer._prior_dp),  # noqa: SLF001  the gait's shifts
        }  # fmt: skip
    return out


def layer_of(env: gym.Env) -> Any:
    """The CPG layer of a made env (its :class:`~cpg_env.CPGAction` or
    :class:`~cpg_env.foot_space.FootSpaceCPG`), or None for a raw twin."""
    while isinstance(env, gym.Wrapper):
        if isinstance(env, (CPGAction, FootSpaceCPG)):
            return env
        env = env.env
    return None


def deploy_contract(env: gym.Env) -> dict[str, Any]:
    """The deploy contract of a made env (a registered id, single env): plain data, see the
    module docstring. ``json.dumps`` writes it; :class:`cpg_env.deploy.Controller` reads it.

    Example:
        >>> import gymnasium as gym, cpg_env
        >>> contract = deploy_contract(gym.make("cpg_env/Go1Foot-v0"))
        >>> contract["layer"]["kind"], contract["robot"]["frame_skip"]
        ('foot_cpg', 10)
        >>> [b["name"] for b in contract["observation"]["blocks"]][-4:]
        ['amplitude', 'amplitude_rate', 'sin_phase', 'cos_phase']
    """
    robot = env.unwrapped
    layer = layer_of(env)
    space: Any = env.action_space  # a Box: every registered id's
    n_actions = int(np.prod(space.shape))
    if isinstance(layer, CPGAction):
        part = _joint_layer(layer)
    elif isinstance(layer, FootSpaceCPG):
        part = _foot_layer(layer)
    else:
        part = _raw_layer(robot, n_actions)
    assert part["kind"] in LAYER_KINDS
    try:
        package = version("cpg-env")
    except PackageNotFoundError:
        package = "unknown"
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "package": {"name": "cpg-env", "version": package},
        "env_id": robot.spec.id if robot.spec else None,
        "robot": _robot_part(robot),
        "observation": _observation_part(env, layer, robot),
        "action": {
            "size": n_actions,
            "low": _floats(np.broadcast_to(space.low, (n_actions,))),
            "high": _floats(np.broadcast_to(space.high, (n_actions,))),
            "blocks": part.pop("action_blocks"),
        },
        "layer": part,
    }
