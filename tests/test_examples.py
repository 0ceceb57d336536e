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


CLEANRL_TINY = ("--total-timesteps", "512", "--num-envs", "2", "--num-steps", "128",
                "--num-minibatches", "4", "--max-episode-steps", "100")  # fmt: skip


@pytest.mark.slow
def test_cleanrl_ppo_trains_and_is_seeded():
    out = run("cleanrl_ppo.py", *CLEANRL_TINY)
    updates = re.findall(r"^update (\d+)/2 .*episodes=(\d+) episodic_return=(\S+) "
                         r"value_loss=(\S+)", out, re.MULTILINE)  # fmt: skip
    assert [u[0] for u in updates] == ["1", "2"], out
    assert sum(int(u[1]) for u in updates) == 4  # 2 envs x 256 steps, episodes cut at 100
    assert all(np.isfinite(float(u[2])) and np.isfinite(float(u[3])) for u in updates), out
    again = run("cleanrl_ppo.py", *CLEANRL_TINY)
    assert re.sub(r"SPS=\d+", "", again) == re.sub(r"SPS=\d+", "", out)


@pytest.mark.slow  # the script in a subprocess
def test_cleanrl_ppo_bad_env_id_is_one_line():
    done = subprocess.run(
        [
            sys.executable,
            str(ROOT / "examples" / "cleanrl_ppo.py"),
            "--env-id",
            "cpg_env:cpg_env/Nope-v0",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2 and done.stdout == ""
    # one line: ours, then Gymnasium's reason (which may suggest a registered name)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        "cleanrl_ppo.py: error: cannot make --env-id 'cpg_env:cpg_env/Nope-v0': "
        "Environment `Nope` doesn't exist in namespace cpg_env."
    )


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
