"""CPG versus raw actions under PPO: learning curves measured fresh at fixed checkpoints, tuning
trials, and the report with IQM and bootstrap confidence intervals.

    python -m benchmarks.learning [--robots swimmer ...] [--variants cpg raw] [--seeds 0 1 2]
        [--checkpoints 50000 100000 200000 500000 1000000] [--jobs 2]
    python -m benchmarks.learning --tune --robots ant --variants raw raw_logstd_m1 [--seeds 100]
        [--checkpoints 200000]
    python -m benchmarks.learning --report
    python -m benchmarks.learning --pin ROBOT FROM TO

A variant is ``cpg`` or ``raw`` (``configs/<robot>_<variant>.yaml``) or a named entry of
``benchmarks/variants.yaml`` (one of those configs with overrides: tuning trials, ablations).
For every robot, variant and seed, PPO trains up to each checkpoint in turn (continuing the same
run), and the model at each checkpoint is evaluated fresh: deterministic, 10 episodes, seeds
10000 to 10009. Each evaluated checkpoint is one JSON line in
``benchmarks/results/<robot>_<variant>_s<seed>.jsonl`` as soon as it is measured, so an
interrupted benchmark resumes where it stopped. Every line carries ``config_sha``, a hash of
the resolved config without seed and budget: lines of an older config are kept but neither
resumed from nor reported. The final model of each run is evaluated once more with every
metric into ``results/final/``.

``--tune`` runs trials instead: results go to ``results/tuning/`` and one line per trial
(robot, arm, variant, changed keys, budget, seed, return) is added to
``results/tuning.jsonl``. ``--report`` writes the learning section of docs/benchmarks.md, its
plots and the README's summary table from the results files alone. ``--pin`` renames results
after an arm's config changed (tuning adopted a new one): the arm's old results go to a variant
defined in variants.yaml to resolve to the old config, or a variant's results become the arm's.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from agents.commands import SUITE_STEPS, command_suite
from benchmarks.maintenance import pin, restamp
from benchmarks.report import write_report
from benchmarks.studies import (
    ARMS,
    CHECKPOINTS,
    EVAL_SEED,
    POWER_SAMPLING,
    RECORD_KEYS,
    RESULTS,
    ROBOT_KEYS,
    ROOT,
    TUNING_SEED,
    append,
    config_sha,
    is_current_final,
    log_trial,
    read_results,
    results_path,
    split_run_name,
    sync_tuning_log,
    variant_config,
    variant_spec,
    variant_suite,
)

__all__ = ["main", "run_job", "write_final"]


# ---------------------------------------------------------------------------- training jobs
def _fresh_run_dir(run_dir: Path, sha: str) -> None:
    """Move a run directory aside that cannot be continued: one of an older config, or one
    whose first segment was interrupted before it saved a model."""
    if not run_dir.is_dir() or not any(run_dir.iterdir()):
        return
    from agents.rundir import has_model, load_run_config

    config_file = run_dir / "config.yaml"
    interrupted = not has_model(run_dir)
    if interrupted or not config_file.is_file() or config_sha(load_run_config(run_dir)) != sha:
        run_dir.rename(run_dir.with_name(f"{run_dir.name}__stale_{int(time.time())}"))


def run_job(robot: str, variant: str, seed: int, checkpoints: list[int], out: Path,
            episodes: int) -> None:  # fmt: skip
    """Train one (robot, variant, seed) through all checkpoints, evaluating at each."""
    from agents.backends import RunOptions, backend_of, load_agent
    from agents.episodes import evaluate
    from agents.rundir import has_model, load_run_config

    arm, overrides = variant_spec(robot, variant)
    config = variant_config(robot, variant, seed, checkpoints[-1])
    suite: dict[str, Any] = {}
    if variant_suite(robot, variant):
        suite = {"suite": command_suite(), "episode_steps": SUITE_STEPS}
    sha = config_sha(config)
    path = results_path(out, robot, variant, seed)
    current = [r for r in read_results(path) if r.get("config_sha") == sha]
    done = {r["checkpoint"] for r in current}
    run_dir = out / "runs" / f"{robot}_{variant}__s{seed}"
    _fresh_run_dir(run_dir, sha)
    wall = max([r["train_wall_s"] for r in current], default=0.0)
    for checkpoint in checkpoints:
        if checkpoint in done:
            continue
        if has_model(run_dir):
            options = RunOptions(progress_bar=False, total_timesteps=checkpoint)
            summary = backend_of(load_run_config(run_dir)).resume(run_dir, options)
        else:
            config["total_timesteps"] = checkpoint
            summary = backend_of(config).start(config, run_dir, RunOptions(progress_bar=False))
        if summary["interrupted"]:
            # Stopped short of the checkpoint (SIGTERM, Ctrl-C): its model is not the
            # checkpoint's; the next start resumes it from its snapshot.
            print(f"{robot} {variant} s{seed}: interrupted at {summary['timesteps']} steps, "
                  f"before {checkpoint}; not evaluated", flush=True)  # fmt: skip
            raise SystemExit(1)
        if summary["timesteps"] > checkpoint + summary["rollout_steps"]:
            print(f"{robot} {variant} s{seed}: run is past {checkpoint}; skipped", flush=True)
            continue
        wall += summary["wall_time_s"]
        result = evaluate(load_agent(run_dir), episodes=episodes, seed=EVAL_SEED, **suite)
        append(path, {
            "robot": robot, "variant": variant, "arm": arm, "seed": seed,
            "checkpoint": checkpoint, "timesteps": summary["timesteps"], "train_wall_s": wall,
            "config_sha": sha, **{k: result[k] for k in RECORD_KEYS if k in result},
        })  # fmt: skip
        tracking = ""
        if "mean_tracking_error_lin_vel" in result:
            tracking = (f", planar error {result['mean_tracking_error_lin_vel']:.3f} m/s, yaw "
                        f"error {result['mean_tracking_error_ang_vel']:.3f} rad/s, falls "
                        f"{result['fall_rate']:.0%}")  # fmt: skip
        print(f"{robot} {variant} s{seed} {checkpoint}: {result['mean_return']:.1f}{tracking}",
              flush=True)  # fmt: skip
    write_final(run_dir, out, episodes, sha)
    if out.name == "tuning":
        log_trial(out.parent / "tuning.jsonl", robot, variant, seed, sha, overrides, path)


def write_final(run_dir: Path, out: Path, episodes: int, sha: str | None = None) -> None:
    """Evaluate a run's final model once more, keeping every number (smoothness, energy)."""
    from agents.backends import load_agent
    from agents.episodes import evaluate
    from agents.rundir import has_model, load_run_config

    path = out / "final" / f"{run_dir.name}.json"
    if not has_model(run_dir):
        return
    sha = sha or config_sha(load_run_config(run_dir))
    agent = load_agent(run_dir)
    sb3_agent: Any = agent  # an SB3 agent: its PPO counts the steps
    timesteps = int(sb3_agent.model.num_timesteps)
    if path.is_file():
        old = json.loads(path.read_text())
        # The same config and the same model (a run continued to a later checkpoint is not).
        if is_current_final(old, sha) and old.get("timesteps") == timesteps:
            return
    result = evaluate(agent, episodes=episodes, seed=EVAL_SEED)
    result["config_sha"] = sha
    result["timesteps"] = timesteps
    result["power_sampling"] = POWER_SAMPLING
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=1))


def run_open_loop(robot: str, out: Path, episodes: int) -> None:
    from agents.episodes import evaluate
    from agents.open_loop import open_loop_agent

    path = results_path(out, robot, "open_loop")
    preset = json.dumps(ROBOT_KEYS[robot].open_loop, sort_keys=True, default=str)
    sha = hashlib.sha1(preset.encode()).hexdigest()[:10]
    if any(r.get("config_sha") == sha for r in read_results(path)):
        return
    result = evaluate(open_loop_agent(ROBOT_KEYS[robot].env_id), episodes=episodes, seed=EVAL_SEED)
    append(path, {
        "robot": robot, "variant": "open_loop", "arm": "open_loop", "seed": None,
        "checkpoint": 0, "timesteps": 0, "train_wall_s": 0.0, "config_sha": sha,
        **{k: result[k] for k in RECORD_KEYS if k in result},
    })  # fmt: skip


def run_all(args: argparse.Namespace) -> None:
    out = args.out / "tuning" if args.tune else args.out
    if not args.tune:
        for robot in args.robots:
            run_open_loop(robot, out, args.episodes)
    for robot in args.robots:
        for variant in args.variants:
            variant_spec(robot, variant)  # unknown variants stop here, before any training
    # Seed by seed, so that an interrupted benchmark has every robot at the first seeds.
    jobs = [(r, v, s) for s in args.seeds for r in args.robots for v in args.variants]
    running: list[subprocess.Popen] = []
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    for robot, variant, seed in jobs:
        while len(running) >= args.jobs:
            running = [p for p in running if p.poll() is None]
            time.sleep(1.0)
        cmd = [
            sys.executable, "-m", "benchmarks.learning", "--job", robot, variant, str(seed),
            "--out", str(out.resolve()),
            "--episodes", str(args.episodes), "--checkpoints", *map(str, args.checkpoints),
        ]  # fmt: skip
        running.append(subprocess.Popen(cmd, env=env, cwd=ROOT))
    for p in running:
        p.wait()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--robots",
        nargs="+",
        choices=sorted(ROBOT_KEYS),
        default=list(ROBOT_KEYS),
        help="robots to run (config keys)",
    )
    parser.add_argument(
        "--variants",
        nargs="+",
        default=list(ARMS),
        help="cpg, raw, or variants of benchmarks/variants.yaml",
    )
    parser.add_argument("--seeds", nargs="+", type=int, help="training seeds")
    parser.add_argument(
        "--checkpoints", nargs="+", type=int, help="env steps at which each run is evaluated"
    )
    parser.add_argument(
        "--episodes", type=int, default=10, help="evaluation episodes per checkpoint"
    )
    parser.add_argument("--jobs", type=int, default=2, help="training runs at a time")
    parser.add_argument(
        "--out", type=Path, default=RESULTS, help="results folder; the docs are written from "
        "the committed one only, another keeps its report (report.md, figures)",
    )  # fmt: skip
    parser.add_argument("--tune", action="store_true", help="tuning trials (seed 100, 200k)")
    parser.add_argument("--report", action="store_true", help="only write docs from results")
    parser.add_argument(
        "--restamp", action="store_true", help="stamp all results with the current configs"
    )
    parser.add_argument(
        "--final", action="store_true", help="evaluate the robots' final models, then report"
    )
    parser.add_argument(
        "--pin",
        nargs=3,
        metavar=("ROBOT", "FROM", "TO"),
        help="rename an arm's or variant's results to a name that gives their config",
    )
    parser.add_argument(
        "--job", nargs=3, metavar=("ROBOT", "VARIANT", "SEED"), help=argparse.SUPPRESS
    )
    args = parser.parse_args()
    if args.seeds is None:
        args.seeds = [TUNING_SEED] if args.tune else [0, 1, 2, 3, 4]
    if args.checkpoints is None:
        args.checkpoints = [200_000] if args.tune else list(CHECKPOINTS)
    if args.final:
        for run_dir in sorted((args.out / "runs").iterdir()):
            parts = split_run_name(run_dir.name)
            if parts is not None and parts[0] in args.robots:
                write_final(run_dir, args.out, args.episodes)
        write_report(args.out)
    elif args.restamp:
        restamp(args.out)
    elif args.pin:
        pin(args.out, *args.pin)
    elif args.report:
        sync_tuning_log(args.out)
        write_report(args.out)
    elif args.job:
        robot, variant, seed = args.job
        run_job(robot, variant, int(seed), sorted(args.checkpoints), args.out, args.episodes)
    else:
        run_all(args)
        sync_tuning_log(args.out)
        if not args.tune:
            write_report(args.out)


if __name__ == "__main__":
    main()
