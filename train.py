"""Train PPO on a registered robot from a YAML config.

    python train.py configs/swimmer_cpg.yaml [--total-timesteps N] [--seed S] [--n-envs K]
        [--run-dir DIR] [--device cpu|cuda|auto] [--set ppo.learning_rate=3e-4 ...]
    python train.py --resume RUN_DIR [--total-timesteps N] [--torch-threads T]
    python train.py configs/swimmer_cpg_rllib.yaml [--ray-address ADDR] [--num-env-runners K]
        [--envs-per-runner E] ...   (backend rllib: RLlib PPO, on a Ray cluster or locally)

Writes everything into the run directory (default runs/<config>__s<seed>__<timestamp>/) and
prints a one-line summary. Ctrl-C (exit 130) and SIGTERM (exit 143) save the model and its
statistics; --resume continues from the newest complete snapshot. One process at a time
writes a run directory.
torch computes on one thread unless --torch-threads says otherwise (agents.threads: its
default of one per core collapses on cores that other jobs share). A progress bar runs on a
terminal; elsewhere (a batch job's log) a progress line is printed every 30 s.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

from agents.arguments import integer_at_least
from agents.backends import RunOptions, backend_of
from agents.config import apply_overrides, load_config, validate
from agents.errors import ConfigError, RunError
from agents.progress import DEFAULT_EVERY_S
from agents.protocols import RunSummary
from agents.rundir import load_run_config


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description="Train PPO on a cpg_env robot from a config.")
    parser.add_argument("config", nargs="?", type=Path, help="YAML config (see configs/)")
    parser.add_argument(
        "--total-timesteps", type=int, metavar="N", help="env steps to train, summed over envs "
        "(config total_timesteps); with --resume, the new total",
    )  # fmt: skip
    parser.add_argument("--seed", type=int, metavar="S", help="seed of everything (config seed)")
    parser.add_argument("--n-envs", type=int, metavar="K", help="parallel envs (config n_envs)")
    parser.add_argument(
        "--run-dir", type=Path, help="exactly this run directory (default "
        "runs/<config>__s<seed>__<timestamp>/)",
    )  # fmt: skip
    parser.add_argument(
        "--device", choices=("cpu", "cuda", "auto"), help="where torch trains (config device)"
    )
    parser.add_argument(
        "--torch-threads", type=integer_at_least(0), metavar="T", help="torch CPU threads (config "
        "torch_threads, default 1; 0: torch's default, one per core); may change on --resume",
    )  # fmt: skip
    parser.add_argument("--resume", type=Path, metavar="RUN_DIR", help="continue this run")
    parser.add_argument(
        "--trust-pickle", action="store_true", help="with --resume, load the model.zip and "
        "vecnormalize.pkl of an older cpg-env: pickles, which can run any code when loaded",
    )  # fmt: skip
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override any config value, e.g. --set ppo.learning_rate=3e-4, or remove a key of a "
        "section, e.g. --set ~env_kwargs.kp (repeatable)",
    )
    parser.add_argument(
        "--no-progress", action="store_true", help="no progress bar and no progress lines"
    )
    parser.add_argument(
        "--progress-every", type=_seconds, default=DEFAULT_EVERY_S, metavar="SECONDS",
        help="where output is not a terminal, a progress line at most this often "
        f"(default {DEFAULT_EVERY_S:.0f}; 0: after every rollout)",
    )  # fmt: skip
    rllib = parser.add_argument_group("backend rllib")
    rllib.add_argument(
        "--ray-address", metavar="ADDR", help="join this Ray cluster (default: RAY_ADDRESS; "
        "without either, a local Ray instance is started and shut down)",
    )  # fmt: skip
    rllib.add_argument(
        "--num-env-runners", type=integer_at_least(0), metavar="K", help="sampling workers"
    )
    rllib.add_argument(
        "--envs-per-runner", type=integer_at_least(0), metavar="E", help="envs in each one"
    )
    args = parser.parse_args(argv)
    if (args.config is None) == (args.resume is None):
        parser.error("give a CONFIG to start a run, or --resume RUN_DIR to continue one")
    if args.trust_pickle and args.resume is None:
        parser.error("--trust-pickle goes with --resume")
    if args.resume is not None and (
        args.set or args.seed is not None or args.n_envs or args.device is not None
    ):
        parser.error(
            "--resume continues a run as configured; only --total-timesteps and "
            "--torch-threads may change"
        )
    return args


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not value >= 0:  # NaN too
        raise argparse.ArgumentTypeError(f"must be a number of seconds >= 0, got {text!r}")
    return value


FANOUT = {"num_env_runners": "--num-env-runners", "num_envs_per_env_runner": "--envs-per-runner"}


def fanout(args: argparse.Namespace) -> dict[str, int]:
    """The ``rllib`` keys that --num-env-runners and --envs-per-runner set."""
    given = {
        "num_env_runners": args.num_env_runners,
        "num_envs_per_env_runner": args.envs_per_runner,
    }
    if given["num_envs_per_env_runner"] == 0:
        raise ConfigError("--envs-per-runner must be >= 1, got 0")
    return {key: value for key, value in given.items() if value is not None}


def check_backend(config: dict[str, Any], args: argparse.Namespace) -> None:
    """The rllib options only go with backend rllib."""
    if config["backend"] == "rllib":
        return
    for key, value in (("--ray-address", args.ray_address), *(
        (FANOUT[k], v) for k, v in fanout(args).items()
    )):  # fmt: skip
        if value is not None:
            raise ConfigError(
                f"{key} goes with backend rllib, the config's backend is {config['backend']!r} "
                "(use --set backend=rllib on a config with an rllib section)"
            )


def summary_line(summary: RunSummary) -> str:
    """The last line a run prints, with why the step count differs from the one asked for."""
    steps, asked = summary["timesteps"], summary["requested_timesteps"]
    count = f"{steps} steps"
    if not summary["interrupted"] and steps != asked:
        if summary["start_timesteps"] >= asked:
            count += f" (the run already had {summary['start_timesteps']}; asked for {asked})"
        else:
            count += (
                f" ({summary.get('rollout_text', 'PPO trains whole rollouts of n_steps x n_envs')}"
                f" = {summary['rollout_steps']}; asked for {asked})"
            )
    last = "none" if summary["last_eval"] is None else f"{summary['last_eval']:.1f}"
    state = "interrupted, saved" if summary["interrupted"] else "done"
    return (
        f"{state}: {count} in {summary['wall_time_s']:.0f} s, last evaluation {last}, "
        f"run directory {summary['run_dir']}"
    )


def start_config(args: argparse.Namespace) -> dict[str, Any]:
    """The config file with ``--set`` and the command-line options applied, validated."""
    config = load_config(args.config, args.set)
    cli = {
        "total_timesteps": args.total_timesteps,
        "seed": args.seed,
        "n_envs": args.n_envs,
        "device": args.device,
        "torch_threads": args.torch_threads,
    }
    overrides = [f"{k}={v}" for k, v in cli.items() if v is not None]
    overrides += [f"rllib.{k}={v}" for k, v in fanout(args).items()]
    apply_overrides(config, overrides)
    config = validate(config)
    check_backend(config, args)
    return config


def options(args: argparse.Namespace) -> RunOptions:
    """The command-line options of a training session, as every backend takes them."""
    return RunOptions(
        progress_bar=not args.no_progress,
        progress_every_s=args.progress_every,
        total_timesteps=args.total_timesteps,
        torch_threads=args.torch_threads,
        trust_pickle=args.trust_pickle,
        ray_address=args.ray_address,
        overrides=fanout(args),
    )


def start(args: argparse.Namespace) -> RunSummary:
    config = start_config(args)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    run_dir = args.run_dir or Path("runs") / f"{args.config.stem}__s{config['seed']}__{stamp}"
    return backend_of(config).start(config, run_dir, options(args))


def resume(args: argparse.Namespace) -> RunSummary:
    config = load_run_config(args.resume)  # a damaged run directory answers before torch loads
    check_backend(config, args)
    return backend_of(config).resume(args.resume, options(args))


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        # Imported after the config is read, so that --help and input errors answer at once,
        # without loading torch.
        summary = resume(args) if args.resume is not None else start(args)
    except (ConfigError, OSError, RunError) as err:
        print(f"train.py: error: {err}", file=sys.stderr)
        return 2
    print(summary_line(summary))
    if not summary["interrupted"]:
        return 0
    return 143 if summary.get("signal") == "SIGTERM" else 130


if __name__ == "__main__":
    sys.exit(main())
