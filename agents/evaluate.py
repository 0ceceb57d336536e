"""Evaluate a trained run, or the open-loop CPG baseline, over seeded episodes.

    python -m agents.evaluate RUN_DIR [--episodes N] [--seed S] [--stochastic] [--best]
        [--json PATH] [--video PATH.mp4] [--video-frames N] [--camera NAME] [--plot PATH.png]
    python -m agents.evaluate --open-loop ENV_ID [--params YAML] [--episodes N] [--json PATH]
    (either) [--perturb NAME[=VALUE] ...]: pushes, payload, friction, ... of agents.perturb

Deterministic actions by default; same seed, same numbers. Prints a table per episode (return,
length, forward speed, and the smoothness and energy numbers of :mod:`agents.metrics` computed
on the actuator forces applied at each physics step) and writes the same as JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any, Protocol

import gymnasium as gym
import mujoco
import numpy as np
import yaml

import cpg_env  # noqa: F401  registers the ids that agents name
from agents import metrics, perturb
from agents.config import ConfigError, load_run_config
from agents.threads import DEFAULT_TORCH_THREADS, set_torch_threads

__all__ = ["Policy", "evaluate", "main"]

TRACK_CAMERA = "track"  # the robots' camera that follows the torso (mode trackcom)
ZOOM_S = 3.0  # seconds shown in the plots' zoomed panels: a few gait cycles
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


class Policy(Protocol):
    """What evaluate needs of an agent (a trained :class:`~agents.build.Agent` or the
    open-loop one): the env it acts in and ``act(obs) -> action``."""

    env_id: str
    env_kwargs: dict[str, Any]

    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray: ...


def channel_actuators(env: gym.Env) -> np.ndarray:
    """Actuator indices in channel order (the CPG's), or in actuator order for a raw robot."""
    try:
        return np.asarray(env.get_wrapper_attr("actuators"))
    except AttributeError:
        robot: Any = env.unwrapped
        return np.arange(robot.model.nu)


class Recorder:
    """Rendered frames of the first ``limit`` env steps, with a progress bar on stderr."""

    def __init__(self, limit: int) -> None:
        from tqdm import tqdm

        self.limit = limit
        self.frames: list[Any] = []  # RGB arrays, as imageio's stubs type them
        self.bar = tqdm(total=limit, desc="rendering video", unit="frame")

    def add(self, env: gym.Env) -> None:
        if len(self.frames) < self.limit:
            self.frames.append(env.render())
            self.bar.update()

    def close(self) -> None:
        self.bar.close()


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
) -> dict[str, Any]:
    """One episode; returns its numbers and, for plots, its command and joint traces."""
    obs, info = env.reset(seed=seed)
    robot: Any = env.unwrapped
    model, data = robot.model, robot.data
    joints = model.jnt_qposadr[model.actuator_trnid[channel_actuators(env), 0]]
    commanded = "command" in info  # a velocity-command task: it walks any way in the plane
    position = data.qpos[:2].copy()  # every robot's free or slide joints lead with x (and y)
    start_x, path = float(info.get("x_position", position[0])), 0.0
    total, length, speeds, forces, velocities, targets, angles = 0.0, 0, [], [], [], [], []
    tracking: dict[str, list[float]] = {key: [] for key in TRACKING_KEYS}
    done, flipped, terminated = False, False, False
    while not done:
        obs, reward, terminated, truncated, info = env.step(agent.act(obs, deterministic))
        total += float(reward)
        length += 1
        done = terminated or truncated
        speeds.append(info.get("x_velocity", np.nan))
        if commanded:
            path += float(np.linalg.norm(data.qpos[:2] - position))
            position = data.qpos[:2].copy()
            for key in TRACKING_KEYS:
                tracking[key].append(float(info[key]))
        forces.extend(info["actuator_force"])
        velocities.extend(info["actuator_velocity"])
        if "cpg_output" in info:
            targets.extend(info["cpg_output"])
        angles.append(data.qpos[joints].copy())
        # Body 1 is every robot's torso: its z axis pointing down means it lies on its back.
        flipped |= bool(data.xmat[1, 8] < 0.0)
        if recorder is not None:
            recorder.add(env)
    force = np.array(forces)
    rate = 1.0 / model.opt.timestep
    frequencies, sm_terms = metrics.smoothness_spectrum(force, rate)
    # Forward progress; of a commanded robot the path walked in the plane, whichever way.
    distance = path if commanded else float(info["x_position"]) - start_x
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
        "cost_of_transport": metrics.cost_of_transport(
            force,
            np.array(velocities),
            dt=float(model.opt.timestep),
            mass=mujoco.mj_getTotalmass(model),
            gravity=float(np.linalg.norm(model.opt.gravity)),
            distance=distance,
        ),
        "_trace": {"commands": force, "targets": np.array(targets), "angles": np.array(angles)},
    }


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
    perturbations: tuple[perturb.Perturbation, ...] = (),
) -> dict[str, Any]:
    """Run ``episodes`` episodes with seeds ``seed, seed + 1, ...``; return the results.

    ``video``: an MP4 of the first ``video_frames`` env steps of the first episode (default
    all of it), rendered headless from ``camera`` (default the robot's tracking camera).
    ``plot``: a PNG of the first episode's CPG outputs (or motor commands) and joint angles.
    The ``mean_*`` entries are means over episodes (``mean_max_command_jump`` too: the mean
    of each episode's largest jump); ``mean_cost_of_transport`` is ``inf`` if any episode did
    not move forward. ``perturbations`` (:mod:`agents.perturb`) change the env; the
    results list them under ``"perturbations"``.
    """
    env_id, env_kwargs = agent.env_id.split(":", 1)[-1], dict(agent.env_kwargs)
    recorder = None
    if video is not None:
        # Headless rendering; set here, where frames are rendered, and only if unset.
        os.environ.setdefault("MUJOCO_GL", "egl")
        env_kwargs.update(render_kwargs(env_id, env_kwargs, camera))
    env = perturb.make_env(env_id, env_kwargs, perturbations)
    if video is not None:
        limit = video_frames or (env.spec.max_episode_steps if env.spec else None) or 1000
        recorder = Recorder(limit)
    try:
        results = [
            run_episode(env, agent, seed + k, deterministic, recorder if k == 0 else None)
            for k in range(episodes)
        ]
    finally:
        if recorder is not None:
            recorder.close()
    if video is not None and recorder is not None:
        import imageio.v2 as imageio

        video.parent.mkdir(parents=True, exist_ok=True)
        imageio.mimsave(video, recorder.frames, fps=env.metadata.get("render_fps", 25))
    if plot is not None:
        plot_episode(results[0]["_trace"], env, plot)
    env.close()
    summary = summarise(agent.env_id, deterministic, seed, results)
    episodes = summary.pop("episodes")  # stays last
    return {**summary, "perturbations": [p.record() for p in perturbations], "episodes": episodes}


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
        "episodes": [{k: v for k, v in r.items() if not k.startswith("_")} for r in results],
    }


def output_label(env: gym.Env) -> str:
    """What the top panels show, with its unit."""
    try:
        mode = env.get_wrapper_attr("mode")
    except AttributeError:
        return "motor command\n(action units)"
    return "CPG output (rad)" if mode == "position" else "CPG output\n(x half ctrlrange)"


LEG_WORDS = {"fr", "fl", "rr", "rl", "front", "back", "rear", "left", "right", "joint"}
MAX_TRACES = 6  # traces one panel can hold and stay readable


def channel_groups(names: list[str]) -> list[tuple[str, list[int]]]:
    """Channels split into panels of at most :data:`MAX_TRACES` traces: by joint type where
    the names say it (the Ant's ``hip_1 .. hip_4`` and ``ankle_1 .. ankle_4``, a Go1's
    ``FR_hip_joint`` ...), else in order. Returns ``(group name, channel indices)`` pairs.

    Example:
        >>> channel_groups(["hip_1", "ankle_1", "hip_2", "ankle_2"] * 2)[0]
        ('hip', [0, 2, 4, 6])
        >>> channel_groups(["bthigh", "bshin", "bfoot"])
        [('', [0, 1, 2])]
    """
    if len(names) <= MAX_TRACES:
        return [("", list(range(len(names))))]
    kinds: dict[str, list[int]] = {}
    for k, name in enumerate(names):
        words = [w for w in name.lower().split("_") if not w.isdigit() and w not in LEG_WORDS]
        kinds.setdefault("_".join(words) or name, []).append(k)
    if 1 < len(kinds) < len(names) and all(len(c) <= MAX_TRACES for c in kinds.values()):
        return list(kinds.items())
    chunks = range(0, len(names), MAX_TRACES)
    return [(f"{k + 1}-{min(k + MAX_TRACES, len(names))}", list(range(k, k + MAX_TRACES))[
        : len(names) - k]) for k in chunks]  # fmt: skip


def plot_episode(trace: dict[str, np.ndarray], env: gym.Env, path: Path) -> None:
    """CPG outputs (or raw motor commands) and joint angles of one episode over time: the
    whole episode on the left, its last :data:`ZOOM_S` seconds on the right; a quadruped's
    channels one panel per joint type, legs told apart by colour."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    robot: Any = env.unwrapped
    model = robot.model
    names = [model.joint(int(model.actuator_trnid[i, 0])).name for i in channel_actuators(env)]
    outputs = trace["targets"] if trace["targets"].size else trace["commands"]
    t_out = model.opt.timestep * np.arange(1, len(outputs) + 1)
    t_angle = robot.dt * np.arange(1, len(trace["angles"]) + 1)
    groups = channel_groups(names)
    rows = [(g, members, outputs, t_out, output_label(env)) for g, members in groups]
    rows += [(g, members, trace["angles"], t_angle, "joint angle (rad)") for g, members in groups]
    fig, axes = plt.subplots(
        len(rows), 2, figsize=(12, 1.0 + 2.2 * len(rows)), dpi=100, sharex="col",
        sharey="row", gridspec_kw={"width_ratios": (3, 1)}, layout="constrained", squeeze=False,
    )  # fmt: skip
    zoom_start = max(t_angle[-1] - ZOOM_S, 0.0)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for row, (group, members, values, times, label) in enumerate(rows):
        for col, since in enumerate((0.0, zoom_start)):
            ax, shown = axes[row, col], times >= since
            for n, k in enumerate(members):
                ax.plot(times[shown], values[shown, k], lw=1, color=colours[n % len(colours)],
                        label=names[k])  # fmt: skip
            ax.grid(alpha=0.3)
        title = f"{group}: {label}" if group else label
        axes[row, 0].set_ylabel(title, fontsize=10)
        if group or row in (0, len(groups)):
            axes[row, 1].legend(fontsize=8, loc="center left", bbox_to_anchor=(1.02, 0.5),
                                title="joint", title_fontsize=8)  # fmt: skip
    for col in range(2):
        axes[-1, col].set_xlabel("time (s)", fontsize=10)
    spec = env.spec.id if env.spec else "episode"
    axes[0, 0].set_title(f"{spec}: whole episode ({t_angle[-1]:.1f} s)", fontsize=11)
    axes[0, 1].set_title(f"last {t_angle[-1] - zoom_start:.1f} s", fontsize=11)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


COLUMNS = (  # (JSON key, header, format): what the table prints, per episode and as means
    ("return", "return", "12.1f"),
    ("length", "length", "8.0f"),
    ("forward_speed", "speed", "9.3f"),
    ("command_change", "|dF|/step", "11.4f"),
    ("command_jerk", "|d2F|/step", "12.5f"),
    ("max_command_jump", "max|dF|", "9.3f"),
    ("smoothness_sm", "Sm", "10.3g"),
    ("smoothness_sm_above_10hz", "Sm>10Hz", "10.3g"),
    ("saturated_fraction", "at limit", "10.2f"),
    ("cost_of_transport", "CoT", "9.3f"),
    ("flipped", "flipped", "9.1f"),
    ("fell", "fell", "6.1f"),
)
TRACKING_COLUMNS = (  # of a velocity-command task only
    ("tracking_error_lin_vel", "v err", "8.3f"),
    ("tracking_error_ang_vel", "yaw err", "9.3f"),
)


def print_table(result: dict[str, Any], source: str) -> None:
    """The results as a table: one row per episode, then the means (and std of the return)."""
    rows = result["episodes"]
    changes = [perturb.Perturbation(p["name"], p["value"]) for p in result.get("perturbations", [])]
    print(
        f"{source}: {result['env_id']}, {plural(len(rows), 'episode')}, seed {result['seed']}, "
        f"{'deterministic' if result['deterministic'] else 'stochastic'}"
        + (f", perturbed: {', '.join(p.label for p in changes)}" if changes else "")
    )
    columns = COLUMNS + (TRACKING_COLUMNS if TRACKING_KEYS[0] in rows[0] else ())
    print(f"{'episode':>8}" + "".join(f"{h:>{fmt.split('.')[0]}}" for _, h, fmt in columns))
    for k, row in enumerate(rows):
        print(f"{k:>8}" + "".join(f"{row[key]:>{fmt}}" for key, _, fmt in columns))
    means = {key: result.get(f"mean_{key}") for key, _, _ in columns}
    means["flipped"], means["fell"] = result["flipped_fraction"], result["fall_rate"]
    print(f"{'mean':>8}" + "".join(f"{means[key]:>{fmt}}" for key, _, fmt in columns))
    print(f"{'std':>8}{result['std_return']:>12.1f}")
    print(
        "F: actuator force per physics step (action units); Sm: CAPS smoothness (Sm>10Hz: "
        "its part above 10 Hz); at limit: share of forces at the actuator's limit; "
        "CoT: cost of transport (inf: did not move forward; of a commanded robot over the "
        "path walked); fell: ended by the robot's termination; flipped: the torso turned "
        "upside down (mean: fraction of episodes)"
    )


def plural(count: int, noun: str) -> str:
    """``1 episode``, ``2 episodes``.

    Example:
        >>> plural(1, "episode"), plural(10, "episode")
        ('1 episode', '10 episodes')
    """
    return f"{count} {noun}" if count == 1 else f"{count} {noun}s"


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {value}")
    return value


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="python -m agents.evaluate", description=(__doc__ or "").split("\n")[0]
    )
    parser.add_argument("run_dir", nargs="?", type=Path, help="a run directory of train.py")
    parser.add_argument("--open-loop", metavar="ENV_ID", help="evaluate the open-loop CPG instead")
    parser.add_argument("--params", help="open-loop CPG inputs: a YAML mapping or a YAML file")
    parser.add_argument(
        "--episodes", type=_positive, default=10, metavar="N", help="episodes (default 10)"
    )
    parser.add_argument(
        "--seed", type=int, default=0, metavar="S", help="episode k resets with seed S + k "
        "(default 0)",
    )  # fmt: skip
    parser.add_argument("--stochastic", action="store_true", help="sample actions")
    parser.add_argument("--best", action="store_true", help="best_model/, not model/")
    parser.add_argument(
        "--trust-pickle", action="store_true", help="load the model.zip and vecnormalize.pkl "
        "of an older cpg-env: pickles, which can run any code when loaded",
    )  # fmt: skip
    parser.add_argument(
        "--torch-threads", type=_threads, default=DEFAULT_TORCH_THREADS, metavar="T",
        help=f"torch CPU threads (default {DEFAULT_TORCH_THREADS}; 0: torch's default, one per "
        "core)",
    )  # fmt: skip
    parser.add_argument("--json", type=Path, help="write the results here")
    parser.add_argument("--video", type=Path, help="MP4 of the first episode (headless)")
    parser.add_argument(
        "--video-frames", type=_positive, metavar="N", help="only its first N env steps"
    )
    parser.add_argument(
        "--camera", metavar="NAME", help=f"model camera of the video (default {TRACK_CAMERA!r})"
    )
    parser.add_argument("--plot", type=Path, help="PNG of outputs and joint angles, episode 1")
    parser.add_argument(
        "--perturb", type=perturb.argument, action="append", default=[], metavar="NAME[=VALUE]",
        help=f"perturb the env, repeatable: {', '.join(perturb.PERTURBATIONS)} (units and "
        "defaults: docs/robustness.md)",
    )  # fmt: skip
    args = parser.parse_args(argv)
    if (args.run_dir is None) == (args.open_loop is None):
        parser.error("give a RUN_DIR, or --open-loop ENV_ID")
    if args.params is not None and args.open_loop is None:
        parser.error("--params goes with --open-loop")
    if args.video is None and (args.video_frames is not None or args.camera is not None):
        parser.error("--video-frames and --camera go with --video")
    return args


def _threads(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be an integer >= 0, got {value}")
    return value


def _params(text: str | None) -> dict[str, Any] | None:
    if text is None:
        return None
    path = Path(text)
    try:
        data = yaml.safe_load(path.read_text() if path.is_file() else text)
    except yaml.YAMLError:
        raise ConfigError(f"--params is not valid YAML: {text!r}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"--params must be a mapping like '{{amplitude: 1.0}}', got {text!r}")
    return data


def _agent(args: argparse.Namespace) -> tuple[Policy, str]:
    if args.open_loop is not None:
        from agents.open_loop import open_loop_agent

        return open_loop_agent(args.open_loop, _params(args.params)), "open loop"
    if not args.run_dir.is_dir():
        raise ConfigError(f"run directory not found: {args.run_dir}")
    load_run_config(args.run_dir)  # a damaged run directory answers before torch loads
    from agents.build import load_agent

    agent = load_agent(args.run_dir, best=args.best, trust_pickle=args.trust_pickle)
    source = getattr(agent, "source", "")
    if source:
        print(f"agents.evaluate: using {source}", file=sys.stderr)
    return agent, str(args.run_dir)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        agent, source = _agent(args)
        set_torch_threads(args.torch_threads)
        result = evaluate(
            agent,
            args.episodes,
            args.seed,
            not args.stochastic,
            args.video,
            args.plot,
            camera=args.camera,
            video_frames=args.video_frames,
            perturbations=tuple(args.perturb),
        )
    except (ConfigError, OSError) as err:
        print(f"agents.evaluate: error: {err}", file=sys.stderr)
        return 2
    print_table(result, source)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
