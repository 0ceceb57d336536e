"""CPG versus raw actions under PPO: learning curves measured fresh at fixed checkpoints, tuning
trials, and the report with IQM and bootstrap confidence intervals.

    python benchmarks/learning.py [--robots swimmer ...] [--variants cpg raw] [--seeds 0 1 2]
        [--checkpoints 50000 100000 200000 500000 1000000] [--jobs 2]
    python benchmarks/learning.py --tune --robots ant --variants raw raw_logstd_m1 [--seeds 100]
        [--checkpoints 200000]
    python benchmarks/learning.py --report
    python benchmarks/learning.py --pin ROBOT FROM TO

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

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cpg_env.robots import ROBOTS  # noqa: E402

ROBOT_KEYS = {robot.key: robot for robot in ROBOTS.values()}
ARMS = ("cpg", "raw")
CHECKPOINTS = (50_000, 100_000, 200_000, 500_000, 1_000_000)
VARIANTS_FILE = ROOT / "benchmarks" / "variants.yaml"
EVAL_SEED = 10_000
TUNING_SEED = 100
# How the final evaluations sample power for the cost of transport; finals of an older
# sampling (once per env step) are evaluated again, and the report leaves them out.
POWER_SAMPLING = "physics step"
# Numbers a final evaluation must have; finals written before one was added are evaluated again.
FINAL_KEYS = ("mean_smoothness_sm_above_10hz", "mean_saturated_fraction")
# Periodic evaluation inside training is replaced by the fresh evaluations here.
TRAIN_OVERRIDES = ["eval.freq=100000000", "eval.episodes=1", "checkpoint_freq=100000000"]
RECORD_KEYS = (
    "mean_return", "std_return", "mean_length", "mean_forward_speed", "mean_command_change",
    "mean_command_jerk", "mean_smoothness_sm", "mean_max_command_jump", "mean_cost_of_transport",
    "mean_smoothness_sm_above_10hz", "mean_saturated_fraction", "flipped_fraction",
    "fall_rate", "mean_tracking_error_lin_vel", "mean_tracking_error_ang_vel",
)  # fmt: skip


def is_current_final(data: dict[str, Any], sha: str) -> bool:
    """Whether a final evaluation's JSON is of config ``sha`` with today's metrics."""
    return (
        data.get("config_sha") == sha
        and data.get("power_sampling") == POWER_SAMPLING
        and all(key in data for key in FINAL_KEYS)
    )


# ---------------------------------------------------------------------------- variants
def read_variants() -> dict[str, dict[str, dict[str, Any]]]:
    import yaml

    if not VARIANTS_FILE.is_file():
        return {}
    return yaml.safe_load(VARIANTS_FILE.read_text()) or {}


def variant_spec(robot: str, variant: str) -> tuple[str, list[str]]:
    """The arm (``cpg`` or ``raw``) a variant belongs to and its config overrides."""
    if variant in ARMS:
        return variant, []
    spec = read_variants().get(robot, {}).get(variant)
    if spec is None:
        known = sorted(read_variants().get(robot, {}))
        raise SystemExit(f"learning.py: unknown variant {variant!r} of {robot}; known: {known}")
    return spec["arm"], list(spec.get("set", []))


def variant_config(robot: str, variant: str, seed: int, total: int) -> dict[str, Any]:
    from agents.config import load_config

    arm, overrides = variant_spec(robot, variant)
    return load_config(
        ROOT / "configs" / f"{robot}_{arm}.yaml",
        [*overrides, f"seed={seed}", f"total_timesteps={total}", *TRAIN_OVERRIDES],
    )


# The config keys a run's learning depends on. Seed, budget, device, evaluation and checkpoint
# cadence, and the vector env (native and Gymnasium's step identically) are left out, so that
# a new config key with a default does not make every result stale.
LEARNING_KEYS = ("env_id", "env_kwargs", "n_envs", "normalize", "normalize_kwargs", "ppo")


def config_sha(config: dict[str, Any]) -> str:
    """A short hash of what a run learns from (:data:`LEARNING_KEYS`, and the RLlib settings
    when the backend is not SB3)."""
    keep = {k: config[k] for k in LEARNING_KEYS}
    if config.get("log_std_schedule"):  # keys added since, hashed only when set
        keep["log_std_schedule"] = config["log_std_schedule"]
    if config.get("backend", "sb3") != "sb3":
        keep.update(backend=config["backend"], rllib=config.get("rllib"))
    return hashlib.sha1(json.dumps(keep, sort_keys=True).encode()).hexdigest()[:10]


def restamp(out: Path) -> None:
    """Stamp every benchmark result line with the current config of its variant.

    Only for when the hash's definition changed and the configs did not: it declares every
    existing line a result of the config as it is now. Tuning trials are history (their
    variants may have been defined against an older base config) and are left as they are.
    """
    for path in sorted(out.glob("*_s*.jsonl")):
        records = read_results(path)
        if not all(r.get("robot") in ROBOT_KEYS and r.get("variant") for r in records):
            continue  # not a result file of this benchmark (e.g. benchmarks/rllib_learning.py)
        for r in records:
            r["config_sha"] = config_sha(variant_config(r["robot"], r["variant"], 0, 1))
        path.write_text("".join(json.dumps(r) + "\n" for r in records))
    for path in sorted(out.glob("final/*.json")):
        parts = split_run_name(path.stem)
        if parts is not None:
            data = json.loads(path.read_text())
            data["config_sha"] = config_sha(variant_config(parts[0], parts[1], 0, 1))
            path.write_text(json.dumps(data, indent=1))


def pin(out: Path, robot: str, source: str, target: str) -> None:
    """Keep the results of ``robot``'s ``source`` (an arm or a variant) under ``target``: result
    files, final evaluations and run dirs renamed, ``target``'s name in every record.

    For after an arm's config changed: ``--pin ROBOT raw raw_old`` keeps the arm's results under
    a variant that gives the old config, and ``--pin ROBOT raw_new raw`` makes a variant's
    results the arm's when its settings became the config. ``target`` must resolve to the
    config the results were trained with (their hash), so nothing is pinned to a config it did
    not run; nothing is moved if anything is refused.
    """
    from agents.rundir import load_run_config

    if source == target or variant_spec(robot, source)[0] != variant_spec(robot, target)[0]:
        raise SystemExit(
            f"learning.py --pin: {source!r} and {target!r} must be two names of one arm of {robot}"
        )
    sha = config_sha(variant_config(robot, target, 0, 1))

    def renamed(path: Path) -> Path:
        return path.with_name(path.name.replace(f"{robot}_{source}_", f"{robot}_{target}_", 1))

    # Exactly <robot>_<source>_s<seed>.jsonl: the glob alone would also take a variant whose
    # name starts with source + "_s" (cpg_stiff's files for cpg).
    files = [p for p in sorted(out.glob(f"{robot}_{source}_s*.jsonl"))
             if p.stem.removeprefix(f"{robot}_{source}_s").isdigit()]  # fmt: skip
    finals = [p for p in sorted(out.glob(f"final/{robot}_{source}__s*.json"))
              if split_run_name(p.stem) is not None]  # fmt: skip
    runs = [p for p in sorted((out / "runs").glob(f"{robot}_{source}__s*"))
            if split_run_name(p.name) is not None]  # fmt: skip
    if not files:
        raise SystemExit(f"learning.py --pin: no results of {robot}'s {source} in {out}")
    for path in files:
        trained = {r.get("config_sha") for r in read_results(path)}
        if trained != {sha}:
            raise SystemExit(
                f"learning.py --pin: {path.name} was trained with config {sorted(trained)}, "
                f"but {target!r} resolves to {sha}; define it so that it gives the results' "
                "config (and change the arm's config first)"
            )
    for path in [*files, *finals, *runs]:
        if renamed(path).exists():
            raise SystemExit(f"learning.py --pin: {renamed(path)} exists already; nothing moved")
    for path in files:
        records = [{**r, "variant": target} for r in read_results(path)]
        renamed(path).write_text("".join(json.dumps(r) + "\n" for r in records))
        path.unlink()
    for path in [*finals, *runs]:
        path.rename(renamed(path))
    for run_dir in map(renamed, runs):
        if (run_dir / "config.yaml").is_file() and config_sha(load_run_config(run_dir)) != sha:
            print(f"learning.py --pin: {run_dir.name}'s config.yaml is not {target}'s config; "
                  "it will be trained afresh, not continued", flush=True)  # fmt: skip
    print(
        f"pinned {len(files)} result files, {len(finals)} final evaluations and {len(runs)} "
        f"run dirs of {robot}'s {source} as {target}"
    )


# ---------------------------------------------------------------------------- results files
def split_run_name(name: str) -> tuple[str, str, int] | None:
    """``(robot, variant, seed)`` of a run dir's or final evaluation's name,
    ``<robot>_<variant>__s<seed>``; ``None`` for any other name (a run dir moved aside).

    Example:
        >>> split_run_name("ant_raw_logstd_m1_lr1e4__s3"), split_run_name("ant_cpg__s0__stale_1")
        (('ant', 'raw_logstd_m1_lr1e4', 3), None)
    """
    robot, _, rest = name.partition("_")
    variant, sep, seed = rest.rpartition("__s")
    if robot not in ROBOT_KEYS or not sep or not variant or not seed.isdigit():
        return None
    return robot, variant, int(seed)


def results_path(out: Path, robot: str, variant: str, seed: int | None = None) -> Path:
    name = f"{robot}_{variant}" + ("" if seed is None else f"_s{seed}")
    return out / f"{name}.jsonl"


def read_results(path: Path) -> list[dict[str, Any]]:
    if not path.is_file():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def append(path: Path, record: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a") as f:
        f.write(json.dumps(record) + "\n")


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
    from agents.backends import load_agent
    from agents.episodes import evaluate
    from agents.rundir import has_model
    from agents.sb3.training import train

    arm, overrides = variant_spec(robot, variant)
    config = variant_config(robot, variant, seed, checkpoints[-1])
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
            summary = train(None, run_dir, resume=True, total_timesteps=checkpoint,
                            progress_bar=False)  # fmt: skip
        else:
            config["total_timesteps"] = checkpoint
            summary = train(config, run_dir, progress_bar=False)
        if (
            summary["timesteps"]
            > checkpoint + config["ppo"].get("n_steps", 2048) * config["n_envs"]
        ):
            print(f"{robot} {variant} s{seed}: run is past {checkpoint}; skipped", flush=True)
            continue
        wall += summary["wall_time_s"]
        result = evaluate(load_agent(run_dir), episodes=episodes, seed=EVAL_SEED)
        append(path, {
            "robot": robot, "variant": variant, "arm": arm, "seed": seed,
            "checkpoint": checkpoint, "timesteps": summary["timesteps"], "train_wall_s": wall,
            "config_sha": sha, **{k: result[k] for k in RECORD_KEYS if k in result},
        })  # fmt: skip
        print(f"{robot} {variant} s{seed} {checkpoint}: {result['mean_return']:.1f}", flush=True)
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
    timesteps = int(agent.model.num_timesteps)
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


def log_trial(log: Path, robot: str, variant: str, seed: int, sha: str, overrides: list[str],
              path: Path) -> None:  # fmt: skip
    """One line per tuning trial: what changed, at what budget, and the return it reached."""
    logged = {(r["robot"], r["variant"], r["seed"], r["budget"], r.get("config_sha"))
              for r in read_results(log)}  # fmt: skip
    arm, _ = variant_spec(robot, variant)
    for r in read_results(path):
        key = (robot, variant, seed, r["checkpoint"], sha)
        if r.get("config_sha") != sha or key in logged:
            continue
        append(log, {
            "robot": robot, "arm": arm, "variant": variant, "changed": overrides,
            "budget": r["checkpoint"], "seed": seed, "mean_return": r["mean_return"],
            "evaluation": "fresh, deterministic, 10 episodes", "config_sha": sha,
        })  # fmt: skip


def sync_tuning_log(out: Path) -> None:
    """Log every trial under ``out/tuning`` that the log lacks (idempotent)."""
    for path in sorted((out / "tuning").glob("*_s*.jsonl")):
        records = read_results(path)
        if not records:
            continue
        first = records[0]
        robot, variant, seed = first["robot"], first["variant"], first["seed"]
        if variant not in read_variants().get(robot, {}) and variant not in ARMS:
            continue
        _, overrides = variant_spec(robot, variant)
        sha = config_sha(variant_config(robot, variant, seed, 1))
        log_trial(out / "tuning.jsonl", robot, variant, seed, sha, overrides, path)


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
            sys.executable, __file__, "--job", robot, variant, str(seed), "--out", str(out),
            "--episodes", str(args.episodes), "--checkpoints", *map(str, args.checkpoints),
        ]  # fmt: skip
        running.append(subprocess.Popen(cmd, env=env))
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
        "--out", type=Path, default=ROOT / "benchmarks" / "results", help="results folder"
    )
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
    from benchmarks.report import write_report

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
