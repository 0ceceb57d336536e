"""The deploy contract (cpg_env.contract) and the NumPy runtime (cpg_env.deploy.Controller):
the controller, given only the robot's part of each observation, rebuilds the env's
observation and the servo targets of every physics step, for every kind of action layer, over
episodes with resets; it refuses a contract that does not match; it runs without torch, SB3,
Gymnasium or MuJoCo. The policy here is a random MLP written to ONNX (agents.export); trained
runs through the CLI are tests/agents/test_export.py's."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import cpg_env  # noqa: F401
from agents.export import Mlp, write_export
from cpg_env.contract import deploy_contract
from cpg_env.deploy import Controller, DeployError

ROOT = Path(__file__).resolve().parents[2]
CASES = {
    "joint CPG, motors made servos": ("cpg_env/Swimmer-v0", {}),
    "joint CPG, torque mode": (
        "cpg_env/Swimmer-v0",
        {"mode": "torque", "amplitude": {"low": 0, "high": 0.8}, "offset": 0.1},
    ),
    "joint CPG, Ant": ("cpg_env/Ant-v0", {}),
    "joint CPG, Go1 servos": ("cpg_env/Go1-v0", {}),
    "joint CPG, Spot, offsets starting at home": ("cpg_env/Spot-v0", {}),
    "foot-space CPG, Spot's legs": ("cpg_env/SpotFoot-v0", {}),
    "foot-space CPG, Barkour's signed joints": ("cpg_env/BarkourFoot-v0", {}),
    "foot-space CPG, steering": (
        "cpg_env/Go1Foot-v0",
        {"step_direction": {"low": -np.pi, "high": np.pi}},
    ),
    "foot-space CPG, learned phases": ("cpg_env/Go1Foot-v0", {"gait": None}),
    "foot-space CPG, command prior": (
        "cpg_env/Go1Foot-v0",
        {"command_prior": True, "command_schedule": "playground"},
    ),
    "joint-target twin around the prior": (
        "cpg_env/Go1Foot-v0",
        {"command_prior": True, "joint_residual": 0.5},
    ),
    "raw twin, Go1": ("cpg_env/Go1Raw-v0", {}),
    "raw twin, Swimmer": ("cpg_env/SwimmerRaw-v0", {}),
}


def random_mlp(env: gym.Env, seed: int = 0, hidden: int = 32) -> Mlp:
    """A random two-layer tanh actor with random normalisation statistics."""
    rng = np.random.default_rng(seed)
    n_obs, n_act = env.observation_space.shape[0], env.action_space.shape[0]
    layers = (
        (rng.normal(0, 0.5, (hidden, n_obs)).astype(np.float32),
         rng.normal(0, 0.1, hidden).astype(np.float32), "Tanh"),
        (rng.normal(0, 0.8, (n_act, hidden)).astype(np.float32),
         rng.normal(0, 0.1, n_act).astype(np.float32), None),
    )  # fmt: skip
    norm = {"mean": rng.normal(0, 0.3, n_obs), "divisor": rng.uniform(0.7, 1.5, n_obs),
            "clip": 10.0}  # fmt: skip
    return Mlp(layers, norm, env.action_space.low, env.action_space.high)


def _layer(env: gym.Env):
    while isinstance(env, gym.Wrapper):
        if hasattr(env, "cpg"):
            return env
        env = env.env
    return None


def _phase(layer, info):
    return None if layer is None else info["cpg_state"][: layer.cpg.n]


@pytest.mark.parametrize("case", CASES)
def test_the_controller_gives_the_envs_observation_and_targets_over_episodes(case, tmp_path):
    env_id, kwargs = CASES[case]
    env = gym.make(env_id, max_episode_steps=12, **kwargs)
    write_export(env, random_mlp(env), tmp_path)
    controller = Controller(tmp_path)
    layer, robot = _layer(env), env.unwrapped
    k = controller.robot_size
    obs, info = env.reset(seed=1)
    controller.reset(phase=_phase(layer, info))
    resets, worst_obs, worst_target = 0, 0.0, 0.0
    for t in range(30):
        targets = controller.step(obs[:k])
        assert targets.shape == (robot.frame_skip, robot.model.nu)
        worst_obs = max(worst_obs, np.abs(controller.observation - obs).max())
        obs, _, terminated, truncated, info = env.step(controller.action.astype(np.float32))
        applied = robot.data.ctrl[None] if layer is None else layer._commands
        worst_target = max(worst_target, np.abs(targets - applied).max())
        if terminated or truncated:
            resets += 1
            obs, info = env.reset(seed=100 + t)
            controller.reset(phase=_phase(layer, info))
    assert resets >= 2
    assert worst_obs <= 1e-12
    assert worst_target <= 1e-9


EVERY_ID = [*cpg_env.ENV_IDS, *cpg_env.RAW_ENV_IDS, *cpg_env.FOOT_SPACE_IDS]


@pytest.mark.parametrize("env_id", EVERY_ID)
def test_every_registered_id_exports_and_the_controller_rebuilds_its_targets(env_id, tmp_path):
    env = gym.make(env_id, max_episode_steps=4)
    write_export(env, random_mlp(env, seed=3), tmp_path)
    controller, layer, robot = Controller(tmp_path), _layer(env), env.unwrapped
    obs, info = env.reset(seed=2)
    controller.reset(phase=_phase(layer, info))
    for t in range(6):
        targets = controller.step(obs[: controller.robot_size])
        np.testing.assert_allclose(controller.observation, obs, rtol=0, atol=1e-12)
        obs, _, terminated, truncated, info = env.step(controller.action.astype(np.float32))
        applied = robot.data.ctrl[None] if layer is None else layer._commands
        np.testing.assert_allclose(targets, np.broadcast_to(applied, targets.shape), atol=1e-9)
        if terminated or truncated:
            obs, info = env.reset(seed=10 + t)
            controller.reset(phase=_phase(layer, info))


def test_the_raw_twin_holds_its_target_over_the_physics_steps(tmp_path):
    env = gym.make("cpg_env/Go1Raw-v0")
    write_export(env, random_mlp(env), tmp_path)
    controller = Controller(tmp_path)
    action = np.linspace(-1.5, 1.5, 12)  # clipped to [-1, 1], as the env clips it
    targets = controller.targets(action)
    settings = env.unwrapped.task_settings
    expected = settings.home + settings.action_scale * np.clip(action, -1, 1)
    np.testing.assert_allclose(targets, np.tile(expected, (10, 1)), rtol=0, atol=1e-12)


def test_the_contract_states_the_gains_rates_and_layout_the_env_runs_with():
    env = gym.make("cpg_env/Swimmer-v0")
    contract = json.loads(json.dumps(deploy_contract(env)))  # plain JSON data
    layer = env.get_wrapper_attr("action_map")
    servos = contract["robot"]["actuators"]
    assert [a["kind"] for a in servos] == ["position servo"] * 2
    np.testing.assert_allclose([a["kp"] for a in servos], layer.kp, rtol=1e-12)
    np.testing.assert_allclose([a["kd"] for a in servos], layer.kd, rtol=1e-12)
    robot = contract["robot"]
    assert robot["control_dt"] == pytest.approx(robot["physics_dt"] * robot["frame_skip"])
    blocks = contract["observation"]["blocks"]
    assert sum(b["size"] for b in blocks) == contract["observation"]["size"] == 20
    assert [b["start"] for b in blocks] == list(np.cumsum([0] + [b["size"] for b in blocks])[:-1])
    assert {b["source"] for b in blocks[:2]} == {"robot"}
    assert [(b["name"], b["start"], b["size"]) for b in contract["action"]["blocks"]] == [
        (b.name, b.start, b.size) for b in layer.layout
    ]


def test_the_go1_contract_has_menageries_model_hash_home_and_servos():
    env = gym.make("cpg_env/Go1Foot-v0", command_prior=True)
    contract = deploy_contract(env)
    robot, model = contract["robot"], env.unwrapped.model
    import hashlib

    path = Path(env.unwrapped.fullpath)
    assert robot["model"]["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert set(robot["model"]["files"]) == {"scene.xml", "go1.xml"}
    assert robot["joints"][:3] == ["FR_hip_joint", "FR_thigh_joint", "FR_calf_joint"]
    np.testing.assert_array_equal(robot["home"], env.unwrapped.task_settings.home)
    assert [a["kp"] for a in robot["actuators"]] == model.actuator_gainprm[:, 0].tolist()
    assert contract["observation"]["command"] == {"start": 45, "size": 3}
    assert contract["layer"]["prior"]["frequency"] == 3.0


@pytest.fixture
def exported(tmp_path) -> Path:
    env = gym.make("cpg_env/Go1Foot-v0")
    write_export(env, random_mlp(env), tmp_path / "export")
    return tmp_path / "export"


def _edit(directory: Path, change) -> None:
    path = directory / "deploy.json"
    contract = json.loads(path.read_text())
    change(contract)
    path.write_text(json.dumps(contract))


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda c: c.update(format_version=99), "format_version 99; this cpg-env reads version 1"),
        (lambda c: c.update(format="something"), "is not a cpg-env deploy contract"),
        (lambda c: c["layer"].update(kind="spline"), "layer kind must be one of raw"),
        (lambda c: c["observation"].update(size=70), "takes 68 observation values, the contract"),
    ],
)
def test_a_contract_that_does_not_match_is_refused_in_one_line(exported, change, message):
    _edit(exported, change)
    with pytest.raises(DeployError, match=message) as caught:
        Controller(exported)
    assert "\n" not in str(caught.value)


def test_a_changed_model_or_policy_file_is_refused(exported, tmp_path):
    other = tmp_path / "other.xml"
    other.write_text("<mujoco/>")
    with pytest.raises(DeployError, match="the policy was trained on another model"):
        Controller(exported, model_file=other)
    Controller(exported, model_file=gym.make("cpg_env/Go1Foot-v0").unwrapped.fullpath)
    (exported / "policy.onnx").write_bytes((exported / "policy.onnx").read_bytes() + b"\0")
    with pytest.raises(DeployError, match="has changed since export"):
        Controller(exported)
    with pytest.raises(DeployError, match="no deploy.json in"):
        Controller(tmp_path)


def test_a_wrong_observation_is_refused_with_what_was_expected(exported):
    controller = Controller(exported)
    with pytest.raises(DeployError, match=r"robot_obs must have shape \(52,\).*got \(68,\)"):
        controller.step(np.zeros(68))
    bad = np.zeros(52)
    bad[7] = np.nan
    with pytest.raises(DeployError, match=r"must be finite, got \[nan\] at \[7\]"):
        controller.step(bad)


def test_the_runtime_needs_neither_torch_sb3_gymnasium_nor_mujoco(exported):
    code = (
        "import sys\n"
        "for name in ('torch', 'stable_baselines3', 'gymnasium', 'mujoco'):\n"
        "    sys.modules[name] = None  # importing it now fails\n"
        "import numpy as np\n"
        "from cpg_env.deploy import Controller\n"
        f"controller = Controller({str(exported)!r})\n"
        "controller.reset(seed=0)\n"
        "print(controller.step(np.zeros(52)).shape)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60, cwd=ROOT)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "(10, 12)"
