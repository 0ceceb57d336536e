"""The command prior of the foot-space CPG (cpg_env.foot_space.CommandPrior), the joint-target
twin around it, and the Go1's Playground command schedule.

Oracles: the trunk-motion kinematics written here (a ground-fixed foot moves at
``-(vx - wz y, vy + wz x)`` in the trunk frame), the step ellipse's equation, the single env
against the native vector env, and counts of the schedule's draws against its probabilities.
"""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

import cpg_env  # noqa: F401  registers the ids
from cpg_env.foot_space import COMMAND_PRIOR, CommandPrior, FootSpaceCPG
from cpg_env.robots import make_foot
from cpg_env.robots.go1 import COMMAND_ZERO, HOLD, Go1Env

ENV_ID = "cpg_env/Go1Foot-v0"
PRIOR = {"command_prior": True}
TWIN = {"command_prior": True, "joint_residual": 0.5}
COMMAND_SLICE = slice(45, 48)  # the command in the Go1's observation


def layer(env) -> FootSpaceCPG:
    while not isinstance(env, FootSpaceCPG):
        env = env.env
    return env


def trunk_motion_velocity(command, feet_xy):
    """Planar velocity at points ``feet_xy`` (legs, 2) of a trunk moving at ``command``."""
    vx, vy, wz = command
    return np.stack([vx - wz * feet_xy[:, 1], vy + wz * feet_xy[:, 0]], axis=1)


@pytest.mark.parametrize(
    "command",
    [(0.4, 0.0, 0.0), (-0.3, 0.2, 0.0), (0.0, 0.0, 0.6), (0.5, -0.1, -0.4), (0.0, 0.3, 0.0)],
)
def test_stance_feet_move_as_the_commanded_trunk_motion_demands(command):
    """Without physics: the CPG rolled out at the prior's inputs; in stance each foot target
    moves at minus the trunk motion's velocity at that foot, to 1e-9."""
    env = make_foot("Go1", **PRIOR)
    foot = layer(env)
    prior = foot.prior
    h = prior.half_steps(np.array([command]))[0]
    inside = np.sqrt((h[:, 0] / np.where(h[:, 0] >= 0, 0.09, 0.06)) ** 2 + (h[:, 1] / 0.04) ** 2)
    assert inside.max() < 1.0  # commands the ellipse leaves unscaled
    cpg = foot.cpg
    u = foot.prior_inputs(np.array([command]), np.zeros((1, 12)))[0]
    cpg.set_inputs(u)
    cpg.reset(np.array([0.0, np.pi, np.pi, 0.0]))
    states = cpg.rollout_states(400)[200:]  # amplitudes and directions settled
    targets = foot.foot_targets(states)  # (steps, legs, 3), trunk frame
    dt = cpg.dt
    velocity = (targets[1:, :, :2] - targets[:-1, :, :2]) / dt
    phase = np.mod(states[:, :4], 2 * np.pi)
    both_stance = (phase[1:] > np.pi) & (phase[:-1] >= np.pi)  # no touch-down in the interval
    expected = -trunk_motion_velocity(command, prior.reference_xy)
    checked = 0
    for leg in range(4):
        got = velocity[both_stance[:, leg], leg]
        assert len(got) > 50
        np.testing.assert_allclose(got, np.broadcast_to(expected[leg], got.shape), atol=1e-9)
        checked += len(got)
    # in stance the feet stay at the nominal depth (no push with ground_penetration=0)
    assert checked > 200


def test_half_steps_are_the_velocity_over_twice_the_frequency_times_the_duty_factor():
    reference = np.array([[0.2, -0.13], [0.2, 0.13], [-0.2, -0.13], [-0.2, 0.13]])
    prior = CommandPrior.create({"frequency": 2.0}, reference)
    command = np.array([[0.3, 0.1, 0.2]])
    v = trunk_motion_velocity(command[0], reference)
    np.testing.assert_allclose(prior.half_steps(command)[0], 0.5 * v / (2 * 2.0), atol=1e-15)


def test_too_fast_commands_scale_every_leg_by_one_factor_onto_the_ellipse():
    reference = np.array([[0.2, -0.13], [0.2, 0.13], [-0.2, -0.13], [-0.2, 0.13]])
    prior = CommandPrior.create(True, reference)
    rng = np.random.default_rng(0)
    commands = rng.uniform([-1.5, -0.8, -1.2], [1.5, 0.8, 1.2], (200, 3))
    h = prior.half_steps(commands)
    raw = prior.leg_velocities(commands) * (0.5 / (2 * COMMAND_PRIOR["frequency"]))
    # one factor per command, for every leg and both components
    with np.errstate(invalid="ignore", divide="ignore"):
        factor = np.nanmean((h / raw).reshape(200, -1), axis=1)
    np.testing.assert_allclose(h, raw * factor[:, None, None], atol=1e-12)
    reach = np.where(h[..., 0] >= 0, COMMAND_PRIOR["step_forward"], COMMAND_PRIOR["step_backward"])
    size = np.sqrt((h[..., 0] / reach) ** 2 + (h[..., 1] / COMMAND_PRIOR["step_lateral"]) ** 2)
    largest = size.max(axis=1)
    assert np.all(largest <= 1.0 + 1e-12)
    scaled = factor < 1.0 - 1e-12
    assert scaled.sum() > 50
    np.testing.assert_allclose(largest[scaled], 1.0, atol=1e-12)


def test_zero_command_keeps_every_foot_on_the_ground():
    env = gym.make(ENV_ID, **PRIOR)
    env.reset(seed=0, options={"command": (0.0, 0.0, 0.0)})
    for _ in range(50):
        *_, info = env.step(np.zeros(12))
    targets = info["foot_target"]
    # zero steps and no lift: every target at its nominal place for the whole step
    np.testing.assert_allclose(targets, np.broadcast_to(targets[0], targets.shape), atol=1e-12)
    np.testing.assert_allclose(targets[..., 2], targets[0, 0, 2], atol=1e-12)


def test_the_open_loop_prior_stands_still_and_walks_where_commanded():
    env = gym.make(ENV_ID, **PRIOR, ground_penetration=0.0)
    speeds = {}
    for command in [(0.0, 0.0, 0.0), (0.5, 0.0, 0.0), (0.0, 0.0, 0.6)]:
        env.reset(seed=1, options={"command": command})
        for k in range(200):
            *_, terminated, _, info = env.step(np.zeros(12))
            assert not terminated
            if k == 49:
                start = env.unwrapped.data.qpos[:2].copy()
        speeds[command] = (env.unwrapped.data.qpos[:2] - start) / 3.0
    assert np.linalg.norm(speeds[(0.0, 0.0, 0.0)]) < 0.01  # m/s of drift, standing
    assert 0.25 < speeds[(0.5, 0.0, 0.0)][0] < 0.7  # the trot lags its command (docs)
    assert np.linalg.norm(speeds[(0.0, 0.0, 0.6)]) < 0.15  # turns on the spot


def test_action_zero_of_the_twin_is_the_prior_trajectory():
    cpg_env_, twin = gym.make(ENV_ID, **PRIOR), gym.make(ENV_ID, **TWIN)
    assert twin.action_space.shape == (12,) and cpg_env_.action_space.shape == (12,)
    assert twin.observation_space == cpg_env_.observation_space
    a, _ = cpg_env_.reset(seed=3)
    b, _ = twin.reset(seed=3)
    np.testing.assert_array_equal(a, b)
    for _ in range(20):
        a, ra, *_ = cpg_env_.step(np.zeros(12))
        b, rb, *_ = twin.step(np.zeros(12))
        np.testing.assert_array_equal(layer(cpg_env_)._commands, layer(twin)._commands)
    np.testing.assert_array_equal(a, b)
    assert ra == rb
    # a residual moves the servo targets by 0.5 rad per unit action, on every physics step
    before = layer(twin)._commands.copy()
    twin.step(np.full(12, 0.2))
    layer(cpg_env_).step(np.zeros(12))
    np.testing.assert_allclose(layer(twin)._commands - layer(cpg_env_)._commands, 0.1, atol=1e-12)
    assert not np.array_equal(before, layer(twin)._commands)


@pytest.mark.slow  # 300 steps of four envs, twice
@pytest.mark.parametrize("kwargs", [PRIOR, TWIN], ids=["prior", "twin"])
def test_vector_env_is_the_single_env_bit_for_bit_with_redraws(kwargs):
    kwargs = {**kwargs, "command_schedule": "playground"}
    n = 3
    envs = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    singles = [gym.make(ENV_ID, **kwargs) for _ in range(n)]
    obs, _ = envs.reset(seed=11)
    for i, env in enumerate(singles):
        np.testing.assert_array_equal(env.reset(seed=11 + i)[0], obs[i])
    rng = np.random.default_rng(0)
    redraws, done = 0, [False] * n
    for _ in range(300):
        actions = rng.uniform(-0.3, 0.3, (n, 12))
        before = obs[:, COMMAND_SLICE].copy()
        obs, reward, *_ = envs.step(actions)
        for i, env in enumerate(singles):
            if done[i]:
                env.reset()
                done[i] = False
                continue
            o, r, terminated, truncated, _ = env.step(actions[i])
            np.testing.assert_array_equal(env.unwrapped.data.qpos, envs.physics.qpos[i])
            np.testing.assert_allclose(o, obs[i], rtol=0, atol=1e-12)
            assert abs(r - reward[i]) < 1e-12
            done[i] = terminated or truncated
        redraws += int(np.any(obs[:, COMMAND_SLICE] != before, axis=1).sum())
    assert redraws >= 1


def test_redraws_follow_playgrounds_probabilities():
    env = Go1Env(command_schedule="playground")
    task = env.task
    rng = np.random.default_rng(0)
    count = 20000
    old = np.array([9.0, 9.0, 9.0])  # outside the ranges: a kept part stays 9
    new = np.array([task.draw_command(rng, old) for _ in range(count)])
    replaced = new != 9.0
    np.testing.assert_allclose(replaced.mean(axis=0), 0.5, atol=0.015)
    zero = (new == 0.0).sum(axis=0) / replaced.sum(axis=0)
    np.testing.assert_allclose(zero, COMMAND_ZERO, atol=0.02)
    intervals = np.array([task.draw_interval(rng) for _ in range(count)])
    assert abs(intervals.mean() - 250.0) < 6.0  # exponential of mean 5 s at 50 Hz


def test_reward_and_observation_follow_the_live_command():
    env = gym.make("cpg_env/Go1Raw-v0", command_schedule="playground")
    obs, info = env.reset(seed=5)
    commands, changes = [obs[COMMAND_SLICE]], 0
    for _ in range(1000):
        obs, _, terminated, truncated, info = env.step(np.zeros(12))
        # the step was scored on the command its observation showed
        np.testing.assert_array_equal(info["command"], commands[-1])
        commands.append(obs[COMMAND_SLICE])
        changes += int(np.any(commands[-1] != commands[-2]))
        if terminated or truncated:
            break
    assert changes >= 1


def test_a_reset_command_is_held_and_the_episode_schedule_draws_nothing_more():
    env = gym.make("cpg_env/Go1Raw-v0", command_schedule="playground")
    obs, info = env.reset(seed=0, options={"command": (0.3, -0.2, 0.1)})
    assert env.unwrapped.task.next_command[0] == HOLD
    for _ in range(400):
        obs, *_ = env.step(np.zeros(12))
    np.testing.assert_array_equal(obs[COMMAND_SLICE], [0.3, -0.2, 0.1])
    # the default schedule's stream: what it drew before the schedule existed
    plain = gym.make("cpg_env/Go1Raw-v0")
    plain.reset(seed=0)
    state = plain.unwrapped.np_random.bit_generator.state
    for _ in range(300):
        plain.step(np.zeros(12))
    assert plain.unwrapped.np_random.bit_generator.state == state


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"command_prior": {"frequncy": 3.0}}, "unknown key.*frequncy"),
        ({"command_prior": {"frequency": 0.0}}, r"command_prior\['frequency'\] must be"),
        ({"command_prior": {"lift_step": float("nan")}}, "lift_step"),
        ({"command_prior": "yes"}, "command_prior must be True or a mapping"),
        ({"joint_residual": 0.5}, "joint_residual.*needs command_prior"),
        ({"command_prior": True, "joint_residual": -1.0}, "joint_residual must be a number > 0"),
        ({"command_prior": True, "frequency": {"low": 0, "high": 4}}, "sets the steps itself"),
        ({"command_schedule": "weekly"}, "command_schedule must be one of episode, playground"),
        ({"command_prior": True, "gait": None}, "runs a fixed gait.*got gait=None"),
    ],
)
def test_bad_settings_are_refused_with_their_name(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(ENV_ID, **kwargs)


def test_a_bad_reset_command_is_refused():
    env = gym.make(ENV_ID, **PRIOR)
    with pytest.raises(ValueError, match=r"options\['command'\] must be 3 finite"):
        env.reset(seed=0, options={"command": (0.1, float("nan"), 0.0)})


@pytest.mark.slow  # both checkers, each with its own rollouts
@pytest.mark.parametrize("kwargs", [PRIOR, TWIN], ids=["prior", "twin"])
def test_gymnasium_and_sb3_check_env(kwargs):
    env = gym.make(ENV_ID, **kwargs, command_schedule="playground")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=r".*Box observation space (min|max)imum value")
        warnings.filterwarnings("ignore", message=r".*is different from the unwrapped version")
        gym_check_env(layer(env), skip_render_check=True)
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_checker.check_env(gym.make(ENV_ID, **kwargs), warn=True, skip_render_check=True)


def test_vector_env_draws_no_command_for_an_env_that_resets(monkeypatch):
    """In the vector env's autoreset step an ended env resets instead of stepping; a redraw
    due there must not draw from its generator (its single env takes no step). Redraws every
    step or two make such a step certain."""
    import cpg_env.robots.quadruped_task as go1_task

    monkeypatch.setattr(go1_task, "COMMAND_INTERVAL", 0.03)
    kwargs = {"command_schedule": "playground", "max_episode_steps": 30}
    n = 3
    envs = gym.make_vec("cpg_env/Go1Raw-v0", num_envs=n, vectorization_mode="vector_entry_point",
                        **kwargs)  # fmt: skip
    singles = [gym.make("cpg_env/Go1Raw-v0", **kwargs) for _ in range(n)]
    envs.reset(seed=1)
    for i, env in enumerate(singles):
        env.reset(seed=1 + i)
    rng = np.random.default_rng(0)
    done, resets = [False] * n, 0
    for _ in range(100):
        actions = rng.uniform(-0.3, 0.3, (n, 12))
        obs, *_ = envs.step(actions)
        for i, env in enumerate(singles):
            if done[i]:
                o, _ = env.reset()
                done[i], resets = False, resets + 1
            else:
                o, _, terminated, truncated, _ = env.step(actions[i])
                done[i] = terminated or truncated
            np.testing.assert_allclose(o, obs[i], rtol=0, atol=1e-12)
    assert resets >= 6


def test_step_directions_turn_the_short_way_when_a_correction_flips_their_side():
    """A backward command puts every leg's step direction at pi; a correction of +-1 mm on
    the lateral half step moves ``atan2`` between about pi and -pi. Given the CPG's direction
    states, the targets stay within pi of them (the same angles modulo 2 pi); without them
    (at a reset) they are ``atan2``'s own."""
    env = make_foot("Go1", **PRIOR)
    foot = layer(env)
    command = np.array([[-0.4, 0.0, 0.0]])
    corrections = np.zeros((1, 12))
    corrections[0, 4:8] = [0.025, -0.025, 0.025, -0.025]  # step_y: +-1 mm at 4 cm per unit
    free = foot.prior_inputs(command, corrections)[0, -4:]
    np.testing.assert_allclose(np.abs(free), np.pi, atol=0.05)
    assert np.ptp(free) > 6.0  # atan2's jump: two legs near pi, two near -pi
    state = np.full((1, 4), np.pi - 0.01)
    held = foot.prior_inputs(command, corrections, direction=state)[0, -4:]
    assert np.all(np.abs(held - state[0]) < 0.05)
    np.testing.assert_allclose(np.cos(held), np.cos(free), atol=1e-12)
    np.testing.assert_allclose(np.sin(held), np.sin(free), atol=1e-12)


@pytest.mark.parametrize("vector", [False, True], ids=["single", "vector"])
def test_a_backward_step_keeps_pointing_backward_under_noisy_corrections(vector):
    """Walking backward with small random lateral corrections (the policy's noise): every
    leg's step direction keeps pointing backward (cos psi < -0.9) at every step, and its state
    stays within [-pi, pi) at the end of each step. Before the directions turned the short way,
    each flip of a correction's sign swept a direction through forward."""
    rng = np.random.default_rng(3)
    n = 2 if vector else 1
    kwargs = {**PRIOR, "command": (-0.4, 0.0, 0.0)}
    if vector:
        envs = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
        envs.reset(seed=0)
        cpg = envs.unwrapped.cpg
    else:
        env = gym.make(ENV_ID, **kwargs)
        env.reset(seed=0)
        cpg = layer(env).cpg
    worst = np.inf
    for _ in range(60):
        action = np.zeros((n, 12))
        action[:, 4:8] = rng.uniform(-0.05, 0.05, (n, 4))
        if vector:
            _, _, terminated, truncated, info = envs.step(action)
            psi = info["cpg_state"][:, -4:]
            assert not np.any(terminated | truncated)
        else:
            _, _, terminated, truncated, info = env.step(action[0])
            psi = info["cpg_state"][-4:]
            assert not (terminated or truncated)
        worst = min(worst, float(-np.cos(psi).max()))
        delta = cpg.delta
        assert np.all((delta >= -np.pi) & (delta < np.pi))
    assert worst > 0.9, f"a step direction turned toward forward: -cos(psi) fell to {worst}"
