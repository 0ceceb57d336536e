"""The usage examples run as documented, and the robots work under Gymnasium's vector envs."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import cpg_env  # noqa: F401  (registers the ids)

ROOT = Path(__file__).resolve().parents[1]


def run(script: str, *args: str) -> str:
    done = subprocess.run(
        [sys.executable, str(ROOT / "examples" / script), *args],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_open_loop_gait_swims_forward():
    out = run("open_loop_gait.py", "--steps", "300")
    ret = float(re.search(r"return (-?[\d.]+)", out).group(1))
    assert ret > 50  # a travelling wave moves the swimmer forward within 300 steps
    assert "forces per physics step" in out


def test_cleanrl_style_script_records_episodes():
    out = run("cleanrl_style.py", "--num-envs", "2", "--steps", "1001")
    assert "observation (2, 20), 2 episodes" in out


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_gymnasium_make_vec(mode):
    envs = gym.make_vec("cpg_env/Ant-v0", num_envs=2, vectorization_mode=mode, gait="pace")
    try:
        obs, _ = envs.reset(seed=0)
        for _ in range(3):
            obs, rewards, terminated, truncated, infos = envs.step(envs.action_space.sample())
        assert obs.shape == (2, 153) and rewards.shape == (2,)
        assert infos["actuator_force"].shape == (2, 5, 8)
        assert np.all(np.isfinite(obs))
    finally:
        envs.close()
