"""The learning study's definitions, shared by its runner (benchmarks.learning), its report
(benchmarks.report) and its maintenance commands (benchmarks.maintenance): robots, arms,
budgets and variants; the config hash a result is stamped with; the results files (one JSON
line per evaluated checkpoint) and the tuning log.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import yaml

from agents.config import EVAL_SEED, load_config
from cpg_env.robots import ROBOTS

__all__ = [
    "ARMS",
    "CHECKPOINTS",
    "EVAL_SEED",
    "ROBOT_KEYS",
    "ROOT",
    "append",
    "config_sha",
    "is_current_final",
    "log_trial",
    "read_results",
    "RESULTS",
    "read_variants",
    "results_path",
    "split_run_name",
    "sync_tuning_log",
    "variant_config",
    "variant_config_file",
    "variant_spec",
    "variant_suite",
    "writes_docs",
]

ROOT = Path(__file__).resolve().parents[1]
# The committed results: the docs and the README are written from these only.
RESULTS = ROOT / "benchmarks" / "results"
ROBOT_KEYS = {robot.key: robot for robot in ROBOTS.values()}
ARMS = ("cpg", "raw")
CHECKPOINTS = (50_000, 100_000, 200_000, 500_000, 1_000_000)
VARIANTS_FILE = ROOT / "benchmarks" / "variants.yaml"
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
    "fall_rate", "mean_tracking_error_lin_vel", "mean_tracking_error_ang_vel", "suite",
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


def variant_config_file(robot: str, variant: str) -> Path:
    """The shipped config a variant changes: ``configs/<robot>_<arm>.yaml``, or the one its
    ``config`` key names (``configs/<config>.yaml``)."""
    arm, _ = variant_spec(robot, variant)
    named = read_variants().get(robot, {}).get(variant, {}).get("config")
    return ROOT / "configs" / f"{named or f'{robot}_{arm}'}.yaml"


def variant_suite(robot: str, variant: str) -> bool:
    """Whether a variant is evaluated on the command suite (``suite: true``;
    agents.commands) instead of seeded episodes."""
    return bool(read_variants().get(robot, {}).get(variant, {}).get("suite", False))


def variant_config(robot: str, variant: str, seed: int, total: int) -> dict[str, Any]:
    arm, overrides = variant_spec(robot, variant)
    return load_config(
        variant_config_file(robot, variant),
        [*overrides, f"seed={seed}", f"total_timesteps={total}", *TRAIN_OVERRIDES],
    )


def writes_docs(out: Path) -> bool:
    """Whether a report of the results in ``out`` goes into the docs: only for
    :data:`RESULTS`; a study run elsewhere (a scratch folder) keeps its report there."""
    return out.resolve() == RESULTS.resolve()


def variant_sha(robot: str, variant: str) -> str:
    """:func:`config_sha` of a variant's config (any seed and budget: neither is hashed)."""
    return config_sha(variant_config(robot, variant, 0, 1))


# The config keys a run's learning depends on. Seed, budget, device, evaluation and checkpoint
# cadence, and the vector env (native and Gymnasium's step identically) are left out, so that
# a new config key with a default does not make every result stale.
LEARNING_KEYS = ("env_id", "env_kwargs", "n_envs", "normalize", "normalize_kwargs", "ppo")


def config_sha(config: dict[str, Any]) -> str:
    """A short hash of what a run learns from (:data:`LEARNING_KEYS`, the RLlib settings when
    the backend is not SB3, the algorithm and its section when it is not PPO)."""
    keep = {k: config[k] for k in LEARNING_KEYS}
    if config.get("log_std_schedule"):  # keys added since, hashed only when set
        keep["log_std_schedule"] = config["log_std_schedule"]
    algo = config.get("algo", "ppo")
    if algo != "ppo":
        keep.update(algo=algo, algo_settings=config[algo])
    if config.get("backend", "sb3") != "sb3":
        keep.update(backend=config["backend"], rllib=config.get("rllib"))
    return hashlib.sha1(json.dumps(keep, sort_keys=True).encode()).hexdigest()[:10]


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


# A commanded arm's trial is scored on the command suite: its errors and falls are logged too.
TRIAL_TRACKING = ("mean_tracking_error_lin_vel", "mean_tracking_error_ang_vel", "fall_rate")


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
        tracking = {k: r[k] for k in TRIAL_TRACKING if k in r}
        evaluation = "fresh, deterministic, " + ("the command suite" if tracking else "10 episodes")
        append(log, {
            "robot": robot, "arm": arm, "variant": variant, "changed": overrides,
            "budget": r["checkpoint"], "seed": seed, "mean_return": r["mean_return"],
            "evaluation": evaluation, "config_sha": sha, **tracking,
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
