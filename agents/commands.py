"""Velocity commands for robots that follow one (the Go1): the fixed evaluation suite, and
command sequences written as text (``agents.evaluate --commands``).

The suite (:func:`command_suite`) is the same for every arm and every checkpoint: standing
still; 8 directions, 45 degrees apart, at 0.4 and 0.8 m/s; turning on the spot at +-0.6 rad/s;
then 10 episodes with the task's own random commands (its command schedule, its seeds). The
fixed commands are held for the whole episode (``reset(options={"command": ...})``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from agents.errors import ConfigError

__all__ = [
    "SUITE_SPEEDS",
    "SUITE_STEPS",
    "CommandSequence",
    "SuiteEntry",
    "command_suite",
    "parse_commands",
]

SUITE_SPEEDS = (0.4, 0.8)  # m/s, the suite's planar speeds
SUITE_TURN = 0.6  # rad/s, its turns on the spot
SUITE_RANDOM = 10  # episodes of the task's own random commands
SUITE_STEPS = 500  # env steps of each suite episode: 10 s of the Go1


@dataclass(frozen=True)
class SuiteEntry:
    """One episode of the suite: a label and the command held (None: the task's own)."""

    label: str
    command: tuple[float, float, float] | None


def command_suite(random: int = SUITE_RANDOM) -> tuple[SuiteEntry, ...]:
    """The evaluation suite, in order: ``stand``, ``0.4@0`` ... ``0.8@315`` (speed in m/s at a
    heading in degrees, 0 forward, 90 to the left), ``turn+0.6``, ``turn-0.6``, ``random1`` ...

    Example:
        >>> suite = command_suite()
        >>> len(suite), suite[0], suite[3].label, suite[3].command
        (29, SuiteEntry(label='stand', command=(0.0, 0.0, 0.0)), '0.4@90', (0.0, 0.4, 0.0))
    """
    entries = [SuiteEntry("stand", (0.0, 0.0, 0.0))]
    for speed in SUITE_SPEEDS:
        for k in range(8):
            heading = k * math.pi / 4
            vx, vy = (round(speed * f(heading), 12) + 0.0 for f in (math.cos, math.sin))
            entries.append(SuiteEntry(f"{speed:g}@{45 * k}", (vx, vy, 0.0)))
    entries += [SuiteEntry(f"turn{s}{SUITE_TURN:g}", (0.0, 0.0, float(f"{s}{SUITE_TURN}")))
                for s in "+-"]  # fmt: skip
    entries += [SuiteEntry(f"random{k + 1}", None) for k in range(random)]
    return tuple(entries)


@dataclass(frozen=True)
class CommandSequence:
    """Commands ``(k, 3)`` (m/s, m/s, rad/s) and the times ``(k,)`` (s) they start at; the
    first starts at 0, each holds until the next. ``gaits``: the gait each part switches to
    (a name of the layer's gaits), or None where it keeps the gait in force."""

    commands: np.ndarray
    times: np.ndarray
    gaits: tuple[str | None, ...] = ()

    def at(self, t: float) -> np.ndarray:
        """The command in force at time ``t`` s."""
        return self.commands[self.index(t)]

    def index(self, t: float) -> int:
        """Which part is in force at time ``t`` s."""
        return int(np.searchsorted(self.times, t, side="right")) - 1

    def gait_at(self, t: float) -> str | None:
        """The gait of the last part up to time ``t`` s that names one (None: none does)."""
        named = [g for g in self.gaits[: self.index(t) + 1] if g is not None]
        return named[-1] if named else None


def parse_commands(
    text: str, low: Sequence[float] | None = None, high: Sequence[float] | None = None
) -> CommandSequence:
    """``"vx,vy,wz@t; ..."`` as a :class:`CommandSequence` (``@t`` may be left out of the
    first, which starts at 0); with ``low`` and ``high`` each command must lie in them. A part
    may name a gait after its three numbers, ``"vx,vy,wz,gait@t"``: the gait switches there
    (on a CPG arm with gaits; :func:`agents.episodes.check_sequence` checks the name).

    Raises:
        ConfigError: one line naming the bad part: unparsable, not finite, times not
            increasing from 0, or outside the task's ranges.

    Example:
        >>> seq = parse_commands("0.5,0,0; 0,0,0.6@4; 0,0,0@8")
        >>> seq.times.tolist(), seq.at(5.0).tolist()
        ([0.0, 4.0, 8.0], [0.0, 0.0, 0.6])
        >>> parse_commands("0.4,0,0,trot; 0.4,0,0,pace@3").gaits
        ('trot', 'pace')
    """
    parts = [p.strip() for p in text.split(";") if p.strip()]
    if not parts:
        raise ConfigError(f"--commands needs 'vx,vy,wz@t; ...', got {text!r}")
    commands: list[list[float]] = []
    times: list[float] = []
    gaits: list[str | None] = []
    for k, part in enumerate(parts):
        values, at, when = part.partition("@")
        fields = [v.strip() for v in values.split(",")]
        gait = None
        if len(fields) == 4 and fields[3] and not _is_number(fields[3]):
            gait = fields.pop()
        try:
            command = [float(v) for v in fields]
            start = float(when) if at else (0.0 if k == 0 else math.nan)
        except ValueError:
            raise ConfigError(f"--commands: cannot read {part!r} as 'vx,vy,wz[,gait]@t'") from None
        if len(command) != 3:
            raise ConfigError(f"--commands: {part!r} must have 3 values vx,vy,wz (then a gait)")
        if not all(math.isfinite(v) for v in (*command, start)):
            raise ConfigError(
                f"--commands: {part!r} must be finite, with a time '@t' after the first"
            )
        if (k == 0 and start != 0.0) or (k > 0 and start <= times[-1]):
            raise ConfigError(f"--commands: the times must start at 0 and increase, got {part!r}")
        if low is not None and high is not None:
            lo, hi = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
            if np.any(np.asarray(command) < lo) or np.any(np.asarray(command) > hi):
                raise ConfigError(
                    f"--commands: {part!r} lies outside the task's ranges "
                    f"{[[float(a), float(b)] for a, b in zip(lo, hi, strict=True)]}"
                )
        commands.append(command)
        times.append(start)
        gaits.append(gait)
    return CommandSequence(np.array(commands), np.array(times), tuple(gaits))


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
