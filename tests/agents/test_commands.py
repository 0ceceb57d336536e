"""Command sequences and the command suite (agents.commands), played by agents.evaluate: the
sequence's commands reach the observation and the reward at their times, the suite holds its
commands, and bad sequences get one line and exit 2 from the CLI."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import cpg_env  # noqa: F401  registers the ids
from agents.commands import command_suite, parse_commands
from agents.episodes import evaluate, run_episode
from agents.errors import ConfigError

ROOT = Path(__file__).resolve().parents[2]
COMMAND = slice(45, 48)  # the command in the Go1's observation


class _Recorder:
    """A zero policy that keeps the observations it was given."""

    env_id, env_kwargs = "cpg_env/Go1Raw-v0", {"command_schedule": "playground"}
    size = 12  # the action's (the joint-space CPG's: 25)

    def __init__(self) -> None:
        self.seen: list[np.ndarray] = []

    def act(self, obs, deterministic=True):
        self.seen.append(np.array(obs))
        return np.zeros(self.size, dtype=np.float32)


def test_the_suite_has_standing_sixteen_walks_two_turns_and_ten_draws():
    suite = command_suite()
    fixed = [e.command for e in suite if e.command is not None]
    assert len(suite) == 29 and len(fixed) == 19 and suite[0].command == (0.0, 0.0, 0.0)
    speeds = sorted(round(float(np.hypot(c[0], c[1])), 9) for c in fixed[1:17])
    assert speeds == [0.4] * 8 + [0.8] * 8
    headings = {round(float(np.degrees(np.arctan2(c[1], c[0]))) % 360) for c in fixed[1:17]}
    assert headings == set(range(0, 360, 45))
    assert fixed[17:] == [(0.0, 0.0, 0.6), (0.0, 0.0, -0.6)]
    assert len({e.label for e in suite}) == 29


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("0.5,0", "must have 3 values"),
        ("fast,0,0", "cannot read"),
        ("0.5,0,nan", "must be finite"),
        ("0.5,0,0; 0,0,0", "must be finite, with a time"),
        ("0.5,0,0@1", "start at 0"),
        ("0.5,0,0; 0,0,0@4; 0,0,1@3", "increase"),
        ("", "needs"),
    ],
)
def test_bad_sequences_are_refused_naming_the_part(text, match):
    with pytest.raises(ConfigError, match=match):
        parse_commands(text)


def test_a_sequence_reaches_the_observation_and_the_reward_at_its_times():
    agent = _Recorder()
    env = gym.make(agent.env_id, **agent.env_kwargs)
    sequence = parse_commands("0.5,0,0; 0,0.3,0@0.5; 0,0,-0.6@1")
    result = run_episode(env, agent, seed=0, deterministic=True, max_steps=75,
                         commands=sequence)  # fmt: skip
    seen = np.array(agent.seen)[:, COMMAND]  # what the policy saw before each step
    scored = result["_trace"]["command"]  # what each step was scored on
    expected = np.array([sequence.at(0.02 * k) for k in range(75)])
    np.testing.assert_array_equal(seen, expected)
    np.testing.assert_array_equal(scored, expected)
    assert result["length"] == 75 and result["_trace"]["achieved"].shape == (75, 3)


def test_sequences_outside_the_task_are_refused():
    agent = _Recorder()
    with pytest.raises(ConfigError, match="outside the task's ranges"):
        evaluate(agent, 1, commands=parse_commands("2.0,0,0"))
    with pytest.raises(ConfigError, match="after the episode's end"):
        evaluate(agent, 1, commands=parse_commands("0.5,0,0; 0,0,0@25"))


def test_a_robot_without_a_command_refuses_the_suite_and_sequences():
    from agents.open_loop import open_loop_agent

    agent = open_loop_agent("cpg_env/Swimmer-v0")
    for kwargs in ({"suite": command_suite()}, {"commands": parse_commands("0.5,0,0")}):
        with pytest.raises(ConfigError, match="follows no velocity command"):
            evaluate(agent, 1, **kwargs)


def test_the_suite_holds_its_commands_and_reports_a_row_each():
    agent = _Recorder()
    suite = command_suite(random=1)
    result = evaluate(agent, suite=suite[:1] + suite[-2:], episode_steps=20)
    rows = result["suite"]
    assert [r["label"] for r in rows] == ["stand", "turn-0.6", "random1"]
    assert rows[1]["command"] == [0.0, 0.0, -0.6] and rows[2]["command"] is None
    assert [e["length"] for e in result["episodes"]] == [20, 20, 20]
    # the robot stands at home (settling from its reset noise): the turn's yaw error is about
    # the command itself, the stand's is not
    assert rows[1]["tracking_error_ang_vel"] == pytest.approx(0.6, abs=0.1)
    assert rows[0]["tracking_error_ang_vel"] < 0.3


def cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "agents.evaluate", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=120, env=env)  # fmt: skip


@pytest.mark.slow  # the real CLI in a subprocess
def test_the_cli_plays_a_sequence_and_refuses_a_bad_one_in_one_line(tmp_path):
    open_loop = ["--open-loop", "cpg_env/Go1Foot-v0", "--params",
                 "{make_kwargs: {command_prior: true}}", "--episodes", "1"]  # fmt: skip
    bad = cli(*open_loop, "--commands", "0.5,0,0; 0,0,0@30", cwd=tmp_path)
    assert bad.returncode == 2 and bad.stdout == ""
    assert bad.stderr.count("\n") == 1 and "after the episode's end" in bad.stderr
    done = cli(*open_loop, "--commands", "0.4,0,0; 0,0,0@10", "--json", "out.json",
               "--plot", "plot.png", cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    result = json.loads((tmp_path / "out.json").read_text())
    assert result["episodes"][0]["length"] == 1000 and (tmp_path / "plot.png").stat().st_size


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [
        ("cpg_env/Go1Foot-v0", {"command_prior": True}),
        ("cpg_env/Go1-v0", {}),  # the joint-space CPG's gait command
    ],
)
def test_a_sequence_names_gaits_and_the_observation_shows_them_at_once(env_id, kwargs):
    seq = parse_commands("0.4,0,0,trot; 0.4,0,0,pace@0.5; 0,0,0@1")
    assert seq.gaits == ("trot", "pace", None) and seq.gait_at(1.5) == "pace"

    class GaitRecorder(_Recorder):
        pass

    GaitRecorder.env_id = env_id
    GaitRecorder.env_kwargs = {**kwargs, "gaits": ["trot", "pace"], "gait_interval": 0.1}
    GaitRecorder.size = gym.make(env_id, **GaitRecorder.env_kwargs).action_space.shape[0]
    agent = GaitRecorder()
    result = evaluate(agent, episodes=1, commands=seq, episode_steps=75)
    seen = np.array(agent.seen)
    # 0.5 s is 25 steps: the one-hot is trot's, then pace's from the step at which it
    # starts, held (no redraws, whatever gait_interval says)
    np.testing.assert_array_equal(seen[:25, -2:], np.tile([1.0, 0.0], (25, 1)))
    np.testing.assert_array_equal(seen[25:, -2:], np.tile([0.0, 1.0], (50, 1)))
    assert result["episodes"][0]["length"] == 75


@pytest.mark.parametrize(
    ("env_id", "kwargs", "text", "match"),
    [
        ("cpg_env/Go1Raw-v0", {}, "0.4,0,0,pace", "no gait to switch"),
        ("cpg_env/Go1Foot-v0", {"gait": None}, "0.4,0,0,pace", "no gait to switch"),
        ("cpg_env/Go1Foot-v0", {"gaits": ["trot", "pace"]}, "0.4,0,0,walk", "not one of"),
        ("cpg_env/Go1Foot-v0", {}, "0.4,0,0,gallop", "not one of"),
        ("cpg_env/Go1-v0", {"gaits": ["trot", "pace"]}, "0.4,0,0,walk", "not one of"),
        ("cpg_env/Go1-v0", {"gait": None}, "0.4,0,0,pace", "no gait to switch"),
    ],
)
def test_a_gait_the_arm_cannot_take_is_refused(env_id, kwargs, text, match):
    class Agent(_Recorder):
        pass

    Agent.env_id, Agent.env_kwargs = env_id, kwargs
    with pytest.raises(ConfigError, match=match):
        evaluate(Agent(), episodes=1, commands=parse_commands(text), episode_steps=5)


def test_a_fixed_gait_arm_switches_gait_on_command():
    class Agent(_Recorder):
        env_id, env_kwargs = "cpg_env/Go1Foot-v0", {"command_prior": True}

    agent = Agent()
    env = gym.make(agent.env_id, **agent.env_kwargs)
    run_episode(env, agent, 0, True, max_steps=30,
                commands=parse_commands("0.4,0,0; 0.4,0,0,bound@0.2"))  # fmt: skip
    assert env.get_wrapper_attr("gait") == "bound"
