"""The errors of agents/, one readable line each, and the number check they share.

A leaf: it imports nothing of the project, so that every layer (config, run directory, the
backends, the CLIs) raises the same kinds without importing each other.
"""

from __future__ import annotations

from typing import Any

__all__ = ["ConfigError", "RunError", "SnapshotError", "as_number"]


class ConfigError(ValueError):
    """A config that cannot be used; the message says what and where."""


class SnapshotError(ConfigError):
    """A snapshot that is missing, incomplete or damaged; the message names the file."""


class RunError(RuntimeError):
    """Training could not go on (the cluster lost what it needs); one readable line."""


def as_number(name: str, value: Any, kind: type) -> float | int:
    """``value`` as a number of ``kind`` (``int`` or ``float``), or a :class:`ConfigError`
    naming ``name``.

    Example:
        >>> as_number("ppo.learning_rate", "3e-4", float), as_number("n_envs", 4.0, int)
        (0.0003, 4)
    """
    # PyYAML reads 3e-4 (no dot) as a string; accept numeric strings for numbers.
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            raise ConfigError(f"{name} must be a number, got {value!r}") from None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{name} must be a number, got {value!r}")
    if kind is int:
        if float(value) != int(value):
            raise ConfigError(f"{name} must be an integer, got {value!r}")
        return int(value)
    return float(value)
