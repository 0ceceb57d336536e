"""``python -m agents.export`` on runs trained through the real CLI (tiny budgets): the ONNX
actor equals the torch policy, and MuJoCo driven by cpg_env.deploy.Controller alone (the
robot's model stepped with the controller's targets, scored by the robot's own reward) gives
agents.evaluate's return on the same seed. A joint-space CPG, a foot-space CPG around the
command prior and a raw twin."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import cpg_env  # noqa: F401
from agents.config import registry_id
from cpg_env.action_map import force_cost
from cpg_env.wrappers import CPGAction
from tests.agents.test_cli import ROOT, run

RUNS = ("swimmer_cpg", "go1_prior_cpg", "go1_raw")
TINY = ["--total-timesteps", "256", "--set", "n_envs=2", "--set", "ppo.n_steps=64",
        "--set", "ppo.batch_size=64", "--set", "eval.freq=100000", "--no-progress"]  # fmt: skip


def exported(name: str, root) -> tuple:
    """The run ``name`` trained by train.py (tiny budget) and exported by agents.export."""
    done = run("train.py", str(ROOT / "configs" / f"{name}.yaml"), "--run-dir", str(root / name),
               *TINY, cwd=root)  # fmt: skip
    assert done.returncode == 0, done.stderr
    done = run("-m", "agents.export", str(root / name), "--out", str(root / "out"), cwd=root)
    assert done.returncode == 0, done.stderr
    assert done.stdout.count("\n") == 1 and "wrote" in done.stdout
    return root / name, root / "out"


def _layer(env):
    while isinstance(env, gym.Wrapper):
        if hasattr(env, "cpg"):
            return env
        env = env.env
    return None


def worst_action_gap(agent, out, steps: int = 200) -> float:
    """Largest difference between the ONNX actor's and the agent's actions over an episode."""
    from cpg_env.deploy import Controller

    controller = Controller(out)
    env = gym.make(registry_id(agent.env_id), **agent.env_kwargs)
    obs, _ = env.reset(seed=0)
    worst = 0.0
    for _ in range(steps):
        action = agent.act(obs)
        worst = max(worst, float(np.abs(controller.act(obs) - action).max()))
        obs, *_ = env.step(action)
    return worst


def controller_return(agent, out, seed: int) -> float:
    """The return of an episode of MuJoCo stepped with the targets of the controller of
    ``out`` alone, scored by the robot's own reward (the env only resets the world)."""
    from cpg_env.deploy import Controller

    controller = Controller(out)
    env = gym.make(registry_id(agent.env_id), **agent.env_kwargs)
    robot, layer = env.unwrapped, _layer(env)
    obs, info = env.reset(seed=seed)  # the world's initial state: the robot's reset noise
    if layer is None:  # a raw twin: its robot plays per-step targets all the same
        robot.attach_commands(*(np.zeros((robot.frame_skip, robot.model.nu)) for _ in range(3)))
    commands, forces, _ = robot._per_step
    controller.reset(phase=None if layer is None else info["cpg_state"][: layer.cpg.n])
    robot_obs = obs[: controller.robot_size]
    total, steps, zero = 0.0, 0, np.zeros(robot.action_space.shape)
    while True:
        commands[:] = controller.step(robot_obs)
        robot_obs, reward, terminated, _, _ = robot.step(zero)
        if isinstance(layer, CPGAction):  # the joint-space layer charges the applied forces
            reward -= float(force_cost(layer.ctrl_cost_weight, forces))
        total, steps = total + reward, steps + 1
        if terminated or steps >= env.spec.max_episode_steps:
            return total


@pytest.mark.slow
@pytest.mark.parametrize("name", RUNS)
def test_the_exported_policy_acts_as_the_run_and_drives_mujoco_to_its_return(name, tmp_path):
    from agents.backends import load_agent
    from agents.episodes import evaluate

    run_dir, out = exported(name, tmp_path)
    agent = load_agent(run_dir)
    assert worst_action_gap(agent, out) <= 1e-5
    expected = evaluate(agent, episodes=1, seed=5)["mean_return"]
    assert controller_return(agent, out, seed=5) == pytest.approx(expected, rel=1e-5, abs=1e-6)


def test_a_missing_run_is_refused_in_one_line(tmp_path):
    done = run("-m", "agents.export", str(tmp_path / "nope"), "--out", str(tmp_path / "o"),
               cwd=tmp_path)  # fmt: skip
    assert done.returncode == 2
    assert done.stderr.strip().count("\n") == 0
    assert "run directory not found" in done.stderr


def test_an_rllib_run_that_cannot_load_is_refused_in_one_line(tmp_path):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "config.yaml").write_text(
        (ROOT / "configs" / "swimmer_cpg_rllib.yaml").read_text()
    )
    done = run("-m", "agents.export", str(tmp_path / "run"), "--out", str(tmp_path / "o"),
               cwd=tmp_path)  # fmt: skip
    assert done.returncode == 2
    assert done.stderr.strip().count("\n") == 0
    # without Ray installed the config is refused; with it, the missing checkpoint
    assert "needs Ray RLlib" in done.stderr or "no complete checkpoint/" in done.stderr
    assert not (tmp_path / "o").exists()


def test_a_policy_that_is_not_an_mlp_is_refused_by_name():
    import torch

    from agents.errors import ConfigError
    from agents.export import _layers

    with pytest.raises(ConfigError, match=r"only MLP policies export .* got the layer LSTM"):
        _layers([torch.nn.Linear(3, 4), torch.nn.Tanh(), torch.nn.LSTM(4, 4)])
    w, b, activation = _layers([torch.nn.Linear(3, 8), torch.nn.ReLU()], rows=2)[0]
    assert w.shape == (2, 3) and b.shape == (2,) and activation == "Relu"
