"""argparse types and arguments shared by the command lines (train.py, agents.evaluate,
agents.play)."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

__all__ = ["add_policy_arguments", "check_policy_arguments", "integer_at_least"]


def integer_at_least(minimum: int) -> Callable[[str], int]:
    """An argparse ``type`` for integers ``>= minimum``, with one readable error.

    Example:
        >>> integer_at_least(1)("3")
        3
    """

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"must be an integer >= {minimum}, got {text!r}"
            ) from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be an integer >= {minimum}, got {value}")
        return value

    return parse


def add_policy_arguments(parser: argparse.ArgumentParser, verb: str) -> None:
    """The arguments that name an agent (agents.evaluate.policy_of loads it): a run
    directory, or the open-loop CPG of an id with its inputs."""
    parser.add_argument("run_dir", nargs="?", type=Path, help="a run directory of train.py")
    parser.add_argument("--open-loop", metavar="ENV_ID", help=f"{verb} the open-loop CPG instead")
    parser.add_argument("--params", help="open-loop CPG inputs: a YAML mapping or a YAML file")


def check_policy_arguments(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Exactly one of a run directory and ``--open-loop``; ``--params`` only with the latter."""
    if (args.run_dir is None) == (args.open_loop is None):
        parser.error("give a RUN_DIR, or --open-loop ENV_ID")
    if args.params is not None and args.open_loop is None:
        parser.error("--params goes with --open-loop")
