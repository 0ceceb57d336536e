"""The native vector envs (cpg_env.vector) against their reference, single gymnasium.make envs.

Env i of a vector env reset with seed s is the single env reset with s + i. The physics must
agree bit for bit: the HalfCheetah turns a one-ulp change of one command into O(1) within 1000
steps, so any looser physics would fail any tolerance. What is computed after the physics
(rewards, the CPG features of the observation, info) is summed in another order over a batch
and agrees to rounding; 1e-12 bounds it with room (1e-15 was measured).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.wrappers.vector import RecordEpisodeStatistics

import cpg_env
from cpg_env import CPG, ENV_IDS, RAW_ENV_IDS, BatchCPG
from cpg_env.vector import CPGVectorEnv, RawVectorEnv

FOOT_IDS = tuple(cpg_env.robots.FOOT_SPACE_IDS)
ALL_IDS = ENV_IDS + RAW_ENV_IDS + FOOT_IDS
ROUNDING = 1e-12


def robot_size(env) -> int:
    """Length of the robot's part of the observation (before the CPG features)."""
    return env.unwrapped.observation_space.shape[0]


def run_side_by_side(env_id, n, steps, seed, **kwargs):
    """Step a vector env and n single envs with the same actions; check every output."""
    venv = gym.make_vec(env_id, num_envs=n, **kwargs)
    singles = [gym.make(env_id, **kwargs) for _ in range(n)]
    size = robot_size(singles[0])
    obs, _ = venv.reset(seed=seed)
    for i, env in enumerate(singles):
        np.testing.assert_array_equal(obs[i], env.reset(seed=seed + i)[0])
    rng = np.random.default_rng(seed)
    done = np.zeros(n, bool)
    resets = 0
    for _ in range(steps):
        actions = rng.uniform(-1, 1, (n, *venv.single_action_space.shape)).astype(np.float32)
        obs, reward, terminated, truncated, info = venv.step(actions)
        for i, env in enumerate(singles):
            if done[i]:
                ref_obs, ref_info = env.reset()
                ref = (0.0, False, False)
                resets += 1
            else:
                ref_obs, *ref, ref_info = env.step(actions[i])
            # the physics part bit for bit, the CPG features to rounding
            np.testing.assert_array_equal(obs[i, :size], ref_obs[:size])
            np.testing.assert_allclose(obs[i], ref_obs, rtol=0, atol=ROUNDING)
            assert abs(reward[i] - ref[0]) <= ROUNDING
            assert (terminated[i], truncated[i]) == (ref[1], ref[2])
            keys = {k for k in info if not k.startswith("_")}
            assert {k for k in keys if info[f"_{k}"][i]} == set(ref_info)
            for key, value in ref_info.items():
                np.testing.assert_allclose(info[key][i], value, rtol=0, atol=ROUNDING)
            done[i] = ref[1] or ref[2]
    return resets


@pytest.mark.slow  # a whole short episode of every id, single and vector
@pytest.mark.parametrize("env_id", ALL_IDS)
def test_short_episodes_match_single_envs(env_id):
    """200 steps in 50-step episodes: every autoreset path, quickly."""
    assert run_side_by_side(env_id, 2, 200, seed=3, max_episode_steps=50) >= 6


def test_the_foot_space_ids_steering_option_matches_single_envs():
    kwargs = {"step_direction": {"low": -np.pi / 2, "high": np.pi / 2}, "gait": None}
    assert run_side_by_side(FOOT_IDS[0], 2, 100, seed=5, max_episode_steps=40, **kwargs) >= 4


@pytest.mark.slow
@pytest.mark.parametrize("env_id", ALL_IDS)
def test_full_episodes_match_single_envs(env_id):
    """1100 steps: the 1000-step truncation, the Ant's terminations, and the resets after."""
    assert run_side_by_side(env_id, 2, 1100, seed=11) >= 2


def test_make_vec_returns_the_native_env_and_sync_still_works():
    envs = gym.make_vec("cpg_env/Ant-v0", num_envs=2)
    assert isinstance(envs, CPGVectorEnv)
    assert envs.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    assert isinstance(gym.make_vec("cpg_env/AntRaw-v0", num_envs=2), RawVectorEnv)
    sync = gym.make_vec("cpg_env/Ant-v0", num_envs=2, vectorization_mode="sync")
    assert isinstance(sync, gym.vector.SyncVectorEnv)
    assert sync.single_observation_space == envs.single_observation_space


@pytest.mark.parametrize("env_id", ["cpg_env/Swimmer5-v0", "cpg_env/AntRaw-v0"])
def test_spaces_dtypes_and_shapes(env_id):
    single = gym.make(env_id)
    envs = gym.make_vec(env_id, num_envs=3)
    assert envs.single_observation_space == single.observation_space
    assert envs.single_action_space == single.action_space
    assert envs.observation_space == gym.vector.utils.batch_space(single.observation_space, 3)
    assert envs.action_space == gym.vector.utils.batch_space(single.action_space, 3)
    obs, info = envs.reset(seed=0)
    assert obs.shape == envs.observation_space.shape and obs.dtype == np.float64
    assert envs.observation_space.contains(obs)
    obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
    assert obs.shape == (3, *single.observation_space.shape)
    assert reward.shape == (3,) and reward.dtype == np.float64
    assert terminated.dtype == truncated.dtype == np.bool_
    assert info["actuator_force"].shape == (
        3,
        single.unwrapped.frame_skip,
        8 if "Ant" in env_id else 5,
    )


def test_keywords_are_those_of_make():
    envs = gym.make_vec("cpg_env/Ant-v0", num_envs=2, gait="walk", healthy_reward=2.0)
    single = gym.make("cpg_env/Ant-v0", gait="walk", healthy_reward=2.0)
    np.testing.assert_array_equal(envs.reset(seed=1)[0][1], single.reset(seed=2)[0])
    with pytest.raises(ValueError, match="unknown keyword"):
        gym.make_vec("cpg_env/Ant-v0", num_envs=2, gait_name="walk")
    with pytest.raises(ValueError, match="does not render"):
        gym.make_vec("cpg_env/Ant-v0", num_envs=2, render_mode="rgb_array")


def test_autoreset_is_next_step():
    envs = gym.make_vec("cpg_env/Swimmer-v0", num_envs=2, max_episode_steps=3)
    envs.reset(seed=0)
    zeros = np.zeros((2, 6), np.float32)
    for _ in range(2):
        _, _, _, truncated, _ = envs.step(zeros)
        assert not truncated.any()
    _, _, _, truncated, info = envs.step(zeros)
    assert truncated.all() and info["_x_velocity"].all()
    obs, reward, terminated, truncated, info = envs.step(zeros)
    np.testing.assert_array_equal(reward, 0.0)
    assert not terminated.any() and not truncated.any()
    assert not info["_x_velocity"].any() and info["_x_position"].all()
    assert info["cpg_state"].shape == (2, 5 * 2)
    np.testing.assert_array_equal(info["cpg_state"][:, 2:], 0.0)  # a CPG reset at rest


def test_reset_mask_resets_only_those_envs():
    envs = gym.make_vec("cpg_env/HalfCheetah-v0", num_envs=3)
    envs.reset(seed=0)
    for _ in range(5):
        before, *_ = envs.step(envs.action_space.sample())
    mask = np.array([False, True, False])
    obs, info = envs.reset(seed=[None, 41, None], options={"reset_mask": mask})
    single = gym.make("cpg_env/HalfCheetah-v0")
    np.testing.assert_array_equal(obs[1], single.reset(seed=41)[0])
    np.testing.assert_array_equal(obs[[0, 2]], before[[0, 2]])
    np.testing.assert_array_equal(info["_x_position"], mask)


def test_record_episode_statistics_wrapper():
    envs = RecordEpisodeStatistics(
        gym.make_vec("cpg_env/Swimmer-v0", num_envs=2, max_episode_steps=10)
    )
    envs.reset(seed=0)
    total = np.zeros(2)
    for _ in range(10):
        _, reward, _, truncated, info = envs.step(envs.action_space.sample())
        total += reward
    assert truncated.all()
    np.testing.assert_allclose(info["episode"]["r"], total)
    np.testing.assert_array_equal(info["episode"]["l"], 10)


@pytest.mark.parametrize(
    "actions, message",
    [
        (np.zeros((2, 5)), r"actions must have shape \(2, 6\), got \(2, 5\)"),
        (np.zeros(6), r"actions must have shape \(2, 6\), got \(6,\)"),
        (
            np.array([[0, 0, 0, 0, 0, 0], [0, np.nan, 0, 0, np.inf, 0]]),
            r"actions must be finite, got \[nan, inf\] at \(env, index\) \[\(1, 1\), \(1, 4\)\]",
        ),
    ],
)
def test_bad_actions_raise_before_the_physics(actions, message):
    envs = gym.make_vec("cpg_env/Swimmer-v0", num_envs=2)
    envs.reset(seed=0)
    qpos, state = envs.unwrapped.physics.qpos.copy(), envs.unwrapped.cpg.state
    with pytest.raises(ValueError, match=message):
        envs.step(actions)
    np.testing.assert_array_equal(envs.unwrapped.physics.qpos, qpos)
    np.testing.assert_array_equal(envs.unwrapped.cpg.state, state)


def test_thread_count_does_not_change_results():
    runs = []
    for threads in (1, 2):
        envs = gym.make_vec("cpg_env/Ant-v0", num_envs=5, num_threads=threads)
        obs, _ = envs.reset(seed=4)
        rng = np.random.default_rng(0)
        for _ in range(30):
            obs, *_ = envs.step(rng.uniform(-1, 1, envs.action_space.shape))
        runs.append(obs)
    np.testing.assert_array_equal(*runs)


def test_exact_batch_cpg_rows_are_single_cpgs_bit_for_bit():
    n, rows = 5, 4
    rng = np.random.default_rng(0)
    singles = [CPG(n, 0.0, 0.0, 2.0, 10.0, dt=0.01) for _ in range(rows)]
    batch = BatchCPG(n, 0.0, 0.0, 2.0, 10.0, dt=0.01, batch_size=rows, exact=True)
    phases = rng.uniform(0, 2 * np.pi, (rows, n))
    for cpg, phi in zip(singles, phases, strict=True):
        cpg.reset(phi, at_rest=True)
    batch.reset(phases, at_rest=True)
    for t in range(300):  # past several phase wraps, with rows reset at different times
        u = np.abs(rng.normal(size=(rows, 3 * n + n - 1)))
        for cpg, row in zip(singles, u, strict=True):
            cpg.set_inputs(row, validate=False)
        batch.set_inputs(u, validate=False)
        expected = np.stack([cpg.rollout(4) for cpg in singles], axis=1)
        np.testing.assert_array_equal(batch.rollout(4), expected)
        if t % 41 == 7:
            row = t % rows
            phi = rng.uniform(0, 2 * np.pi, n)
            singles[row].reset(phi, at_rest=True)
            batch.reset(phi[None], at_rest=True, rows=[row])
    np.testing.assert_allclose(batch.state, np.vstack([c.state for c in singles]), atol=1e-12)
    # the whole states of a rollout (what the foot-space CPG reads): phases, amplitudes and
    # offsets bit for bit, their rates to rounding
    states = batch.rollout_states(4)
    expected = np.stack([cpg.rollout_states(4) for cpg in singles], axis=1)
    np.testing.assert_array_equal(states[..., : 3 * n], expected[..., : 3 * n])
    np.testing.assert_allclose(states, expected, rtol=1e-12, atol=1e-12)


@pytest.mark.slow
def test_sb3_adapter_equals_dummy_vec_env_with_monitor():
    from stable_baselines3.common.env_util import make_vec_env

    from agents.build import make_training_env
    from agents.config import default_config

    config = default_config()
    config.update(env_id="cpg_env/Ant-v0", n_envs=3, seed=5, normalize=False, vec_env="batched")
    config["env_kwargs"] = {"max_episode_steps": 40}
    batched = make_training_env(config)
    dummy = make_vec_env(
        "cpg_env:cpg_env/Ant-v0", n_envs=3, seed=5, env_kwargs={"max_episode_steps": 40}
    )
    np.testing.assert_array_equal(batched.reset(), dummy.reset())
    rng = np.random.default_rng(0)
    episodes = 0
    for _ in range(100):
        actions = rng.uniform(-1, 1, (3, *batched.action_space.shape)).astype(np.float32)
        obs_b, rew_b, done_b, info_b = batched.step(actions)
        obs_d, rew_d, done_d, info_d = dummy.step(actions)
        np.testing.assert_allclose(obs_b, obs_d, rtol=0, atol=ROUNDING)
        np.testing.assert_allclose(rew_b, rew_d, rtol=1e-6)  # SB3 keeps rewards as float32
        np.testing.assert_array_equal(done_b, done_d)
        for i in np.flatnonzero(done_d):
            episodes += 1
            for key in ("terminal_observation", "TimeLimit.truncated"):
                np.testing.assert_allclose(info_b[i][key], info_d[i][key], rtol=0, atol=ROUNDING)
            assert info_b[i]["episode"]["l"] == info_d[i]["episode"]["l"]
            assert info_b[i]["episode"]["r"] == pytest.approx(info_d[i]["episode"]["r"], abs=1e-3)
    assert episodes >= 6


def test_each_robots_task_lives_beside_its_env():
    """One robot, one module: its vector task is defined in the module of its single env, or
    in that module's ``_task`` companion, or beside the shared env its env derives from (the
    quadrupeds' task, in quadruped_task.py beside quadruped.py, serves the Go1 and Spot)."""
    for robot in cpg_env.ROBOTS.values():
        env_module = robot.env_class.__module__
        assert env_module == robot.raw_class.__module__
        homes = {
            c.__module__ for c in robot.env_class.__mro__ if c.__module__.startswith("cpg_env.")
        }
        assert robot.task.__module__ in {m for h in homes for m in (h, f"{h}_task")}
        assert env_module.startswith("cpg_env.robots.")


def test_registry_covers_every_id():
    for env_id in ENV_IDS + RAW_ENV_IDS:
        spec = gym.spec(env_id)
        assert (
            spec.vector_entry_point
            == f"cpg_env.vector:make_{'raw' if 'Raw' in env_id else 'cpg'}_vec"
        )
    for env_id in cpg_env.FOOT_SPACE_IDS:
        assert gym.spec(env_id).vector_entry_point == "cpg_env.vector:make_foot_vec"
    assert set(cpg_env.ENV_IDS) | set(cpg_env.RAW_ENV_IDS) | set(FOOT_IDS) == set(ALL_IDS)


@pytest.mark.slow
def test_train_py_with_batched_envs_resumes_and_writes_monitor_csv(tmp_path):
    from tests.agents.test_cli import ROOT, TINY, run

    run_dir = tmp_path / "run"
    first = run("train.py", str(ROOT / "configs" / "swimmer_cpg.yaml"), *TINY, "--set",
                "vec_env=batched", "--set", "env_kwargs.max_episode_steps=32", "--run-dir",
                str(run_dir), "--no-progress", cwd=tmp_path, timeout=120)  # fmt: skip
    assert first.returncode == 0, first.stderr
    done = run("train.py", "--resume", str(run_dir), "--total-timesteps", "512", "--no-progress",
               cwd=tmp_path, timeout=120)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "done: 512 steps in" in done.stdout
    rows = (run_dir / "monitor" / "batched.monitor.csv").read_text().splitlines()
    # header lines, then one row per 32-step episode of 4 envs over both sessions
    assert rows[1] == "r,l,t" and len([r for r in rows if r.endswith(tuple("0123456789"))]) >= 12
