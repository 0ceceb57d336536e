"""Every SB3 and sb3-contrib algorithm through train.py with PPO's guarantees: config sections
checked against each class, pickle-free snapshots with the replay buffer, exact resume
(in-process and after SIGKILL through the CLI), SIGTERM, damaged saves, the NaN guard, the
native vector env, and the evaluation tools on the result."""

from __future__ import annotations

import io
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from agents.config import ConfigError, load_config
from agents.rundir import read_snapshot
from tests.agents.test_faults import checkpoints, env, popen, run, wait_for

ROOT = Path(__file__).resolve().parents[2]
SWIMMER = ROOT / "configs" / "swimmer_cpg.yaml"
EVAL_FREQ, CHECKPOINT_FREQ = 200, 400


def tiny(algo: str, n_envs: int = 1) -> list[str]:
    """Overrides of the Swimmer's PPO config that make it a tiny run of ``algo``."""
    common = [
        "ppo={}", f"algo={algo}", f"n_envs={n_envs}", f"eval.freq={EVAL_FREQ}",
        "eval.episodes=1", f"checkpoint_freq={CHECKPOINT_FREQ}",
        "env_kwargs.max_episode_steps=100",
    ]  # fmt: skip
    if algo == "recurrent_ppo":
        return [*common, "recurrent_ppo.n_steps=50", "recurrent_ppo.batch_size=50",
                "recurrent_ppo.policy_kwargs={lstm_hidden_size: 16, net_arch: [32]}"]  # fmt: skip
    section = [f"{algo}.learning_starts=100", f"{algo}.batch_size=64"]
    arch = "{pi: [32, 32], qf: [64, 64]}" if algo == "crossq" else "[32, 32]"
    section.append(f"{algo}.policy_kwargs={{net_arch: {arch}}}")
    if algo == "td3":
        section.append("td3.action_noise={sigma: 0.1}")
    return [*common, *section]


def cli_args(algo: str, *more: str) -> list[str]:
    out = ["--no-progress"]
    for item in [*tiny(algo), *more]:
        out += ["--set", item]
    return out


def final_state(run_dir: Path, place: str = "model") -> dict[str, np.ndarray]:
    """Parameters, every optimizer's state, learned tensors, replay buffer, evaluations."""
    _, files = read_snapshot(run_dir / place)
    out = {f"policy.{k}": v.numpy() for k, v in _torch(files["policy.pt"]).items()}
    optimizers = _torch(files["optimizer.pt"])
    if "state" in optimizers:  # PPO's layout: one optimizer
        optimizers = {"optimizer": optimizers}
    for name, state in optimizers.items():
        if name == "tensors":
            out.update({f"tensor.{k}": v.numpy() for k, v in state.items()})
            continue
        for i, slots in state["state"].items():
            out.update({f"{name}.{i}.{k}": np.asarray(v) for k, v in slots.items()})
    if "replay.npz" in files:
        with np.load(io.BytesIO(files["replay.npz"])) as replay:
            out.update({f"replay.{k}": replay[k] for k in replay.files})
    with np.load(run_dir / "eval" / "evaluations.npz") as log:
        out.update({f"eval.{k}": log[k] for k in log.files})
    return out


def _torch(data: bytes):
    return torch.load(io.BytesIO(data), weights_only=True)


def assert_same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys(), set(a) ^ set(b)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


# ---------------------------------------------------------------------------- config
def config_error(*overrides: str) -> str:
    with pytest.raises(ConfigError) as err:
        load_config(SWIMMER, list(overrides))
    return str(err.value)


def test_another_algorithms_section_is_refused_naming_both():
    message = config_error("algo=sac")  # the Swimmer config's ppo section is still there
    assert "has a ppo section but algo sac" in message and "sac section" in message
    message = config_error("sac.learning_rate=1e-3")  # algo ppo, a sac section
    assert "has a sac section but algo ppo" in message


def test_a_key_of_another_algorithm_names_where_it_belongs():
    message = config_error("ppo={}", "algo=sac", "sac.n_epochs=3")
    assert message.startswith("unknown config key 'sac.n_epochs' (n_epochs is a setting of ppo")
    assert "valid keys: learning_rate, buffer_size" in message


@pytest.mark.parametrize(
    ("override", "expected"),
    [
        ("sac.gamma=1.5", "sac.gamma must be in (0, 1], got 1.5"),
        ("sac.tau=0", "sac.tau must be in (0, 1], got 0"),
        ("sac.buffer_size=0", "sac.buffer_size must be >= 1"),
        ("sac.learning_rate=nan", "sac.learning_rate must be > 0 and finite, got nan"),
        ("sac.train_freq=[2, days]", "sac.train_freq must be an integer >= 1 or [n, step|episode]"),
        ("sac.gradient_steps=-2", "sac.gradient_steps must be an integer >= 0, or -1"),
        ("sac.ent_coef=autox", "sac.ent_coef must be a number > 0, 'auto' or 'auto_<initial>'"),
        ("sac.ent_coef=0", "sac.ent_coef must be a number > 0"),
        ("sac.action_noise=0.1", "sac.action_noise must be a mapping {sigma: <std>}"),
        ("sac.action_noise={sigma: -1}", "sac.action_noise.sigma must be a number > 0, got -1"),
        ("sac.policy_kwargs={activation_fn: swish}", "sac.policy_kwargs.activation_fn must be"),
    ],
)
def test_off_policy_numbers_out_of_range_are_refused(override, expected):
    assert expected in config_error("ppo={}", "algo=sac", override)


def test_valid_off_policy_settings_resolve():
    config = load_config(SWIMMER, [*tiny("sac"), "sac.train_freq=[2, episode]",
                                   "sac.ent_coef=auto_0.2", "sac.gradient_steps=-1"])  # fmt: skip
    assert config["algo"] == "sac" and config["sac"]["train_freq"] == [2, "episode"]
    for algo in ("td3", "tqc", "crossq", "recurrent_ppo"):
        assert load_config(SWIMMER, tiny(algo))["algo"] == algo


def test_schedules_and_backends_that_do_not_fit_the_algorithm_are_refused():
    schedule = "log_std_schedule={start: -1, end: -2, steps: 10}"
    assert "algo sac learns its noise" in config_error(*tiny("sac"), schedule)
    assert "backend rllib trains PPO only" in config_error(*tiny("sac"), "backend=rllib")


def test_ppo_configs_resolve_as_before():
    """Today's configs pick PPO, and their learning hash leaves the new keys out."""
    from benchmarks.studies import config_sha

    config = load_config(SWIMMER)
    assert config["algo"] == "ppo" and config["buffer_in_snapshots"] is True
    stripped = {k: v for k, v in config.items() if k not in ("sac", "td3", "tqc", "crossq")}
    assert config_sha(stripped) == config_sha(config)
    assert config_sha(load_config(SWIMMER, tiny("sac"))) != config_sha(config)


def test_the_cli_refuses_a_wrong_key_in_one_line(tmp_path):
    done = run("train.py", str(SWIMMER), "--run-dir", str(tmp_path / "r"), "--set", "ppo={}",
               "--set", "algo=sac", "--set", "sac.n_epochs=3", cwd=tmp_path)  # fmt: skip
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "sac.n_epochs" in lines[0], done.stderr
    assert not (tmp_path / "r").exists()


# ---------------------------------------------------------------------------- exact resume
@pytest.mark.slow
@pytest.mark.parametrize("algo", ["sac", "crossq", "td3", "tqc", "recurrent_ppo"])
def test_stopped_and_resumed_equals_never_stopped(algo, tmp_path):
    """Parameters, optimizers, entropy coefficient, replay buffer and evaluations bit for bit
    (VecNormalize and two envs on, so that the last unnormalised observation matters)."""
    from agents.sb3.training import resume_run, start_run

    extra = ["n_envs=2", "normalize=true"]
    total = 800

    def config(steps: int) -> dict:
        return load_config(SWIMMER, [*tiny(algo), *extra, f"total_timesteps={steps}"])

    start_run(config(total), tmp_path / "straight", progress_bar=False)
    start_run(config(total // 2), tmp_path / "split", progress_bar=False)
    resume_run(tmp_path / "split", total_timesteps=total, progress_bar=False)
    straight, split = final_state(tmp_path / "straight"), final_state(tmp_path / "split")
    if algo != "recurrent_ppo":
        assert "replay.observations" in split and len(split["replay.observations"]) == total // 2
        assert "tensor.log_ent_coef" in split or algo == "td3"
    assert split["eval.timesteps"].tolist() == list(range(EVAL_FREQ, total + 1, EVAL_FREQ))
    assert_same(straight, split)


@pytest.mark.slow
def test_without_the_buffer_resume_says_so_refills_and_differs(tmp_path, capsys):
    from agents.sb3.training import resume_run, start_run

    def config(steps: int, *more: str) -> dict:
        return load_config(SWIMMER, [*tiny("sac"), f"total_timesteps={steps}", *more])

    start_run(config(600), tmp_path / "straight", progress_bar=False)
    start_run(config(300, "buffer_in_snapshots=false"), tmp_path / "split", progress_bar=False)
    assert "replay.npz" not in read_snapshot(tmp_path / "split" / "model")[1]
    summary = resume_run(tmp_path / "split", total_timesteps=600, progress_bar=False)
    err = capsys.readouterr().err
    assert "resume is not exact: the snapshot holds no replay buffer (buffer_in_snapshots: " \
           "false); the policy refills it for 100 steps" in err  # fmt: skip
    assert summary["timesteps"] == 600
    straight, split = final_state(tmp_path / "straight"), final_state(tmp_path / "split")
    assert not np.array_equal(straight["policy.actor.mu.weight"], split["policy.actor.mu.weight"])


@pytest.mark.slow
def test_the_manifest_states_the_buffer_size(tmp_path):
    from agents.sb3.training import start_run

    config = load_config(SWIMMER, [*tiny("sac"), "total_timesteps=300"])
    start_run(config, tmp_path / "run", progress_bar=False)
    snapshot, files = read_snapshot(tmp_path / "run" / "model")
    assert snapshot.manifest["replay_bytes"] == len(files["replay.npz"]) > 300 * 8


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["sac", "crossq"])
def test_sigkill_then_resume_through_the_cli_equals_never_stopped(algo, tmp_path):
    total, every = "600", "checkpoint_freq=200"
    straight = run("train.py", str(SWIMMER), "--run-dir", str(tmp_path / "straight"),
                   *cli_args(algo, every), "--total-timesteps", total, cwd=tmp_path)  # fmt: skip
    assert straight.returncode == 0, straight.stderr
    run_dir = tmp_path / "killed"
    proc = popen(str(SWIMMER), "--run-dir", str(run_dir), *cli_args(algo, every),
                 "--total-timesteps", total, cwd=tmp_path)  # fmt: skip
    wait_for(lambda: len(checkpoints(run_dir)) >= 2)
    time.sleep(0.3)
    proc.send_signal(signal.SIGKILL)
    proc.communicate()
    assert not (run_dir / "model").exists()
    done = run("train.py", "--resume", str(run_dir), "--no-progress", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "resuming from checkpoints/step_" in done.stderr and "not exact" not in done.stderr
    assert_same(final_state(tmp_path / "straight"), final_state(run_dir))
    # only the newest checkpoint keeps a replay buffer (older ones keep their policy)
    *older, newest = checkpoints(run_dir)
    assert "replay.npz" in read_snapshot(newest)[1] and older
    assert all("replay.npz" not in read_snapshot(c)[1] for c in older)
    assert all(not (c / "replay.npz").exists() for c in older)


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["sac", "crossq"])
def test_sigterm_saves_the_next_rollout_start_and_resumes(algo, tmp_path):
    run_dir = tmp_path / "run"
    proc = popen(str(SWIMMER), "--run-dir", str(run_dir), *cli_args(algo),
                 "--total-timesteps", "10000000", cwd=tmp_path)  # fmt: skip
    wait_for(lambda: checkpoints(run_dir))
    time.sleep(0.5)
    proc.terminate()
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 143, stderr
    assert "Traceback" not in stderr
    assert stdout.strip().splitlines()[-1].startswith("interrupted, saved: ")
    saved = json.loads((run_dir / "model" / "state.json").read_text())["num_timesteps"]
    snapshot, files = read_snapshot(run_dir / "model")
    with np.load(io.BytesIO(files["replay.npz"])) as replay:
        assert len(replay["observations"]) == saved  # every transition up to the save
    done = run("train.py", "--resume", str(run_dir), "--total-timesteps", str(saved + 200),
               "--no-progress", cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0 and "not exact" not in done.stderr, done.stderr
    evaluations = np.load(run_dir / "eval" / "evaluations.npz")["timesteps"]
    assert list(evaluations) == list(range(EVAL_FREQ, saved + 201, EVAL_FREQ))


@pytest.mark.slow
def test_sigkill_inside_the_buffer_save_keeps_the_previous_snapshot(tmp_path):
    from tests.agents.test_faults import check_run_directory

    run_dir = tmp_path / "run"
    first = run("train.py", str(SWIMMER), "--run-dir", str(run_dir), *cli_args("sac"),
                "--total-timesteps", "200", cwd=tmp_path)  # fmt: skip
    assert first.returncode == 0, first.stderr
    mark = tmp_path / "mark"
    proc = popen("--resume", str(run_dir), "--total-timesteps", "400", "--no-progress",
                 cwd=tmp_path, faulty=True, FAULT="/replay.npz", FAULT_MARK=str(mark))  # fmt: skip
    wait_for(mark.exists)
    proc.kill()
    proc.communicate()
    assert check_run_directory(run_dir) >= 200
    done = run("train.py", "--resume", str(run_dir), "--total-timesteps", "400",
               "--no-progress", cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0 and "not exact" not in done.stderr, done.stderr
    assert not list(run_dir.rglob(".*tmp-*"))


# ---------------------------------------------------------------------------- the rest
@pytest.mark.slow
def test_a_diverged_update_keeps_the_last_good_model(tmp_path):
    from agents.sb3.callbacks import RunKeeper, boundary_of
    from agents.sb3.envs import make_training_env
    from agents.sb3.model import make_model

    config = load_config(SWIMMER, tiny("crossq"))
    venv = make_training_env(config)
    model = make_model(config, venv)
    keeper = RunKeeper(config, tmp_path, boundary_of(model, replay=True))
    keeper.init_callback(model)
    with torch.no_grad():
        model.critic.parameters().__next__()[0] = float("nan")
    keeper._on_rollout_start()
    assert keeper.diverged_at == 0 and not keeper._on_step()
    venv.close()


@pytest.mark.slow
def test_the_native_vector_env_resumes_exactly(tmp_path):
    """CrossQ on the Go1's foot-space prior in cpg-env's batched vector env."""
    from agents.sb3.training import resume_run, start_run

    def config(steps: int) -> dict:
        return load_config(ROOT / "configs" / "go1_prior_cpg.yaml", [
            "ppo={}", "algo=crossq", "n_envs=4", "crossq.learning_starts=64",
            "crossq.batch_size=32", "crossq.policy_kwargs={net_arch: [32, 32]}",
            "eval.freq=128", "eval.episodes=1", "checkpoint_freq=256",
            "env_kwargs.max_episode_steps=50", f"total_timesteps={steps}",
        ])  # fmt: skip

    assert config(8)["vec_env"] == "batched"
    start_run(config(256), tmp_path / "straight", progress_bar=False)
    start_run(config(128), tmp_path / "split", progress_bar=False)
    resume_run(tmp_path / "split", total_timesteps=256, progress_bar=False)
    assert_same(final_state(tmp_path / "straight"), final_state(tmp_path / "split"))


@pytest.mark.slow
def test_evaluate_plot_video_and_perturb_on_an_off_policy_run(tmp_path):
    run_dir = tmp_path / "run"
    args = [a for a in cli_args("sac") if a != "--no-progress"]
    done = run("train.py", str(SWIMMER), "--run-dir", str(run_dir), *args,
               "--progress-every", "0", "--total-timesteps", "300", cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    progress = [line for line in done.stdout.splitlines() if line.startswith("progress: ")]
    assert progress and "/300 steps" in progress[-1] and "steps/s" in progress[-1]
    assert any("last evaluation" in line for line in progress)
    assert (run_dir / "tb" / "SAC_1").is_dir()
    done = run("-m", "agents.evaluate", str(run_dir), "--episodes", "1", "--json",
               str(tmp_path / "e.json"), "--plot", str(tmp_path / "p.png"), "--video",
               str(tmp_path / "v.mp4"), "--video-frames", "10", cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "using model/ (300 steps)" in done.stderr
    assert (tmp_path / "p.png").stat().st_size > 0 and (tmp_path / "v.mp4").stat().st_size > 0
    first = json.loads((tmp_path / "e.json").read_text())["mean_return"]
    again = run("-m", "agents.evaluate", str(run_dir), "--episodes", "1", "--perturb",
                "payload", cwd=tmp_path)  # fmt: skip
    assert again.returncode == 0, again.stderr
    assert np.isfinite(first)


@pytest.mark.slow
def test_a_recurrent_policy_starts_every_episode_afresh(tmp_path):
    """Its LSTM state carries from step to step but not across episodes: two evaluations
    of the same seeds give the same returns, episode by episode."""
    from agents.backends import load_agent
    from agents.episodes import evaluate
    from agents.sb3.training import start_run

    config = load_config(SWIMMER, [*tiny("recurrent_ppo"), "total_timesteps=100"])
    start_run(config, tmp_path / "run", progress_bar=False)
    agent = load_agent(tmp_path / "run")
    first = evaluate(agent, episodes=2, seed=5)
    second = evaluate(agent, episodes=2, seed=5)
    returns = [[e["return"] for e in result["episodes"]] for result in (first, second)]
    assert returns[0] == returns[1]
    obs = np.zeros(agent.model.observation_space.shape)
    agent.reset()
    a = agent.act(obs)
    assert agent._state is not None  # carried to the next step
    agent.reset()
    np.testing.assert_array_equal(agent.act(obs), a)


def test_subprocess_train_imports_contrib_only_when_asked():
    """A PPO config resolves without importing sb3-contrib (its section checks import it)."""
    code = ("import sys; from agents.config import load_config; "
            f"load_config({str(SWIMMER)!r}); print('sb3_contrib' in sys.modules)")  # fmt: skip
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=env(), timeout=60, cwd=ROOT)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "False"


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["sac", "td3", "tqc", "crossq"])
def test_an_off_policy_actor_exports_and_acts_as_the_run(algo, tmp_path):
    """The ONNX actor (tanh of the Gaussian's mean, or TD3's tanh output, unscaled into the
    bounds; CrossQ's batch renormalisation folded into its Linear layers; VecNormalize
    folded in) gives the trained agent's actions over an episode."""
    from agents.backends import load_agent
    from agents.sb3.training import start_run
    from tests.agents.test_export import worst_action_gap

    config = load_config(SWIMMER, [*tiny(algo), "normalize=true", "total_timesteps=300"])
    start_run(config, tmp_path / "run", progress_bar=False)
    done = run("-m", "agents.export", str(tmp_path / "run"), "--out", str(tmp_path / "out"),
               cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    agent = load_agent(tmp_path / "run")
    if algo == "crossq":  # the renorm statistics moved away from (0, 1) while training
        renorm = agent.model.policy.actor.latent_pi[0]
        assert float(renorm.ra_var.sub(1).abs().max()) > 1e-3
    assert worst_action_gap(agent, tmp_path / "out", steps=100) <= 1e-5


@pytest.mark.slow
def test_export_refuses_a_recurrent_policy_in_one_line(tmp_path):
    from agents.sb3.training import start_run

    config = load_config(SWIMMER, [*tiny("recurrent_ppo"), "total_timesteps=50"])
    start_run(config, tmp_path / "run", progress_bar=False)
    done = run("-m", "agents.export", str(tmp_path / "run"), "--out", str(tmp_path / "x"),
               cwd=tmp_path)  # fmt: skip
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "recurrent policies (an LSTM) do not export" in lines[0]
    assert not (tmp_path / "x" / "policy.onnx").exists()


@pytest.mark.slow
def test_an_older_checkpoint_without_its_buffer_resumes_and_says_why(tmp_path, capsys):
    import shutil

    from agents.sb3.training import resume_run, start_run

    config = load_config(SWIMMER, [*tiny("sac"), "checkpoint_freq=200", "total_timesteps=600"])
    start_run(config, tmp_path / "run", progress_bar=False)
    *older, newest = checkpoints(tmp_path / "run")
    shutil.rmtree(tmp_path / "run" / "model")
    shutil.rmtree(newest)
    summary = resume_run(tmp_path / "run", total_timesteps=600, progress_bar=False)
    err = capsys.readouterr().err
    assert f"resuming from checkpoints/{older[-1].name}/" in err
    assert "holds no replay buffer (an older checkpoint: its buffer went when a newer one" in err
    assert summary["timesteps"] == 600
