"""Exact resume: a run stopped and resumed (in-process, or killed with SIGKILL and resumed
through train.py) ends with the same parameters, optimizer state, statistics, evaluations and
episode log as the run that never stopped; without the saved rollout state it would not."""

from __future__ import annotations

import csv
import io
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from agents.config import load_config
from agents.rundir import read_snapshot
from agents.sb3.checkpoint import ROLLOUT
from tests.agents.test_faults import CONFIG, TINY, checkpoints, env, run, wait_for

ROOT = Path(__file__).resolve().parents[2]
TINY_SETTINGS = [TINY[i + 1] for i, arg in enumerate(TINY) if arg == "--set"]


def config(name: str, total: int, *extra: str) -> dict:
    return load_config(
        ROOT / "configs" / f"{name}.yaml",
        [*TINY_SETTINGS, f"total_timesteps={total}", *extra],
    )


def final_state(run_dir: Path) -> dict:
    """Everything a run ends with that must not depend on where it stopped."""
    _, files = read_snapshot(run_dir / "model")
    with np.load(io.BytesIO(files["vecnormalize.npz"])) as stats:
        arrays = {f"stats.{k}": stats[k] for k in stats.files}
    policy = torch.load(io.BytesIO(files["policy.pt"]), weights_only=True)
    arrays.update({f"policy.{k}": v.numpy() for k, v in policy.items()})
    optimizer = torch.load(io.BytesIO(files["optimizer.pt"]), weights_only=True)
    for i, state in optimizer["state"].items():
        arrays.update({f"adam.{i}.{k}": np.asarray(v) for k, v in state.items()})
    with np.load(run_dir / "eval" / "evaluations.npz") as log:
        arrays.update({f"eval.{k}": log[k] for k in log.files})
    episodes = []
    for path in sorted((run_dir / "monitor").glob("*.monitor.csv")):
        rows = list(csv.DictReader(path.read_text().splitlines()[1:]))
        episodes.append([(float(r["r"]), int(r["l"])) for r in rows])
    arrays["episodes"] = np.array(episodes, dtype=object)
    return arrays


def assert_same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        if key == "episodes":
            assert a[key].tolist() == b[key].tolist(), key
        else:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)


# The Swimmer and the Ant (contacts: MuJoCo arrays of other sizes in each env) in SB3's
# DummyVecEnv; the Go1 in the native vector env (the batched backend).
CASES = {
    "dummy": ("swimmer_cpg", ()),
    "dummy_contacts": ("ant_cpg", ("n_envs=2",)),
    "batched": ("go1_raw", ("n_envs=4",)),
    # the command prior on Playground's schedule: commands redrawn from each env's generator
    "batched_commands": ("go1_prior_cpg", ("n_envs=4",)),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES))
def test_stopped_and_resumed_equals_never_stopped(case, tmp_path):
    from agents.sb3.training import resume_run, start_run

    name, extra = CASES[case]
    start_run(config(name, 1536, *extra), tmp_path / "straight", progress_bar=False)
    start_run(config(name, 768, *extra), tmp_path / "split", progress_bar=False)
    resume_run(tmp_path / "split", total_timesteps=1536, progress_bar=False)
    straight, split = final_state(tmp_path / "straight"), final_state(tmp_path / "split")
    assert split["eval.timesteps"].tolist() == list(range(256, 1537, 256))
    assert_same(straight, split)


@pytest.mark.slow
def test_without_the_rollout_state_resume_differs_and_says_so(tmp_path, capsys):
    """The control: the same split run from a snapshot stripped of its rollout state."""
    from agents.rundir import write_snapshot
    from agents.sb3.training import resume_run, start_run

    start_run(config("swimmer_cpg", 1536), tmp_path / "straight", progress_bar=False)
    start_run(config("swimmer_cpg", 768), tmp_path / "split", progress_bar=False)
    snapshot, files = read_snapshot(tmp_path / "split" / "model")
    del files[ROLLOUT]
    write_snapshot(tmp_path / "split" / "model", files, snapshot.steps, snapshot.manifest)
    resume_run(tmp_path / "split", total_timesteps=1536, progress_bar=False)
    assert "resume is not exact: the snapshot holds no rollout state" in capsys.readouterr().err
    straight, split = final_state(tmp_path / "straight"), final_state(tmp_path / "split")
    assert not np.array_equal(straight["policy.mlp_extractor.policy_net.0.weight"],
                              split["policy.mlp_extractor.policy_net.0.weight"])  # fmt: skip


@pytest.mark.slow
def test_sigkill_then_resume_through_the_cli_equals_never_stopped(tmp_path):
    total = "3072"
    straight = run("train.py", str(CONFIG), "--run-dir", str(tmp_path / "straight"), *TINY,
                   "--total-timesteps", total, cwd=tmp_path)  # fmt: skip
    assert straight.returncode == 0, straight.stderr
    run_dir = tmp_path / "killed"
    proc = subprocess.Popen(
        [sys.executable, str(ROOT / "train.py"), str(CONFIG), "--run-dir", str(run_dir), *TINY,
         "--total-timesteps", total],
        cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env(),
    )  # fmt: skip
    wait_for(lambda: len(checkpoints(run_dir)) >= 2)
    time.sleep(0.3)  # somewhere inside a rollout
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (run_dir / "model").exists()  # nothing but checkpoints to resume from
    done = run("train.py", "--resume", str(run_dir), "--no-progress", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "resuming from checkpoints/step_" in done.stderr
    assert "not exact" not in done.stderr
    assert_same(final_state(tmp_path / "straight"), final_state(run_dir))
