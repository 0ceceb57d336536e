"""cpg_env/QuadrupedsFoot-v0 (cpg_env.many_quadrupeds): one policy's env over the Go1, Spot and
Barkour. Oracles: each robot's own foot-space env (the shared env's steps on a robot equal that
robot's env's, observation for observation, with the size appended), the checkers, a restored
state continuing bit for bit, and the draw of the robots."""

from __future__ import annotations

import collections
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

import cpg_env
from cpg_env.many_quadrupeds import ManyQuadrupedsFoot
from cpg_env.state import get_state, set_state

KW = {"step_direction": {"low": -1.5708, "high": 1.5708}, "command_schedule": "playground"}


def shared(env) -> ManyQuadrupedsFoot:
    while not isinstance(env, ManyQuadrupedsFoot):
        env = env.env
    return env


def test_checkers_pass():
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(cpg_env.MANY_QUADRUPEDS_ID, **KW)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=r".*Box observation space (min|max)imum value")
        warnings.filterwarnings("ignore", message=r".*is different from the unwrapped version")
        gym_check_env(shared(env), skip_render_check=True)
        sb3_checker.check_env(env, warn=True, skip_render_check=True)


@pytest.mark.parametrize("robot", ["Spot", "Barkour"])
def test_a_robots_episode_is_that_robots_own_env_with_its_size_appended(robot):
    env = shared(gym.make(cpg_env.MANY_QUADRUPEDS_ID, **KW))
    alone = gym.make(f"cpg_env/{robot}Foot-v0", **KW)
    k = env.robots.index(robot)
    obs, info = env.reset(seed=5, options={"robot": robot})
    ref, _ = alone.reset(seed=5 + k * 1_000_003)
    assert info["robot"] == robot and type(env.unwrapped).__name__ == f"{robot}Env"
    layer = env.envs[robot]
    size = [layer.legs.thigh[0] + layer.legs.calf[0], layer.trajectory.body_height]
    np.testing.assert_array_equal(obs, np.concatenate([ref, size]))
    rng = np.random.default_rng(0)
    for _ in range(20):
        action = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        obs, reward, *_ = env.step(action)
        ref, ref_reward, *_ = alone.step(action)
        np.testing.assert_array_equal(obs[:-2], ref)
        assert reward == ref_reward
    assert env.observation_structure["robot_size"] == 2


def test_resets_draw_every_robot_and_a_seed_repeats_the_episode():
    env = shared(gym.make(cpg_env.MANY_QUADRUPEDS_ID))
    counts = collections.Counter(env.reset()[1]["robot"] for _ in range(150))
    assert set(counts) == {"Go1", "Spot", "Barkour"} and min(counts.values()) > 25
    first, again = env.reset(seed=11), env.reset(seed=11)
    assert first[1]["robot"] == again[1]["robot"]
    np.testing.assert_array_equal(first[0], again[0])


def test_a_restored_state_continues_bit_for_bit():
    a = gym.make(cpg_env.MANY_QUADRUPEDS_ID, **KW)
    a.reset(seed=4)
    rng = np.random.default_rng(1)
    for _ in range(10):
        a.step(rng.uniform(-1, 1, 12).astype(np.float32))
    b = gym.make(cpg_env.MANY_QUADRUPEDS_ID, **KW)
    b.reset(seed=99)
    set_state(b, get_state(a))
    for _ in range(300):  # through episode ends: the next robots are drawn alike
        action = rng.uniform(-1, 1, 12).astype(np.float32)
        (oa, ra, ta, tra, ia), (ob, rb, tb, trb, ib) = a.step(action), b.step(action)
        np.testing.assert_array_equal(oa, ob)
        assert (ra, ta, tra, ia["robot"]) == (rb, tb, trb, ib["robot"])
        if ta or tra:
            np.testing.assert_array_equal(a.reset()[0], b.reset()[0])


def test_bad_robots_are_refused_in_one_line():
    with pytest.raises(
        ValueError,
        match=r"robots must name distinct robots with a foot-space "
        r"CPG, \['Go1', 'Spot', 'Barkour'\], got \['Ant'\]",
    ):
        gym.make(cpg_env.MANY_QUADRUPEDS_ID, robots=["Ant"])
    env = shared(gym.make(cpg_env.MANY_QUADRUPEDS_ID, robots=["Go1"]))
    with pytest.raises(ValueError, match=r"options\['robot'\] must be one of \['Go1'\]"):
        env.reset(options={"robot": "Spot"})
