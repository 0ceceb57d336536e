"""The RLlib backend end to end on real Ray: a two-node cluster simulated on this machine
(``ray.cluster_utils.Cluster``, one CPU per node), training through the real ``train.py`` in
subprocesses with tiny budgets, evaluation, resume on a local instance, a killed env runner,
token authentication and bad input.

Ray must reach nothing but loopback: run these inside a loopback-only network namespace,
``unshare -n sh -c 'ip link set lo up; python -m pytest -m rllib'`` (as ``.ci/run`` does);
elsewhere they are skipped, as they are where Ray is not installed.
"""

from __future__ import annotations

import json
import os
import pickle
import secrets
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("ray.rllib", reason="Ray RLlib is not installed (pip install -e '.[rllib]')")
pytestmark = [pytest.mark.rllib, pytest.mark.slow, pytest.mark.xdist_group("ray")]

from agents.rllib.cluster import in_loopback_namespace  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "swimmer_cpg_rllib.yaml"
TINY = [
    "--no-progress",
    "--set", "rllib.train_batch_size_per_learner=1000",
    "--set", "rllib.minibatch_size=250",
    "--set", "rllib.num_epochs=2",
    "--set", "eval.freq=1000",
    "--set", "eval.episodes=1",
    "--set", "checkpoint_freq=2000",
]  # fmt: skip


if not in_loopback_namespace():
    pytest.skip(
        "the RLlib tests start Ray; run them in a loopback-only network namespace: "
        "unshare -n sh -c 'ip link set lo up; python -m pytest -m rllib'",
        allow_module_level=True,
    )


@pytest.fixture(scope="module")
def token(tmp_path_factory) -> Path:
    """This module's cluster token, in a file of its own (not ~/.ray/auth_token)."""
    path = tmp_path_factory.mktemp("auth") / "auth_token"
    path.write_text(secrets.token_hex(32))
    return path


@pytest.fixture(scope="module")
def cluster(token):
    """Two nodes of one CPU each, with token authentication (Ray's default)."""
    os.environ["RAY_AUTH_TOKEN_PATH"] = str(token)
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    from ray.cluster_utils import Cluster

    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    cluster.add_node(num_cpus=1)
    cluster.wait_for_nodes()
    yield cluster
    cluster.shutdown()


def run(*args: str, cwd: Path, timeout: float = 240, env: dict | None = None, **kwargs):
    args = tuple(str(ROOT / "train.py") if a == "train.py" else a for a in args)
    base = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env={**base, **(env or {})}, **kwargs)  # fmt: skip


def one_line(done: subprocess.CompletedProcess) -> str:
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr
    lines = [line for line in done.stderr.strip().splitlines() if "train.py: error" in line]
    assert len(lines) == 1, done.stderr
    return lines[0]


def no_partial_checkpoints(run_dir: Path) -> None:
    assert not list(run_dir.rglob(".*.tmp")) and not list(run_dir.rglob(".*.old"))
    for checkpoint in [run_dir / "checkpoint", *(run_dir / "checkpoints").glob("step_*")]:
        assert (checkpoint / "run_state.json").is_file(), checkpoint


@pytest.fixture(scope="module")
def cluster_run(cluster, tmp_path_factory) -> tuple[Path, subprocess.CompletedProcess]:
    run_dir = tmp_path_factory.mktemp("runs") / "swimmer_rllib"
    done = run("train.py", str(CONFIG), "--run-dir", str(run_dir), "--ray-address",
               cluster.address, "--num-env-runners", "2", "--envs-per-runner", "1",
               "--total-timesteps", "3000", *TINY, cwd=run_dir.parent)  # fmt: skip
    assert done.returncode == 0, done.stderr
    return run_dir, done


def test_training_on_two_nodes_fills_the_run_directory(cluster_run):
    run_dir, done = cluster_run
    assert done.stdout.strip().splitlines()[-1].startswith("done: 3000 steps in ")
    placed = json.loads((run_dir / "cluster.json").read_text())
    assert placed["nodes"] == 2 and len(placed["env_runner_nodes"]) == 2  # one on each node
    saved = yaml.safe_load((run_dir / "config.yaml").read_text())
    assert saved["backend"] == "rllib" and saved["rllib"]["num_env_runners"] == 2
    assert {"ray", "gymnasium", "torch", "mujoco"} <= set(saved["versions"])
    assert saved["versions"]["ray"] != "not installed"
    for name in ("checkpoint", "best_checkpoint"):
        assert (run_dir / name / "rllib_checkpoint.json").is_file(), name
    assert [p.name for p in (run_dir / "checkpoints").iterdir()] == ["step_000002000"]
    no_partial_checkpoints(run_dir)
    log = np.load(run_dir / "eval" / "evaluations.npz")
    assert list(log["timesteps"]) == [1000, 2000, 3000] and log["results"].shape == (3, 1)
    assert list((run_dir / "tb").rglob("events.out.tfevents.*"))


def test_evaluate_an_rllib_run_like_an_sb3_run(cluster_run, tmp_path):
    import imageio.v2 as imageio

    run_dir = cluster_run[0]
    outs = []
    for k in range(2):
        path = tmp_path / f"eval{k}.json"
        extra = ["--video", str(tmp_path / "v.mp4"), "--video-frames", "3",
                 "--plot", str(tmp_path / "p.png")] if k == 0 else []  # fmt: skip
        done = run("-m", "agents.evaluate", str(run_dir), "--episodes", "2", "--seed", "3",
                   "--json", str(path), *extra, cwd=tmp_path)  # fmt: skip
        assert done.returncode == 0, done.stderr
        assert "mean" in done.stdout and "CoT" in done.stdout
        outs.append(json.loads(path.read_text()))
    assert outs[0] == outs[1]  # same seeds, same numbers
    assert len(outs[0]["episodes"]) == 2
    assert len(imageio.mimread(tmp_path / "v.mp4")) == 3
    assert (tmp_path / "p.png").stat().st_size > 10_000
    best = run("-m", "agents.evaluate", str(run_dir), "--best", "--episodes", "1", cwd=tmp_path)
    assert best.returncode == 0, best.stderr


def test_reloaded_agent_normalises_observations_as_in_training(cluster_run):
    import torch

    from agents.backends import load_agent

    run_dir = cluster_run[0]
    agent = load_agent(run_dir)
    # the filter state as the checkpoint stores it, applied by hand: (obs - mean) / std, clipped
    path = run_dir / "checkpoint/env_runner/env_to_module_connector/MeanStdFilter/state.pkl"
    from ray.rllib.utils.serialization import _deserialize_ndarray

    stats = pickle.loads(path.read_bytes())[None]["running_stats"][0]
    count = stats["num_pushes"]
    assert count >= 3000  # every env step of the run went into it
    mean = _deserialize_ndarray(stats["mean_array"])
    std = np.sqrt(_deserialize_ndarray(stats["sum_sq_diff_array"]) / (count - 1))
    obs = np.random.default_rng(0).normal(size=(20, 20)).astype(np.float32) * 3
    normalised = np.clip((obs - mean) / (std + 1e-8), -10, 10).astype(np.float32)
    n = agent.action_space.shape[0]
    with torch.no_grad():
        out = agent.module.forward_inference({"obs": torch.as_tensor(normalised).float()})
    expected = out["action_dist_inputs"][:, :n].numpy()  # the Gaussian's means
    np.testing.assert_allclose(agent.act(obs), np.clip(expected, -1, 1), atol=1e-5)
    # negative control: the raw observation gives other actions
    with torch.no_grad():
        raw = agent.module.forward_inference({"obs": torch.as_tensor(obs)})
    assert not np.allclose(agent.act(obs), np.clip(raw["action_dist_inputs"][:, :n].numpy(), -1, 1))


def test_an_exported_rllib_policy_acts_as_the_run_and_drives_mujoco_to_its_return(
    cluster_run, tmp_path
):
    pytest.importorskip("onnxruntime", reason="the deploy extra is not installed")
    from agents.backends import load_agent
    from agents.episodes import evaluate
    from tests.agents.test_export import controller_return, worst_action_gap

    run_dir, out = cluster_run[0], tmp_path / "export"
    done = run("-m", "agents.export", str(run_dir), "--out", str(out), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert json.loads((out / "deploy.json").read_text())["run"]["backend"] == "rllib"
    agent = load_agent(run_dir)
    assert worst_action_gap(agent, out) <= 1e-5
    expected = evaluate(agent, episodes=1, seed=5)["mean_return"]
    assert controller_return(agent, out, seed=5) == pytest.approx(expected, rel=1e-5, abs=1e-6)


def test_a_crash_while_saving_leaves_the_last_complete_checkpoint(cluster_run, tmp_path):
    from agents.backends import load_agent
    from agents.rllib.checkpoints import complete_checkpoint

    run_dir = tmp_path / "crashed"
    shutil.copytree(cluster_run[0], run_dir)
    # killed between the two renames: the complete one moved aside, the new one half-written
    (run_dir / "checkpoint").rename(run_dir / ".checkpoint.old")
    (run_dir / "checkpoint").mkdir()
    (run_dir / "checkpoint" / "algorithm_state.pkl").write_bytes(b"")
    shutil.copytree(run_dir / "best_checkpoint", run_dir / ".checkpoint.tmp")
    assert complete_checkpoint(run_dir / "checkpoint") == run_dir / "checkpoint"
    state = json.loads((run_dir / "checkpoint" / "run_state.json").read_text())
    assert state["timesteps"] == 3000 and not (run_dir / ".checkpoint.old").exists()
    assert load_agent(run_dir).act(np.zeros(20, dtype=np.float32)).shape == (4,)
    # a checkpoint without its run_state.json is not taken for a complete one
    (run_dir / "best_checkpoint" / "run_state.json").unlink()
    with pytest.raises(ValueError, match="no complete best_checkpoint/ in"):
        load_agent(run_dir, best=True)


def test_resume_on_a_local_instance_continues_the_run(cluster_run, tmp_path):
    run_dir = tmp_path / "resumed"
    shutil.copytree(cluster_run[0], run_dir)
    before = json.loads((run_dir / "checkpoint" / "run_state.json").read_text())
    done = run("train.py", "--resume", str(run_dir), "--total-timesteps", "5000",
               "--no-progress", "--num-env-runners", "1", cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "done: 5000 steps in" in done.stdout.strip().splitlines()[-1]
    after = json.loads((run_dir / "checkpoint" / "run_state.json").read_text())
    assert (before["timesteps"], after["timesteps"]) == (3000, 5000)
    assert after["iterations"] == before["iterations"] + 2
    log = np.load(run_dir / "eval" / "evaluations.npz")
    assert list(log["timesteps"]) == [1000, 2000, 3000, 4000, 5000]
    assert json.loads((run_dir / "cluster.json").read_text())["local"] is True
    saved = yaml.safe_load((run_dir / "config.yaml").read_text())
    assert saved["total_timesteps"] == 5000 and saved["rllib"]["num_env_runners"] == 1
    no_partial_checkpoints(run_dir)


def parent(pid: int) -> int:
    stat = Path(f"/proc/{pid}/stat").read_text()
    return int(stat.rsplit(")", 1)[1].split()[1])


def env_runner_pids() -> list[int]:
    """The env runners of this module's cluster: processes descended from this one."""
    pids = []
    for proc in Path("/proc").iterdir():
        try:
            if not proc.name.isdigit():
                continue
            if not (proc / "cmdline").read_bytes().startswith(b"ray::SingleAgentEnvRunner"):
                continue
            ancestor = int(proc.name)
            while ancestor > 1 and ancestor != os.getpid():
                ancestor = parent(ancestor)
        except OSError:  # the process ended meanwhile
            continue
        if ancestor == os.getpid():
            pids.append(int(proc.name))
    return pids


def test_a_killed_env_runner_is_replaced_and_the_run_goes_on(cluster, tmp_path):
    run_dir = tmp_path / "killed"
    cmd = [sys.executable, str(ROOT / "train.py"), str(CONFIG), "--run-dir", str(run_dir),
           "--ray-address", cluster.address, "--num-env-runners", "2", "--envs-per-runner", "1",
           "--total-timesteps", "6000", *TINY]  # fmt: skip
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env)  # fmt: skip
    deadline = time.time() + 180
    while not (run_dir / "eval" / "evaluations.npz").is_file() and time.time() < deadline:
        time.sleep(0.2)
    victims = env_runner_pids()
    assert len(victims) == 2, victims
    os.kill(victims[0], signal.SIGKILL)
    stdout, stderr = proc.communicate(timeout=240)
    if proc.returncode == 0:  # RLlib restarted the env runner and sampling went on
        assert stdout.strip().splitlines()[-1].startswith("done: 6000 steps")
    else:  # or it stopped, saying where the last complete checkpoint is
        assert proc.returncode == 2 and "Traceback" not in stderr, stderr
        assert "the last complete checkpoint" in stderr and "--resume" in stderr
    no_partial_checkpoints(run_dir)


def default_sigint() -> None:
    """In a child before exec: SIGINT at its default, even when the tests run as a background
    job of a non-interactive shell (which starts them with SIGINT ignored)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_saves_a_complete_checkpoint(cluster, tmp_path):
    run_dir = tmp_path / "interrupted"
    cmd = [sys.executable, str(ROOT / "train.py"), str(CONFIG), "--run-dir", str(run_dir),
           "--ray-address", cluster.address, "--num-env-runners", "1",
           "--total-timesteps", "100000", *TINY]  # fmt: skip
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env, preexec_fn=default_sigint)  # fmt: skip
    deadline = time.time() + 180
    while not (run_dir / "eval" / "evaluations.npz").is_file() and time.time() < deadline:
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr
    assert stdout.strip().splitlines()[-1].startswith("interrupted, saved: ")
    steps = int(stdout.split("interrupted, saved: ", 1)[1].split(" steps", 1)[0])
    state = json.loads((run_dir / "checkpoint" / "run_state.json").read_text())
    assert state["timesteps"] == steps >= 1000
    no_partial_checkpoints(run_dir)


def test_a_client_without_the_token_is_refused(cluster, tmp_path):
    home = tmp_path / "home"
    home.mkdir()
    wrong = tmp_path / "wrong_token"
    wrong.write_text(secrets.token_hex(32))
    args = ("train.py", str(CONFIG), "--run-dir", str(tmp_path / "run"), "--ray-address",
            cluster.address, "--total-timesteps", "1000", *TINY)  # fmt: skip
    no_token = {k: v for k, v in os.environ.items() if not k.startswith("RAY_AUTH_TOKEN")}
    for env in ({"RAY_AUTH_TOKEN_PATH": str(wrong)}, {"HOME": str(home)}):
        full = {**no_token, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT), **env}
        done = subprocess.run([sys.executable, *(str(ROOT / a) if a == "train.py" else a
                                                for a in args)],
                              cwd=tmp_path, capture_output=True, text=True, timeout=120,
                              env=full)  # fmt: skip
        line = one_line(done)
        assert f"cannot connect to the Ray cluster at {cluster.address}" in line
        assert "token" in line.lower()
        assert not (tmp_path / "run" / "checkpoint").exists()


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "config.yaml"
    path.write_text(text)
    return path


BAD = [
    (
        lambda p: [str(write(p, "backend: rllib\nrllib: {learning_rate: 0.1}\n"))],
        "unknown config key 'rllib.learning_rate'; valid keys (PPOConfig): ",
    ),
    (lambda p: [str(CONFIG), "--set", "rllib.lambda=0.9"], "unknown config key 'rllib.lambda'"),
    (
        lambda p: [str(ROOT / "configs" / "swimmer_cpg.yaml"), "--set", "backend=rllib"],
        "backend rllib takes its PPO settings from an rllib section",
    ),
    (lambda p: [str(CONFIG), "--set", "rllib.lr=fast"], "rllib.lr must be a number, got 'fast'"),
    (
        lambda p: [str(CONFIG), "--ray-address", "127.0.0.1:9"],
        "--ray-address: no Ray cluster answers at 127.0.0.1:9",
    ),
    (lambda p: [str(CONFIG), "--ray-address", "headnode"], "--ray-address must be host:port"),
    (
        lambda p: [str(ROOT / "configs" / "swimmer_cpg.yaml"), "--num-env-runners", "2"],
        "--num-env-runners goes with backend rllib, the config's backend is 'sb3'",
    ),
]


@pytest.mark.parametrize("args, message", BAD)
def test_bad_rllib_input_gives_one_clear_line(args, message, tmp_path):
    done = run("train.py", *args(tmp_path), "--run-dir", str(tmp_path / "run"), cwd=tmp_path)
    assert message in one_line(done), done.stderr
    assert not (tmp_path / "run").exists()
