"""train.py and agents.evaluate end to end, through the real CLIs in subprocesses, tiny budgets."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
ALL_CONFIGS = sorted((ROOT / "configs").glob("*.yaml"))
# The SB3 configs; those of backend rllib are tested in tests/agents/test_rllib.py.
CONFIGS = [c for c in ALL_CONFIGS if yaml.safe_load(c.read_text()).get("backend") != "rllib"]
TINY = [
    "--total-timesteps", "256",
    "--set", "ppo.n_steps=64",
    "--set", "ppo.batch_size=64",
    "--set", "eval.freq=128",
    "--set", "eval.episodes=1",
    "--set", "checkpoint_freq=128",
]  # fmt: skip


def run(*args: str, cwd: Path, timeout: float = 60, **kwargs) -> subprocess.CompletedProcess:
    """``python ARGS`` in ``cwd`` (a temporary folder, so that nothing a run writes, such as
    MuJoCo's log, lands in the repository); ``train.py`` is the repository's script."""
    args = tuple(str(ROOT / "train.py") if a == "train.py" else a for a in args)
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        **kwargs,
    )


def train(config: Path, run_dir: Path, *extra: str) -> subprocess.CompletedProcess:
    done = run("train.py", str(config), "--run-dir", str(run_dir), *TINY, *extra,
               cwd=run_dir.parent)  # fmt: skip
    assert done.returncode == 0, done.stderr
    return done


@pytest.fixture(autouse=True)
def nothing_lands_in_the_repository_root():
    before = set(ROOT.iterdir())
    yield
    assert set(ROOT.iterdir()) <= before | {ROOT / ".pytest_cache"}


@pytest.fixture(scope="module")
def swimmer_training(tmp_path_factory) -> tuple[Path, subprocess.CompletedProcess]:
    # 200 asked, 4 envs x 64 steps per rollout: PPO trains 256.
    run_dir = tmp_path_factory.mktemp("runs") / "swimmer"
    done = train(ROOT / "configs" / "swimmer_cpg.yaml", run_dir, "--no-progress",
                 "--total-timesteps", "200")  # fmt: skip
    return run_dir, done


@pytest.fixture(scope="module")
def swimmer_run(swimmer_training) -> Path:
    return swimmer_training[0]


def test_there_is_a_config_per_robot_and_twin():
    from cpg_env.robots import ROBOTS

    names = {c.stem for c in CONFIGS}
    for robot in ROBOTS.values():
        assert {f"{robot.key}_cpg", f"{robot.key}_raw"} <= names
        for arm, env_id in (("cpg", robot.env_id), ("raw", robot.raw_env_id)):
            config = yaml.safe_load((ROOT / "configs" / f"{robot.key}_{arm}.yaml").read_text())
            assert config["env_id"] == env_id


@pytest.mark.slow
@pytest.mark.parametrize("config", CONFIGS, ids=[c.stem for c in CONFIGS])
def test_each_config_trains_and_fills_its_run_directory(config, tmp_path):
    run_dir = tmp_path / "run"
    algo = yaml.safe_load(config.read_text()).get("algo", "ppo")
    off_policy = algo not in ("ppo", "recurrent_ppo")
    # 4 envs: 16 envs of 64 steps are 1024 steps, 8 evaluations of 1000-step Go1 episodes
    if off_policy:  # no PPO settings: a short warm-up and small batches instead
        args = ["--total-timesteps", "256", "--set", "eval.freq=128", "--set", "eval.episodes=1",
                "--set", "checkpoint_freq=128", "--set", f"{algo}.learning_starts=64",
                "--set", f"{algo}.batch_size=32"]  # fmt: skip
        done = run("train.py", str(config), "--run-dir", str(run_dir), *args, "--set",
                   "n_envs=4", cwd=run_dir.parent)  # fmt: skip
        assert done.returncode == 0, done.stderr
    else:
        done = train(config, run_dir, "--set", "n_envs=4")
    saved = yaml.safe_load((run_dir / "config.yaml").read_text())
    steps = 256 if off_policy else max(256, 64 * saved["n_envs"])  # PPO: rollouts of 64 x n_envs
    assert f"done: {steps} steps" in done.stdout.splitlines()[-1]
    assert saved["total_timesteps"] == 256 and saved["algo"] == algo
    assert off_policy or saved["ppo"]["n_steps"] == 64
    assert {"python", "cpu", "gymnasium", "mujoco", "stable-baselines3", "torch"} <= set(
        saved["versions"]
    )
    for name in ("model/manifest.json", "best_model/manifest.json", "eval/evaluations.npz"):
        assert (run_dir / name).is_file(), name
    for snapshot in ("model", "best_model", f"checkpoints/step_{steps:09d}"):
        files = {"policy.pt", "optimizer.pt", "state.json", "manifest.json"}
        files |= {"vecnormalize.npz"} if saved["normalize"] else set()
        # a rollout's start, for an exact resume; the best model is for evaluation only
        files |= {"rollout.npz"} if snapshot != "best_model" else set()
        files |= {"replay.npz"} if off_policy and snapshot != "best_model" else set()
        assert {p.name for p in (run_dir / snapshot).iterdir()} == files, snapshot
    assert not list(run_dir.rglob("*.zip")) and not list(run_dir.rglob("*.pkl"))
    assert list((run_dir / "monitor").glob("*.monitor.csv"))
    assert list((run_dir / "tb").rglob("events.out.tfevents.*"))


@pytest.mark.slow
def test_summary_says_why_ppo_trained_more_steps_than_asked(swimmer_training):
    run_dir, done = swimmer_training
    last = done.stdout.strip().splitlines()[-1]
    assert last.startswith(
        "done: 256 steps (PPO trains whole rollouts of n_steps x n_envs = 256; asked for 200) in "
    ), last
    assert yaml.safe_load((run_dir / "config.yaml").read_text())["total_timesteps"] == 200


@pytest.mark.slow
def test_evaluate_writes_json_and_is_repeatable(swimmer_run, tmp_path):
    outs = []
    for k in range(2):
        path = tmp_path / f"eval{k}.json"
        done = run("-m", "agents.evaluate", str(swimmer_run), "--episodes", "2", "--seed", "3",
                   "--json", str(path), cwd=tmp_path)  # fmt: skip
        assert done.returncode == 0, done.stderr
        assert "mean" in done.stdout and "Sm" in done.stdout and "CoT" in done.stdout
        outs.append(json.loads(path.read_text()))
    assert outs[0] == outs[1]
    result = outs[0]
    assert len(result["episodes"]) == 2
    returns = [e["return"] for e in result["episodes"]]
    assert result["mean_return"] == pytest.approx(np.mean(returns))
    assert result["std_return"] == pytest.approx(np.std(returns))
    for key in ("length", "forward_speed", "command_change", "command_jerk", "max_command_jump",
                "smoothness_sm", "cost_of_transport"):  # fmt: skip
        per_episode = [e[key] for e in result["episodes"]]
        assert result[f"mean_{key}"] == pytest.approx(np.mean(per_episode)), key
    for episode in result["episodes"]:
        assert episode["max_command_jump"] >= episode["command_change"] > 0
        assert episode["smoothness_sm"] > 0
        # a swimmer that swam forward at a positive speed has a finite, positive cost
        assert (episode["distance"] > 0) == np.isfinite(episode["cost_of_transport"])


@pytest.mark.slow
def test_evaluate_best_stochastic_plot_and_short_video(swimmer_run, tmp_path):
    import imageio.v2 as imageio

    plot, video = tmp_path / "episode.png", tmp_path / "episode.mp4"
    done = run("-m", "agents.evaluate", str(swimmer_run), "--episodes", "1", "--best",
               "--stochastic", "--plot", str(plot), "--video", str(video), "--video-frames", "4",
               cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert plot.stat().st_size > 10_000
    assert imageio.mimread(video).__len__() == 4
    assert "rendering video" in done.stderr  # the progress bar


@pytest.mark.slow
def test_video_uses_the_tracking_camera_by_default(tmp_path):
    import imageio.v2 as imageio

    frames = {}
    for camera in ("track", None):
        video = tmp_path / f"{camera}.mp4"
        chosen = () if camera is None else ("--camera", camera)
        done = run("-m", "agents.evaluate", "--open-loop", "cpg_env/Swimmer-v0", "--episodes",
                   "1", "--video", str(video), "--video-frames", "3", *chosen,
                   cwd=tmp_path)  # fmt: skip
        assert done.returncode == 0, done.stderr
        frames[camera] = imageio.mimread(video)
        assert len(frames[camera]) == 3
    # the default is the tracking camera: the same pictures as asking for it by name
    np.testing.assert_array_equal(frames[None][2], frames["track"][2])


@pytest.mark.slow
def test_a_log_shows_progress_lines_and_the_threads_are_recorded(tmp_path):
    # stdout is a pipe here, as in a batch job's log: no bar, a line after every rollout
    run_dir = tmp_path / "run"
    done = train(ROOT / "configs" / "swimmer_cpg.yaml", run_dir, "--progress-every", "0",
                 "--torch-threads", "2")  # fmt: skip
    lines = [x for x in done.stdout.splitlines() if x.startswith("progress: ")]
    assert lines[0].startswith("progress: 256/256 steps (100 %), ")
    assert "steps/s, last evaluation " in lines[0]
    assert "\r" not in done.stdout + done.stderr  # no bar redrawn into the log
    assert yaml.safe_load((run_dir / "config.yaml").read_text())["torch_threads"] == 2
    done = run("train.py", "--resume", str(run_dir), "--total-timesteps", "512",
               "--torch-threads", "1", "--progress-every", "0", cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "progress: 512/512 steps (100 %)" in done.stdout
    assert yaml.safe_load((run_dir / "config.yaml").read_text())["torch_threads"] == 1


def test_removing_a_key_gives_the_config_without_it(tmp_path):
    from agents.config import load_config

    plain = write(tmp_path, "env_kwargs: {mu: 5.0}\nppo: {n_steps: 64, batch_size: 64}\n")
    stated = tmp_path / "stated.yaml"
    stated.write_text("env_kwargs: {mu: 5.0, mode: position, kp: 200}\nppo: {n_steps: 64}\n")
    removed = load_config(stated, ["~env_kwargs.mode", "~env_kwargs.kp", "ppo.batch_size=64"])
    assert removed == load_config(plain)
    assert "kp" not in removed["env_kwargs"] and removed["env_kwargs"]["mu"] == 5.0


@pytest.mark.slow
def test_resume_continues_the_same_run(tmp_path):
    run_dir = tmp_path / "run"
    train(ROOT / "configs" / "swimmer_raw.yaml", run_dir, "--no-progress")
    first = np.load(run_dir / "model" / "vecnormalize.npz")
    done = run("train.py", "--resume", str(run_dir), "--total-timesteps", "512", "--no-progress",
               cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "done: 512 steps in" in done.stdout
    assert json.loads((run_dir / "model" / "state.json").read_text())["num_timesteps"] == 512
    assert "resuming from model/ at 256 steps" in done.stderr
    second = np.load(run_dir / "model" / "vecnormalize.npz")
    # continued, not restarted: 256 more steps, and no new reset (the episodes go on)
    assert second["obs_count"] == pytest.approx(first["obs_count"] + 256)
    evaluations = np.load(run_dir / "eval" / "evaluations.npz")["timesteps"]
    assert list(evaluations) == [128, 256, 384, 512]


def log_std(run_dir: Path) -> np.ndarray:
    from agents.backends import load_agent

    return load_agent(run_dir).model.policy.log_std.detach().numpy()


@pytest.mark.slow  # trains through the CLI
def test_log_std_schedule_sets_the_noise_and_a_resumed_run_continues_it(tmp_path):

    # 4 envs x 64 steps per rollout: rollouts start at 0 and 256 steps, then 512 on resume.
    # Linear from -0.5 to -2.5 over 512 steps, -1.5 at 256; a learned log std would have moved.
    run_dir = tmp_path / "run"
    schedule = "log_std_schedule={start: -0.5, end: -2.5, steps: 512}"
    train(ROOT / "configs" / "swimmer_raw.yaml", run_dir, "--no-progress",
          "--total-timesteps", "512", "--set", schedule)  # fmt: skip
    assert log_std(run_dir).shape == (2,) and np.all(log_std(run_dir) == np.float32(-1.5))
    done = run("train.py", "--resume", str(run_dir), "--total-timesteps", "768", "--no-progress",
               cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert np.all(log_std(run_dir) == np.float32(-2.5))  # the schedule's end, held after it


@pytest.mark.slow  # trains through the CLI
def test_without_a_schedule_the_log_std_is_learned(tmp_path):
    run_dir = tmp_path / "run"
    train(ROOT / "configs" / "swimmer_raw.yaml", run_dir, "--no-progress")
    assert np.all(log_std(run_dir) != 0.0)  # SB3's initial value, moved by the updates


@pytest.mark.slow
def test_reloaded_agent_acts_as_the_trained_one(tmp_path):
    from agents.backends import load_agent
    from agents.config import apply_overrides, load_config
    from agents.sb3 import checkpoint
    from agents.sb3.envs import make_training_env
    from agents.sb3.model import make_model

    config = load_config(ROOT / "configs" / "swimmer_cpg.yaml")
    apply_overrides(config, ["ppo.n_steps=64", "ppo.batch_size=64", "n_envs=2"])
    venv = make_training_env(config)
    model = make_model(config, venv)
    model.learn(256)
    tmp_path.joinpath("config.yaml").write_text(yaml.safe_dump(config))
    checkpoint.save(model, tmp_path / "model")
    agent = load_agent(tmp_path)
    obs = np.random.default_rng(0).normal(size=(20, 20)) * 3
    expected, _ = model.predict(venv.normalize_obs(obs), deterministic=True)
    np.testing.assert_array_equal(agent.act(obs), expected)
    assert not np.array_equal(agent.act(obs), model.predict(obs, deterministic=True)[0])


@pytest.mark.slow  # the real script in a subprocess
def test_open_loop_baseline_scores_like_a_hand_set_oscillator(tmp_path):
    path = tmp_path / "open_loop.json"
    done = run("-m", "agents.evaluate", "--open-loop", "cpg_env/Swimmer-v0", "--episodes", "1",
               "--json", str(path), cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    result = json.loads(path.read_text())
    assert result["mean_return"] > 330


@pytest.mark.slow  # the real script in a subprocess
def test_open_loop_takes_params(tmp_path):
    path = tmp_path / "open_loop.json"
    params = "{amplitude: 0.0, frequency: 0.5, phase_shift: 0.0, offset: 0.0}"
    done = run("-m", "agents.evaluate", "--open-loop", "cpg_env/Swimmer-v0", "--params", params,
               "--episodes", "1", "--json", str(path), cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert json.loads(path.read_text())["mean_return"] < 50  # no amplitude, hardly any swimming


@pytest.mark.slow
def test_ctrl_c_saves_model_and_statistics(tmp_path):
    run_dir = tmp_path / "run"
    cmd = [sys.executable, str(ROOT / "train.py"), str(ROOT / "configs" / "swimmer_cpg.yaml"),
           "--run-dir", str(run_dir), "--no-progress", "--total-timesteps", "1000000"]  # fmt: skip
    proc = subprocess.Popen(
        cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=default_sigint,
    )  # fmt: skip
    deadline = time.time() + 120
    while not list((run_dir / "tb").glob("PPO_*")) and time.time() < deadline:
        time.sleep(0.2)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr
    assert stdout.strip().splitlines()[-1].startswith("interrupted, saved:")
    assert (run_dir / "model" / "manifest.json").is_file()
    assert (run_dir / "model" / "vecnormalize.npz").is_file()


def test_ctrl_c_asks_the_loop_to_stop_and_a_second_one_interrupts():
    from agents.interrupt import StopRequest

    inherited = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        check_stop_request()
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # ignored (a background job): left so
        with StopRequest() as stop:
            assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN and not stop.requested
    finally:
        signal.signal(signal.SIGINT, inherited)


def check_stop_request() -> None:
    from agents.interrupt import StopRequest

    before = signal.getsignal(signal.SIGINT)
    with StopRequest() as stop:
        assert not stop.requested and signal.getsignal(signal.SIGINT) is not before
        os.kill(os.getpid(), signal.SIGINT)  # handled: no KeyboardInterrupt here
        time.sleep(0.01)
        assert stop.requested and stop.signum == signal.SIGINT
        assert signal.getsignal(signal.SIGINT) is before  # the next Ctrl-C interrupts
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.01)
    assert signal.getsignal(signal.SIGINT) is before
    with StopRequest():  # left without a Ctrl-C: the handler goes back too
        assert signal.getsignal(signal.SIGINT) is not before
    assert signal.getsignal(signal.SIGINT) is before


def default_sigint() -> None:
    """In a child before exec: SIGINT at its default, even when the tests run as a background
    job of a non-interactive shell (which starts them with SIGINT ignored)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "config.yaml"
    path.write_text(text)
    return path


def run_dir_with(tmp_path: Path, config_text: str) -> str:
    """A run directory whose config.yaml holds ``config_text`` (a damaged or empty file)."""
    run_dir = tmp_path / "damaged_run"
    run_dir.mkdir()
    (run_dir / "config.yaml").write_text(config_text)
    (run_dir / "model.zip").write_bytes(b"")
    return str(run_dir)


SCHEDULE_WITH_GSDE = "log_std_schedule: {start: -1, end: -2, steps: 10}\nppo: {use_sde: true}\n"
BAD_TRAIN = [
    (lambda p: [str(p / "missing.yaml")], "config file not found"),
    (lambda p: [str(write(p, "env_id: [unclosed\n"))], "is not valid YAML at line"),
    (lambda p: [str(write(p, "n_env: 4\n"))], "unknown config key 'n_env'; valid keys: env_id,"),
    (
        lambda p: [str(write(p, "ppo: {learning_rat: 1}\n"))],
        "unknown config key 'ppo.learning_rat'",
    ),
    (lambda p: [str(write(p, "eval: {every: 1}\n"))], "unknown config key 'eval.every'"),
    (
        lambda p: [str(write(p, "log_std_schedule: {start: -1, stop: -2}\n"))],
        "unknown config key 'log_std_schedule.stop'; valid keys: start, end, steps",
    ),
    (
        lambda p: [str(write(p, "log_std_schedule: {start: -1, end: -2}\n"))],
        "log_std_schedule needs start, end and steps, got {'start': -1, 'end': -2} (missing steps)",
    ),
    (
        lambda p: [str(write(p, "log_std_schedule: {start: -1, end: -2, steps: 0}\n"))],
        "log_std_schedule.steps must be >= 1, got 0",
    ),
    (
        lambda p: [str(write(p, SCHEDULE_WITH_GSDE))],
        "log_std_schedule does not apply with ppo.use_sde: true",
    ),
    (lambda p: [str(write(p, "n_envs: four\n"))], "n_envs must be a number, got 'four'"),
    (lambda p: [str(write(p, "normalize: 3\n"))], "normalize must be true or false, got 3"),
    (lambda p: [str(write(p, "ppo: {n_steps: 1.5}\n"))], "ppo.n_steps must be an integer"),
    (lambda p: [str(write(p, "env_id: cpg_env/Snake-v0\n"))], "unknown env_id 'cpg_env/Snake-v0'"),
    (lambda p: [str(write(p, "vec_env: threads\n"))], "vec_env must be one of dummy, subproc"),
    (lambda p: [str(write(p, "")), "--set", "seed"], "--set takes key=value, got 'seed'"),
    (
        lambda p: [str(write(p, "")), "--set", "~seed"],
        "--set ~KEY removes a key of a section (e.g. ~env_kwargs.kp), got '~seed'",
    ),  # fmt: skip
    (
        lambda p: [str(write(p, "env_kwargs: {mu: 5.0}\n")), "--set", "~env_kwargs.kp"],
        "--set ~env_kwargs.kp: env_kwargs.kp is not set (keys set there: mu)",
    ),  # fmt: skip
    (
        lambda p: [str(write(p, "")), "--set", "~seed.x"],
        "--set ~seed.x: seed is not a section",
    ),  # fmt: skip
    (
        lambda p: [str(write(p, "")), "--set", "ppo.policy_kwargs.activation_fn=swish"],
        "activation_fn must be one of",
    ),  # fmt: skip
    (
        lambda p: [str(write(p, "")), "--set", "env_kwargs.kpp=200"],
        "env_kwargs: cpg_env/Swimmer-v0 got unknown keyword(s) kpp; robot keywords: xml_file,",
    ),  # fmt: skip
    (
        lambda p: [str(write(p, "env_id: cpg_env/AntRaw-v0\n")), "--set", "env_kwargs.gait=trot"],
        "cpg_env/AntRaw-v0 got unknown keyword(s) gait",
    ),  # fmt: skip
    (
        lambda p: [str(write(p, "env_kwargs: {mode: speed}\n"))],
        "env_kwargs: mode must be one of ('position', 'torque'), got 'speed'",
    ),  # fmt: skip
    (
        lambda p: [str(write(p, "torch_threads: -1\n"))],
        "torch_threads must be >= 0 (0: torch's default), got -1",
    ),
    (lambda p: [str(write(p, "eval: {freq: 100}\n")), "--set", "eval={}"], "eval needs freq"),
    *[
        (lambda p, kv=kv: [str(write(p, "")), "--set", kv], message)
        for kv, message in [
            ("ppo.learning_rate=-1", "ppo.learning_rate must be > 0 and finite, got -1"),
            ("ppo.learning_rate=nan", "ppo.learning_rate must be > 0 and finite, got nan"),
            ("ppo.n_steps=0", "ppo.n_steps must be >= 1 and finite, got 0"),
            ("ppo.batch_size=-5", "ppo.batch_size must be >= 1 and finite, got -5"),
            ("ppo.batch_size=1", "ppo.batch_size must be >= 2 with advantage normalisation"),
            ("ppo.gamma=2", "ppo.gamma must be in (0, 1], got 2"),
            ("ppo.gae_lambda=-0.1", "ppo.gae_lambda must be in [0, 1], got -0.1"),
            ("ppo.clip_range=0", "ppo.clip_range must be > 0 and finite, got 0"),
            ("ppo.max_grad_norm=inf", "ppo.max_grad_norm must be > 0 and finite, got inf"),
            ("ppo.ent_coef=-1", "ppo.ent_coef must be >= 0 and finite, got -1"),
            ("seed=-1", "seed must lie in 0 .. 2**32 - 1 (NumPy's seeds), got -1"),
            ("seed=4294967296", "seed must lie in 0 .. 2**32 - 1"),
            ("n_envs=1e9", "n_envs must be at most 4096"),
            ("eval.episodes=0", "eval.episodes must be >= 1, got 0"),
            ("env_kwargs.frame_skip=0", "env_kwargs.frame_skip must be >= 1"),
            ("env_id=this:cpg_env/Swimmer-v0", "env_id may only carry the module prefix"),
            ("env_id=Ant-v5", "unknown env_id 'Ant-v5'"),
            ("env_kwargs.frequency=-5", "frequency must lie in (0, 50) Hz"),
            ("env_kwargs.frequency=1e6", "frequency must lie in (0, 50) Hz"),
            ("env_kwargs.amplitude=1e9", "amplitude up to 1e+09 and offset"),
            ("env_kwargs.offset=1e9", "must stay within the joint's range (rad)"),
        ]
    ],
    (
        lambda p: [str(write(p, "")), "--set", "ppo.n_steps=1", "--n-envs", "1"],
        "ppo.n_steps x n_envs must be > 1 with advantage normalisation (SB3), got 1 x 1",
    ),
    (
        lambda p: [str(write(p, "env_kwargs: {mode: torque}\n")), "--set", "env_kwargs.offset=2"],
        "must stay within [-1, 1] (torque mode)",
    ),
    (lambda p: ["--resume", str(p)], "not a run directory (no config.yaml)"),
    (
        lambda p: ["--resume", run_dir_with(p, "env_id: [unclosed\n")],
        "damaged_run/config.yaml is not valid YAML at line 2",
    ),  # fmt: skip
    (
        lambda p: ["--resume", run_dir_with(p, "")],
        "damaged_run/config.yaml is empty; expected the run's resolved config",
    ),  # fmt: skip
    (
        lambda p: ["--resume", run_dir_with(p, "n_envs: 4\nn_env: 4\n")],
        "damaged_run/config.yaml: unknown config key 'n_env'",
    ),  # fmt: skip
]


@pytest.mark.slow  # the real script in a subprocess
def test_backend_rllib_without_ray_gives_one_clear_line(tmp_path):
    from importlib.util import find_spec

    if find_spec("ray") is not None:
        pytest.skip("Ray is installed here; this checks the message where it is not")
    for args in (
        [str(ROOT / "configs" / "swimmer_cpg_rllib.yaml")],
        [str(ROOT / "configs" / "swimmer_cpg.yaml"), "--set", "backend=rllib"],
    ):
        done = run("train.py", *args, "--run-dir", str(tmp_path / "run"), cwd=tmp_path)
        assert done.returncode == 2 and "Traceback" not in done.stderr
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1, done.stderr
        assert "backend rllib needs Ray RLlib, which is not installed" in lines[0]
        assert "pip install -e '.[rllib]'" in lines[0]
        assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("args, message", BAD_TRAIN)
def test_bad_training_input_gives_one_clear_line(args, message, tmp_path, capsys):
    # In this process (train.main, what the script runs), so that the table stays quick; the
    # sample below goes through the real script in a subprocess.
    code = in_process(load_script("train.py").main, [*args(tmp_path), "--run-dir",
                      str(tmp_path / "run")])  # fmt: skip
    stderr = capsys.readouterr().err
    assert code == 2
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], stderr
    assert not (tmp_path / "run").exists()


@pytest.mark.slow  # the real script in a subprocess
@pytest.mark.parametrize("args, message", BAD_TRAIN[:3] + BAD_TRAIN[-3:])
def test_bad_training_input_gives_one_clear_line_from_the_script(args, message, tmp_path):
    done = run("train.py", *args(tmp_path), "--run-dir", str(tmp_path / "run"), cwd=tmp_path)
    assert done.returncode == 2
    assert "Traceback" not in done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], done.stderr
    assert not (tmp_path / "run").exists()


def load_script(name: str):
    """The repository's script ``name`` as a module (``train.py`` is no package module)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(name.removesuffix(".py"), ROOT / name)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def in_process(main, argv: list[str]) -> int:
    """``main(argv)``'s exit code; argparse's errors exit through SystemExit."""
    try:
        return main(argv)
    except SystemExit as exit_:
        return int(exit_.code or 0)


@pytest.mark.slow
def test_existing_run_directory_is_not_overwritten(swimmer_run, tmp_path):
    done = run("train.py", str(ROOT / "configs" / "swimmer_cpg.yaml"), "--run-dir",
               str(swimmer_run), cwd=tmp_path)  # fmt: skip
    assert done.returncode == 2 and "run directory exists and is not empty" in done.stderr


SWIMMER = ["--open-loop", "cpg_env/Swimmer-v0"]
BAD_EVAL = [
    (lambda p: ["/nonexistent/run"], "run directory not found: /nonexistent/run"),
    (lambda p: ["--open-loop", "cpg_env/SwimmerRaw-v0"], "--open-loop needs a CPG robot id"),
    (
        lambda p: [*SWIMMER, "--params", "{amplitude: 9}"],
        "open-loop params: amplitude must lie in",
    ),  # fmt: skip
    (
        lambda p: [*SWIMMER, "--params", "{speed: 1}"],
        "open-loop params: ['speed'] are not learned inputs",
    ),  # fmt: skip
    (lambda p: [*SWIMMER, "--params", "[1, 2"], "--params is not valid YAML"),
    (
        lambda p: [*SWIMMER, "--video", str(p / "v.mp4"), "--camera", "top"],
        "--camera must name a camera of cpg_env/Swimmer-v0's model (track), got 'top'",
    ),  # fmt: skip
    (
        lambda p: [run_dir_with(p, "env_id: [unclosed\n")],
        "damaged_run/config.yaml is not valid YAML at line 2",
    ),  # fmt: skip
    (
        lambda p: [run_dir_with(p, "")],
        "damaged_run/config.yaml is empty; expected the run's resolved config",
    ),  # fmt: skip
    (lambda p: [run_dir_with(p, "[1, 2]\n")], "config.yaml must hold a mapping of keys, got list"),
]


@pytest.mark.parametrize("args, message", BAD_EVAL)
def test_bad_evaluation_input_gives_one_clear_line(args, message, tmp_path, capsys, monkeypatch):
    from agents.evaluate import main

    monkeypatch.setenv("MUJOCO_GL", os.environ.get("MUJOCO_GL", "egl"))  # restored afterwards
    code = in_process(main, args(tmp_path))
    stderr = capsys.readouterr().err
    assert code == 2
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], stderr
    assert not (tmp_path / "v.mp4").exists()


@pytest.mark.slow  # the real script in a subprocess
@pytest.mark.parametrize("args, message", BAD_EVAL[:2] + BAD_EVAL[-2:])
def test_bad_evaluation_input_gives_one_clear_line_from_the_script(args, message, tmp_path):
    done = run("-m", "agents.evaluate", *args(tmp_path), cwd=tmp_path)
    assert done.returncode == 2
    assert "Traceback" not in done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], done.stderr
    assert not (tmp_path / "v.mp4").exists()
