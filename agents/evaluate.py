"""Evaluate a trained run, or the open-loop CPG baseline, over seeded episodes.

    python -m agents.evaluate RUN_DIR [--episodes N] [--seed S] [--stochastic] [--best]
        [--json PATH] [--video PATH.mp4] [--plot PATH.png]
    python -m agents.evaluate --open-loop ENV_ID [--params YAML] [--episodes N] [--json PATH]

Deterministic actions by default. Prints a table (return, episode length, forward speed, mean
|change| and mean |second difference| of the applied joint commands per physics step) and
writes JSON with ``mean_return``,
``std_return`` and one entry per episode. Same seed, same numbers.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from agents.config import ConfigError

__all__ = ["evaluate", "main"]


def channel_actuators(env) -> np.ndarray:
    """Actuator indices in channel order (the CPG's), or in actuator order for a raw robot."""
    try:
        return env.get_wrapper_attr("actuators")
    except AttributeError:
        return np.arange(env.unwrapped.model.nu)


def run_episode(env, agent, seed: int, deterministic: bool, frames: list | None = None) -> dict:
    """One episode; returns its numbers and, for plots, its command and joint traces."""
    obs, _ = env.reset(seed=seed)
    robot = env.unwrapped
    joints = robot.model.jnt_qposadr[robot.model.actuator_trnid[channel_actuators(env), 0]]
    total, length, speeds, commands, targets, angles = 0.0, 0, [], [], [], []
    done = False
    while not done:
        obs, reward, terminated, truncated, info = env.step(agent.act(obs, deterministic))
        total += float(reward)
        length += 1
        done = terminated or truncated
        speeds.append(info.get("x_velocity", np.nan))
        commands.extend(info["actuator_force"])
        if "cpg_output" in info:
            targets.extend(info["cpg_output"])
        angles.append(robot.data.qpos[joints].copy())
        if frames is not None:
            frames.append(env.render())
    commands = np.array(commands)
    return {
        "return": total,
        "length": length,
        "forward_speed": float(np.nanmean(speeds)),
        "command_change": float(np.abs(np.diff(commands, axis=0)).mean()),
        # Second difference: zero for a command that changes at a steady rate, large at jumps.
        "command_jerk": float(np.abs(np.diff(commands, n=2, axis=0)).mean()),
        "_trace": {"commands": commands, "targets": np.array(targets), "angles": np.array(angles)},
    }


def evaluate(
    agent,
    episodes: int = 10,
    seed: int = 0,
    deterministic: bool = True,
    video: Path | None = None,
    plot: Path | None = None,
) -> dict[str, Any]:
    """Run ``episodes`` episodes with seeds ``seed, seed + 1, ...``; return the results."""
    import gymnasium as gym

    env_id, env_kwargs = agent.env_id, agent.env_kwargs
    if video is not None:
        os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering
        env_kwargs = {**env_kwargs, "render_mode": "rgb_array"}
    env = gym.make(env_id.split(":", 1)[-1], **env_kwargs)
    results, frames = [], ([] if video is not None else None)
    for k in range(episodes):
        results.append(run_episode(env, agent, seed + k, deterministic, frames if k == 0 else None))
    if video is not None:
        import imageio.v2 as imageio

        video.parent.mkdir(parents=True, exist_ok=True)
        imageio.mimsave(video, frames, fps=env.metadata.get("render_fps", 25))
    if plot is not None:
        plot_episode(results[0]["_trace"], env, plot)
    env.close()
    returns = np.array([r["return"] for r in results])
    return {
        "env_id": env_id,
        "deterministic": deterministic,
        "seed": seed,
        "mean_return": float(returns.mean()),
        "std_return": float(returns.std()),
        "mean_length": float(np.mean([r["length"] for r in results])),
        "mean_forward_speed": float(np.mean([r["forward_speed"] for r in results])),
        "mean_command_change": float(np.mean([r["command_change"] for r in results])),
        "mean_command_jerk": float(np.mean([r["command_jerk"] for r in results])),
        "episodes": [{k: v for k, v in r.items() if not k.startswith("_")} for r in results],
    }


def plot_episode(trace: dict[str, np.ndarray], env, path: Path) -> None:
    """CPG outputs (or raw commands) and joint angles of one episode over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    model = env.unwrapped.model
    order = channel_actuators(env)
    names = [model.joint(int(model.actuator_trnid[i, 0])).name for i in order]
    dt_physics, dt_env = model.opt.timestep, env.unwrapped.dt
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 5), dpi=80, sharex=True)
    if trace["targets"].size:
        top.plot(dt_physics * np.arange(len(trace["targets"])), trace["targets"], lw=1)
        top.set_ylabel("CPG output")
    else:
        top.plot(dt_physics * np.arange(len(trace["commands"])), trace["commands"], lw=1)
        top.set_ylabel("motor command")
    bottom.plot(dt_env * np.arange(1, len(trace["angles"]) + 1), trace["angles"], lw=1)
    bottom.set(xlabel="time (s)", ylabel="joint angle (rad)")
    bottom.legend(names, loc="upper right", ncols=min(len(names), 8), fontsize=7)
    top.set_title(env.spec.id if env.spec else "episode")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def print_table(result: dict[str, Any], source: str) -> None:
    rows = result["episodes"]
    print(
        f"{source}: {result['env_id']}, {len(rows)} episodes, seed {result['seed']}, "
        f"{'deterministic' if result['deterministic'] else 'stochastic'}"
    )
    print(
        f"{'episode':>8}{'return':>12}{'length':>8}{'speed':>9}{'|dcmd|/step':>13}"
        f"{'|d2cmd|/step':>14}"
    )
    for k, r in enumerate(rows):
        print(
            f"{k:>8}{r['return']:>12.1f}{r['length']:>8}{r['forward_speed']:>9.3f}"
            f"{r['command_change']:>13.4f}{r['command_jerk']:>14.5f}"
        )
    print(
        f"{'mean':>8}{result['mean_return']:>12.1f}{result['mean_length']:>8.0f}"
        f"{result['mean_forward_speed']:>9.3f}{result['mean_command_change']:>13.4f}"
        f"{result['mean_command_jerk']:>14.5f}"
    )
    print(f"{'std':>8}{result['std_return']:>12.1f}")


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="python -m agents.evaluate", description=__doc__.split("\n")[0]
    )
    parser.add_argument("run_dir", nargs="?", type=Path, help="a run directory of train.py")
    parser.add_argument("--open-loop", metavar="ENV_ID", help="evaluate the open-loop CPG instead")
    parser.add_argument("--params", help="open-loop CPG inputs: a YAML mapping or a YAML file")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--stochastic", action="store_true", help="sample actions")
    parser.add_argument("--best", action="store_true", help="best_model.zip, not model.zip")
    parser.add_argument("--json", type=Path, help="write the results here")
    parser.add_argument("--video", type=Path, help="MP4 of the first episode (headless)")
    parser.add_argument("--plot", type=Path, help="PNG of outputs and joint angles, episode 1")
    args = parser.parse_args(argv)
    if (args.run_dir is None) == (args.open_loop is None):
        parser.error("give a RUN_DIR, or --open-loop ENV_ID")
    if args.params is not None and args.open_loop is None:
        parser.error("--params goes with --open-loop")
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    return args


def _params(text: str | None) -> dict | None:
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


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        if args.open_loop is not None:
            from agents.open_loop import open_loop_agent

            agent, source = open_loop_agent(args.open_loop, _params(args.params)), "open loop"
        else:
            from agents.build import load_agent

            if not args.run_dir.is_dir():
                raise ConfigError(f"run directory not found: {args.run_dir}")
            agent, source = load_agent(args.run_dir, best=args.best), str(args.run_dir)
        result = evaluate(
            agent, args.episodes, args.seed, not args.stochastic, args.video, args.plot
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
