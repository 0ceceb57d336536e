"""The benchmark report's statistics against values computed by hand."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

report = pytest.importorskip("benchmarks.report")


def test_iqm_is_the_mean_of_the_middle_half():
    scores = np.array([0.0, 10.0, 11.0, 12.0, 13.0, 14.0, 15.0, 100.0])
    iqm, lo, hi = report.iqm_ci(scores, reps=500)
    assert iqm == pytest.approx(12.5)  # 11, 12, 13, 14: the outer quarters are cut
    assert lo <= iqm <= hi and hi - lo < 100


def test_probability_of_improvement_and_verdict():
    better, worse = np.array([5.0, 6.0, 7.0, 8.0]), np.array([1.0, 2.0, 3.0, 4.0])
    p, lo, hi = report.improvement_ci(better, worse, reps=500)
    assert (p, lo, hi) == (1.0, 1.0, 1.0)
    assert report.verdict(lo, hi) == "CPG better"
    p, lo, hi = report.improvement_ci(np.array([1.0, 3.0]), np.array([2.0, 2.0]), reps=500)
    assert p == 0.5 and report.verdict(lo, hi) == "not significant"
