"""Every test runs in its own temporary directory, so that nothing (MuJoCo's MUJOCO_LOG.TXT
from compiling Gymnasium's own models, run directories, videos) lands in the repository."""

from __future__ import annotations

import pytest


@pytest.fixture(autouse=True)
def _run_in_tmp_path(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
