"""Where the final policies' CAPS smoothness Sm comes from: Sm by frequency, CPG against raw.

    python benchmarks/spectrum.py [--seed 0] [--out docs/sm_spectrum.png]

For each robot, the final models of the benchmark runs ``<robot>_cpg__s<seed>`` and
``<robot>_raw__s<seed>`` (``benchmarks/results/runs``, written by ``learning.py``) drive one
deterministic episode (evaluation seed 10000). Top row: Sm summed up to each frequency
(``agents.metrics.smoothness_spectrum``), so a curve's last value is the episode's Sm and its
height at 10 Hz the gait's part. Bottom row: the first actuator's applied force over 2 s.
Prints each episode's Sm, its part above 10 Hz and its share of forces at the limit.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from agents import metrics
from agents.backends import load_agent
from agents.config import EVAL_SEED, registry_id
from agents.episodes import SM_SPLIT_HZ, force_limits, run_episode
from agents.rundir import has_model
from cpg_env.robots import ROBOTS

ROOT = Path(__file__).resolve().parents[1]

ROBOT_KEYS = {robot.key: robot for robot in ROBOTS.values()}

TRACE_S = 2.0  # seconds of force shown in the bottom row
COLORS = {"cpg": "C3", "raw": "0.4"}


def episode_forces(run_dir: Path) -> tuple[np.ndarray, float, np.ndarray]:
    """The applied forces ``(T, nu)`` of one evaluation episode, the physics rate, the limits."""
    agent = load_agent(run_dir)
    env = gym.make(registry_id(agent.env_id), **dict(agent.env_kwargs))
    try:
        result = run_episode(env, agent, EVAL_SEED, deterministic=True)
        robot: Any = env.unwrapped
        model = robot.model
        return result["_trace"]["commands"], 1.0 / model.opt.timestep, force_limits(model)
    finally:
        env.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seed", type=int, default=0, help="the benchmark runs' seed")
    parser.add_argument(
        "--runs",
        type=Path,
        default=ROOT / "benchmarks" / "results" / "runs",
        help="folder of the benchmark's run directories",
    )
    parser.add_argument(
        "--out", type=Path, default=ROOT / "docs" / "sm_spectrum.png", help="the PNG to write"
    )
    args = parser.parse_args()

    missing = [
        f"{robot}_{arm}__s{args.seed}"
        for robot in ROBOT_KEYS
        for arm in COLORS
        if not has_model(args.runs / f"{robot}_{arm}__s{args.seed}")
    ]
    if missing:
        sys.exit(f"spectrum.py: no trained model in {args.runs} for {', '.join(missing)}")
    fig, axes = plt.subplots(2, len(ROBOT_KEYS), figsize=(12, 5.5), dpi=80)
    print(f"{'run':<24}{'Sm':>11}{'above 10 Hz':>13}{'at limit':>10}")
    for col, robot in enumerate(ROBOT_KEYS):
        top, bottom = axes[0, col], axes[1, col]
        for arm, color in COLORS.items():
            forces, rate, limits = episode_forces(args.runs / f"{robot}_{arm}__s{args.seed}")
            frequencies, terms = metrics.smoothness_spectrum(forces, rate)
            above = terms[frequencies > SM_SPLIT_HZ].sum()
            saturated = metrics.saturated_fraction(forces, limits)
            print(f"{robot + '_' + arm:<24}{terms.sum():>11.3g}{above:>13.3g}{saturated:>10.0%}")
            top.plot(frequencies[1:], np.cumsum(terms)[1:], color=color, label=f"{arm} PPO")
            shown = int(TRACE_S * rate)
            t = np.arange(shown) / rate
            bottom.plot(t, forces[:shown, 0], color=color, lw=1.0, label=f"{arm} PPO")
        top.axvline(SM_SPLIT_HZ, color="0.7", ls="--", lw=0.8)
        top.set(xscale="log", title=ROBOT_KEYS[robot].env_id.split("/")[-1],
                xlabel="frequency (Hz)")  # fmt: skip
        bottom.set(xlabel="time (s)", ylim=(-1.1, 1.1))
        if col == 0:
            top.set_ylabel("Sm up to this frequency")
            bottom.set_ylabel("force, actuator 1\n(action units)")
            top.legend(loc="upper left", fontsize=8)
        top.grid(alpha=0.3)
    fig.suptitle(
        f"Final policies (seed {args.seed}), one episode each: Sm by frequency (dashed: "
        f"{SM_SPLIT_HZ:g} Hz) and the applied force"
    )
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
