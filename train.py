"""Train PPO on a registered robot from a YAML config.

    python train.py configs/swimmer_cpg.yaml [--total-timesteps N] [--seed S] [--n-envs K]
        [--run-dir DIR] [--device cpu|cuda|auto] [--set ppo.learning_rate=3e-4 ...]
    python train.py --resume RUN_DIR [--total-timesteps N]

Writes everything into the run directory (default runs/<config>__s<seed>__<timestamp>/) and
prints a one-line summary. Ctrl-C saves the model and its statistics; --resume continues.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from agents.config import ConfigError, apply_overrides, load_config, validate


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description="Train PPO on a cpg_env robot from a config.")
    parser.add_argument("config", nargs="?", type=Path, help="YAML config (see configs/)")
    parser.add_argument("--total-timesteps", type=int)
    parser.add_argument("--seed", type=int)
    parser.add_argument("--n-envs", type=int)
    parser.add_argument("--run-dir", type=Path, help="exactly this run directory")
    parser.add_argument("--device", choices=("cpu", "cuda", "auto"))
    parser.add_argument("--resume", type=Path, metavar="RUN_DIR", help="continue this run")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override any config value, e.g. --set ppo.learning_rate=3e-4 (repeatable)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    if (args.config is None) == (args.resume is None):
        parser.error("give a CONFIG to start a run, or --resume RUN_DIR to continue one")
    if args.resume is not None and (args.set or args.seed is not None or args.n_envs):
        parser.error("--resume continues a run as configured; only --total-timesteps may change")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    # Imported here so that --help and argument errors answer at once.
    from agents.training import train

    try:
        if args.resume is not None:
            run_dir, config = args.resume, None
        else:
            config = load_config(args.config, args.set)
            cli = {
                "total_timesteps": args.total_timesteps,
                "seed": args.seed,
                "n_envs": args.n_envs,
                "device": args.device,
            }
            apply_overrides(config, [f"{k}={v}" for k, v in cli.items() if v is not None])
            validate(config)
            stamp = time.strftime("%Y%m%d-%H%M%S")
            run_dir = (
                args.run_dir or Path("runs") / f"{args.config.stem}__s{config['seed']}__{stamp}"
            )
        summary = train(
            config,
            run_dir,
            resume=args.resume is not None,
            total_timesteps=args.total_timesteps,
            progress_bar=not args.no_progress,
        )
    except (ConfigError, OSError) as err:
        print(f"train.py: error: {err}", file=sys.stderr)
        return 2
    last = "none" if summary["last_eval"] is None else f"{summary['last_eval']:.1f}"
    state = "interrupted, saved" if summary["interrupted"] else "done"
    print(
        f"{state}: {summary['timesteps']} steps in {summary['wall_time_s']:.0f} s, "
        f"last evaluation {last}, run directory {summary['run_dir']}"
    )
    return 130 if summary["interrupted"] else 0


if __name__ == "__main__":
    sys.exit(main())
