"""Spot and Barkour (cpg_env.robots.spot, cpg_env.robots.barkour): each robot's three ids on the
quadrupeds' shared env and the Go1's task.

Oracles: MuJoCo's forward kinematics of the servo targets (the feet of each commanded pose are on
the foot-space layer's targets), the models' own names, joint order and keyframes, and physics
rollouts of the open-loop presets (forward distance, no fall). Gymnasium's and SB3's checkers
for the joint-space and raw ids run in test_envs.py, the vector envs' equality in
test_vector.py, the legs' FK and IK against MuJoCo in test_legs.py.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

from cpg_env.foot_space import FootSpaceCPG
from cpg_env.robots import barkour, make_foot, robot_for, spot


@dataclass(frozen=True)
class Case:
    name: str
    module: object
    gains: tuple[float, float]  # kp, kv of every servo
    timestep: float
    frame_skip: int
    command_high: tuple[float, float, float]
    legs: tuple[str, ...]  # the foot-space layer's, in the task's order FR, FL, RR, RL
    parts: tuple[str, str, str]  # joint names: "{leg}" and "{part}"
    joint: str  # format of a joint's name
    feet: str  # "geom" or "site": where MuJoCo puts each foot (the IK's foot point)
    foot: str  # format of that geom's or site's name
    trunk_height: tuple[float, float]  # standing at home, m
    thighs: tuple[int, int, int, int]  # channel of the FR, FL, RR, RL hip pitch
    joint_walk: float | None  # m the joint-space open loop goes in 10 s; None: it only stays up


SPOT = Case(
    "Spot",
    spot,
    (500.0, 40.0),
    0.002,
    10,
    (1.0, 0.8, 1.0),
    ("fr", "fl", "hr", "hl"),
    ("hx", "hy", "kn"),
    "{leg}_{part}",
    "geom",
    "{LEG}",
    (0.40, 0.47),
    (4, 1, 10, 7),
    5.0,
)
BARKOUR = Case(
    "Barkour",
    barkour,
    (50.0, 0.5),
    0.001,
    20,
    (1.5, 0.8, 0.7),
    ("front_right", "front_left", "hind_right", "hind_left"),
    ("abduction", "hip", "knee"),
    "{part}_{leg}",
    "site",
    "foot_{leg}",
    (0.22, 0.28),
    (7, 1, 10, 4),
    None,  # its joint-space open loop stays up but does not walk (cpg_env/robots/barkour.py)
)
CASES = [pytest.param(SPOT, id="Spot"), pytest.param(BARKOUR, id="Barkour")]


def ids(case: Case) -> tuple[str, str, str]:
    return (f"cpg_env/{case.name}Foot-v0", f"cpg_env/{case.name}Raw-v0",
            f"cpg_env/{case.name}-v0")  # fmt: skip


def layer(env) -> FootSpaceCPG:
    while not isinstance(env, FootSpaceCPG):
        env = env.env
    return env


@pytest.mark.parametrize("case", CASES)
def test_ids_are_one_registry_row(case):
    foot_id, raw_id, cpg_id = ids(case)
    robot = robot_for(foot_id)
    assert (robot.name, robot.key, robot.env_id, robot.raw_env_id) == (
        case.name, case.name.lower(), cpg_id, raw_id)  # fmt: skip
    assert {foot_id, raw_id, cpg_id} <= set(gym.registry)
    assert robot.foot_kwargs == getattr(case.module, f"{case.name.upper()}_FOOT")


@pytest.mark.parametrize("case", CASES)
def test_foot_space_passes_gymnasiums_and_sb3s_checkers(case):
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    foot_id = ids(case)[0]
    env = gym.make(foot_id, step_direction={"low": -1.5, "high": 1.5})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=r".*Box observation space (min|max)imum value")
        warnings.filterwarnings("ignore", message=r".*is different from the unwrapped version")
        gym_check_env(layer(env), skip_render_check=True)
        sb3_checker.check_env(gym.make(foot_id), warn=True, skip_render_check=True)


@pytest.mark.parametrize("case", CASES)
def test_the_model_is_menageries_with_the_tasks_sensors(case):
    env = gym.make(ids(case)[1])
    model, home = env.unwrapped.model, case.module.HOME
    assert (
        tuple(model.joint(int(j)).name for j in model.actuator_trnid[:, 0]) == case.module.CHANNELS
    )
    np.testing.assert_array_equal(model.keyframe("home").qpos[7:], home)
    np.testing.assert_array_equal(env.unwrapped.task_settings.home, home)
    kp, kv = case.gains  # Menagerie's servos
    np.testing.assert_array_equal(model.actuator_gainprm[:, 0], kp)
    np.testing.assert_array_equal(model.actuator_biasprm[:, 1:3], [[-kp, -kv]] * 12)
    assert model.opt.timestep == case.timestep and env.unwrapped.frame_skip == case.frame_skip
    feet = case.module.__dict__[f"{case.name.upper()}_BODY"].feet
    names = [model.sensor(i).name for i in range(5)]
    assert names == [f"{f}_floor_contact" for f in feet] + [f"{case.module.TRUNK}_floor_contact"]
    settings = env.unwrapped.task_settings  # Playground's ranges and action scale
    np.testing.assert_array_equal(settings.command_high, case.command_high)
    assert settings.action_scale == 0.3


@pytest.mark.parametrize("case", CASES)
def test_standing_at_zero_action_touches_with_four_feet(case):
    env = gym.make(ids(case)[1], command=(0.0, 0.0, 0.0))
    env.reset(seed=0)
    for _ in range(100):
        obs, _, terminated, _, _ = env.step(np.zeros(12))
        assert not terminated
    np.testing.assert_array_equal(obs[-4:], 1.0)  # the four contact flags
    low, high = case.trunk_height
    assert low < env.unwrapped.data.qpos[2] < high


@pytest.mark.parametrize("case", CASES)
def test_the_foot_space_legs_are_the_robots_in_the_tasks_leg_order(case):
    foot_id = ids(case)[0]
    foot = layer(gym.make(foot_id))
    assert foot.legs.names == case.legs
    joints = [j for leg in foot.legs.geometries for j in leg.joints]
    assert joints == [case.joint.format(leg=leg, part=p) for leg in case.legs for p in case.parts]
    model = foot.unwrapped.model
    named = [model.joint(int(model.actuator_trnid[a, 0])).name for a in foot.servos]
    assert named == joints  # each leg joint's own servo
    defaults = getattr(case.module, f"{case.name.upper()}_FOOT")
    assert foot.trajectory.body_height == defaults["body_height"]
    # a user's keyword still wins over the robot's
    assert layer(gym.make(foot_id, body_height=0.21)).trajectory.body_height == 0.21


@pytest.mark.parametrize("case", CASES)
def test_servo_targets_put_the_feet_on_their_targets(case):
    """MuJoCo's FK of each physics step's servo targets against the step's foot targets."""
    env = make_foot(case.name, command=(0.5, 0.0, 0.0))
    foot = layer(env)
    env.reset(seed=1)
    model = env.unwrapped.model
    data = mujoco.MjData(model)
    kind = mujoco.mjtObj.mjOBJ_GEOM if case.feet == "geom" else mujoco.mjtObj.mjOBJ_SITE
    points = [mujoco.mj_name2id(model, kind, case.foot.format(leg=leg, LEG=leg.upper()))
              for leg in case.legs]  # fmt: skip
    rng = np.random.default_rng(1)
    for _ in range(3):
        *_, info = env.step(rng.uniform(-1, 1, 8))
        assert info["ik_projected"] == 0
        for command, targets in zip(foot._commands, info["foot_target"], strict=True):
            data.qpos[:7] = [0, 0, 0, 1, 0, 0, 0]
            data.qpos[7:] = command  # actuator order is qpos[7:] order on both
            mujoco.mj_kinematics(model, data)
            where = data.geom_xpos if case.feet == "geom" else data.site_xpos
            np.testing.assert_allclose(where[points], targets, rtol=0, atol=1e-6)


@pytest.mark.parametrize("case", CASES)
def test_joint_space_gaits_in_the_robots_leg_order(case):
    trot, bound = case.module.GAITS["trot"], case.module.GAITS["bound"]
    fr, fl, rr, rl = case.thighs
    assert trot[fr] == trot[rl] and trot[fl] == trot[rr] and trot[fr] != trot[fl]
    assert bound[fl] == bound[fr] and bound[rl] == bound[rr] and bound[fl] != bound[rl]
    assert case.module.COUPLING[:4] == [(fr, fl), (fl, rl), (rl, rr), (rr, fr)]  # the ring


@pytest.mark.parametrize("case", CASES)
def test_joint_space_cpg_starts_at_home_not_at_zero(case, monkeypatch):
    env = gym.make(ids(case)[2])
    env.reset(seed=0)
    first = []
    real_step = mujoco.mj_step

    def recording_step(model, data, nstep=1):
        first.append(data.ctrl.copy())
        real_step(model, data, nstep)

    monkeypatch.setattr(mujoco, "mj_step", recording_step)
    env.step(np.zeros(env.action_space.shape))
    np.testing.assert_allclose(first[0], case.module.HOME, atol=0.02)  # one physics step on


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("layer_id", [0, 2], ids=["foot space", "joint space"])
def test_open_loop_presets_walk_forward_without_falling(case, layer_id):
    from agents.open_loop import open_loop_agent

    agent = open_loop_agent(ids(case)[layer_id])
    env = gym.make(agent.env_id, **agent.env_kwargs)
    for seed in (0, 1):
        obs, _ = env.reset(seed=seed, options={"command": (0.0, 0.0, 0.0)})
        start = env.unwrapped.data.qpos[:2].copy()
        for _ in range(500):
            obs, _, terminated, _, _ = env.step(agent.act(obs))
            assert not terminated
        dx, dy = env.unwrapped.data.qpos[:2] - start
        least = 5.0 if layer_id == 0 else case.joint_walk  # m in 10 s
        if least is not None:
            assert dx > least and abs(dy) < dx / 2, (dx, dy)


@pytest.mark.parametrize("case", CASES)
def test_missing_assets_name_the_pip_command(case, monkeypatch):
    from cpg_env.robots import quadruped

    compiled = getattr(case.module, f"_compiled_{case.name.lower()}")
    monkeypatch.setattr(quadruped.importlib.util, "find_spec", lambda name: None)
    compiled.cache_clear()
    with pytest.raises(ImportError) as err:
        gym.make(ids(case)[1])
    message = str(err.value)
    assert f'pip install -e ".[{case.name.lower()}]"' in message and "\n" not in message
    monkeypatch.undo()
    compiled.cache_clear()
