"""The learning report's statistics (rliable): the IQM of one score per run and the
probability of improvement, each with its 95 % stratified bootstrap interval, reproducibly."""

from __future__ import annotations

import functools
import warnings
from typing import Any

import numpy as np

__all__ = ["REPS", "improvement_ci", "interval_estimates", "iqm", "iqm_ci", "verdict"]

REPS = 2_000  # arch's bootstrap runs in Python: 2000 resamples take about a second


def _rng() -> np.random.RandomState:
    return np.random.RandomState(0)  # the report is reproducible: same files, same numbers


def interval_estimates(scores: dict[str, Any], func: Any, reps: int) -> tuple[dict, dict]:
    """rliable's point estimates and 95 % stratified bootstrap intervals, reproducibly."""
    from rliable import library as rly

    # rliable's StratifiedBootstrap draws its indices from NumPy's global generator, not from
    # the RandomState it is given: seed that one too, and put it back afterwards.
    state = np.random.get_state()  # noqa: NPY002  (the legacy global generator is the point)
    np.random.seed(0)  # noqa: NPY002
    try:
        with warnings.catch_warnings():  # arch deprecates the RandomState rliable passes it
            warnings.simplefilter("ignore", FutureWarning)
            return rly.get_interval_estimates(scores, func, reps=reps, random_state=_rng())
    finally:
        np.random.set_state(state)  # noqa: NPY002


def iqm(s: np.ndarray) -> np.ndarray:
    from rliable import metrics

    return np.array([metrics.aggregate_iqm(s)])


def iqm_ci(scores: np.ndarray, reps: int = REPS) -> tuple[float, float, float]:
    """IQM of one score per run and its 95 % stratified bootstrap interval."""
    return _iqm_ci(tuple(float(s) for s in np.ravel(scores)), reps)


@functools.cache
def _iqm_ci(scores: tuple[float, ...], reps: int) -> tuple[float, float, float]:
    point, interval = interval_estimates({"x": np.array(scores).reshape(-1, 1)}, iqm, reps)
    return float(point["x"][0]), float(interval["x"][0, 0]), float(interval["x"][1, 0])


def improvement_ci(x: np.ndarray, y: np.ndarray, reps: int = REPS) -> tuple[float, float, float]:
    """P(X > Y) over runs (ties count half) and its 95 % stratified bootstrap interval."""
    from rliable import metrics

    x = np.asarray(x, dtype=float).reshape(len(x), -1)
    y = np.asarray(y, dtype=float).reshape(len(y), -1)
    point, interval = interval_estimates({"p": (x, y)}, metrics.probability_of_improvement, reps)
    lo, hi = np.ravel(interval["p"])
    return float(point["p"]), float(lo), float(hi)


def verdict(p_lo: float, p_hi: float) -> str:
    if p_lo > 0.5:
        return "CPG better"
    if p_hi < 0.5:
        return "raw better"
    return "not significant"
