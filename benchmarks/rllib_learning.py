"""RLlib backend evidence: does RLlib's PPO learn Swimmer within 300k steps, and how fast does
it sample against the number of env runners, side by side with Stable-Baselines3?

Run it inside a loopback-only network namespace (it starts Ray; it refuses otherwise):

    unshare -n sh -c 'ip link set lo up; python benchmarks/rllib_learning.py --learning
        [--robot swimmer|ant] [--seeds 0 1 2] [--total-timesteps 300000]'
    unshare -n sh -c 'ip link set lo up; python benchmarks/rllib_learning.py --throughput
        [--runners 1 2] [--envs 2] [--iterations 8] [--repeats 2]'

``--learning`` trains ``configs/<robot>_cpg_rllib.yaml`` per seed through ``train.py`` (a
local Ray instance), keeps the evaluation log of the run (5 episodes every 20k steps on
Swimmer, 50k on the Ant) and evaluates the final checkpoint fresh with ``agents.evaluate``
(deterministic, 10 episodes, seeds 10000 to 10009): one JSON line per seed in
``benchmarks/results/rllib_<robot>_s<seed>.jsonl``.

``--throughput`` times RLlib PPO of the same config with each number of env runners (``--envs``
each; a warm-up iteration, then ``--iterations`` timed ones of 4096 steps) and SB3's
``configs/swimmer_cpg.yaml`` (4 envs, through ``train.py``) for the same steps, one after the
other on the same machine, ``--repeats`` rounds: one JSON line per measurement in
``benchmarks/results/rllib_throughput.jsonl``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from agents.config import EVAL_SEED

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
RUNS = RESULTS / "runs"
CONFIG = ROOT / "configs" / "swimmer_cpg_rllib.yaml"  # the throughput runs
SB3_CONFIG = ROOT / "configs" / "swimmer_cpg.yaml"
# One torch thread per process, as for train.py below: on 2 cores, the learner's extra threads
# and the env runners otherwise take the CPUs from each other (steps/s fall by half or more).
os.environ.setdefault("OMP_NUM_THREADS", "1")


def python(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True,
                          text=True)  # fmt: skip
    if done.returncode != 0:
        raise SystemExit(f"rllib_learning.py: {' '.join(args[:2])} failed: {done.stderr[-2000:]}")
    return done


def machine() -> dict[str, Any]:
    return {
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "load_1min": os.getloadavg()[0],
        "omp_num_threads": os.environ["OMP_NUM_THREADS"],
    }


def learning(robot: str, seeds: list[int], total: int) -> None:
    import numpy as np

    config = ROOT / "configs" / f"{robot}_cpg_rllib.yaml"
    for seed in seeds:
        run_dir = RUNS / f"rllib_{robot}_s{seed}"
        if run_dir.exists():
            import shutil

            shutil.rmtree(run_dir)
        start = time.perf_counter()
        done = python(str(ROOT / "train.py"), str(config), "--seed", str(seed), "--run-dir",
                      str(run_dir), "--total-timesteps", str(total), "--no-progress")  # fmt: skip
        wall = time.perf_counter() - start
        out = run_dir / "final.json"
        python("-m", "agents.evaluate", str(run_dir), "--episodes", "10", "--seed",
               str(EVAL_SEED), "--json", str(out))  # fmt: skip
        final = json.loads(out.read_text())
        log = np.load(run_dir / "eval" / "evaluations.npz")
        record = {
            "config": config.name,
            "seed": seed,
            "total_timesteps": total,
            "summary": done.stdout.strip().splitlines()[-1],
            "wall_time_s": round(wall, 1),
            "curve": [
                {"timesteps": int(t), "mean_return": float(np.mean(r))}
                for t, r in zip(log["timesteps"], log["results"], strict=True)
            ],
            "final_mean_return": final["mean_return"],
            "final_std_return": final["std_return"],
            "machine": machine(),
        }
        path = RESULTS / f"rllib_{robot}_s{seed}.jsonl"
        with path.open("a") as f:
            f.write(json.dumps(record) + "\n")
        print(f"seed {seed}: final {final['mean_return']:.1f}, {wall:.0f} s", flush=True)


def rllib_throughput(runners: int, envs: int, iterations: int) -> dict[str, Any]:
    """RLlib PPO of the Swimmer config with ``runners`` env runners on a local Ray instance:
    env steps per second over ``iterations`` iterations after a warm-up one, and the time the
    runners take to sample one iteration's steps alone."""
    import ray

    from agents.config import apply_overrides, load_config
    from agents.rllib.cluster import connect
    from agents.rllib.schema import ppo_config

    config = load_config(CONFIG)
    apply_overrides(config, [f"rllib.num_env_runners={runners}",
                             f"rllib.num_envs_per_env_runner={envs}"])  # fmt: skip
    connect(None, num_cpus=runners)
    algo = ppo_config(config).build_algo()
    try:
        algo.train()  # warm-up: actor start, first weights, first resets
        steps, wall = 0, 0.0
        for _ in range(iterations):
            start = time.perf_counter()
            result = algo.train()
            wall += time.perf_counter() - start
            steps += int(result["env_runners"]["num_env_steps_sampled"])
        # sampling alone, the same steps split over the runners: the rest of an iteration is
        # the learner's update and RLlib's bookkeeping (weights, filter states, metrics)
        share = config["rllib"]["train_batch_size_per_learner"] // max(runners, 1)
        start = time.perf_counter()
        for _ in range(iterations):
            algo.env_runner_group.foreach_env_runner(
                lambda runner: runner.sample(num_timesteps=share), local_env_runner=False
            )
        sample_s = (time.perf_counter() - start) / iterations
    finally:
        algo.stop()
        ray.shutdown()
    return {
        "job": f"rllib_{runners}runners_x{envs}envs",
        "steps": steps,
        "train_wall_s": round(wall, 2),
        "steps_per_s": round(steps / wall, 1),
        "batch": config["rllib"]["train_batch_size_per_learner"],
        "iteration_s": round(wall / iterations, 3),
        "sample_only_s": round(sample_s, 3),
    }


def sb3_throughput(steps: int) -> dict[str, Any]:
    """SB3 PPO of configs/swimmer_cpg.yaml (4 envs) through train.py: its training time."""
    run_dir = RUNS / "throughput_sb3"
    if run_dir.exists():
        import shutil

        shutil.rmtree(run_dir)
    done = python(str(ROOT / "train.py"), str(SB3_CONFIG), "--run-dir", str(run_dir),
                  "--total-timesteps", str(steps), "--no-progress", "--set",
                  f"eval.freq={10 * steps}", "--set", f"checkpoint_freq={10 * steps}")  # fmt: skip
    summary = done.stdout.strip().splitlines()[-1]
    trained = int(summary.split("done: ", 1)[1].split(" steps", 1)[0])
    wall = float(summary.split(" in ", 1)[1].split(" s,", 1)[0])
    return {"job": "sb3_4envs", "steps": trained, "train_wall_s": wall,
            "steps_per_s": round(trained / wall, 1)}  # fmt: skip


def throughput(runners: list[int], envs: int, iterations: int, repeats: int) -> None:
    """Alternating RLlib (each number of runners) and SB3, ``repeats`` rounds."""
    path = RESULTS / "rllib_throughput.jsonl"
    for round_ in range(repeats):
        records = [rllib_throughput(k, envs, iterations) for k in runners]
        records.append(sb3_throughput(records[0]["steps"]))
        for record in records:
            record.update(round=round_, machine=machine())
            with path.open("a") as f:
                f.write(json.dumps(record) + "\n")
            print(json.dumps(record), flush=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    parser.add_argument("--learning", action="store_true", help="train the learning runs")
    parser.add_argument(
        "--throughput", action="store_true", help="measure sampling throughput by env runners"
    )
    parser.add_argument(
        "--robot", choices=["swimmer", "ant"], default="swimmer", help="which robot's RLlib config"
    )
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="training seeds")
    parser.add_argument(
        "--total-timesteps", type=int, default=300_000, help="env steps per learning run"
    )
    parser.add_argument(
        "--runners", type=int, nargs="+", default=[1, 2], help="env runner counts to measure"
    )
    parser.add_argument("--envs", type=int, default=2, help="envs per env runner")
    parser.add_argument("--iterations", type=int, default=8, help="timed, after a warm-up")
    parser.add_argument("--repeats", type=int, default=2, help="throughput repeats")
    args = parser.parse_args(argv)
    from agents.rllib.cluster import in_loopback_namespace

    if not in_loopback_namespace():
        hint = "run inside unshare -n sh -c 'ip link set lo up; ...'"
        print(f"rllib_learning.py: error: {hint} (it starts Ray: loopback only)", file=sys.stderr)
        return 2
    RESULTS.mkdir(parents=True, exist_ok=True)
    if args.learning:
        learning(args.robot, args.seeds, args.total_timesteps)
    if args.throughput:
        throughput(args.runners, args.envs, args.iterations, args.repeats)
    return 0


if __name__ == "__main__":
    sys.exit(main())
