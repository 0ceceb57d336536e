"""The Go1 (cpg_env/Go1-v0, cpg_env/Go1Raw-v0): frames, commands, termination, reward terms and
servos, each against a reference computed here; the registry-wide checks are in test_envs.py
and test_vector.py."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import cpg_env
from cpg_env.robots import go1
from cpg_env.wrappers import CPGAction, actuator_kinds

DT = 0.02


def quat(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.r_[np.cos(angle / 2), np.sin(angle / 2) * axis]


def rotation(axis, angle):
    """Rodrigues' formula: the matrix of a rotation by angle about axis (body to world)."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def robot(env):
    return env.unwrapped


def set_pose(env, qpos, qvel=None):
    r = robot(env)
    r.set_state(qpos, np.zeros(r.model.nv) if qvel is None else qvel)


def part(obs, name):
    start = 0
    for key, size in go1.OBSERVATION_STRUCTURE.items():
        if key == name:
            return obs[start : start + size]
        start += size
    raise KeyError(name)


def test_observation_frames_against_rodrigues():
    env = gym.make("cpg_env/Go1Raw-v0", command=(0.3, -0.2, 0.5))
    env.reset(seed=0)
    axis, angle = [0.3, -0.5, 0.8], 0.7
    qpos = robot(env).init_qpos.copy()
    qpos[3:7] = quat(axis, angle)
    qpos[7:] += 0.05
    qvel = np.linspace(-1, 1, 18)
    set_pose(env, qpos, qvel)
    obs = robot(env)._get_obs()
    R = rotation(axis, angle)
    np.testing.assert_allclose(part(obs, "gravity"), R.T @ [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(part(obs, "linear_velocity"), R.T @ qvel[:3], atol=1e-12)
    # MuJoCo's own frame of the trunk agrees (after mj_forward, xmat is the current pose)
    xmat = robot(env).data.xmat[robot(env).model.body("trunk").id].reshape(3, 3)
    np.testing.assert_allclose(xmat, R, atol=1e-12)
    np.testing.assert_array_equal(part(obs, "gyro"), qvel[3:6])
    np.testing.assert_allclose(part(obs, "joint_position"), 0.05, atol=1e-12)
    np.testing.assert_array_equal(part(obs, "joint_velocity"), qvel[6:])
    np.testing.assert_array_equal(part(obs, "command"), [0.3, -0.2, 0.5])
    np.testing.assert_allclose(go1.to_world(qpos[None, 3:7], qvel[None, 3:6])[0], R @ qvel[3:6])


def test_observation_structure_and_spaces():
    raw, cpg = gym.make("cpg_env/Go1Raw-v0"), gym.make("cpg_env/Go1-v0")
    assert sum(go1.OBSERVATION_STRUCTURE.values()) == 52
    assert robot(raw).observation_structure == dict(go1.OBSERVATION_STRUCTURE)
    assert raw.observation_space.shape == (52,) and raw.action_space.shape == (12,)
    layer = cpg.get_wrapper_attr("observation_structure")
    assert layer["robot"] == 52 and cpg.observation_space.shape == (52 + 6 * 12,)


def test_standing_at_home_touches_with_four_feet_and_holds():
    env = gym.make("cpg_env/Go1Raw-v0", reset_noise_scale=0.0, command=(0.0, 0.0, 0.0))
    env.reset(seed=0)
    for _ in range(50):
        obs, reward, terminated, _, info = env.step(np.zeros(12, np.float32))
    assert not terminated
    np.testing.assert_array_equal(part(obs, "foot_contact"), 1.0)
    np.testing.assert_allclose(part(obs, "joint_position"), 0.0, atol=0.08)  # calves sag
    assert 0.2 < robot(env).data.qpos[2] < 0.3
    assert isinstance(reward, float) and isinstance(terminated, bool)
    assert reward > 0  # pose and tracking of the zero command outweigh the penalties


def test_fixed_command_and_drawn_commands():
    env = gym.make("cpg_env/Go1-v0", command=[0.4, 0.1, -0.3])
    for seed in range(3):
        obs, info = env.reset(seed=seed)
        np.testing.assert_array_equal(info["command"], [0.4, 0.1, -0.3])
        np.testing.assert_array_equal(part(obs, "command"), [0.4, 0.1, -0.3])
    env = gym.make("cpg_env/Go1Raw-v0", command_range=[(0.5, 1.0), (0.0, 0.0), (-0.2, 0.2)])
    commands = np.array([env.reset(seed=s)[1]["command"] for s in range(20)])
    assert np.all((commands[:, 0] >= 0.5) & (commands[:, 0] <= 1.0))
    assert np.all(commands[:, 1] == 0.0) and np.all(np.abs(commands[:, 2]) <= 0.2)
    assert len(np.unique(commands[:, 0])) == 20
    np.testing.assert_array_equal(env.reset(seed=3)[1]["command"], commands[3])
    _, _, _, _, info = env.step(np.zeros(12))
    np.testing.assert_array_equal(info["command"], commands[3])


def test_termination_when_tipped_over_or_trunk_on_the_floor():
    env = gym.make("cpg_env/Go1Raw-v0", reset_noise_scale=0.0)
    env.reset(seed=0)
    upside_down = robot(env).init_qpos.copy()
    upside_down[2] = 0.6
    upside_down[3:7] = quat([1, 0, 0], 0.55 * np.pi)  # up axis just below the horizon
    set_pose(env, upside_down)
    _, reward, terminated, _, info = env.step(np.zeros(12))
    assert terminated and info["reward_termination"] == -1.0 * DT
    assert isinstance(terminated, bool)
    tilted = upside_down.copy()
    tilted[3:7] = quat([1, 0, 0], 0.45 * np.pi)  # in the air, tilted but not over
    set_pose(env, tilted)
    assert not env.step(np.zeros(12))[2]
    lying = robot(env).init_qpos.copy()
    lying[2] = 0.05  # upright, legs folded over the trunk, trunk box (half height 0.057) down
    lying[7:] = np.tile([0.0, 3.0, -2.7], 4)
    set_pose(env, lying)
    _, _, terminated, _, info = env.step(np.zeros(12))
    assert terminated and info["reward_termination"] == -DT


def test_reward_terms_at_a_known_state():
    settings = go1.QuadrupedSettings.create(
        (0.5, 0.0, 0.3), go1.COMMAND_RANGE, None, 0.25, 0.5, 0.0, dt=DT
    )
    task = go1.QuadrupedTask(settings)
    assert (go1.Go1Task, go1.Go1Settings) == (go1.QuadrupedTask, go1.QuadrupedSettings)  # old names
    task.reset(0, np.array([[0.5, 0.0, 0.3]]))
    yaw = np.pi / 2
    qpos = np.r_[0.0, 0.0, 0.3, quat([0, 0, 1], yaw), go1.HOME + 0.1]
    # world velocity (-0.1, 0.4, 0.2) is (0.4, 0.1, 0.2) in the trunk frame
    qvel = np.r_[-0.1, 0.4, 0.2, 0.1, -0.2, 0.5, np.full(12, 2.0)]
    force = np.r_[np.full(6, 3.0), np.full(6, -4.0)]
    ctrl = go1.HOME + 0.5 * 0.2  # action 0.2 everywhere
    sensors = np.array([1.0, 0.0, 0.0, 1.0, 0.0])
    reward, terminated, info = task.step(qpos[None], qvel[None], sensors[None], ctrl[None],
                                         force[None])  # fmt: skip
    w = go1.REWARD_WEIGHTS
    expected = {
        "tracking_lin_vel": np.exp(-((0.5 - 0.4) ** 2 + 0.1**2) / 0.25),
        "tracking_ang_vel": np.exp(-((0.3 - 0.5) ** 2) / 0.25),
        "lin_vel_z": 0.2**2,
        # world angular velocity: the trunk's (0.1, -0.2) rotated by 90 deg about z
        "ang_vel_xy": 0.2**2 + 0.1**2,
        "orientation": 0.0,
        "torques": np.sqrt(6 * 9 + 6 * 16) + 6 * 3 + 6 * 4,
        "action_rate": 12 * 0.2**2,
        "energy": 2.0 * (6 * 3 + 6 * 4),
        "feet_air_time": 0.0,  # no foot was in the air before
        "pose": np.exp(-0.01 * (1 + 1 + 0.1) * 4),
        "termination": 0.0,
    }
    assert set(expected) == set(w)
    for name, value in expected.items():
        np.testing.assert_allclose(info[f"reward_{name}"][0], w[name] * value * DT, atol=1e-12)
    total = sum(w[name] * value * DT for name, value in expected.items())
    np.testing.assert_allclose(reward[0], max(total, 0.0), atol=1e-12)
    assert not terminated[0]
    np.testing.assert_allclose(info["tracking_error_lin_vel"][0], np.sqrt(0.02), atol=1e-12)
    np.testing.assert_allclose(info["tracking_error_ang_vel"][0], 0.2, atol=1e-12)
    # Air time: feet FL and RR lift for 0.3 s (15 steps), then FL lands.
    air = np.array([1.0, 0.0, 0.0, 1.0, 0.0])
    for _ in range(14):
        task.step(qpos[None], qvel[None], air[None], ctrl[None], force[None])
    land = np.array([1.0, 1.0, 0.0, 1.0, 0.0])
    _, _, info = task.step(qpos[None], qvel[None], land[None], ctrl[None], force[None])
    np.testing.assert_allclose(
        info["reward_feet_air_time"][0], w["feet_air_time"] * (16 * DT - 0.1) * DT, atol=1e-12
    )


def test_reward_weights_keyword_overrides_one_term():
    env = gym.make("cpg_env/Go1Raw-v0", reward_weights={"pose": 0.0, "energy": -1.0})
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.full(12, 0.5))
    assert info["reward_pose"] == 0.0
    assert info["reward_energy"] < 0 and info["reward_tracking_lin_vel"] > 0
    with pytest.raises(ValueError, match="reward_weights got unknown term.s. posture; terms: "):
        gym.make("cpg_env/Go1Raw-v0", reward_weights={"posture": 1.0})
    with pytest.raises(ValueError, match=r"command must be 3 finite numbers .* got \[1, 2\]"):
        gym.make("cpg_env/Go1-v0", command=[1, 2])
    with pytest.raises(ValueError, match="action_scale must be a number > 0, got -1"):
        gym.make("cpg_env/Go1Raw-v0", action_scale=-1)


def record_physics(monkeypatch):
    """Record (ctrl, q, qdot) before and actuator_force after each mj_step."""
    rows = []
    real_step = mujoco.mj_step

    def recording_step(model, data, nstep=1):
        for _ in range(nstep):
            before = (data.ctrl.copy(), data.qpos[7:].copy(), data.qvel[6:].copy())
            real_step(model, data)
            rows.append((*before, data.actuator_force.copy()))

    monkeypatch.setattr(mujoco, "mj_step", recording_step)
    return rows


LIMIT = np.tile([23.7, 23.7, 35.55], 4)


@pytest.mark.parametrize(
    "env_id, kwargs, kp, kd",
    [
        ("cpg_env/Go1Raw-v0", {}, 100.0, 0.0),  # Menagerie's servos as they are
        ("cpg_env/Go1-v0", {}, 100.0, 0.0),
        ("cpg_env/Go1-v0", {"kp": 40.0, "kd": 1.5}, 40.0, 1.5),
    ],
)
def test_servo_force_is_clipped_pd_on_the_target(env_id, kwargs, kp, kd, monkeypatch):
    env = gym.make(env_id, **kwargs)
    env.reset(seed=1)
    env.action_space.seed(1)
    low, high = robot(env).model.actuator_ctrlrange.T
    rows = record_physics(monkeypatch)
    saturated = 0
    for _ in range(10):
        _, _, _, _, info = env.step(env.action_space.sample())
        recorded = np.array([r[3] for r in rows[-10:]])
        np.testing.assert_array_equal(info["actuator_force"], recorded)
    for ctrl, q, qdot, force in rows:
        pd = kp * (np.clip(ctrl, low, high) - q) - kd * qdot
        np.testing.assert_allclose(force, np.clip(pd, -LIMIT, LIMIT), rtol=1e-12, atol=1e-9)
        saturated += int(np.any(np.abs(pd) > LIMIT))
    if env_id.endswith("Raw-v0"):
        assert saturated > 0  # the limits were exercised
        # the targets are home + 0.5 * action, held over the env step
        np.testing.assert_array_equal(rows[-1][0], rows[-10][0])


def test_cpg_writes_each_target_to_the_servos(monkeypatch):
    env = gym.make("cpg_env/Go1-v0")
    env.reset(seed=0)
    rows = record_physics(monkeypatch)
    _, _, _, _, info = env.step(env.action_space.sample())
    np.testing.assert_array_equal(np.array([r[0] for r in rows]), info["cpg_output"])
    model = robot(env).model
    np.testing.assert_array_equal(model.actuator_gainprm[:, 0], 100.0)  # the robot's own gains
    np.testing.assert_array_equal(model.actuator_forcerange[:, 1], LIMIT)


def test_gait_presets_and_learned_phases():
    from cpg_env.foot_trajectory import GAITS as LEG_PATTERNS  # FR, FL, RR, RL

    # the thighs' ring FR -> FL -> RL -> RR, each hip and calf to its thigh
    ring = [(1, 4), (4, 10), (10, 7), (7, 1)]
    assert go1.COUPLING == ring + [(t, t + k) for t in (1, 4, 7, 10) for k in (-1, 1)]
    for gait, legs in LEG_PATTERNS.items():
        env = gym.make("cpg_env/Go1-v0", gait=gait)
        layer = env.get_wrapper_attr("action_layout")
        assert [b.name for b in layer] == ["amplitude", "frequency", "offset"]
        phases = go1.GAITS[gait]
        np.testing.assert_array_equal(phases[1::3], legs)  # thighs follow the leg pattern
        np.testing.assert_allclose(phases[2::3], np.asarray(legs) + np.pi / 2)
    trot = go1.GAITS["trot"]
    assert trot[1] == trot[10] and trot[4] == trot[7] and trot[1] != trot[4]  # FR-RL, FL-RR
    env = gym.make("cpg_env/Go1-v0", gait=None)
    assert "phase_shift" in [b.name for b in env.get_wrapper_attr("action_layout")]
    assert env.action_space.shape == (12 + 1 + len(go1.COUPLING) + 12,)
    with pytest.raises(ValueError, match="gait must be one of"):
        gym.make("cpg_env/Go1-v0", gait="gallop")


def test_open_loop_preset_walks_forward_without_falling():
    spec = cpg_env.robots.robot_for("cpg_env/Go1-v0")
    preset = dict(spec.open_loop)
    env = gym.make(spec.env_id, **preset.pop("make_kwargs"))
    action = env.get_wrapper_attr("action_for")(**preset)
    env.reset(seed=0)
    start = robot(env).data.qpos[:2].copy()
    for _ in range(1000):
        _, _, terminated, truncated, _ = env.step(action)
        assert not terminated
    assert truncated
    dx, dy = robot(env).data.qpos[:2] - start
    assert dx > 2.0 and abs(dy) < dx, (dx, dy)


def test_missing_assets_name_the_pip_command(monkeypatch):
    monkeypatch.setattr(go1, "ASSETS_PACKAGE", "no_such_assets_package")
    with pytest.raises(ImportError) as err:
        gym.make("cpg_env/Go1-v0")
    message = str(err.value)
    assert 'pip install -e ".[go1]"' in message and "\n" not in message
    assert "envpool-assets-mujoco-large==0.4.0" in message


GENERAL = """
<mujoco>
  <worldbody>
    <body><joint name="a" type="hinge"/><geom size="0.1"/>
      <body pos="0 0 -0.3"><joint name="b" type="hinge"/><geom size="0.1"/></body>
    </body>
  </worldbody>
  <actuator>
    <general name="pd" joint="a" gainprm="30" biastype="affine" biasprm="0 -30 -2"/>
    {second}
  </actuator>
</mujoco>
"""


def test_general_affine_servo_is_accepted_and_others_are_named():
    motor = '<motor name="m" joint="b"/>'
    model = mujoco.MjModel.from_xml_string(GENERAL.format(second=motor))
    assert actuator_kinds(model).tolist() == ["servo", "motor"]
    velocity = '<velocity name="spin" joint="b" kv="3"/>'
    model = mujoco.MjModel.from_xml_string(GENERAL.format(second=velocity))
    with pytest.raises(ValueError) as err:
        actuator_kinds(model)
    message = str(err.value)
    assert "actuator 1 ('spin': mjTRN_JOINT on mjJNT_HINGE joint 'b'" in message
    assert "mjBIAS_AFFINE bias [0.0, 0.0, -3.0]" in message
    assert "CPGAction drives motors" in message


def test_torque_mode_refuses_servos():
    with pytest.raises(ValueError, match="torque mode needs motors, got position servos on FR_hip"):
        gym.make("cpg_env/Go1-v0", mode="torque")


def test_mixed_servo_and_motor_model_in_position_mode():
    """The general servo keeps its gains, the motor becomes a PD servo with the given ones."""
    from gymnasium.envs.mujoco import MujocoEnv

    class Pendulum(MujocoEnv):
        metadata = {"render_modes": ["rgb_array"], "render_fps": 500}

        def __init__(self, path):
            super().__init__(path, 1, observation_space=gym.spaces.Box(-np.inf, np.inf, (4,)))
            self._ctrl_cost_weight = 0.0

        def step(self, action):
            self.do_simulation(action, 1)
            return np.r_[self.data.qpos, self.data.qvel], 0.0, False, False, {}

        def reset_model(self):
            return np.r_[self.data.qpos, self.data.qvel]

    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "p.xml"
        path.write_text(GENERAL.format(second='<motor name="m" joint="b" gear="2"/>'))
        env = CPGAction(Pendulum(str(path)), amplitude=0.3, frequency={"low": 1, "high": 2},
                        kp=[30.0, 10.0], kd=[2.0, 1.0])  # fmt: skip
    model = env.unwrapped.model
    np.testing.assert_array_equal(model.actuator_gainprm[:, 0], [30.0, 5.0])  # kp / gear
    np.testing.assert_array_equal(model.actuator_biasprm[:, 1:3], [[-30, -2], [-2.5, -0.25]])
    assert env.actuator_kinds == ("servo", "motor")


def test_playground_physics_is_playgrounds_feet_only_model_and_settings():
    env = gym.make("cpg_env/Go1Raw-v0", physics="playground", reset_noise_scale=0.0)
    robot = env.unwrapped
    model = robot.model
    assert robot.frame_skip == 5 and model.opt.timestep == 0.004 and robot.dt == 0.02
    assert model.opt.iterations == 1 and model.opt.ls_iterations == 5
    np.testing.assert_array_equal(model.actuator_gainprm[:, 0], 35.0)
    np.testing.assert_array_equal(model.dof_damping[6:], 0.5)
    home = model.keyframe("home").qpos[7:]
    np.testing.assert_array_equal(home[[0, 3, 6, 9]], [0.1, -0.1, 0.1, -0.1])
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(obs[9:21], 0.0)  # joint angles minus Playground's home
    for _ in range(50):  # zero action holds Playground's home pose, on four feet
        obs, *_ = env.step(np.zeros(12))
    np.testing.assert_array_equal(obs[48:52], 1.0)
    assert model.nsensor == 5 and abs(obs[9:21]).max() < 0.25  # kp 35: the calves sag 0.2 rad
    # only the feet collide with the floor: the trunk's contact sensor never fires
    assert not any(model.geom_contype[g] or model.geom_conaffinity[g]
                   for g in range(model.ngeom) if model.geom_bodyid[g] == 1)  # fmt: skip


def test_playground_physics_in_the_vector_env_equals_the_single_env():
    kwargs = {"physics": "playground", "command_schedule": "playground"}
    envs = gym.make_vec("cpg_env/Go1Raw-v0", num_envs=2, vectorization_mode="vector_entry_point",
                        **kwargs)  # fmt: skip
    singles = [gym.make("cpg_env/Go1Raw-v0", **kwargs) for _ in range(2)]
    obs, _ = envs.reset(seed=4)
    for i, env in enumerate(singles):
        np.testing.assert_array_equal(env.reset(seed=4 + i)[0], obs[i])
    rng = np.random.default_rng(1)
    steps = 0
    for steps in range(1, 61):  # noqa: B007  (counted for the check below)
        actions = rng.uniform(-0.2, 0.2, (2, 12))
        obs, reward, terminated, *_ = envs.step(actions)
        for i, env in enumerate(singles):
            o, r, *_ = env.step(actions[i])
            np.testing.assert_array_equal(env.unwrapped.data.qpos, envs.physics.qpos[i])
            np.testing.assert_allclose(o, obs[i], rtol=0, atol=1e-12)
            assert abs(r - reward[i]) < 1e-12
        if terminated.any():  # the next step would reset it in the vector env only
            break
    assert steps > 20


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"physics": "mjx"}, "physics must be one of menagerie, playground"),
        ({"physics": "playground", "scene": "rough"}, "flat scene only"),
    ],
)
def test_bad_physics_is_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("cpg_env/Go1Raw-v0", **kwargs)
