"""cpg_env.state and the vector envs' state_arrays: an env rebuilt from saved arrays continues
bit for bit as the env it came from (the basis of exact resume)."""

from __future__ import annotations

import io

import gymnasium as gym
import numpy as np
import pytest

import cpg_env
from cpg_env.state import generator_from_text, generator_text, get_state, set_state

IDS = (*cpg_env.ENV_IDS, *cpg_env.RAW_ENV_IDS, *cpg_env.robots.FOOT_SPACE_IDS)


def _through_npz(arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The arrays as a run directory stores them: npz, read without pickle."""
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    buffer.seek(0)
    with np.load(buffer, allow_pickle=False) as data:
        return {key: data[key] for key in data.files}


def _steps(env, actions):
    out = []
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(action)
        out.append((obs, reward, terminated, truncated, info))
        if np.any(terminated) or np.any(truncated):
            break
    return out


def _assert_same(a, b):
    assert len(a) == len(b)
    for (oa, ra, ta, ua, ia), (ob, rb, tb, ub, ib) in zip(a, b, strict=True):
        np.testing.assert_array_equal(oa, ob)
        np.testing.assert_array_equal(ra, rb)
        assert np.array_equal(ta, tb) and np.array_equal(ua, ub)
        assert ia.keys() == ib.keys()
        for key in ia:
            np.testing.assert_array_equal(ia[key], ib[key], err_msg=key)


@pytest.mark.parametrize("env_id", IDS)
def test_a_restored_env_continues_bit_for_bit(env_id):
    rng = np.random.default_rng(0)
    env = gym.make(env_id)
    env.reset(seed=3)
    shape = env.action_space.shape
    _steps(env, rng.uniform(-1, 1, (6, *shape)).astype(np.float32))
    saved = _through_npz(get_state(env))
    twin = gym.make(env_id)  # never reset: everything comes from the arrays
    set_state(twin, saved)
    actions = rng.uniform(-1, 1, (8, *shape)).astype(np.float32)
    _assert_same(_steps(env, actions), _steps(twin, actions))
    # the generators came along: the next (unseeded) episodes start alike
    np.testing.assert_array_equal(env.reset()[0], twin.reset()[0])
    _assert_same(_steps(env, actions[:3]), _steps(twin, actions[:3]))


def test_the_restored_state_is_the_saved_one_not_a_fresh_env():
    """The test above can fail: a twin left as built diverges from the stepped env."""
    env, twin = gym.make("cpg_env/Ant-v0"), gym.make("cpg_env/Ant-v0")
    env.reset(seed=3)
    twin.reset(seed=3)
    zero = np.zeros(env.action_space.shape, np.float32)
    env.step(zero)
    assert not np.array_equal(env.step(zero)[0], twin.step(zero)[0])


def test_time_limit_count_is_restored():
    env = gym.make("cpg_env/Swimmer-v0", max_episode_steps=10)
    env.reset(seed=0)
    zero = np.zeros(env.action_space.shape, np.float32)
    for _ in range(7):
        env.step(zero)
    twin = gym.make("cpg_env/Swimmer-v0", max_episode_steps=10)
    set_state(twin, get_state(env))
    truncations = [twin.step(zero)[3] for _ in range(3)]
    assert truncations == [False, False, True]


def test_state_of_another_env_is_refused_by_layer():
    state = get_state(gym.make("cpg_env/Swimmer-v0"))
    with pytest.raises(ValueError, match="env state of the layers .*CPGAction"):
        set_state(gym.make("cpg_env/SwimmerRaw-v0"), state)


def test_an_unknown_stateful_wrapper_is_named():
    env = gym.wrappers.RecordEpisodeStatistics(gym.make("cpg_env/Swimmer-v0"))
    with pytest.raises(TypeError, match="cannot save the state of RecordEpisodeStatistics"):
        get_state(env)


def test_generator_text_round_trip_and_refusal():
    rng = np.random.default_rng(7)
    rng.uniform(size=3)
    copy = generator_from_text(generator_text(rng))
    assert copy.uniform() == rng.uniform()
    assert generator_from_text(generator_text(None)) is None
    with pytest.raises(ValueError, match="must name one of"):
        generator_from_text('{"bit_generator": "os.system"}')


@pytest.mark.parametrize("env_id", IDS)
def test_a_restored_vector_env_continues_bit_for_bit(env_id):
    rng = np.random.default_rng(1)
    envs = gym.make_vec(env_id, num_envs=3, num_threads=1)
    envs.reset(seed=5)
    shape = envs.action_space.shape
    mask = np.array([True, False, True])
    for k, action in enumerate(rng.uniform(-1, 1, (6, *shape))):
        envs.step(action)
        if k == 2:  # rows on different schedules (episode steps, CPG phase wraps)
            envs.reset(options={"reset_mask": mask})
    saved = _through_npz(envs.state_arrays())
    twin = gym.make_vec(env_id, num_envs=3, num_threads=1)
    twin.load_state_arrays(saved)
    actions = rng.uniform(-1, 1, (20, *shape))  # past the CPG's next phase wrap
    _assert_same(_steps(envs, actions), _steps(twin, actions))
    (obs, info), (twin_obs, twin_info) = (
        e.reset(options={"reset_mask": ~mask}) for e in (envs, twin)
    )
    _assert_same([(obs, 0, False, False, info)], [(twin_obs, 0, False, False, twin_info)])


def test_vector_state_of_another_size_is_refused():
    state = gym.make_vec("cpg_env/Swimmer-v0", num_envs=2, num_threads=1).state_arrays()
    twin = gym.make_vec("cpg_env/Swimmer-v0", num_envs=3, num_threads=1)
    with pytest.raises(ValueError, match="vector env state of \\(2,\\) envs, this one has 3"):
        twin.load_state_arrays(state)
