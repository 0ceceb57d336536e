"""The one evaluation loop: seeded episodes of an agent (agents.protocols.Policy) in its env,
each with its return, length, speed and the smoothness and energy numbers of agents.metrics
computed on the actuator forces applied at each physics step; means over episodes. Used by
``python -m agents.evaluate``, by the RLlib backend's periodic evaluation and by the
benchmarks. Renders an episode's frames (video) and plots its traces (agents.plots) on request.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

import cpg_env  # noqa: F401  registers the ids that agents name
from agents import gait, metrics, perturb
from agents.commands import CommandSequence, SuiteEntry
from agents.config import EVAL_SEED, registry_id
from agents.errors import ConfigError
from agents.plots import plot_episode
from agents.protocols import Policy, start_episode
from agents.video import (
    DEFAULT_VIDEO_FPS,
    EpisodeLines,
    Recorder,
    apply_quality,
    resolve_quality,
    stride_for,
)

__all__ = [
    "evaluate",
    "force_limits",
    "periodic_evaluation",
    "render_kwargs",
    "run_episode",
    "summarise",
]

TRACK_CAMERA = "track"  # the robots' camera that follows the torso (mode trackcom)
EPISODE_KEYS = (
    "command_change",
    "command_jerk",
    "max_command_jump",
    "smoothness_sm",
    "smoothness_sm_above_10hz",
    "saturated_fraction",
    "cost_of_transport",
)
SM_SPLIT_HZ = 10.0  # above every gait frequency the robots use (the JSON key names it)
# Of robots that follow a velocity command (the Go1): |commanded - actual| per env step,
# averaged over the episode, planar velocity in m/s and yaw rate in rad/s.
TRACKING_KEYS = ("tracking_error_lin_vel", "tracking_error_ang_vel")


def robot_model(env: gym.Env) -> mujoco.MjModel:
    """The MuJoCo model of the robot under ``env``'s wrappers."""
    robot: Any = env.unwrapped
    return robot.model


def channel_actuators(env: gym.Env) -> np.ndarray:
    """Actuator indices in channel order (the CPG's), or in actuator order for a raw robot."""
    try:
        return np.asarray(env.get_wrapper_attr("actuators"))
    except AttributeError:
        robot: Any = env.unwrapped
        return np.arange(robot.model.nu)


def force_limits(model: mujoco.MjModel) -> np.ndarray:
    """Each actuator's largest |force|: its force range if limited, else its gain times its
    control range (a raw motor's), else ``inf``."""
    limits = np.full(model.nu, np.inf)
    for i in range(model.nu):
        if model.actuator_forcelimited[i]:
            limits[i] = np.abs(model.actuator_forcerange[i]).max()
        elif model.actuator_ctrllimited[i] and model.actuator_biastype[i] == 0:
            gain = abs(model.actuator_gainprm[i, 0])
            limits[i] = gain * np.abs(model.actuator_ctrlrange[i]).max()
    return limits


def run_episode(
    env: gym.Env,
    agent: Policy,
    seed: int,
    deterministic: bool,
    recorder: Recorder | None = None,
    *,
    options: dict[str, Any] | None = None,
    max_steps: int | None = None,
    commands: CommandSequence | None = None,
) -> dict[str, Any]:
    """One episode (reset with ``options``, at most ``max_steps`` env steps); returns its
    numbers and, for plots, its command and joint traces. ``commands``: a commanded robot's
    command sequence, played in place of the task's own commands."""
    robot: Any = env.unwrapped
    player = None if commands is None else _Player(env, commands)
    if player is not None:
        options = player.reset_options(options)
    obs, info = env.reset(seed=seed, options=options)
    if player is not None:
        player.started()
    start_episode(agent)
    model, data = robot.model, robot.data
    joints = model.jnt_qposadr[model.actuator_trnid[channel_actuators(env), 0]]
    commanded = "command" in info  # a velocity-command task: it walks any way in the plane
    feet = gait.feet_of(robot)
    contacts: list[np.ndarray] = []
    position = data.qpos[:2].copy()  # every robot's free or slide joints lead with x (and y)
    start_x, path = float(info.get("x_position", position[0])), 0.0
    total, length, speeds, forces, velocities, targets, angles = 0.0, 0, [], [], [], [], []
    tracking: dict[str, list[float]] = {key: [] for key in TRACKING_KEYS}
    commanded_trace: list[np.ndarray] = []
    achieved: list[np.ndarray] = []
    done, flipped, terminated = False, False, False
    while not done:
        obs, reward, terminated, truncated, info = env.step(agent.act(obs, deterministic))
        total += float(reward)
        length += 1
        done = terminated or truncated or length == max_steps
        speeds.append(info.get("x_velocity", np.nan))
        if commanded:
            path += float(np.linalg.norm(data.qpos[:2] - position))
            position = data.qpos[:2].copy()
            for key in TRACKING_KEYS:
                tracking[key].append(float(info[key]))
            commanded_trace.append(np.asarray(info["command"], dtype=float))
            achieved.append(trunk_velocity(data))
            if player is not None:
                obs = player.at(length * robot.dt, obs)
        forces.extend(info["actuator_force"])
        velocities.extend(info["actuator_velocity"])
        if "cpg_output" in info:
            targets.extend(info["cpg_output"])
        angles.append(data.qpos[joints].copy())
        if feet is not None:
            contacts.append(gait.contacts_of(data, feet))
        # Body 1 is every robot's torso: its z axis pointing down means it lies on its back.
        flipped |= bool(data.xmat[1, 8] < 0.0)
        if recorder is not None:
            recorder.add(env)
    force = np.array(forces)
    rate = 1.0 / model.opt.timestep
    frequencies, sm_terms = metrics.smoothness_spectrum(force, rate)
    # Forward progress; of a commanded robot the path walked in the plane, whichever way.
    distance = path if commanded else float(info["x_position"]) - start_x
    walked = {}
    if feet is not None:
        speed = abs(distance) / (length * robot.dt)
        walked = {"gait": gait.analyse(np.array(contacts), robot.dt, speed, feet)}
        windows = gait.windows(np.array(contacts), robot.dt, feet)
    return {
        "return": total,
        "length": length,
        "forward_speed": float(np.nanmean(speeds)),
        "distance": distance,
        "flipped": flipped,
        "fell": bool(terminated),  # ended by the robot's own termination, not the time limit
        **({key: float(np.mean(v)) for key, v in tracking.items()} if commanded else {}),
        "command_change": metrics.command_change(force),
        "command_jerk": metrics.command_jerk(force),
        "max_command_jump": metrics.max_command_jump(force),
        "smoothness_sm": float(sm_terms.sum()),
        "smoothness_sm_above_10hz": float(sm_terms[frequencies > SM_SPLIT_HZ].sum()),
        "saturated_fraction": metrics.saturated_fraction(force, force_limits(model)),
        # Power at physics rate, for CPG robots and raw twins alike.
        **walked,
        "cost_of_transport": metrics.cost_of_transport(
            force,
            np.array(velocities),
            dt=float(model.opt.timestep),
            mass=mujoco.mj_getTotalmass(model),
            gravity=float(np.linalg.norm(model.opt.gravity)),
            distance=distance,
        ),
        "_trace": {
            "commands": force,
            "targets": np.array(targets),
            "angles": np.array(angles),
            **(
                {"command": np.array(commanded_trace), "achieved": np.array(achieved)}
                if commanded
                else {}
            ),  # fmt: skip
            **(
                {
                    "contacts": gait.clean(np.array(contacts), robot.dt),
                    "feet": feet.names,
                    "gait_windows": windows,
                }
                if feet is not None
                else {}
            ),  # fmt: skip
        },
    }


def trunk_velocity(data: mujoco.MjData) -> np.ndarray:
    """The trunk's forward and lateral velocity (trunk frame, m/s) and its yaw rate (rad/s),
    as a velocity-command task scores them, of a robot on a free joint."""
    from cpg_env.robots.go1 import to_trunk

    planar = to_trunk(data.qpos[None, 3:7], data.qvel[None, 0:3])[0, :2]
    return np.array([planar[0], planar[1], data.qvel[5]])


def command_offset(robot: Any) -> int:
    """Where the command lies in a commanded robot's observation (its
    ``observation_structure``, which leads the observation of every layer on it)."""
    offset = 0
    for key, size in getattr(robot, "observation_structure", {}).items():
        if key == "command":
            return offset
        offset += int(size)
    raise ConfigError(
        f"{type(robot).__name__} follows no velocity command: --commands and --suite need one"
    )


def check_sequence(env: gym.Env, commands: CommandSequence) -> None:
    """A command sequence against the robot's task: its ranges and the episode's length."""
    robot: Any = env.unwrapped
    command_offset(robot)  # a commanded robot
    settings = robot.task_settings
    low, high = settings.command_low, settings.command_high
    bad = np.flatnonzero(np.any((commands.commands < low) | (commands.commands > high), axis=1))
    if bad.size:
        ranges = [[float(a), float(b)] for a, b in zip(low, high, strict=True)]
        raise ConfigError(
            f"--commands: command {commands.commands[bad[0]].tolist()} lies outside the task's "
            f"ranges {ranges}"
        )
    named = sorted({g for g in commands.gaits if g is not None})
    if named:
        choices = gait_choices(env)
        if not choices:
            raise ConfigError(
                f"--commands names gaits {named}, but this arm has no gait to switch (a raw "
                "twin, learned phase shifts, or a robot without gait presets)"
            )
        unknown = [g for g in named if g not in choices]
        if unknown:
            raise ConfigError(f"--commands: gait {unknown[0]!r} is not one of {list(choices)}")
    limit = env.spec.max_episode_steps if env.spec else None
    if limit is not None and commands.times[-1] >= limit * robot.dt:
        raise ConfigError(
            f"--commands: the last command starts at {commands.times[-1]:g} s, after the "
            f"episode's end ({limit * robot.dt:g} s)"
        )


class _Player:
    """A command sequence played into one episode of a commanded robot: the reset's options,
    then at each step the command (and gait) in force, shown in the observation at once."""

    def __init__(self, env: gym.Env, commands: CommandSequence) -> None:
        from cpg_env.contract import layer_of

        self.env, self.commands = env, commands
        self.robot: Any = env.unwrapped
        self.offset = command_offset(self.robot)
        self.gait = commands.gait_at(0.0)
        #: a gait command's schedule (its one-hot ends the observation), or None
        self.schedule: Any = getattr(layer_of(env), "gait_schedule", None)

    def reset_options(self, options: dict[str, Any] | None) -> dict[str, Any]:
        options = {**(options or {}), "command": self.commands.commands[0]}
        if self.gait is not None and self.schedule is not None:
            options["gait"] = self.gait  # held from the reset on
        return options

    def started(self) -> None:
        if self.gait is not None and self.schedule is None:
            switch_gait(self.env, self.gait)  # a fixed-gait arm: switched before its first step

    def at(self, t: float, obs: Any) -> Any:
        command = self.commands.at(t)
        if not np.array_equal(command, self.robot.task.command[0]):
            self.robot.hold_command(command)
            obs = np.array(obs)
            obs[self.offset : self.offset + 3] = command
        gait = self.commands.gait_at(t)
        if gait is not None and gait != self.gait:
            switch_gait(self.env, gait)
            self.gait = gait
            if self.schedule is not None:
                obs = np.array(obs)
                obs[-len(self.schedule.gaits) :] = self.schedule.one_hot()[0]
        return obs


def gait_choices(env: gym.Env) -> tuple[str, ...]:
    """The gaits a command can switch this arm to: a gait command's own, else every preset
    of a CPG arm with a fixed gait; none for raw twins and learned phase shifts."""
    from cpg_env.contract import layer_of
    from cpg_env.foot_space import GAITS, FootSpaceCPG
    from cpg_env.robots import robot_for

    layer = layer_of(env)
    if isinstance(layer, FootSpaceCPG):
        if layer.gait is None:
            return ()
        return tuple(GAITS) if layer.gait_schedule is None else layer.gait_schedule.gaits
    if layer is None or env.spec is None:
        return ()
    if layer.gait_schedule is not None:  # a joint-space gait command: its gaits only
        return tuple(layer.gait_schedule.gaits)
    if any(b.name == "phase_shift" for b in layer.action_layout):
        return ()
    return tuple(robot_for(env.spec.id).gaits)


def switch_gait(env: gym.Env, gait: str) -> None:
    """Switch a CPG arm to ``gait`` from its next step (:func:`gait_choices`)."""
    from cpg_env.contract import layer_of
    from cpg_env.foot_space import FootSpaceCPG
    from cpg_env.robots import robot_for

    layer: Any = layer_of(env)
    if isinstance(layer, FootSpaceCPG) or layer.gait_schedule is not None:
        layer.set_gait(gait)
    else:
        assert env.spec is not None
        layer.set_phase_shift(robot_for(env.spec.id).gait_phase_shifts(gait))


def render_kwargs(env_id: str, env_kwargs: dict[str, Any], camera: str | None) -> dict[str, Any]:
    """``gymnasium.make`` keywords that render frames from ``camera``: by default the robot's
    tracking camera if its model has one, else the free default camera."""
    if camera is None and ("camera_name" in env_kwargs or "camera_id" in env_kwargs):
        return {"render_mode": "rgb_array"}  # the config chose its camera itself
    probe = gym.make(env_id, **env_kwargs)
    robot: Any = probe.unwrapped
    model = robot.model
    names = [model.camera(i).name for i in range(model.ncam)]
    probe.close()
    if camera is None:
        camera = TRACK_CAMERA if TRACK_CAMERA in names else None
    elif camera not in names:
        raise ConfigError(
            f"--camera must name a camera of {env_id}'s model "
            f"({', '.join(names) if names else 'it has none'}), got {camera!r}"
        )
    return {"render_mode": "rgb_array", **({} if camera is None else {"camera_name": camera})}


def evaluate(
    agent: Policy,
    episodes: int = 10,
    seed: int = 0,
    deterministic: bool = True,
    video: Path | None = None,
    plot: Path | None = None,
    *,
    camera: str | None = None,
    video_frames: int | None = None,
    video_quality: str = "auto",
    video_fps: float = DEFAULT_VIDEO_FPS,
    perturbations: tuple[perturb.Perturbation, ...] = (),
    suite: Sequence[SuiteEntry] | None = None,
    episode_steps: int | None = None,
    commands: CommandSequence | None = None,
) -> dict[str, Any]:
    """Run ``episodes`` episodes with seeds ``seed, seed + 1, ...``; return the results.

    ``suite`` (a commanded robot's, :func:`agents.commands.command_suite`) replaces
    ``episodes``: one episode per entry, its command held (or the task's own), each row
    labelled, and ``"suite"`` lists the rows' tracking errors. ``episode_steps`` ends every
    episode after that many env steps (a truncation, not a fall). ``commands``: a command
    sequence every episode plays (a commanded robot's), checked against the task's ranges and
    the episode's length.

    ``video``: an MP4 of the first ``video_frames`` env steps of the first episode (default
    all of it), rendered headless from ``camera`` (default the robot's tracking camera) at
    ``video_quality`` (:mod:`agents.video`: ``"auto"`` is ``"fast"`` on software OpenGL), one
    frame every env step or every few, for about ``video_fps`` frames per simulated second.
    ``plot``: a PNG of the first episode's CPG outputs (or motor commands) and joint angles.
    The ``mean_*`` entries are means over episodes (``mean_max_command_jump`` too: the mean
    of each episode's largest jump); ``mean_cost_of_transport`` is ``inf`` if any episode did
    not move forward. ``perturbations`` (:mod:`agents.perturb`) change the env; the
    results list them under ``"perturbations"``.
    """
    env_id, env_kwargs = registry_id(agent.env_id), dict(agent.env_kwargs)
    recorder = None
    if video is not None:
        # Headless rendering; set here, where frames are rendered, and only if unset.
        os.environ.setdefault("MUJOCO_GL", "egl")
        env_kwargs.update(render_kwargs(env_id, env_kwargs, camera))
    env = perturb.make_env(env_id, env_kwargs, perturbations)
    fps = float(env.metadata.get("render_fps", 25))
    if video is not None:
        apply_quality(robot_model(env), resolve_quality(video_quality))
        limit = video_frames or (env.spec.max_episode_steps if env.spec else None) or 1000
        recorder = Recorder(limit, stride_for(fps, video_fps))
    if commands is not None:
        check_sequence(env, commands)
    if suite is not None:
        command_offset(env.unwrapped)  # a robot that follows a command, or one line
    entries: Sequence[SuiteEntry | None] = [None] * episodes if suite is None else suite
    progress = EpisodeLines(len(entries))
    try:
        results = []
        for k, entry in enumerate(entries):
            options = None if entry is None or entry.command is None else {"command": entry.command}
            result = run_episode(env, agent, seed + k, deterministic,
                                 recorder if k == 0 else None, options=options,
                                 max_steps=episode_steps, commands=commands)  # fmt: skip
            if entry is not None:
                result = {"label": entry.label, **result}
            results.append(result)
            progress.update()
    finally:
        progress.close()
        if recorder is not None:
            recorder.close()
    if video is not None and recorder is not None:
        import imageio.v2 as imageio

        video.parent.mkdir(parents=True, exist_ok=True)
        imageio.mimsave(video, recorder.frames, fps=fps / recorder.stride)
    if plot is not None:
        names = [robot_model(env).joint(int(robot_model(env).actuator_trnid[i, 0])).name
                 for i in channel_actuators(env)]  # fmt: skip
        plot_episode(results[0]["_trace"], env, plot, names)
    env.close()
    summary = summarise(agent.env_id, deterministic, seed, results)
    rows = summary.pop("episodes")  # stays last
    if suite is not None:
        summary["suite"] = [
            {"label": r["label"], "command": None if e.command is None else list(e.command),
             **{key: r.get(key) for key in ("fell", *TRACKING_KEYS)}}
            for r, e in zip(rows, suite, strict=True)
        ]  # fmt: skip
    return {**summary, "perturbations": [p.record() for p in perturbations], "episodes": rows}


def summarise(
    env_id: str, deterministic: bool, seed: int, results: list[dict[str, Any]]
) -> dict[str, Any]:
    """The JSON of an evaluation: means over episodes, then one entry per episode."""
    returns = np.array([r["return"] for r in results])

    def mean(key: str) -> float:
        return float(np.mean([r[key] for r in results]))

    return {
        "env_id": env_id,
        "deterministic": deterministic,
        "seed": seed,
        "mean_return": float(returns.mean()),
        "std_return": float(returns.std()),
        "mean_length": mean("length"),
        "mean_forward_speed": mean("forward_speed"),
        "flipped_fraction": mean("flipped"),
        "fall_rate": mean("fell"),
        **{f"mean_{key}": mean(key) for key in EPISODE_KEYS},
        **{f"mean_{key}": mean(key) for key in TRACKING_KEYS if key in results[0]},
        **(gait_summary([r["gait"] for r in results]) if "gait" in results[0] else {}),
        "episodes": [{k: v for k, v in r.items() if not k.startswith("_")} for r in results],
    }


def gait_summary(gaits: list[dict[str, Any]]) -> dict[str, Any]:
    """Over episodes: how many had each gait, and each leg's mean duty factor, stride
    frequency and stride length (over the episodes in which it stepped; None if in none)."""
    counts: dict[str, int] = {}
    for g in gaits:
        counts[g["gait"]] = counts.get(g["gait"], 0) + 1
    out: dict[str, Any] = {"gaits": counts}
    for key in ("duty_factor", "stride_frequency", "stride_length"):
        values = np.array([g[key] for g in gaits], dtype=float)
        stepped = ~np.isnan(values)
        n = stepped.sum(axis=0)
        sums = np.where(stepped, values, 0.0).sum(axis=0)
        out[f"mean_{key}"] = [float(v) if k else None for v, k in
                              zip(sums / np.maximum(n, 1), n, strict=True)]  # fmt: skip
    return out


def periodic_evaluation(agent: Policy, config: dict[str, Any]) -> tuple[list[float], list[int]]:
    """The periodic evaluation of a run during training, for either backend: the config's
    ``eval.episodes`` deterministic episodes of :func:`evaluate` (seeds from the config's seed
    + :data:`~agents.config.EVAL_SEED`, the same at every evaluation); their returns and
    lengths."""
    result = evaluate(agent, config["eval"]["episodes"], config["seed"] + EVAL_SEED)
    episodes = result["episodes"]
    return [float(e["return"]) for e in episodes], [int(e["length"]) for e in episodes]
