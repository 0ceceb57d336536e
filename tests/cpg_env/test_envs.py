"""Registered robots and the CPGAction wrapper, checked with Gymnasium's and SB3's own checkers."""

from __future__ import annotations

import pickle
import subprocess
import sys
import warnings

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import cpg_env
from cpg_env import ENV_IDS, RAW_ENV_IDS, RAW_TWIN, CPGAction

ALL_IDS = ENV_IDS + RAW_ENV_IDS


def rollout(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, reward, terminated, truncated, _ = env.step(a)
        out.append(np.append(obs, reward))
        if terminated or truncated:
            break
    return out


def cpg_wrapper(env) -> CPGAction:
    while not isinstance(env, CPGAction):
        env = env.env
    return env


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_sb3_check_env_without_warnings(env_id):
    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check_env(env, warn=True, skip_render_check=True)


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_gymnasium_check_env(env_id):
    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # Gymnasium's own MuJoCo envs have unbounded observation spaces, which its checker
        # reports; that is the robot's space, inherited on purpose.
        warnings.filterwarnings("ignore", message=r".*Box observation space (min|max)imum value")
        # A CPG robot is a wrapper by design; check what the policy sees, the CPGAction.
        warnings.filterwarnings("ignore", message=r".*is different from the unwrapped version")
        target = env.unwrapped if env_id in RAW_ENV_IDS else cpg_wrapper(env)
        gym_check_env(target, skip_render_check=True)


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_seeded_determinism(env_id):
    env = gym.make(env_id)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(50)]
    a, b, c = (rollout(env, s, actions) for s in (3, 3, 4))
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[0], c[0])


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_random_rollout_finite_and_inside_space(env_id):
    env = gym.make(env_id)
    env.action_space.seed(1)
    obs, _ = env.reset(seed=1)
    for _ in range(1000):
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        assert np.all(np.isfinite(obs)) and np.isfinite(reward)
        assert env.observation_space.contains(obs)
        if terminated or truncated:
            obs, _ = env.reset()


@pytest.mark.parametrize(
    "name, v5",
    [("Swimmer", "Swimmer-v5"), ("Ant", "Ant-v5"), ("Hopper", "Hopper-v5"),
     ("Walker2d", "Walker2d-v5"), ("Humanoid", "Humanoid-v5")],
)  # fmt: skip
def test_raw_twin_is_the_gymnasium_robot(name, v5):
    """Step for step, the Gymnasium robot given the twin's actions in its own units (the
    Humanoid's twin normalises them: ctrl = 0.4 * action)."""
    twin, ref = gym.make(RAW_TWIN[f"cpg_env/{name}-v0"]), gym.make(v5)
    assert twin.spec.max_episode_steps == ref.spec.max_episode_steps
    twin.action_space.seed(0)
    actions = [twin.action_space.sample() for _ in range(100)]
    low, high = ref.unwrapped.model.actuator_ctrlrange.T
    scaled = actions
    if not np.array_equal(twin.action_space.low, ref.action_space.low):
        assert np.array_equal(twin.action_space.low, -np.ones_like(low))
        scaled = [(high + low) / 2 + (high - low) / 2 * a.astype(np.float64) for a in actions]
    for x, y in zip(rollout(twin, 5, actions), rollout(ref, 5, scaled), strict=True):
        np.testing.assert_array_equal(x, y)


def test_halfcheetah_twin_matches_gymnasium_model():
    """Compiled without settotalmass warnings, the model is the same (the mass was rescaled)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = gym.make("HalfCheetah-v5").unwrapped.model
    ours = gym.make("cpg_env/HalfCheetahRaw-v0").unwrapped.model
    np.testing.assert_array_equal(ours.body_mass, ref.body_mass)
    np.testing.assert_array_equal(ours.body_inertia, ref.body_inertia)
    np.testing.assert_array_equal(ours.dof_M0, ref.dof_M0)


def test_no_mujoco_output_and_no_log_file(tmp_path):
    code = (
        "import gymnasium as gym, cpg_env\n"
        "for i in cpg_env.ENV_IDS + cpg_env.RAW_ENV_IDS:\n"
        "    e = gym.make(i); e.reset(seed=0); e.step(e.action_space.sample())\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout == "" and done.stderr == ""
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_make_without_prior_import():
    code = (
        "import gymnasium as gym\n"
        "env = gym.make('cpg_env:cpg_env/Swimmer5-v0')\n"
        "print(env.action_space.shape)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "(15,)"


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_every_physics_step_gets_its_own_command(env_id, monkeypatch):
    env = gym.make(env_id)
    wrapper = cpg_wrapper(env)
    frame_skip = env.unwrapped.frame_skip
    env.reset(seed=0)
    recorded = []
    real_step = mujoco.mj_step

    def recording_step(model, data, *args):
        recorded.append(data.ctrl.copy())
        real_step(model, data, *args)

    monkeypatch.setattr(mujoco, "mj_step", recording_step)
    env.action_space.seed(0)
    for _ in range(5):
        recorded.clear()
        _, _, _, _, info = env.step(env.action_space.sample())
        ctrl = np.array(recorded)
        assert ctrl.shape == (frame_skip, env.unwrapped.model.nu)
        assert np.all(np.abs(np.diff(ctrl, axis=0)) > 0)  # every substep differs
        # channel c drives the actuator of joint channels[c]
        np.testing.assert_array_equal(ctrl[:, wrapper.actuators], info["cpg_output"])


def test_ant_channels_follow_joint_names():
    wrapper = cpg_wrapper(gym.make("cpg_env/Ant-v0"))
    model = wrapper.unwrapped.model
    joints = [model.joint(int(model.actuator_trnid[i, 0])).name for i in wrapper.actuators]
    assert tuple(joints) == wrapper.channels == cpg_env.robots.ant.CHANNELS
    assert list(wrapper.actuators) == [2, 3, 4, 5, 6, 7, 0, 1]


def mean_command_change(env, steps=300, seed=0):
    """Mean |change of the applied actuator force| per physics step under random actions."""
    env.reset(seed=seed)
    env.action_space.seed(seed)
    forces = []
    for _ in range(steps):
        _, _, terminated, truncated, info = env.step(env.action_space.sample())
        forces.extend(info["actuator_force"])
        if terminated or truncated:
            break
    return np.abs(np.diff(np.array(forces), axis=0)).mean()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_commands_jump_far_less_than_the_raw_twin(env_id):
    cpg, raw = (
        mean_command_change(gym.make(env_id)),
        mean_command_change(gym.make(RAW_TWIN[env_id])),
    )
    assert cpg < raw / 3, (cpg, raw)


def test_nan_action_raises_before_touching_the_simulation():
    env = gym.make("cpg_env/Swimmer-v0")
    env.reset(seed=0)
    qpos, time = env.unwrapped.data.qpos.copy(), env.unwrapped.data.time
    state = cpg_wrapper(env).cpg.state
    action = np.zeros(env.action_space.shape, np.float32)
    action[[1, 4]] = [np.nan, np.inf]
    with pytest.raises(ValueError, match=r"action must be finite, got \[nan, inf\] at \[1, 4\]"):
        env.step(action)
    np.testing.assert_array_equal(env.unwrapped.data.qpos, qpos)
    assert env.unwrapped.data.time == time
    np.testing.assert_array_equal(cpg_wrapper(env).cpg.state, state)


def test_wrong_action_shape_raises():
    env = gym.make("cpg_env/Swimmer-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must have shape \(6,\), got \(5,\)"):
        env.step(np.zeros(5))


def test_out_of_range_actions_are_clipped():
    env = gym.make("cpg_env/HalfCheetah-v0")
    big = np.linspace(-5, 5, env.action_space.shape[0])
    a = rollout(env, 0, [big] * 20)
    b = rollout(env, 0, [np.clip(big, -1, 1)] * 20)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)


def test_reward_charges_the_applied_forces():
    env = gym.make("cpg_env/Swimmer-v0")
    env.reset(seed=0)
    weight = env.unwrapped._ctrl_cost_weight
    for _ in range(20):
        _, reward, _, _, info = env.step(np.ones(env.action_space.shape))
        cost = weight * np.square(info["actuator_force"]).sum(axis=1).mean()
        assert cost > 0
        np.testing.assert_allclose(info["reward_ctrl"], -cost)
        np.testing.assert_allclose(reward, info["reward_forward"] - cost)
        # the applied force is what MuJoCo used: the joint torque is gear times it
        np.testing.assert_allclose(
            env.unwrapped.data.qfrc_actuator[-2:],
            info["actuator_force"][-1] * env.unwrapped.model.actuator_gear[:, 0],
        )


def test_reset_starts_from_rest_with_seeded_phases():
    env = gym.make("cpg_env/Ant-v0")
    obs, info = env.reset(seed=0)
    n = 8
    features = obs[-6 * n :]
    np.testing.assert_array_equal(features[2 * n :], 0.0)  # r, delta and their rates
    phases = info["cpg_state"][:n]
    obs2, info2 = env.reset(seed=1)
    assert not np.allclose(info2["cpg_state"][:n], phases)
    np.testing.assert_allclose(np.sin(phases), features[:n])


def test_info_carries_cpg_state_and_commands():
    env = gym.make("cpg_env/Swimmer5-v0")
    env.reset(seed=0)
    _, _, _, _, info = env.step(env.action_space.sample())
    assert info["cpg_state"].shape == (25,)
    assert info["cpg_output"].shape == (4, 5)
    assert info["actuator_force"].shape == (4, 5)


def test_pickle_round_trip():
    env = gym.make("cpg_env/Ant-v0")
    copy = pickle.loads(pickle.dumps(env))
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(30)]
    for x, y in zip(rollout(env, 2, actions), rollout(copy, 2, actions), strict=True):
        np.testing.assert_array_equal(x, y)


@pytest.mark.slow
def test_subproc_vec_env_with_two_workers():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    vec = make_vec_env("cpg_env:cpg_env/Swimmer-v0", n_envs=2, seed=0, vec_env_cls=SubprocVecEnv)
    try:
        obs = vec.reset()
        assert obs.shape == (2, 20)
        for _ in range(10):
            obs, rewards, dones, infos = vec.step(np.zeros((2, 6), np.float32))
        assert np.all(np.isfinite(obs)) and not np.array_equal(obs[0], obs[1])
    finally:
        vec.close()


def test_wrapper_works_on_another_mujoco_robot():
    env = CPGAction(
        gym.make("Hopper-v5").unwrapped,
        amplitude={"low": 0.0, "high": 0.5},
        frequency=1.0,
        offset=0.0,
        kp=100.0,
        kd=5.0,
    )
    assert env.action_space.shape == (3,)
    assert env.channels == ("thigh_joint", "leg_joint", "foot_joint")
    env.reset(seed=0)
    obs, reward, *_ = env.step(env.action_space.sample())
    assert obs.shape == (11 + 18,) and np.isfinite(reward)


def test_torque_mode_scales_into_ctrlrange():
    env = gym.make("cpg_env/Swimmer-v0", mode="torque", amplitude=1.0, offset=0.25)
    env.reset(seed=0)
    for _ in range(100):
        _, _, _, _, info = env.step(env.action_space.sample())
    np.testing.assert_allclose(info["actuator_force"], np.clip(info["cpg_output"], -1, 1))
    assert env.action_space.shape == (2,)  # frequency and one phase shift learned


BAD_WRAPPER = [
    (dict(mode="velocity"), "mode must be one of"),
    (dict(amplitude={"low": 1.0, "high": 0.5}), "amplitude: high must be >= low"),
    (dict(amplitude={"low": -1.0, "high": 0.5}), r"amplitude\['low'\] must be >= 0"),
    (dict(offset=[0.0, 0.0, 0.0]), r"offset must be a number or 2 numbers, got shape \(3,\)"),
    (dict(kp=None), "position mode needs PD gains kp and kd"),
    (dict(kp=-1.0), "kp must be > 0"),
    (dict(channels=["motor1_rot", "nope"]), "channels must name each actuated joint once"),
    (dict(frequency={"low": 0.1, "high": np.nan}), "must be finite"),
    (
        dict(amplitude={"lo": 0.0, "hi": 1.0}),
        r"amplitude must be a value or a range \{'low': ..., 'high': ...\}, "
        r"got keys \['hi', 'lo'\]",
    ),
]


@pytest.mark.parametrize("kwargs, message", BAD_WRAPPER)
def test_bad_wrapper_settings_raise(kwargs, message):
    with pytest.raises(ValueError, match=message):
        gym.make("cpg_env/Swimmer-v0", **kwargs)


def test_unknown_gait_raises():
    with pytest.raises(ValueError, match="gait must be one of"):
        gym.make("cpg_env/Ant-v0", gait="gallop")


def test_action_for_maps_values_into_the_action():
    env = gym.make("cpg_env/Swimmer-v0")
    action_for = env.get_wrapper_attr("action_for")
    env.reset(seed=0)
    env.step(action_for(amplitude=0.9, frequency=0.5, phase_shift=0.4, offset=[0.1, -0.1]))
    cpg = cpg_wrapper(env).cpg
    np.testing.assert_allclose(cpg.R.ravel(), 0.9)
    np.testing.assert_allclose(cpg.omega.ravel(), 2 * np.pi * 0.5, rtol=1e-6)
    np.testing.assert_allclose(cpg.dp.ravel(), 0.4, rtol=1e-6)
    np.testing.assert_allclose(cpg.offset.ravel(), [0.1, -0.1], atol=1e-7)
    with pytest.raises(ValueError, match="amplitude must lie in"):
        action_for(amplitude=5.0)


@pytest.mark.parametrize(
    "env_id, keyword",
    [("cpg_env/Swimmer-v0", "amplitud"), ("cpg_env/Ant-v0", "kpp"), ("cpg_env/AntRaw-v0", "kp")],
)
def test_unknown_keyword_names_it_and_lists_the_valid_ones(env_id, keyword):
    with pytest.raises(cpg_env.robots.UnknownKeywordError) as err:
        gym.make(env_id, **{keyword: 1.0})
    message = str(err.value)
    assert "was raised from the environment creator" not in message  # Gymnasium's rewrite
    assert f"unknown keyword(s) {keyword};" in message and "\n" not in message
    assert "ctrl_cost_weight" in message and "render_mode" in message  # robot keywords
    assert "robot," not in message  # the registry's internal keyword is not offered
    if env_id in RAW_ENV_IDS:
        assert "CPG keywords" not in message
    else:
        assert "CPG keywords: channels, mode, amplitude" in message


def test_robot_and_cpg_keywords_are_routed():
    env = gym.make("cpg_env/Ant-v0", ctrl_cost_weight=0.1, kp=30.0, gait="pace")
    wrapper = cpg_wrapper(env)
    assert wrapper.ctrl_cost_weight == 0.1 and np.all(wrapper.kp == 30.0)
    assert env.unwrapped._ctrl_cost_weight == 0.1


def test_no_keyword_is_both_the_robots_and_its_cpg_layers():
    # such a keyword would reach one of them only (the foot-space layer's height once hid the
    # robot's render height)
    from cpg_env.foot_space import FOOT_SPACE_KWARGS

    for robot in cpg_env.ROBOTS.values():
        layers = [robot.cpg_keywords(), FOOT_SPACE_KWARGS if robot.foot_space else ()]
        for layer in layers:
            assert not set(robot.robot_keywords()) & set(layer), robot.name


def test_one_joint_swimmer_has_no_phase_shift_block():
    env = gym.make("cpg_env/Swimmer5-v0", n_joints=1)
    assert [block.name for block in cpg_wrapper(env).action_layout] == [
        "amplitude",
        "frequency",
        "offset",
    ]
    env.reset(seed=0)
    obs, reward, *_ = env.step(env.action_space.sample())
    assert env.action_space.shape == (3,) and np.isfinite(reward)


def test_wrapping_a_cpg_robot_again_is_refused():
    with pytest.raises(ValueError, match="already under CPG control"):
        CPGAction(gym.make("cpg_env/Swimmer-v0"), amplitude=1.0, frequency=1.0, kp=1.0, kd=1.0)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_observation_structure_and_action_layout_describe_the_spaces(env_id):
    env = gym.make(env_id)
    wrapper = cpg_wrapper(env)
    structure = wrapper.observation_structure
    raw = gym.make(RAW_TWIN[env_id])
    assert structure["robot"] == raw.observation_space.shape[0]
    assert sum(structure.values()) == env.observation_space.shape[0]
    assert set(structure.values()) - {structure["robot"]} == {wrapper.n_channels}
    obs, _ = env.reset(seed=0)
    n = wrapper.n_channels
    sin_phase = obs[structure["robot"] : structure["robot"] + n]
    np.testing.assert_allclose(sin_phase, np.sin(wrapper.cpg.phi.ravel()))
    starts = [block.start for block in wrapper.action_layout]
    sizes = [block.size for block in wrapper.action_layout]
    assert starts == list(np.cumsum([0, *sizes[:-1]]))
    assert sum(sizes) == env.action_space.shape[0]


@pytest.mark.parametrize("env_id", RAW_ENV_IDS + ENV_IDS)
def test_envs_report_the_force_and_velocity_of_every_physics_step(env_id):
    env = gym.make(env_id)
    robot = env.unwrapped
    env.reset(seed=0)
    recorded, moved = [], []
    real_step = mujoco.mj_step

    def recording_step(model, data, nstep=1):
        for _ in range(nstep):
            real_step(model, data)
            recorded.append(data.actuator_force.copy())
            moved.append(data.actuator_velocity.copy())

    action = env.action_space.sample()
    mujoco.mj_step = recording_step
    try:
        _, _, _, _, info = env.step(action)
    finally:
        mujoco.mj_step = real_step
    assert info["actuator_force"].shape == (robot.frame_skip, robot.model.nu)
    np.testing.assert_allclose(info["actuator_force"], np.array(recorded))
    np.testing.assert_array_equal(info["actuator_velocity"], np.array(moved))
    assert np.abs(np.diff(info["actuator_velocity"], axis=0)).max() > 0  # not one row repeated


def test_import_registers_without_sb3_or_torch():
    code = (
        "import sys, gymnasium as gym, cpg_env\n"
        "gym.make('cpg_env/Ant-v0').reset(seed=0)\n"
        "print(sorted(m for m in ('torch', 'stable_baselines3') if m in sys.modules))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


def test_keyword_list_follows_the_signature():
    import inspect

    params = set(inspect.signature(CPGAction.__init__).parameters) - {"self", "env"}
    # the robot's reward weight, and the gait command its gaits keyword makes
    assert set(cpg_env.wrappers.CPG_KWARGS) == params - {"ctrl_cost_weight", "gait_command"}


@pytest.mark.parametrize("env_id", [*ENV_IDS, "cpg_env/Go1Foot-v0"])
def test_registered_robots_step_through_gymnasiums_hook(env_id):
    """The CPG layer drives a registered robot through MujocoEnv._step_mujoco_simulation (a
    method of its class), not by replacing do_simulation on the instance."""
    robot = gym.make(env_id).unwrapped
    assert "do_simulation" not in vars(robot) and robot.commands_attached


def test_a_foreign_env_wrapped_by_hand_has_do_simulation_replaced():
    robot = gym.make("Swimmer-v5").unwrapped
    CPGAction(robot, amplitude=1.0, frequency={"low": 0.2, "high": 1.0}, kp=20.0, kd=2.0)
    assert "do_simulation" in vars(robot)


def test_a_raw_twin_wrapped_by_hand_steps_as_the_gymnasium_robot_wrapped_by_hand():
    """The hook path (a registered robot) and the replaced do_simulation (a foreign env)
    give the same numbers."""
    kwargs = dict(amplitude={"low": 0, "high": 1}, frequency={"low": 0.2, "high": 1.0})
    envs = [CPGAction(gym.make(i), **kwargs, kp=20.0, kd=2.0)
            for i in ("cpg_env/SwimmerRaw-v0", "Swimmer-v5")]  # fmt: skip
    actions = np.random.default_rng(0).uniform(-1, 1, (20, 3)).astype(np.float32)
    runs = [rollout(env, 7, actions) for env in envs]
    for x, y in zip(*runs, strict=True):
        np.testing.assert_array_equal(x, y)
