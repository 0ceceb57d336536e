"""The foot-space CPG (cpg_env.foot_space) on cpg_env/Go1Foot-v0.

Oracles: the closed-form critically damped amplitude and the locked phase (written here), the
trajectory's values at its quarter phases, and MuJoCo's forward kinematics of the servo targets
(the feet of the commanded pose are on the commanded foot targets).
"""

from __future__ import annotations

import warnings

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

import cpg_env  # registers the ids
from cpg_env.foot_space import GAITS, LEG_COUPLING, FootSpaceCPG, FootTrajectory
from cpg_env.robots import go1, make_foot
from cpg_env.robots.go1 import GO1_FOOT_OPEN_LOOP

ENV_ID = "cpg_env/Go1Foot-v0"
N_ROBOT = 52  # the Go1's observation


def layer(env) -> FootSpaceCPG:
    while not isinstance(env, FootSpaceCPG):
        env = env.env
    return env


def test_trajectory_at_its_quarter_phases():
    traj = FootTrajectory(0.15, 0.3, 0.07, 0.01, np.array([[0.02, -0.08]]))
    hip = np.array([[0.19, -0.05, 0.0]])
    theta = np.array([[0.0], [np.pi / 2], [np.pi], [1.5 * np.pi]])
    got = traj.targets(np.full((4, 1), 1.6), theta, hip)[:, 0]
    half_step = 0.15 * 0.6
    expected = [
        [0.21 - half_step, -0.13, -0.3],  # swing starts behind
        [0.21, -0.13, -0.3 + 0.07],  # top of the swing
        [0.21 + half_step, -0.13, -0.3],  # touch-down in front
        [0.21, -0.13, -0.3 - 0.01],  # deepest in stance
    ]
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-15)


def test_amplitude_and_phase_against_closed_form():
    env = make_foot("Go1", command=(0.5, 0.0, 0.0))
    foot = layer(env)
    env.reset(seed=0)
    theta0 = foot.cpg.phi[:, 0].copy()
    mu, f = 1.7, 2.5
    action = foot.action_for(amplitude=mu, frequency=f)
    # the values the float32 action stands for (ranges [1, 2] and [0, 6] Hz)
    mu, f = 1.5 + 0.5 * float(action[0]), 3.0 + 3.0 * float(action[4])
    lam, dt = 150.0 / 2, 0.02
    for k in range(1, 6):
        *_, info = env.step(action)
        t = k * dt
        state = info["cpg_state"]
        # from r = 1, r' = 0 towards mu: r = mu + (1 - mu)(1 + lam t) exp(-lam t)
        r = mu + (1 - mu) * (1 + lam * t) * np.exp(-lam * t)
        r_dot = (mu - 1) * lam**2 * t * np.exp(-lam * t)
        np.testing.assert_allclose(state[4:8], r, rtol=0, atol=1e-12)
        np.testing.assert_allclose(state[8:12], r_dot, rtol=0, atol=1e-9)
        # started locked to the trot: the coupling stays zero and each phase runs at 2 pi f
        lag = np.remainder(state[:4] - theta0 - 2 * np.pi * f * t + np.pi, 2 * np.pi) - np.pi
        np.testing.assert_allclose(lag, 0.0, atol=1e-9)


def test_servo_targets_put_the_feet_on_their_targets():
    """MuJoCo's FK of each physics step's servo targets against the foot targets of the step."""
    env = make_foot("Go1", command=(0.5, 0.0, 0.0))
    foot = layer(env)
    env.reset(seed=1)
    model = env.unwrapped.model
    data = mujoco.MjData(model)
    feet = [model.geom(leg).id for leg in go1.LEGS]
    rng = np.random.default_rng(1)
    for _ in range(3):
        *_, info = env.step(rng.uniform(-1, 1, 8))
        assert info["ik_projected"] == 0
        for command, targets in zip(foot._commands, info["foot_target"], strict=True):
            data.qpos[:7] = [0, 0, 0, 1, 0, 0, 0]
            data.qpos[7:] = command  # actuator order is qpos[7:] order on the Go1
            mujoco.mj_kinematics(model, data)
            np.testing.assert_allclose(data.geom_xpos[feet], targets, rtol=0, atol=1e-9)


@pytest.mark.parametrize(
    "kwargs", [{}, {"step_direction": {"low": -1.5, "high": 1.5}}], ids=["forward", "steering"]
)
def test_gymnasium_check_env(kwargs):
    env = gym.make(ENV_ID, **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=r".*Box observation space (min|max)imum value")
        warnings.filterwarnings("ignore", message=r".*is different from the unwrapped version")
        gym_check_env(layer(env), skip_render_check=True)


def test_sb3_check_env_without_warnings():
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(ENV_ID)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_checker.check_env(env, warn=True, skip_render_check=True)


def rollout(seed, steps=40, **kwargs):
    env = gym.make(ENV_ID, **kwargs)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    out = [obs]
    for _ in range(steps):
        action = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        obs, reward, terminated, truncated, info = env.step(action)
        assert isinstance(reward, float) and isinstance(terminated, bool)
        assert isinstance(info["ik_projected"], int)
        out.append(np.append(obs, reward))
        if terminated or truncated:
            out.append(env.reset()[0])
    return np.concatenate(out)


def test_seeded_determinism_and_no_nan():
    a, b, c = rollout(3), rollout(3), rollout(4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert np.all(np.isfinite(a))


def test_out_of_reach_targets_are_counted_and_never_nan():
    env = gym.make(ENV_ID, body_height=0.6)  # deeper than the legs reach
    env.reset(seed=0)
    for _ in range(5):
        obs, _, terminated, _, info = env.step(env.action_space.sample())
        assert info["ik_projected"] == 10 * 4
        assert np.all(np.isfinite(obs))
        if terminated:
            break


def test_learned_phase_shifts_lock_the_legs():
    env = gym.make(ENV_ID, gait=None)
    foot = layer(env)
    assert env.action_space.shape == (8 + len(LEG_COUPLING),)
    env.reset(seed=0)
    shifts = np.array([0.5, -1.0, 2.0])
    action = foot.action_for(phase_shift=shifts, frequency=2.0)
    for _ in range(300):  # 6 s: the tree's slowest locking rate is 5 (2 - sqrt 2) = 2.9 / s
        env.step(action)
    phi = foot.cpg.phi[:, 0]
    lags = [phi[i] - phi[j] for i, j in LEG_COUPLING]
    np.testing.assert_allclose(np.remainder(np.subtract(lags, shifts) + np.pi, 2 * np.pi) - np.pi,
                               0.0, atol=1e-6)  # fmt: skip


def test_gaits_match_the_go1_joint_space_presets():
    for name, legs in GAITS.items():
        np.testing.assert_allclose(legs, go1.GAITS[name][1::3], err_msg=name)  # the thighs


def test_bad_keywords_are_refused():
    with pytest.raises(ValueError, match=r"gait must be one of .* or None, got 'gallop'"):
        make_foot("Go1", gait="gallop")
    with pytest.raises(ValueError, match=r"frequency must have finite low <= high"):
        make_foot("Go1", frequency={"low": 3.0, "high": 1.0})
    with pytest.raises(ValueError, match=r"body_height must be a number >= 0 \(m\), got -0.3"):
        make_foot("Go1", body_height=-0.3)
    # a keyword of neither the robot nor the layer, through gymnasium.make as a user meets it
    with pytest.raises(ValueError, match=r"cpg_env/Go1Foot-v0 got unknown keyword\(s\) heigth; "
                       r"robot keywords: .*command.*; CPG keywords: .*body_height"):  # fmt: skip
        gym.make(ENV_ID, heigth=0.3)
    with pytest.raises(ValueError, match=r"robot must be one with a foot-space CPG, "
                       r"\['Go1', 'Spot', 'Barkour'\], got 'Ant'"):  # fmt: skip
        make_foot("Ant")


def test_height_is_the_render_height_and_body_height_the_feet_depth():
    # MujocoEnv's render height and the trajectory's depth are two keywords, not one.
    env = gym.make(ENV_ID, height=120, width=160, body_height=0.27)
    assert (env.unwrapped.height, env.unwrapped.width) == (120, 160)
    assert layer(env).trajectory.body_height == 0.27


def test_the_foot_space_id_is_a_row_of_the_go1():
    robot = cpg_env.robots.robot_for(ENV_ID)
    assert (robot.name, robot.foot_env_id, robot.raw_env_id) == ("Go1", ENV_ID, "cpg_env/Go1Raw-v0")
    assert gym.spec(ENV_ID).max_episode_steps == robot.max_episode_steps
    assert cpg_env.FOOT_SPACE_IDS == (ENV_ID, "cpg_env/SpotFoot-v0", "cpg_env/BarkourFoot-v0")
    assert robot.foot_open_loop == GO1_FOOT_OPEN_LOOP
    assert {r.name for r in cpg_env.ROBOTS.values() if r.foot_env_id} == {"Go1", "Spot", "Barkour"}


def test_open_loop_trot_walks_forward():
    env = gym.make(ENV_ID, command=(0.5, 0.0, 0.0))
    foot = layer(env)
    env.reset(seed=0)
    action = foot.action_for(**GO1_FOOT_OPEN_LOOP)
    x0 = env.unwrapped.data.qpos[0]
    projected = 0
    for step in range(1000):
        _, _, terminated, truncated, info = env.step(action)
        projected += info["ik_projected"]
        assert not terminated, f"fell at step {step}"
    assert truncated
    assert env.unwrapped.data.qpos[0] - x0 > 15.0  # 17.9 m measured
    assert projected == 0


def test_a_step_direction_turns_the_step_in_the_plane():
    # Against the formula: psi = 0 is the forward step; psi = pi/2 moves the same step onto y.
    traj = FootTrajectory(0.15, 0.3, 0.07, 0.01, np.array([[0.02, -0.08]]))
    hip = np.array([[0.19, -0.05, 0.0]])
    r, theta = np.array([[1.6]]), np.array([[0.4]])
    step = 0.15 * 0.6 * np.cos(0.4)
    forward = traj.targets(r, theta, hip)
    np.testing.assert_array_equal(traj.targets(r, theta, hip, np.zeros((1, 1))), forward)
    side = traj.targets(r, theta, hip, np.full((1, 1), np.pi / 2))
    np.testing.assert_allclose(side[0, 0, :2], [0.19 + 0.02, -0.05 - 0.08 - step], atol=1e-15)
    np.testing.assert_array_equal(side[..., 2], forward[..., 2])


STEER = {"low": -np.pi / 2, "high": np.pi / 2}


def test_learned_step_directions_add_an_action_block_and_observations():
    env = gym.make(ENV_ID, step_direction=STEER)
    foot = layer(env)
    assert [name for name, _, _ in foot.action_layout] == [
        "amplitude",
        "frequency",
        "step_direction",
    ]
    assert env.action_space.shape == (12,) and env.observation_space.shape == (N_ROBOT + 20,)
    assert foot.observation_structure["step_direction"] == 4
    obs, info = env.reset(seed=0)
    np.testing.assert_array_equal(obs[-4:], 0.0)  # mid-range: forward
    action = foot.action_for(amplitude=1.5, step_direction=np.pi / 2)
    for _ in range(10):
        obs, *_, info = env.step(action)
    # each direction is critically damped at b = 50 /s, psi'' = b (b/4 (target - psi) - psi'):
    # from rest, psi(t) = target (1 - (1 + t/tau) exp(-t/tau)) with tau = 2/b
    t, tau = 10 * env.unwrapped.dt, 2.0 / 50.0
    expected = np.pi / 2 * (1.0 - (1.0 + t / tau) * np.exp(-t / tau))
    np.testing.assert_allclose(obs[-4:], expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose(info["cpg_state"][-4:], obs[-4:])
    with pytest.raises(ValueError, match=r"step_direction must lie in \[-pi, pi\]"):
        make_foot("Go1", step_direction={"low": -4.0, "high": 0.0})
    with pytest.raises(ValueError, match=r"direction_rate must be a number > 0 \(1/s\), got 0"):
        make_foot("Go1", direction_rate=0)


def _open_loop_displacement(directions, seconds=4.0):
    """Trunk displacement (x, y in the world, m) and yaw change (rad, unwrapped) of a fixed
    short-step trot (amplitude 1.2, 3 Hz; longer lateral steps tip the Go1 over)."""
    env = gym.make(ENV_ID, step_direction=STEER, command=(0.0, 0.0, 0.0))
    foot = layer(env)
    env.reset(seed=0)
    data = env.unwrapped.data
    start, yaws = data.qpos[:2].copy(), [_yaw(data.qpos[3:7])]
    action = foot.action_for(amplitude=1.2, frequency=3.0, step_direction=directions)
    for _ in range(int(seconds / env.unwrapped.dt)):
        *_, terminated, _, _ = env.step(action)
        assert not terminated
        yaws.append(_yaw(data.qpos[3:7]))
    return data.qpos[:2] - start, float(np.unwrap(yaws)[-1] - yaws[0])


def _yaw(q):
    w, x, y, z = q
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


@pytest.mark.slow
def test_open_loop_steps_sideways_and_turns():
    # psi = +pi/2 on every leg walks left, -pi/2 right; front legs stepping left and rear legs
    # right (FR, FL, RR, RL: pi/2, pi/2, -pi/2, -pi/2) turns to the left on the spot.
    left, _ = _open_loop_displacement(np.pi / 2)
    right, _ = _open_loop_displacement(-np.pi / 2)
    assert left[1] > 1.0 and right[1] < -1.0, (left, right)  # over 0.25 m/s sideways
    assert abs(left[0]) < 0.5 * left[1] and abs(right[0]) < -0.5 * right[1]
    turned, yaw = _open_loop_displacement(np.array([np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2]))
    assert yaw > 3.0 and np.linalg.norm(turned) < 0.3, (turned, yaw)  # over 0.75 rad/s
