"""The gait as part of a command: which phase pattern each env's legs run, and when it changes.

A CPG layer made with ``gaits=("trot", "pace", ...)`` (the foot-space
:class:`~cpg_env.FootSpaceCPG`, or the joint-space :class:`~cpg_env.CPGAction` of a robot with
gait presets) keeps one :class:`GaitSchedule` for its envs (one for the single env, ``N`` for
the native vector env, the same formulas). Each env runs one of ``gaits`` at a time; its index
is in the observation, one-hot, beside the velocity command. At a reset the gait is drawn
uniformly from ``gaits``; with an ``interval`` it is redrawn (uniformly again, so it may stay)
after exponentially distributed times of mean ``interval`` s, as the Go1 task's
``"playground"`` schedule redraws the velocity command; without one it is held for the
episode. A gait set by hand (``set_gait``, ``reset(options={"gait": ...})``) is held.

On a change the CPG's target phase shifts become the new pattern's: on a tree coupling each
taken within pi of the env's last target (:func:`cpg_env.cpg.nearest_shifts`), on a coupling
with cycles (the Go1's joint-space ring) as given, since shifts must sum to zero around each
cycle. The coupling carries the legs there smoothly (docs/gaits.md). No MuJoCo, no Gymnasium
here.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cpg_env.cpg import nearest_shifts, phase_shifts_for

__all__ = ["HOLD", "GaitSchedule", "held_gait", "start_episode"]

FloatArray = NDArray[np.float64]
HOLD = np.iinfo(np.int64).max  # steps to the next redraw of a gait that is held


def held_gait(
    schedule: GaitSchedule | None, options: dict[str, Any] | None
) -> tuple[int | None, dict[str, Any] | None]:
    """A layer's reset options split into the gait they hold (its index in ``schedule``, or
    None) and the rest, for the robot; ``options["gait"]`` without a schedule is refused."""
    if options is None or "gait" not in options:
        return None, options
    if schedule is None:
        raise ValueError(
            "options['gait'] needs an env made with gaits (the gait as part of the command); "
            "this one has none"
        )
    return schedule.position(options["gait"]), {k: v for k, v in options.items() if k != "gait"}


def start_episode(schedule: GaitSchedule, rng: np.random.Generator, held: int | None) -> int:
    """Draw a reset's gait and countdown for the single env (held: that gait, no redraws; the
    draws are made all the same, so the streams stay aligned); the gait's index."""
    index, interval = schedule.draw_reset(rng)
    if held is not None:
        index, interval = held, int(HOLD)
    schedule.reset([0], [index], [interval])
    return index


class GaitSchedule:
    """The live gait of ``num_envs`` envs, its target phase shifts and its next redraw.

    Args:
        gaits: the gait names the command chooses from, in one-hot order (at least two,
            no repeats), each a key of ``patterns``.
        patterns: each gait's phases per leg (rad).
        coupling: the CPG's coupling pairs, on which phase shifts are taken.
        interval: mean time between redraws (s), or None to hold a reset's gait.
        control_dt: the env step (s).
        num_envs: how many envs.
        nearest: take each new shift within pi of the last one (trees only); else the
            pattern's own shifts.

    Example:
        >>> from cpg_env.foot_trajectory import GAITS, LEG_COUPLING
        >>> s = GaitSchedule(("trot", "pace"), GAITS, LEG_COUPLING, None, 0.02)
        >>> s.reset([0], [1], [HOLD]); s.one_hot().tolist(), s.names()
        ([[0.0, 1.0]], ['pace'])
    """

    STATE = ("index", "next_change", "shifts")

    def __init__(
        self,
        gaits: Sequence[str],
        patterns: Any,
        coupling: Sequence[Sequence[int]],
        interval: float | None,
        control_dt: float,
        num_envs: int = 1,
        nearest: bool = True,
    ) -> None:
        if isinstance(gaits, str) or not isinstance(gaits, Sequence):
            raise ValueError(f"gaits must be a list of gait names, got {gaits!r}")
        names = list(gaits)
        if len(names) < 2 or len(set(names)) != len(names):
            raise ValueError(f"gaits must name at least two different gaits, got {names!r}")
        unknown = [g for g in names if not isinstance(g, str) or g not in patterns]
        if unknown:
            raise ValueError(f"gaits must be among {sorted(patterns)}, got {unknown!r}")
        if interval is not None and not (
            isinstance(interval, (int, float)) and not isinstance(interval, bool)
            and np.isfinite(interval) and interval > 0
        ):  # fmt: skip
            raise ValueError(f"gait_interval must be a number > 0 (s) or None, got {interval!r}")
        self._settings = (names, patterns, coupling, interval, control_dt)
        self.nearest = bool(nearest)
        self.gaits = tuple(names)
        self.interval = None if interval is None else float(interval)
        self.control_dt = float(control_dt)
        pairs = [list(p) for p in coupling]
        #: each gait's phase shifts on the coupling ``(G, m)``, unwrapped
        self.base = np.array([phase_shifts_for(patterns[g], pairs) for g in names])
        self.patterns = np.array([patterns[g] for g in names], dtype=float)
        n = int(num_envs)
        self.index = np.zeros(n, dtype=np.int64)
        self.next_change = np.full(n, HOLD, dtype=np.int64)
        #: each env's target phase shifts ``(N, m)`` (the base ones up to multiples of 2 pi)
        self.shifts = np.repeat(self.base[:1], n, axis=0)
        self._eye = np.eye(len(names))

    def resized(self, num_envs: int) -> GaitSchedule:
        """A schedule of the same settings for ``num_envs`` envs (the vector env's)."""
        return GaitSchedule(*self._settings, num_envs=num_envs, nearest=self.nearest)

    # ------------------------------------------------------------------ draws
    def position(self, gait: str) -> int:
        """The index of ``gait`` in :attr:`gaits`; a ValueError names the choices."""
        if not isinstance(gait, str) or gait not in self.gaits:
            raise ValueError(f"gait must be one of {list(self.gaits)}, got {gait!r}")
        return self.gaits.index(gait)

    def draw_interval(self, rng: np.random.Generator) -> int:
        """Env steps to the next redraw: exponential of mean :attr:`interval`, rounded, at
        least one; :data:`HOLD` without an interval (no draw)."""
        if self.interval is None:
            return int(HOLD)
        return max(1, round(rng.exponential(self.interval) / self.control_dt))

    def draw_reset(self, rng: np.random.Generator) -> tuple[int, int]:
        """``(gait index, steps to its first redraw)`` of a reset."""
        return int(rng.integers(len(self.gaits))), self.draw_interval(rng)

    def reset(self, rows: Any, index: Any, next_change: Any) -> None:
        """Start the episodes of ``rows`` with gaits ``index`` and their redraw countdowns; the
        target phase shifts are the gaits' own (the legs start at those lags)."""
        idx = np.asarray(index, dtype=np.int64)
        self.index[rows] = idx
        self.next_change[rows] = next_change
        self.shifts[rows] = self.base[idx]

    def switch(self, row: int, index: int, hold: bool = False) -> None:
        """Env ``row`` runs gait ``index`` from its next step (held with ``hold``)."""
        self.index[row] = index
        base = self.base[index]
        self.shifts[row] = nearest_shifts(base, self.shifts[row]) if self.nearest else base
        if hold:
            self.next_change[row] = HOLD

    def tick(
        self, rngs: Sequence[np.random.Generator | None], rows: NDArray[np.intp] | None = None
    ) -> NDArray[np.intp]:
        """Count down the next redraw of every env (of ``rows``: those that stepped) and
        redraw those that are due (after the step's reward, so the next observation shows the
        gait the next step runs); the rows that were redrawn."""
        if self.interval is None:
            return np.zeros(0, dtype=np.intp)
        if rows is None:
            self.next_change -= 1
            due = np.flatnonzero(self.next_change <= 0)
        else:
            self.next_change[rows] -= 1
            due = rows[self.next_change[rows] <= 0]
        for i in due.tolist():  # rare: once in interval / control_dt steps per env
            rng = rngs[i]
            if rng is None:
                raise RuntimeError("the gait schedule redraws gaits but has no generator")
            self.switch(i, int(rng.integers(len(self.gaits))))
            self.next_change[i] = self.draw_interval(rng)
        return due

    # ------------------------------------------------------------------ views
    def one_hot(self) -> FloatArray:
        """The observation's gait part ``(N, G)``."""
        return self._eye[self.index]

    def names(self) -> list[str]:
        """Each env's live gait."""
        return [self.gaits[i] for i in self.index.tolist()]

    def state_arrays(self) -> dict[str, np.ndarray]:
        return {name: getattr(self, name).copy() for name in self.STATE}

    def load_state_arrays(self, arrays: dict[str, Any]) -> None:
        for name in self.STATE:
            value = np.asarray(arrays[name])
            if value.shape != getattr(self, name).shape:
                raise ValueError(
                    f"gait schedule state {name!r} of shape {value.shape}, expected "
                    f"{getattr(self, name).shape}"
                )
            getattr(self, name)[...] = value
