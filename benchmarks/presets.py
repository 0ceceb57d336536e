"""Random search over fixed CPG settings: how the robots' open-loop presets and output modes
were chosen.

    python benchmarks/presets.py ROBOT [--samples 150] [--seed 0] [--set KEY=VALUE ...]
        [--gains LOW HIGH] [--grid NAME=LOW:HIGH:COUNT ...] [--top 3] [--json PATH]

Every sample is one constant action drawn uniformly from the robot's action space, i.e. CPG
inputs drawn uniformly from their learned ranges (amplitudes, frequency, phase shifts,
offsets). With ``--gains LOW HIGH`` (position mode) each sample also draws its PD gain factor
log-uniformly from [LOW, HIGH]: ``kp`` is that factor times the robot's default ``kp`` (or its
joint stiffness where the robot has one), ``kd = kp / 10``. Each sample is scored on one episode
(seed 0); the best ``--top`` are scored again on 10 episodes with the evaluation seeds of
``benchmarks/learning.py`` (10000 to 10009) and listed best first. ``--set`` passes keywords
to ``gymnasium.make`` (values parsed as YAML), e.g. ``--set mode=torque`` or ``--set gait=pace``.

With ``--grid`` the samples are a grid instead: every combination of the listed inputs (one
value shared by all elements of an input, COUNT values from LOW to HIGH), the other learned
inputs at mid-range.

Prints the median and best one-episode returns and the best settings in physical units (rad,
Hz), ready for ``agents.evaluate --open-loop ENV_ID --params ...``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

from agents.config import EVAL_SEED
from cpg_env.robots import ROBOTS

ROOT = Path(__file__).resolve().parents[1]

ROBOT_KEYS = {robot.key: robot for robot in ROBOTS.values()}


def episode_return(env: gym.Env, action: np.ndarray, seed: int) -> float:
    env.reset(seed=seed)
    total, done = 0.0, False
    while not done:
        _, reward, terminated, truncated, _ = env.step(action)
        total += float(reward)
        done = terminated or truncated
    return total


def settings_of(env: gym.Env, action: np.ndarray) -> dict[str, Any]:
    """The CPG inputs (constructor units) that a constant action sets."""
    out: dict[str, Any] = {}
    for name, start, size, low, high in env.get_wrapper_attr("action_layout"):
        value = (high + low) / 2 + action[start : start + size] * (high - low) / 2
        out[name] = round(float(value[0]), 6) if size == 1 else np.round(value, 6).tolist()
    return out


def base_gain(robot: Any, make_kwargs: dict[str, Any]) -> np.ndarray:
    """What ``--gains`` factors scale, per channel: the joints' stiffness, else the default kp."""
    probe = {**make_kwargs, "mode": "position", "kp": 1.0, "kd": 0.0}
    env = gym.make(robot.env_id, **probe)
    unwrapped: Any = env.unwrapped
    model = unwrapped.model
    stiffness = model.jnt_stiffness[model.actuator_trnid[env.get_wrapper_attr("actuators"), 0]]
    if np.all(stiffness > 0):
        return stiffness
    return np.full(stiffness.shape, float(robot.cpg_settings()["kp"]))


def gains(factor: float, base: np.ndarray) -> dict[str, np.ndarray]:
    return {"kp": factor * base, "kd": factor * base / 10}


def grid_actions(env: gym.Env, grid: list[str]) -> list[np.ndarray]:
    import itertools

    axes = {}
    for item in grid:
        name, _, spec = item.partition("=")
        low, high, count = spec.split(":")
        axes[name] = np.linspace(float(low), float(high), int(count))
    action_for = env.get_wrapper_attr("action_for")
    return [
        action_for(**dict(zip(axes, values, strict=True)))
        for values in itertools.product(*axes.values())
    ]


def search(args: argparse.Namespace) -> dict[str, Any]:
    robot = ROBOT_KEYS[args.robot]
    make_kwargs = {k: yaml.safe_load(v) for k, _, v in (s.partition("=") for s in args.set)}
    rng = np.random.default_rng(args.seed)
    base = base_gain(robot, make_kwargs) if args.gains else None
    samples = []
    kwargs: dict[str, Any] = {**make_kwargs, **({} if base is None else gains(1.0, base))}
    env = gym.make(robot.env_id, **kwargs)
    grid = grid_actions(env, args.grid) if args.grid else None
    for k in range(len(grid) if grid else args.samples):
        kwargs = dict(make_kwargs)
        if base is not None:
            factor = float(np.exp(rng.uniform(np.log(args.gains[0]), np.log(args.gains[1]))))
            kwargs.update(gains(factor, base))
            env = gym.make(robot.env_id, **kwargs)
        if grid:
            action = grid[k]
        else:
            action = rng.uniform(-1.0, 1.0, env.action_space.shape).astype(np.float32)
        sample = {"return": episode_return(env, action, seed=0), "action": action}
        if base is not None:
            sample["gain_factor"] = factor
        samples.append(sample)
    returns = np.array([s["return"] for s in samples])
    best = []
    for i in np.argsort(returns)[::-1][: args.top]:
        sample = samples[i]
        kwargs = dict(make_kwargs)
        if base is not None:
            kwargs.update(gains(sample["gain_factor"], base))
        env = gym.make(robot.env_id, **kwargs)
        scores = [episode_return(env, sample["action"], EVAL_SEED + k) for k in range(10)]
        best.append({
            "one_episode_return": sample["return"],
            "mean_return_10": float(np.mean(scores)),
            "settings": settings_of(env, sample["action"]),
            **({"gain_factor": round(sample["gain_factor"], 3)} if "gain_factor" in sample else {}),
        })  # fmt: skip
    best.sort(key=lambda b: -b["mean_return_10"])  # the preset: best over 10 episodes
    return {
        "robot": robot.env_id,
        "make_kwargs": make_kwargs,
        "samples": len(returns),
        "grid": args.grid,
        "seed": args.seed,
        "gains": args.gains,
        "median_return": float(np.median(returns)),
        "best_return": float(returns.max()),
        "best": best,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("robot", choices=sorted(ROBOT_KEYS), help="the robot's config key")
    parser.add_argument(
        "--samples", type=int, default=150, help="random fixed settings, one episode each"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the random settings")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a gymnasium.make keyword, value as YAML, e.g. mode=torque or gait=pace (repeatable)",
    )
    parser.add_argument(
        "--gains",
        nargs=2,
        type=float,
        metavar=("LOW", "HIGH"),
        help="position mode: each sample draws a PD gain factor log-uniformly in [LOW, HIGH] "
        "(kp = factor x the default, kd = kp / 10)",
    )
    parser.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="NAME=LOW:HIGH:COUNT",
        help="a grid instead of random samples: COUNT values of input NAME from LOW to HIGH "
        "(repeatable)",
    )
    parser.add_argument(
        "--top",
        type=int,
        default=3,
        help="the best settings scored again on 10 episodes and listed",
    )
    parser.add_argument("--json", type=Path, help="write the best settings here")
    args = parser.parse_args()
    result = search(args)
    print(
        f"{result['robot']} {result['make_kwargs']}: {result['samples']} samples, median "
        f"one-episode return {result['median_return']:.1f}, best {result['best_return']:.1f}"
    )
    for b in result["best"]:
        print(f"  10 episodes {b['mean_return_10']:.1f}: {json.dumps(b['settings'])}"
              + (f", gain factor {b['gain_factor']}" if "gain_factor" in b else ""))  # fmt: skip
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
