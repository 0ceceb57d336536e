"""The gait as part of the command on a joint-space CPG (``gaits`` on cpg_env/Go1-v0 and
cpg_env/Ant-v0): keywords, the observation's one-hot, held gaits, a smooth switch, exact resume
(the native vector env and the deploy runtime: test_gait_command.py, shared with the foot-space
layer).

Oracles: the presets' own channel lags (where a switch must end), the steady gait's rate of
change of the servo targets (a switch may not jump), an env restored from saved arrays against
the one it came from.
"""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

import cpg_env  # noqa: F401  registers the ids
from cpg_env.cpg import phase_shifts_for
from cpg_env.robots import go1
from cpg_env.state import get_state, set_state
from cpg_env.wrappers import CPGAction

ENV_ID = "cpg_env/Go1-v0"
GAIT_SET = ("trot", "pace", "bound")
WITH_GAITS = {"gaits": list(GAIT_SET), "gait_interval": 0.5}


def layer(env) -> CPGAction:
    while not isinstance(env, CPGAction):
        env = env.env
    return env


def lags(phases):
    """Each channel's phase less the first one's, wrapped into [-pi, pi)."""
    d = np.asarray(phases) - np.asarray(phases)[..., :1]
    return (d + np.pi) % (2 * np.pi) - np.pi


def test_keywords_are_checked_with_the_choices_named():
    with pytest.raises(ValueError, match="gait_interval needs gaits"):
        gym.make(ENV_ID, gait_interval=1.0)
    with pytest.raises(ValueError, match="not learned phase shifts"):
        gym.make(ENV_ID, gait=None, gaits=["trot", "pace"])
    with pytest.raises(ValueError, match=r"one of gaits \['pace', 'bound'\]"):
        gym.make(ENV_ID, gaits=["pace", "bound"])
    with pytest.raises(ValueError, match="gaits must be among"):
        gym.make(ENV_ID, gaits=["trot", "gallop"])
    env = gym.make(ENV_ID, **WITH_GAITS)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"one of \['trot', 'pace', 'bound'\], got 'walk'"):
        env.get_wrapper_attr("set_gait")("walk")
    with pytest.raises(ValueError, match="switch it with set_gait"):
        env.get_wrapper_attr("set_phase_shift")(0.0)
    plain = gym.make(ENV_ID)
    with pytest.raises(ValueError, match="needs an env made with gaits"):
        plain.reset(options={"gait": "trot"})
    with pytest.raises(ValueError, match="needs an env made with gaits"):
        plain.get_wrapper_attr("set_gait")("pace")


def test_observation_ends_with_the_live_gait_one_hot_and_the_shifts_follow():
    env = gym.make(ENV_ID, **{**WITH_GAITS, "gait_interval": 0.2})
    plain = gym.make(ENV_ID)
    structure = layer(env).observation_structure
    assert list(structure)[-1] == "gait_command" and structure["gait_command"] == 3
    assert env.observation_space.shape[0] == plain.observation_space.shape[0] + 3
    obs, info = env.reset(seed=1)
    np.testing.assert_array_equal(obs[-3:], np.eye(3)[info["gait"]])
    cpg = layer(env)
    dp = cpg.cpg.input_slices["dp"]
    seen, changes = {info["gait"]}, 0
    for _ in range(300):
        obs, _, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
        live = int(np.argmax(obs[-3:]))
        assert cpg.gait == GAIT_SET[live]
        # the CPG's target shifts are the live preset's own
        want = phase_shifts_for(go1.GAITS[GAIT_SET[live]], go1.COUPLING)
        np.testing.assert_array_equal(cpg.action_map.u0[dp], want)
        changes += live != info["gait"]  # info: the gait the step ran; obs: the next one's
        seen.add(live)
        if terminated or truncated:
            obs, info = env.reset()
    assert changes >= 3 and seen == {0, 1, 2}


@pytest.mark.slow  # Gymnasium's and SB3's checkers on both robots, 8 s
@pytest.mark.parametrize("env_id", [ENV_ID, "cpg_env/Ant-v0"])
def test_checkers_pass(env_id):
    env = gym.make(env_id, **WITH_GAITS)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=r".*Box observation space (min|max)imum value")
        warnings.filterwarnings("ignore", message=r".*is different from the unwrapped version")
        gym_check_env(layer(env), skip_render_check=True)
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check_env(gym.make(env_id, **WITH_GAITS))


def test_a_held_gait_is_not_redrawn_and_draws_stay_aligned():
    env = gym.make(ENV_ID, **{**WITH_GAITS, "gait_interval": 0.05})
    zero = np.zeros(env.action_space.shape)
    obs, info = env.reset(seed=2, options={"gait": "pace"})
    assert info["gait"] == 1
    for _ in range(40):
        obs, *_ = env.step(zero)
        np.testing.assert_array_equal(obs[-3:], [0.0, 1.0, 0.0])
    env.get_wrapper_attr("set_gait")("bound")
    for _ in range(40):
        obs, *_ = env.step(zero)
        np.testing.assert_array_equal(obs[-3:], [0.0, 0.0, 1.0])
    other = gym.make(ENV_ID, **{**WITH_GAITS, "gait_interval": 0.05})
    other.reset(seed=2)
    assert str(env.unwrapped.np_random.bit_generator.state) == str(
        other.unwrapped.np_random.bit_generator.state
    )


def test_a_switch_reaches_the_new_pattern_without_a_jump_in_the_targets():
    env = gym.make(ENV_ID, gaits=["trot", "pace"])
    env.reset(seed=3, options={"gait": "trot"})
    cpg = layer(env)
    n, zero = cpg.n_channels, np.zeros(env.action_space.shape)

    def run(steps):
        targets, phases = [], []
        for _ in range(steps):
            *_, info = env.step(zero)  # the CPG runs on whether or not the robot is up
            targets.append(info["cpg_output"])
            phases.append(info["cpg_state"][:n])
        return np.concatenate(targets), np.array(phases)

    steady, before = run(500)
    np.testing.assert_allclose(np.cos(lags(before[-1]) - lags(go1.GAITS["trot"])), 1.0, atol=1e-3)
    cpg.set_gait("pace")
    switching, after = run(500)  # 10 s: the ring's slowest lag mode is slow (mu 2/s)
    np.testing.assert_allclose(np.cos(lags(after[-1]) - lags(go1.GAITS["pace"])), 1.0, atol=1e-3)
    rate_steady = np.abs(np.diff(steady[-500:], axis=0)).max()
    rate_switch = np.abs(np.diff(np.concatenate([steady[-1:], switching]), axis=0)).max()
    assert rate_switch < 2.0 * rate_steady  # a phase reset jumps by ~20x (docs/gaits.md)


def test_a_restored_env_continues_bit_for_bit():
    kwargs = {**WITH_GAITS, "gait_interval": 0.1}
    env = gym.make(ENV_ID, **kwargs)
    env.reset(seed=4)
    size = env.action_space.shape[0]
    rng = np.random.default_rng(0)
    for a in rng.uniform(-1, 1, (20, size)):
        env.step(a)
    twin = gym.make(ENV_ID, **kwargs)
    set_state(twin, get_state(env))
    assert layer(twin).gait == layer(env).gait
    for a in rng.uniform(-1, 1, (40, size)):
        oa, ra, *_ = env.step(a)
        ob, rb, *_ = twin.step(a)
        np.testing.assert_array_equal(oa, ob)
        assert ra == rb
    assert layer(twin).gait == layer(env).gait
