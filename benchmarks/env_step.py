"""Steps per second of each CPG robot against its raw twin, side by side in one process.

    python benchmarks/env_step.py [--steps 20000] [--repeats 5] [--ids ID ...]

``--ids`` takes joint-space and foot-space ids (``cpg_env/SpotFoot-v0``); each is timed against
its robot's raw twin.

Both envs come from gymnasium.make (same wrappers), step random actions drawn up front, and are
timed in alternation, best of the repeats. The ratio is CPG steps/s over raw steps/s.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import cpg_env


def shape(env: gym.Env) -> tuple[int, ...]:
    """The shape of ``env``'s (Box) action space."""
    return tuple(env.action_space.shape or ())


def steps_per_second(env: gym.Env, actions: np.ndarray) -> float:
    env.reset(seed=0)
    start = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    return len(actions) / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=20000, help="env steps per timing")
    parser.add_argument("--repeats", type=int, default=5, help="timing repeats; the median is kept")
    parser.add_argument(
        "--ids",
        nargs="*",
        default=list(cpg_env.ENV_IDS),
        help="CPG or foot-space ids to time against their raw twins (default all CPG ids)",
    )
    args = parser.parse_args()

    print(f"{'robot':<26}{'raw steps/s':>12}{'CPG steps/s':>12}{'ratio':>8}")
    for env_id in args.ids:
        twin = cpg_env.robots.robot_for(env_id).raw_env_id
        cpg, raw = gym.make(env_id), gym.make(twin)
        rng = np.random.default_rng(0)
        cpg_actions = rng.uniform(-1, 1, (args.steps, *shape(cpg)))
        raw_actions = rng.uniform(-1, 1, (args.steps, *shape(raw)))
        best_cpg = best_raw = 0.0
        for _ in range(args.repeats):
            best_raw = max(best_raw, steps_per_second(raw, raw_actions))
            best_cpg = max(best_cpg, steps_per_second(cpg, cpg_actions))
        print(f"{env_id:<26}{best_raw:>12.0f}{best_cpg:>12.0f}{best_cpg / best_raw:>8.3f}")


if __name__ == "__main__":
    main()
