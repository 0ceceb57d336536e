"""Coupling graphs of a CPG network and the phase shifts of a gait on them: which channel pairs
are coupled (a chain by default, or any list of pairs), the incidence matrix of those pairs, and
the phase shifts that hold a set of channel phases (a gait pattern) on them."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeAlias

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "Coupling",
    "chain_pairs",
    "coupling_pairs",
    "incidence_matrix",
    "nearest_shifts",
    "phase_shifts_for",
    "phases_for_shifts",
]

FloatArray: TypeAlias = NDArray[np.float64]
# "chain", or the coupled pairs (i, j), each with its own phase shift phi_i - phi_j.
Coupling: TypeAlias = "str | Sequence[Sequence[int]]"


def chain_pairs(n: int) -> list[tuple[int, int]]:
    """The default nearest-neighbour coupling: pairs (0, 1), (1, 2), ..., (n-2, n-1).

    Example:
        >>> chain_pairs(4)
        [(0, 1), (1, 2), (2, 3)]
    """
    return [(i, i + 1) for i in range(n - 1)]


def incidence_matrix(n: int, pairs: Sequence[tuple[int, int]]) -> FloatArray:
    """The (n, m) matrix B of the coupling graph: column k is +1 at pairs[k][0], -1 at [1].

    ``B.T @ phi`` are the lags ``phi_i - phi_j`` of the coupled pairs, the quantities the phase
    shifts ``dp`` set. For the chain, B has +1 on its diagonal and -1 just below it.

    Example:
        >>> incidence_matrix(3, chain_pairs(3))
        array([[ 1.,  0.],
               [-1.,  1.],
               [ 0., -1.]])
    """
    B = np.zeros((n, len(pairs)))
    for k, (i, j) in enumerate(pairs):
        B[i, k] = 1.0
        B[j, k] = -1.0
    return B


def phase_shifts_for(phases: ArrayLike, coupling: Coupling = "chain") -> FloatArray:
    """Phase shifts ``dp`` (shape (m,)) that lock the network to the given relative phases.

    On a graph with cycles only such shifts are consistent: their signed sum around every cycle
    is zero. Gait presets are written as phases per channel and turned into ``dp`` here.

    Example:
        >>> phase_shifts_for([0.0, np.pi, np.pi, 0.0], coupling=[(0, 1), (1, 2), (2, 3), (3, 0)])
        array([-3.14159265,  0.        ,  3.14159265,  0.        ])
    """
    phases = np.asarray(phases, dtype=float).reshape(-1)
    pairs = coupling_pairs(phases.size, coupling)
    return incidence_matrix(phases.size, pairs).T @ phases


def coupling_pairs(n: int, coupling: Coupling) -> list[tuple[int, int]]:
    if isinstance(coupling, str):
        if coupling != "chain":
            raise ValueError(
                f"coupling must be 'chain' or a list of (i, j) pairs, got {coupling!r}"
            )
        return chain_pairs(n)
    pairs: list[tuple[int, int]] = []
    for pair in coupling:
        if len(pair) != 2:
            raise ValueError(f"coupling pairs must be (i, j), got {pair!r}")
        i, j = (int(v) for v in pair)
        if not (0 <= i < n and 0 <= j < n) or i == j:
            raise ValueError(
                f"coupling pair {pair!r} must join two different channels in [0, {n - 1}]"
            )
        if (i, j) in pairs or (j, i) in pairs:
            raise ValueError(f"coupling pair {pair!r} appears twice")
        pairs.append((i, j))
    return pairs


def nearest_shifts(shifts: ArrayLike, current: ArrayLike) -> FloatArray:
    """``shifts`` (rad) each moved by a multiple of 2 pi to lie within pi of ``current``: the
    same phase pattern, which a CPG whose lags sit at ``current`` reaches without turning any
    oscillator a whole extra cycle (its coupling is linear in the lags, not periodic). For a
    tree coupling only: on a graph with cycles, moving shifts one by one can break their sum
    of zero around a cycle.

    Example:
        >>> nearest_shifts([np.pi, -np.pi / 2], [-np.pi + 0.1, 3 * np.pi]).round(4).tolist()
        [-3.1416, 10.9956]
    """
    target = np.asarray(shifts, dtype=float)
    now = np.asarray(current, dtype=float)
    return now + (target - now + np.pi) % (2.0 * np.pi) - np.pi


def phases_for_shifts(shifts: ArrayLike, coupling: Coupling, first: float = 0.0) -> FloatArray:
    """Phases whose lags ``phi_i - phi_j`` on a tree ``coupling`` are ``shifts``, channel 0 at
    ``first``: :func:`phase_shifts_for`'s inverse, up to a common phase.

    Example:
        >>> phases_for_shifts(phase_shifts_for([0.0, 1.0, 3.0]), "chain").tolist()
        [0.0, 1.0, 3.0]
    """
    lags = np.asarray(shifts, dtype=float)
    pairs = coupling_pairs(len(lags) + 1, coupling)
    phases = np.full(len(lags) + 1, np.nan)
    phases[0] = first
    for _ in range(len(phases)):
        for (i, j), lag in zip(pairs, lags, strict=True):
            if np.isnan(phases[j]) and not np.isnan(phases[i]):
                phases[j] = phases[i] - lag
            elif np.isnan(phases[i]) and not np.isnan(phases[j]):
                phases[i] = phases[j] + lag
    if np.isnan(phases).any():
        raise ValueError(f"coupling must connect every channel (a tree), got {pairs}")
    return phases
