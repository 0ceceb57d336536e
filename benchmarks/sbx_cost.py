"""SB3 (PyTorch) against SBX (its JAX port, ``sbx-rl``) per env step on one core: the same
algorithm, networks and env, timed side by side in one process.

    python -m benchmarks.sbx_cost [--env cpg_env/Ant-v0] [--algos sac crossq] [--steps 300]
        [--rounds 3] [--json docs/sbx_cost.json]

cpg-env does not depend on SBX: install it to measure (``pip install sbx-rl``; it brings JAX
and Flax). Both libraries build the algorithm with 256x2 networks, a batch of 256 and one
gradient step per env step; after a warm-up of ``learning_starts`` random steps and the first
updates (JAX compiles then), each round times ``--steps`` env steps of each library in turn,
and the median over rounds is reported. JAX runs on one CPU thread, as torch does
(``XLA_FLAGS``, set before JAX loads).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    parser.add_argument("--env", default="cpg_env/Ant-v0", help="registered env id")
    parser.add_argument("--algos", nargs="+", default=["sac", "crossq"], help="sac, crossq, tqc")
    parser.add_argument("--steps", type=int, default=300, help="env steps per timed round")
    parser.add_argument("--rounds", type=int, default=3, help="timed rounds (median taken)")
    parser.add_argument("--json", type=Path, default=None, help="also write the rows here")
    args = parser.parse_args()
    os.environ["XLA_FLAGS"] = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
    try:
        import sbx
    except ImportError:
        print("benchmarks.sbx_cost: error: sbx-rl is not installed (pip install sbx-rl)",
              file=sys.stderr)  # fmt: skip
        raise SystemExit(2) from None
    import gymnasium as gym
    import sb3_contrib
    import stable_baselines3

    import cpg_env  # noqa: F401  registers the ids
    from agents.threads import set_torch_threads

    set_torch_threads(1)
    torch_classes = {"sac": stable_baselines3.SAC, "crossq": sb3_contrib.CrossQ,
                     "tqc": sb3_contrib.TQC}  # fmt: skip
    jax_classes = {"sac": sbx.SAC, "crossq": sbx.CrossQ, "tqc": sbx.TQC}
    models = {}
    for algo in args.algos:
        arch = {"pi": [256, 256], "qf": [256, 256]}
        for lib, classes in (("sb3", torch_classes), ("sbx", jax_classes)):
            model = classes[algo]("MlpPolicy", gym.make(args.env), learning_starts=200,
                                  batch_size=256, seed=0, verbose=0,
                                  policy_kwargs={"net_arch": arch})  # fmt: skip
            model.learn(300)  # warm-up, first updates, JAX's compilation
            models[(algo, lib)] = model
    times: dict[tuple[str, str], list[float]] = {key: [] for key in models}
    for round_ in range(args.rounds):
        for key, model in models.items():
            start = time.perf_counter()
            model.learn(args.steps, reset_num_timesteps=False)
            times[key].append((time.perf_counter() - start) / args.steps)
        print(f"round {round_ + 1}/{args.rounds} done", flush=True)
    rows = []
    print(f"\n{'algorithm':<10} {'SB3 steps/s':>12} {'SBX steps/s':>12} {'SBX speed-up':>13}")
    for algo in args.algos:
        torch_s = statistics.median(times[(algo, "sb3")])
        jax_s = statistics.median(times[(algo, "sbx")])
        rows.append({"algo": algo, "sb3_steps_per_s": 1 / torch_s, "sbx_steps_per_s": 1 / jax_s,
                     "speedup": torch_s / jax_s})  # fmt: skip
        print(f"{algo:<10} {1 / torch_s:>12.1f} {1 / jax_s:>12.1f} {torch_s / jax_s:>12.2f}x")
    if args.json:
        versions = {"sbx": sbx.__version__, "stable_baselines3": stable_baselines3.__version__}
        args.json.write_text(json.dumps({"env": args.env, "rows": rows, "rounds": args.rounds,
                                         "versions": versions}, indent=1))  # fmt: skip


if __name__ == "__main__":
    main()
