"""Env steps per second per core of the Go1's native vector envs against EnvPool's C++ port of
MuJoCo Playground's Go1 joystick task, side by side.

    python -m benchmarks.envpool_go1 --envpool-python VENV/bin/python [--envs 16]
        [--steps 400] [--repeats 5]

EnvPool 1.2.5 (``pip install envpool==1.2.5``, in a virtual environment of its own: it pins
its own asset package) runs ``Go1JoystickFlatTerrain-v1`` in a subprocess of that Python; this
package's envs run here. Every arm steps ``--envs`` envs with one thread on one core (the
process pinned to core 0), zero actions, no rendering; the arms take turns, ``--repeats``
rounds, and the best round of each is kept (the machine is shared). Printed: env steps/s
(summed over envs) of each arm and each arm's ratio to EnvPool, and the ceilings: plain
``mj_step`` loops over the same models (no task, no observation, no reward).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

import cpg_env  # noqa: F401  registers the ids
from cpg_env.robots.go1 import go1_model

ENVPOOL_ID = "Go1JoystickFlatTerrain-v1"
ENVPOOL_WORKER = """
import json, os, sys, time
ENV_ID = sys.argv[3]
import numpy as np
import envpool
os.sched_setaffinity(0, {0})
n, steps = int(sys.argv[1]), int(sys.argv[2])
env = envpool.make(ENV_ID, env_type="gymnasium", num_envs=n, batch_size=n, num_threads=1)
env.reset()
action = np.zeros((n, *env.action_space.shape), env.action_space.dtype)
for _ in range(20):
    env.step(action)
start = time.perf_counter()
for _ in range(steps):
    env.step(action)
print(json.dumps({"steps_per_s": n * steps / (time.perf_counter() - start),
                  "version": envpool.__version__}))
"""

# (label, env id, keywords) of this package's arms
ARMS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("Go1Raw-v0, Playground physics", "cpg_env/Go1Raw-v0", {"physics": "playground"}),
    ("Go1Foot-v0 + prior, Playground physics", "cpg_env/Go1Foot-v0",
     {"physics": "playground", "command_prior": True}),
    ("Go1Raw-v0, Menagerie physics", "cpg_env/Go1Raw-v0", {}),
    ("Go1Foot-v0 + prior, Menagerie physics", "cpg_env/Go1Foot-v0", {"command_prior": True}),
)  # fmt: skip


def ours(env_id: str, kwargs: dict[str, Any], n: int, steps: int) -> float:
    envs = gym.make_vec(env_id, num_envs=n, num_threads=1, command_schedule="playground",
                        **kwargs)  # fmt: skip
    envs.reset(seed=0)
    action = np.zeros((n, *(envs.single_action_space.shape or ())), np.float32)
    for _ in range(20):
        envs.step(action)
    start = time.perf_counter()
    for _ in range(steps):
        envs.step(action)
    rate = n * steps / (time.perf_counter() - start)
    envs.close()
    return rate


def envpool(python: str, n: int, steps: int) -> dict[str, Any]:
    done = subprocess.run([python, "-c", ENVPOOL_WORKER, str(n), str(steps), ENVPOOL_ID],
                          capture_output=True, text=True, check=True)  # fmt: skip
    return json.loads(done.stdout.strip().splitlines()[-1])


def ceiling(physics: str, steps: int) -> float:
    """Env steps/s of a bare ``mj_step`` loop: ``frame_skip`` physics steps per env step."""
    model = go1_model(physics=physics)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    frame_skip = round(0.02 / model.opt.timestep)
    start = time.perf_counter()
    for _ in range(steps * frame_skip):
        mujoco.mj_step(model, data)
    return steps / (time.perf_counter() - start)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.envpool_go1")
    parser.add_argument("--envpool-python", required=True, help="a Python with envpool 1.2.5")
    parser.add_argument("--envs", type=int, default=16, help="envs per arm (default 16)")
    parser.add_argument("--steps", type=int, default=400, help="env steps per round")
    parser.add_argument("--repeats", type=int, default=5, help="rounds; each arm's best counts")
    args = parser.parse_args(argv)
    os.sched_setaffinity(0, {0})
    os.environ["OMP_NUM_THREADS"] = "1"
    best: dict[str, float] = {}
    version = "?"
    for _ in range(args.repeats):
        result = envpool(args.envpool_python, args.envs, args.steps)
        version = result["version"]
        best["envpool"] = max(best.get("envpool", 0.0), result["steps_per_s"])
        for label, env_id, kwargs in ARMS:
            best[label] = max(best.get(label, 0.0), ours(env_id, kwargs, args.envs, args.steps))
        for physics in ("playground", "menagerie"):
            key = f"bare mj_step loop, {physics} model"
            best[key] = max(best.get(key, 0.0), ceiling(physics, args.steps))
    base = best["envpool"]
    print(f"N={args.envs}, one thread on one core, best of {args.repeats} rounds, "
          f"{args.steps} env steps each (mujoco {mujoco.__version__}, "
          f"envpool {version})")  # fmt: skip
    print(f"{'arm':<44}{'env steps/s':>12}{'x EnvPool':>11}")
    print(f"{'EnvPool ' + ENVPOOL_ID:<44}{base:>12.0f}{1.0:>11.2f}")
    for key, rate in best.items():
        if key != "envpool":
            print(f"{key:<44}{rate:>12.0f}{rate / base:>11.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
