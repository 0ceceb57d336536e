"""Boston Dynamics Spot (cpg_env.robots.spot): its three ids on the quadrupeds' shared env and
the Go1's task.

Oracles: MuJoCo's forward kinematics of the servo targets (the feet of each commanded pose are on
the foot-space layer's targets), the model's own names, joint order and keyframe, and physics
rollouts of the open-loop presets (forward distance, no fall). Gymnasium's and SB3's checkers
for the joint-space and raw ids run in test_envs.py, the vector envs' equality in
test_vector.py, the legs' FK and IK against MuJoCo in test_legs.py.
"""

from __future__ import annotations

import warnings

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

from cpg_env.foot_space import FootSpaceCPG
from cpg_env.robots import make_foot, robot_for, spot

FOOT_ID, RAW_ID, CPG_ID = "cpg_env/SpotFoot-v0", "cpg_env/SpotRaw-v0", "cpg_env/Spot-v0"


def layer(env) -> FootSpaceCPG:
    while not isinstance(env, FootSpaceCPG):
        env = env.env
    return env


def test_ids_are_one_registry_row():
    robot = robot_for(FOOT_ID)
    assert (robot.name, robot.key, robot.env_id, robot.raw_env_id) == (
        "Spot",
        "spot",
        CPG_ID,
        RAW_ID,
    )
    assert {FOOT_ID, RAW_ID, CPG_ID} <= set(gym.registry)
    assert robot.foot_kwargs == spot.SPOT_FOOT


def test_foot_space_passes_gymnasiums_and_sb3s_checkers():
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(FOOT_ID, step_direction={"low": -1.5, "high": 1.5})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=r".*Box observation space (min|max)imum value")
        warnings.filterwarnings("ignore", message=r".*is different from the unwrapped version")
        gym_check_env(layer(env), skip_render_check=True)
        sb3_checker.check_env(gym.make(FOOT_ID), warn=True, skip_render_check=True)


def test_the_model_is_menageries_spot_with_the_tasks_sensors():
    env = gym.make(RAW_ID)
    model = env.unwrapped.model
    assert tuple(model.joint(int(j)).name for j in model.actuator_trnid[:, 0]) == spot.CHANNELS
    np.testing.assert_array_equal(model.keyframe("home").qpos[7:], spot.HOME)
    np.testing.assert_array_equal(env.unwrapped.task_settings.home, spot.HOME)
    np.testing.assert_array_equal(model.actuator_gainprm[:, 0], 500.0)  # Menagerie's servos
    np.testing.assert_array_equal(model.actuator_biasprm[:, 2], -40.0)
    assert model.opt.timestep == 0.002 and env.unwrapped.frame_skip == 10
    names = [model.sensor(i).name for i in range(5)]
    assert names == ["FR_floor_contact", "FL_floor_contact", "HR_floor_contact",
                     "HL_floor_contact", "body_floor_contact"]  # fmt: skip
    # Playground's Spot ranges and action scale
    settings = env.unwrapped.task_settings
    np.testing.assert_array_equal(settings.command_high, [1.0, 0.8, 1.0])
    assert settings.action_scale == 0.3


def test_standing_at_zero_action_touches_with_four_feet_and_nothing_else():
    env = gym.make(RAW_ID, command=(0.0, 0.0, 0.0))
    env.reset(seed=0)
    for _ in range(100):
        obs, _, terminated, _, _ = env.step(np.zeros(12))
        assert not terminated
    np.testing.assert_array_equal(obs[-4:], 1.0)  # the four contact flags
    assert 0.40 < env.unwrapped.data.qpos[2] < 0.47  # the trunk at about home height


def test_the_foot_space_legs_are_spots_in_the_tasks_leg_order():
    foot = layer(gym.make(FOOT_ID))
    assert foot.legs.names == ("fr", "fl", "hr", "hl")
    joints = [j for leg in foot.legs.geometries for j in leg.joints]
    assert joints == [
        f"{leg}_{part}" for leg in ("fr", "fl", "hr", "hl") for part in ("hx", "hy", "kn")
    ]
    model = foot.unwrapped.model
    named = [model.joint(int(model.actuator_trnid[a, 0])).name for a in foot.servos]
    assert named == joints  # each leg joint's own servo
    assert foot.trajectory.body_height == spot.SPOT_FOOT["body_height"]
    # a user's keyword still wins over the robot's
    assert layer(gym.make(FOOT_ID, body_height=0.42)).trajectory.body_height == 0.42


def test_servo_targets_put_the_feet_on_their_targets():
    """MuJoCo's FK of each physics step's servo targets against the step's foot targets."""
    env = make_foot("Spot", command=(0.5, 0.0, 0.0))
    foot = layer(env)
    env.reset(seed=1)
    model = env.unwrapped.model
    data = mujoco.MjData(model)
    feet = [model.geom(name).id for name in spot.SPOT_BODY.feet]
    rng = np.random.default_rng(1)
    for _ in range(3):
        *_, info = env.step(rng.uniform(-1, 1, 8))
        assert info["ik_projected"] == 0
        for command, targets in zip(foot._commands, info["foot_target"], strict=True):
            data.qpos[:7] = [0, 0, 0, 1, 0, 0, 0]
            data.qpos[7:] = command  # actuator order is qpos[7:] order on Spot
            mujoco.mj_kinematics(model, data)
            np.testing.assert_allclose(data.geom_xpos[feet], targets, rtol=0, atol=1e-6)


def test_joint_space_gaits_in_spots_leg_order():
    trot, bound = spot.GAITS["trot"], spot.GAITS["bound"]
    fl, fr, hl, hr = 1, 4, 7, 10  # the thighs (hy) of fl, fr, hl, hr
    assert trot[fr] == trot[hl] and trot[fl] == trot[hr] and trot[fr] != trot[fl]
    assert bound[fl] == bound[fr] and bound[hl] == bound[hr] and bound[fl] != bound[hl]
    ring = spot.COUPLING[:4]  # FR -> FL -> RL -> RR -> FR
    assert ring == [(fr, fl), (fl, hl), (hl, hr), (hr, fr)]


def test_joint_space_cpg_starts_at_home_not_at_straight_legs(monkeypatch):
    env = gym.make(CPG_ID)
    env.reset(seed=0)
    first = []
    real_step = mujoco.mj_step

    def recording_step(model, data, nstep=1):
        first.append(data.ctrl.copy())
        real_step(model, data, nstep)

    monkeypatch.setattr(mujoco, "mj_step", recording_step)
    env.step(np.zeros(env.action_space.shape))
    np.testing.assert_allclose(first[0], spot.HOME, atol=0.02)  # one physics step from home


@pytest.mark.parametrize("env_id", [CPG_ID, FOOT_ID])
def test_open_loop_presets_walk_forward_without_falling(env_id):
    from agents.open_loop import open_loop_agent

    agent = open_loop_agent(env_id)
    env = gym.make(agent.env_id, **agent.env_kwargs)
    for seed in (0, 1):
        obs, _ = env.reset(seed=seed, options={"command": (0.0, 0.0, 0.0)})
        start = env.unwrapped.data.qpos[:2].copy()
        for _ in range(500):
            obs, _, terminated, _, _ = env.step(agent.act(obs))
            assert not terminated
        dx, dy = env.unwrapped.data.qpos[:2] - start
        assert dx > 7.0 and abs(dy) < dx / 2, (dx, dy)  # over 0.7 m/s forward


def test_missing_assets_name_the_pip_command(monkeypatch):
    from cpg_env.robots import quadruped

    monkeypatch.setattr(quadruped.importlib.util, "find_spec", lambda name: None)
    spot._compiled_spot.cache_clear()
    with pytest.raises(ImportError) as err:
        gym.make(RAW_ID)
    message = str(err.value)
    assert 'pip install -e ".[spot]"' in message and "\n" not in message
    assert "boston_dynamics_spot" in message
    monkeypatch.undo()
    spot._compiled_spot.cache_clear()
