"""The gait as part of the command (cpg_env.gait_command, FootSpaceCPG's ``gaits``; the
joint-space CPG's in test_gait_command_joint_space.py, and here where both share a test): draws,
redraws, the observation's one-hot, held gaits, smooth switches, exact resume, and the native
vector env against the single env.

Oracles: counts of the draws against their probabilities, the patterns' own lags (the phases
after a switch), the steady gait's servo-target rate (a switch may not jump), the single env
against the vector env, an env restored from saved arrays against the one it came from.
"""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

import cpg_env  # noqa: F401  registers the ids
from cpg_env.foot_space import GAITS, LEG_COUPLING, FootSpaceCPG
from cpg_env.gait_command import HOLD, GaitSchedule
from cpg_env.state import get_state, set_state

ENV_ID = "cpg_env/Go1Foot-v0"
GAIT_SET = ("trot", "pace", "bound")
WITH_GAITS = {"command_prior": True, "gaits": list(GAIT_SET), "gait_interval": 0.5}


def layer(env) -> FootSpaceCPG:
    while not isinstance(env, FootSpaceCPG):
        env = env.env
    return env


def lags(phases):
    """Each leg's phase less the first leg's, wrapped into [-pi, pi)."""
    d = np.asarray(phases) - np.asarray(phases)[..., :1]
    return (d + np.pi) % (2 * np.pi) - np.pi


def test_schedule_draws_uniform_gaits_and_exponential_intervals():
    s = GaitSchedule(GAIT_SET, GAITS, LEG_COUPLING, 2.0, 0.02)
    rng = np.random.default_rng(0)
    draws = np.array([s.draw_reset(rng) for _ in range(30000)])
    counts = np.bincount(draws[:, 0], minlength=3) / len(draws)
    np.testing.assert_allclose(counts, 1 / 3, atol=0.01)
    assert abs(draws[:, 1].mean() - 100.0) < 2.0  # mean 2 s at 50 Hz
    assert draws[:, 1].min() >= 1
    held = GaitSchedule(GAIT_SET, GAITS, LEG_COUPLING, None, 0.02)
    assert held.draw_reset(rng)[1] == HOLD


def test_schedule_redraws_only_due_rows_and_wraps_the_shifts():
    s = GaitSchedule(GAIT_SET, GAITS, LEG_COUPLING, 1.0, 0.02, num_envs=3)
    s.reset([0, 1, 2], [0, 0, 0], [1, 5, HOLD])
    rngs = [np.random.default_rng(i) for i in range(3)]
    before = s.shifts.copy()
    due = s.tick(rngs)
    assert due.tolist() == [0]
    assert s.next_change[1] == 4 and s.next_change[2] == HOLD - 1
    # a redrawn row's shifts are its gait's, each within pi of the last target
    i = s.index[0]
    assert np.all(np.abs(s.shifts[0] - before[0]) <= np.pi + 1e-12)
    np.testing.assert_allclose(np.cos(s.shifts[0] - s.base[i]), 1.0, atol=1e-12)
    np.testing.assert_array_equal(s.shifts[1:], before[1:])
    # only the rows that stepped count down
    s.tick(rngs, rows=np.array([1]))
    assert s.next_change[1] == 3 and s.next_change[2] == HOLD - 1
    np.testing.assert_array_equal(s.one_hot()[1], [1.0, 0.0, 0.0])


@pytest.mark.parametrize(
    ("gaits", "interval", "match"),
    [
        (["trot"], None, "at least two"),
        (["trot", "trot"], None, "at least two"),
        (["trot", "gallop"], None, "among"),
        ("trot", None, "list of gait names"),
        (["trot", "pace"], 0.0, "gait_interval"),
        (["trot", "pace"], float("nan"), "gait_interval"),
        (["trot", "pace"], True, "gait_interval"),
    ],
)
def test_schedule_refuses_bad_settings(gaits, interval, match):
    with pytest.raises(ValueError, match=match):
        GaitSchedule(gaits, GAITS, LEG_COUPLING, interval, 0.02)


def test_env_keywords_are_checked():
    with pytest.raises(ValueError, match="gait_interval needs gaits"):
        gym.make(ENV_ID, gait_interval=1.0)
    with pytest.raises(ValueError, match="learned phase shifts"):
        gym.make(ENV_ID, gait=None, gaits=["trot", "pace"])
    with pytest.raises(ValueError, match=r"one of gaits \['pace', 'bound'\]"):
        gym.make(ENV_ID, gait="trot", gaits=["pace", "bound"])
    env = gym.make(ENV_ID, **WITH_GAITS)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"one of \['trot', 'pace', 'bound'\], got 'walk'"):
        env.get_wrapper_attr("set_gait")("walk")
    with pytest.raises(ValueError, match="one of"):
        env.reset(options={"gait": "gallop"})
    plain = gym.make(ENV_ID)
    with pytest.raises(ValueError, match="needs an env made with gaits"):
        plain.reset(options={"gait": "trot"})


def test_observation_ends_with_the_live_gait_one_hot():
    env = gym.make(ENV_ID, **WITH_GAITS)
    plain = gym.make(ENV_ID, command_prior=True)
    structure = layer(env).observation_structure
    assert list(structure)[-1] == "gait_command" and structure["gait_command"] == 3
    assert env.observation_space.shape[0] == plain.observation_space.shape[0] + 3
    obs, info = env.reset(seed=1)
    seen = {info["gait"]}
    np.testing.assert_array_equal(obs[-3:], np.eye(3)[info["gait"]])
    changes = 0
    for _ in range(300):
        obs, _, terminated, truncated, info = env.step(np.zeros(12))
        live = int(np.argmax(obs[-3:]))
        assert layer(env).gait == GAIT_SET[live]
        changes += live != info["gait"]  # info: the gait the step ran; obs: the next one's
        seen.add(live)
        if terminated or truncated:
            obs, info = env.reset()
    assert changes >= 3 and seen == {0, 1, 2}


@pytest.mark.slow  # Gymnasium's and SB3's checkers, 6 s
def test_checkers_pass():
    env = gym.make(ENV_ID, **WITH_GAITS)
    gym_check_env(env.unwrapped, skip_render_check=True)
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check_env(gym.make(ENV_ID, **WITH_GAITS))


def test_a_held_gait_is_not_redrawn():
    env = gym.make(ENV_ID, **{**WITH_GAITS, "gait_interval": 0.05})
    obs, info = env.reset(seed=2, options={"gait": "pace"})
    assert info["gait"] == 1
    for _ in range(50):
        obs, *_ = env.step(np.zeros(12))
        np.testing.assert_array_equal(obs[-3:], [0.0, 1.0, 0.0])
    env.get_wrapper_attr("set_gait")("bound")
    for _ in range(50):
        obs, *_ = env.step(np.zeros(12))
        np.testing.assert_array_equal(obs[-3:], [0.0, 0.0, 1.0])
    # the held reset drew as an unheld one does: the streams of the next episodes agree
    other = gym.make(ENV_ID, **{**WITH_GAITS, "gait_interval": 0.05})
    other.reset(seed=2)
    assert str(env.unwrapped.np_random.bit_generator.state) == str(
        other.unwrapped.np_random.bit_generator.state
    )


def test_a_switch_reaches_the_new_pattern_without_a_servo_jump():
    env = gym.make(ENV_ID, command_prior=True, gaits=["trot", "pace"])
    env.reset(seed=3, options={"gait": "trot"})
    foot = layer(env)
    n = foot.cpg.n

    def run(steps):
        targets, phases = [], []
        for _ in range(steps):
            env.step(np.zeros(12))
            targets.append(foot._commands[:, foot.servos].copy())
            phases.append(foot._states[-1, :n].copy())
        return np.concatenate(targets), np.array(phases)

    command = (0.4, 0.0, 0.0)
    env.unwrapped.hold_command(command)
    steady, before = run(100)
    np.testing.assert_allclose(np.cos(lags(before[-1]) - lags(GAITS["trot"])), 1.0, atol=1e-3)
    foot.set_gait("pace")
    switching, after = run(150)  # 3 s: the slowest lag mode's time constant is 0.34 s
    np.testing.assert_allclose(np.cos(lags(after[-1]) - lags(GAITS["pace"])), 1.0, atol=1e-3)
    rate_steady = np.abs(np.diff(steady, axis=0)).max()
    rate_switch = np.abs(np.diff(np.concatenate([steady[-1:], switching]), axis=0)).max()
    assert rate_switch < 2.0 * rate_steady


def test_a_restored_env_continues_bit_for_bit():
    env = gym.make(ENV_ID, **{**WITH_GAITS, "gait_interval": 0.1})
    env.reset(seed=4)
    rng = np.random.default_rng(0)
    for a in rng.uniform(-1, 1, (20, 12)):
        env.step(a)
    twin = gym.make(ENV_ID, **{**WITH_GAITS, "gait_interval": 0.1})
    set_state(twin, get_state(env))
    for a in rng.uniform(-1, 1, (40, 12)):
        oa, ra, *_ = env.step(a)
        ob, rb, *_ = twin.step(a)
        np.testing.assert_array_equal(oa, ob)
        assert ra == rb
    assert layer(twin).gait == layer(env).gait


@pytest.mark.slow  # 160 steps of three envs, four times
@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    # the plain arms redraw every few steps: one due in an autoreset step, where the single
    # env takes no step, would be drawn there by mistake
    [
        (ENV_ID, {**WITH_GAITS, "gait_interval": 0.3}),
        (ENV_ID, {"gaits": ["trot", "pace", "walk"], "gait_interval": 0.03}),
        ("cpg_env/Go1-v0", {"gaits": ["trot", "pace", "walk"], "gait_interval": 0.1}),
        ("cpg_env/Ant-v0", {"gaits": ["trot", "pace", "walk"], "gait_interval": 0.1}),
    ],
    ids=["prior", "plain", "joint space", "ant"],
)
def test_vector_env_is_the_single_env_bit_for_bit(env_id, kwargs):
    kwargs = {**kwargs, "max_episode_steps": 70}
    n = 3
    envs = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    singles = [gym.make(env_id, **kwargs) for _ in range(n)]
    obs, info = envs.reset(seed=11)
    for i, env in enumerate(singles):
        o, single_info = env.reset(seed=11 + i)
        np.testing.assert_array_equal(o, obs[i])
        assert single_info["gait"] == info["gait"][i]
    size = envs.single_action_space.shape[0]
    rng = np.random.default_rng(0)
    done, switches, resets = [False] * n, 0, 0
    for _ in range(160):
        actions = rng.uniform(-0.5, 0.5, (n, size))
        obs, reward, _, _, info = envs.step(actions)
        for i, env in enumerate(singles):
            if done[i]:
                o, _ = env.reset()
                done[i], resets = False, resets + 1
                np.testing.assert_array_equal(o, obs[i])
                continue
            o, r, terminated, truncated, single_info = env.step(actions[i])
            np.testing.assert_array_equal(env.unwrapped.data.qpos, envs.physics.qpos[i])
            np.testing.assert_allclose(o, obs[i], rtol=0, atol=1e-12)
            assert abs(r - reward[i]) < 1e-12
            assert single_info["gait"] == info["gait"][i]
            switches += int(np.argmax(o[-3:]) != single_info["gait"])
            done[i] = terminated or truncated
    assert switches >= 3 and resets >= 3


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [(ENV_ID, {**WITH_GAITS, "gait_interval": None}), ("cpg_env/Go1-v0", {"gaits": GAIT_SET})],
    ids=["foot space", "joint space"],
)
def test_the_controller_follows_a_gait_command_and_its_switches(tmp_path, env_id, kwargs):
    """The deploy runtime, told the same gaits as the env, gives its observation (one-hot
    included) and servo targets, through a switch and a reset."""
    from agents.export import write_export
    from cpg_env.contract import layer_of
    from cpg_env.deploy import Controller, DeployError
    from tests.cpg_env.test_deploy import random_mlp

    env = gym.make(env_id, max_episode_steps=40, **kwargs)
    write_export(env, random_mlp(env), tmp_path)
    controller = Controller(tmp_path)
    foot, k = layer_of(env), controller.robot_size
    n = foot.cpg.n  # oscillators
    obs, info = env.reset(seed=1, options={"gait": "pace"})
    controller.set_gait("pace")
    controller.reset(phase=info["cpg_state"][:n])
    worst_obs = worst_target = 0.0
    for t in range(60):
        if t in (10, 45):  # a switch mid-episode, and one after the reset at 40
            env.get_wrapper_attr("set_gait")("bound" if t == 10 else "trot")
            controller.set_gait("bound" if t == 10 else "trot")
            obs = np.array(obs)
            obs[-3:] = foot.gait_schedule.one_hot()[0]
        targets = controller.step(obs[:k])
        worst_obs = max(worst_obs, np.abs(controller.observation - obs).max())
        obs, _, terminated, truncated, info = env.step(controller.action.astype(np.float32))
        worst_target = max(worst_target, np.abs(targets - foot._commands).max())
        if terminated or truncated:
            obs, info = env.reset(seed=7, options={"gait": "bound"})
            controller.reset(phase=info["cpg_state"][:n])
    assert worst_obs <= 1e-12 and worst_target <= 1e-9
    with pytest.raises(DeployError, match="one of"):
        controller.set_gait("walk")
