"""Evaluate a trained run, or the open-loop CPG baseline, over seeded episodes.

    python -m agents.evaluate RUN_DIR [--episodes N] [--seed S] [--stochastic] [--best]
        [--json PATH] [--video PATH.mp4] [--video-frames N] [--camera NAME] [--plot PATH.png]
        [--video-quality auto|fast|full] [--video-fps FPS] [--commands 'VX,VY,WZ@T; ...']
        [--suite]
    python -m agents.evaluate --open-loop ENV_ID [--params YAML] [--episodes N] [--json PATH]
    (either) [--perturb NAME[=VALUE] ...]: pushes, payload, friction, ... of agents.perturb

Deterministic actions by default; same seed, same numbers. Prints a table per episode (return,
length, forward speed, and the smoothness and energy numbers of :mod:`agents.metrics` computed
on the actuator forces applied at each physics step) and writes the same as JSON. The
command line lives here; the episodes are run by agents.episodes.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import yaml

from agents import perturb
from agents.arguments import add_policy_arguments, check_policy_arguments, integer_at_least
from agents.commands import SUITE_STEPS, command_suite, parse_commands
from agents.episodes import TRACK_CAMERA, TRACKING_KEYS, evaluate
from agents.errors import ConfigError
from agents.protocols import Policy
from agents.rundir import load_run_config
from agents.threads import DEFAULT_TORCH_THREADS, set_torch_threads
from agents.video import DEFAULT_VIDEO_FPS, VIDEO_QUALITIES

__all__ = ["main", "policy_of"]

COLUMNS = (  # (JSON key, header, format): what the table prints, per episode and as means
    ("return", "return", "12.1f"),
    ("length", "length", "8.0f"),
    ("forward_speed", "speed", "9.3f"),
    ("command_change", "|dF|/step", "11.4f"),
    ("command_jerk", "|d2F|/step", "12.5f"),
    ("max_command_jump", "max|dF|", "9.3f"),
    ("smoothness_sm", "Sm", "10.3g"),
    ("smoothness_sm_above_10hz", "Sm>10Hz", "10.3g"),
    ("saturated_fraction", "at limit", "10.2f"),
    ("cost_of_transport", "CoT", "9.3f"),
    ("flipped", "flipped", "9.1f"),
    ("fell", "fell", "6.1f"),
)
TRACKING_COLUMNS = (  # of a velocity-command task only
    ("tracking_error_lin_vel", "v err", "8.3f"),
    ("tracking_error_ang_vel", "yaw err", "9.3f"),
)


def print_table(result: dict[str, Any], source: str) -> None:
    """The results as a table: one row per episode, then the means (and std of the return)."""
    rows = result["episodes"]
    changes = [perturb.Perturbation(p["name"], p["value"]) for p in result.get("perturbations", [])]
    print(
        f"{source}: {result['env_id']}, {plural(len(rows), 'episode')}, seed {result['seed']}, "
        f"{'deterministic' if result['deterministic'] else 'stochastic'}"
        + (f", perturbed: {', '.join(p.label for p in changes)}" if changes else "")
    )
    columns = COLUMNS + (TRACKING_COLUMNS if TRACKING_KEYS[0] in rows[0] else ())
    width = max([8, *(len(str(row.get("label", ""))) + 1 for row in rows)])
    print(f"{'episode':>{width}}" + "".join(f"{h:>{fmt.split('.')[0]}}" for _, h, fmt in columns))
    for k, row in enumerate(rows):
        name = row.get("label", k)
        print(f"{name:>{width}}" + "".join(f"{row[key]:>{fmt}}" for key, _, fmt in columns))
    means = {key: result.get(f"mean_{key}") for key, _, _ in columns}
    means["flipped"], means["fell"] = result["flipped_fraction"], result["fall_rate"]
    print(f"{'mean':>{width}}" + "".join(f"{means[key]:>{fmt}}" for key, _, fmt in columns))
    print(f"{'std':>{width}}{result['std_return']:>12.1f}")
    if "gait" in rows[0]:
        print_gaits(result, width)
    print(
        "F: actuator force per physics step (MuJoCo's actuator_force: a motor's action units, "
        "a servo's N m at gear 1); Sm: CAPS smoothness (Sm>10Hz: "
        "its part above 10 Hz); at limit: share of forces at the actuator's limit; "
        "CoT: cost of transport (inf: did not move forward; of a commanded robot over the "
        "path walked); fell: ended by the robot's termination; flipped: the torso turned "
        "upside down (mean: fraction of episodes)"
    )


def print_gaits(result: dict[str, Any], width: int) -> None:
    """A legged robot's gait per episode (agents.gait): its name and, per leg, the duty factor,
    stride frequency (Hz) and phase lag (cycles) to the first leg; then the counts."""
    rows = result["episodes"]
    legs = rows[0]["gait"].get("legs") or [f"leg {i + 1}" for i in range(4)]

    def cells(values: list[float], fmt: str) -> str:
        return " ".join("-" if v is None or v != v else format(v, fmt) for v in values)

    names = ", ".join(legs)
    print(f"{'gait':>{width}}{'':2}{'name':<11}duty factor, stride Hz, phase lag ({names})")
    for k, row in enumerate(rows):
        g = row["gait"]
        print(f"{str(row.get('label', k)):>{width}}{'':2}{g['gait']:<11}"
              f"{cells(g['duty_factor'], '.2f')} | {cells(g['stride_frequency'], '.2f')} | "
              f"{cells(g['phase_lag'], '.2f')}")  # fmt: skip
    counts = ", ".join(f"{name} {n}" for name, n in result["gaits"].items())
    print(f"{'gaits':>{width}}{'':2}{counts}")


def plural(count: int, noun: str) -> str:
    """``1 episode``, ``2 episodes``.

    Example:
        >>> plural(1, "episode"), plural(10, "episode")
        ('1 episode', '10 episodes')
    """
    return f"{count} {noun}" if count == 1 else f"{count} {noun}s"


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="python -m agents.evaluate", description=(__doc__ or "").split("\n")[0]
    )
    add_policy_arguments(parser, "evaluate")
    parser.add_argument(
        "--episodes",
        type=integer_at_least(1),
        default=10,
        metavar="N",
        help="episodes (default 10)",
    )
    parser.add_argument(
        "--seed", type=int, default=0, metavar="S", help="episode k resets with seed S + k "
        "(default 0)",
    )  # fmt: skip
    parser.add_argument("--stochastic", action="store_true", help="sample actions")
    parser.add_argument("--best", action="store_true", help="best_model/, not model/")
    parser.add_argument(
        "--trust-pickle", action="store_true", help="load the model.zip and vecnormalize.pkl "
        "of an older cpg-env: pickles, which can run any code when loaded",
    )  # fmt: skip
    parser.add_argument(
        "--torch-threads", type=integer_at_least(0), default=DEFAULT_TORCH_THREADS, metavar="T",
        help=f"torch CPU threads (default {DEFAULT_TORCH_THREADS}; 0: torch's default, one per "
        "core)",
    )  # fmt: skip
    parser.add_argument("--json", type=Path, help="write the results here")
    parser.add_argument("--video", type=Path, help="MP4 of the first episode (headless)")
    parser.add_argument(
        "--video-frames", type=integer_at_least(1), metavar="N", help="only its first N env steps"
    )
    parser.add_argument(
        "--camera", metavar="NAME", help=f"model camera of the video (default {TRACK_CAMERA!r})"
    )
    parser.add_argument(
        "--video-quality", choices=VIDEO_QUALITIES, default="auto", help="fast: no shadows, "
        "reflections or anti-aliasing (about 10x as fast on a CPU); full: MuJoCo's look; auto "
        "(default): fast on software OpenGL, full elsewhere",
    )  # fmt: skip
    parser.add_argument(
        "--video-fps", type=float, default=DEFAULT_VIDEO_FPS, metavar="FPS", help="frames per "
        f"simulated second (default {DEFAULT_VIDEO_FPS:g}: every other step of a 50 Hz robot); "
        "the MP4 plays in real time",
    )  # fmt: skip
    parser.add_argument("--plot", type=Path, help="PNG of outputs and joint angles, episode 1")
    parser.add_argument(
        "--commands", metavar="'VX,VY,WZ@T; ...'", help="a commanded robot (the Go1): play this "
        "command sequence instead of the task's commands (m/s, m/s, rad/s from T s; the first "
        "from 0; a fourth field 'VX,VY,WZ,GAIT@T' switches a CPG arm's gait there), in every "
        "episode, the video's and the plot's too",
    )  # fmt: skip
    parser.add_argument(
        "--suite", action="store_true", help="a commanded robot: evaluate on the command suite "
        "(standing, 8 directions at 0.4 and 0.8 m/s, turns on the spot, 10 random; "
        "agents.commands) instead of --episodes, 10 s per episode",
    )  # fmt: skip
    parser.add_argument(
        "--perturb", type=perturb.argument, action="append", default=[], metavar="NAME[=VALUE]",
        help=f"perturb the env, repeatable: {', '.join(perturb.PERTURBATIONS)} (units and "
        "defaults: docs/robustness.md)",
    )  # fmt: skip
    args = parser.parse_args(argv)
    check_policy_arguments(parser, args)
    video_options = (args.video_frames, args.camera, args.video_quality != "auto" or None,
                     args.video_fps != DEFAULT_VIDEO_FPS or None)  # fmt: skip
    if args.video is None and any(o is not None for o in video_options):
        parser.error("--video-frames, --camera, --video-quality and --video-fps go with --video")
    if not args.video_fps > 0 or args.video_fps != args.video_fps:
        parser.error(f"--video-fps must be a number > 0, got {args.video_fps}")
    if args.suite and args.commands is not None:
        parser.error("--suite runs its own commands: give --suite or --commands")
    return args


def _params(text: str | None) -> dict[str, Any] | None:
    if text is None:
        return None
    path = Path(text)
    try:
        data = yaml.safe_load(path.read_text() if path.is_file() else text)
    except yaml.YAMLError:
        raise ConfigError(f"--params is not valid YAML: {text!r}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"--params must be a mapping like '{{amplitude: 1.0}}', got {text!r}")
    return data


def policy_of(args: argparse.Namespace) -> tuple[Policy, str]:
    """The agent that ``args`` name (``run_dir``, ``best``, ``trust_pickle``; or ``open_loop``
    and ``params``) and where it came from (agents.play loads its agent so too)."""
    if args.open_loop is not None:
        from agents.open_loop import open_loop_agent

        return open_loop_agent(args.open_loop, _params(args.params)), "open loop"
    if not args.run_dir.is_dir():
        raise ConfigError(f"run directory not found: {args.run_dir}")
    load_run_config(args.run_dir)  # a damaged run directory answers before torch loads
    from agents.backends import load_agent

    agent = load_agent(args.run_dir, best=args.best, trust_pickle=args.trust_pickle)
    source = getattr(agent, "source", "")
    if source:
        print(f"agents.evaluate: using {source}", file=sys.stderr)
    return agent, str(args.run_dir)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        commands = None if args.commands is None else parse_commands(args.commands)
        agent, source = policy_of(args)
        set_torch_threads(args.torch_threads)
        result = evaluate(
            agent,
            args.episodes,
            args.seed,
            not args.stochastic,
            args.video,
            args.plot,
            camera=args.camera,
            video_frames=args.video_frames,
            video_quality=args.video_quality,
            video_fps=args.video_fps,
            perturbations=tuple(args.perturb),
            suite=command_suite() if args.suite else None,
            episode_steps=SUITE_STEPS if args.suite else None,
            commands=commands,
        )
    except (ConfigError, OSError) as err:
        print(f"agents.evaluate: error: {err}", file=sys.stderr)
        return 2
    print_table(result, source)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
