"""What each algorithm costs per env step on one core: env steps and updates together, as
ratios against PPO measured side by side in one process.

    python -m benchmarks.update_cost [--configs ant_cpg ant_cpg_sac ant_cpg_crossq]
        [--set crossq:crossq.policy_kwargs.net_arch=[256,256] ...] [--rounds 3]
        [--json docs/update_cost.json]

For every config (``configs/<name>.yaml``, with ``--set NAME:KEY=VALUE`` overrides, the label
``NAME:KEY=VALUE`` a config of its own), the model is built as train.py builds it (one torch
thread), trained past its warm-up (``learning_starts``; no updates there), then timed over
the next env steps: PPO over whole rollouts (its ``n_steps`` x ``n_envs``, epochs included),
an off-policy algorithm over ``--steps`` env steps (one gradient step each at ``train_freq``
1). Rounds go config by config in turn, so that a change in the machine's load falls on all
alike; each config's time is its median over the rounds. A baseline times the env alone
(random actions, no policy). Prints env steps per second, gradient steps per second and the
cost per env step relative to PPO's.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]


def build(name: str, overrides: list[str]) -> Any:
    from agents.config import load_config
    from agents.sb3.envs import make_training_env
    from agents.sb3.model import make_model

    config = load_config(ROOT / "configs" / f"{name}.yaml", [*overrides, "seed=0"])
    return make_model(config, make_training_env(config)), config


def rollout_steps(model: Any) -> int:
    if hasattr(model, "train_freq"):
        return 0
    return int(model.n_steps * model.n_envs)


def timed_learn(model: Any, steps: int) -> float:
    start = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    return time.perf_counter() - start


def env_only(model: Any, steps: int) -> float:
    venv = model.get_env()
    venv.reset()
    start = time.perf_counter()
    for _ in range(steps // venv.num_envs):
        venv.step(
            [venv.action_space.sample() for _ in range(venv.num_envs)]  # type: ignore[arg-type]
        )
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    default = ["ant_cpg", "ant_cpg_sac", "ant_cpg_crossq"]
    parser.add_argument("--configs", nargs="+", default=default,
                        help="configs/<name>.yaml to time; the first is the reference")  # fmt: skip
    parser.add_argument("--set", action="append", default=[], metavar="NAME:KEY=VALUE",
                        help="one more config: NAME with the override KEY=VALUE")  # fmt: skip
    parser.add_argument("--steps", type=int, default=400, help="off-policy env steps per round")
    parser.add_argument("--rounds", type=int, default=3, help="timed rounds (median taken)")
    parser.add_argument("--json", type=Path, default=None, help="also write the rows here")
    args = parser.parse_args()

    from agents.threads import set_torch_threads

    set_torch_threads(1)
    labels: list[tuple[str, str, list[str]]] = [(c, c, []) for c in args.configs]
    for item in args.set:
        name, _, override = item.partition(":")
        labels.append((item, name, [override]))
    models = {}
    for label, name, overrides in labels:
        model, config = build(name, overrides)
        warm = (
            int(config[config["algo"]].get("learning_starts", 100))
            if rollout_steps(model) == 0
            else rollout_steps(model)
        )
        model.learn(warm + 2 * model.n_envs, reset_num_timesteps=False)  # past the warm-up
        models[label] = model
    times: dict[str, list[float]] = {label: [] for label, _, _ in labels}
    steps: dict[str, int] = {}
    baseline: list[float] = []
    first = models[labels[0][0]]
    for round_ in range(args.rounds):
        baseline.append(env_only(first, args.steps) / args.steps)
        for label, _, _ in labels:
            model = models[label]
            n = rollout_steps(model) or args.steps
            steps[label] = n
            times[label].append(timed_learn(model, n) / n)
        print(f"round {round_ + 1}/{args.rounds} done", flush=True)
    reference = statistics.median(times[labels[0][0]])
    env_s = statistics.median(baseline)
    rows = []
    print(f"\n{'config':<58} {'env steps/s':>11} {'grad steps/s':>12} {'x ' + labels[0][0]:>10}")
    print(
        f"{'env alone (random actions)':<58} {1 / env_s:>11.0f} {'':>12} {env_s / reference:>10.2f}"
    )
    for label, _, _ in labels:
        per_step = statistics.median(times[label])
        model = models[label]
        grad = None
        if hasattr(model, "train_freq"):
            grad = (1 / per_step) * max(model.gradient_steps, 1) / model.n_envs
        rows.append({"config": label, "seconds_per_env_step": per_step,
                     "env_steps_per_s": 1 / per_step, "gradient_steps_per_s": grad,
                     "relative": per_step / reference})  # fmt: skip
        grad_text = "" if grad is None else f"{grad:.1f}"
        print(f"{label:<58} {1 / per_step:>11.1f} {grad_text:>12} {per_step / reference:>10.2f}")
    if args.json:
        args.json.write_text(json.dumps({"rows": rows, "env_alone_s": env_s,
                                         "rounds": args.rounds}, indent=1))  # fmt: skip


if __name__ == "__main__":
    main()
