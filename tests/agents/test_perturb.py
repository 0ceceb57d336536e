"""agents.perturb: each perturbation checked against what MuJoCo itself computes (masses,
momenta, contact friction, actuator forces) or against an unperturbed twin of the env."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import cpg_env  # noqa: F401  registers the ids
from agents.perturb import (
    PERTURBATIONS,
    PerturbationError,
    make_env,
    parse_perturbation,
)
from cpg_env.robots.go1 import ACTION_SCALE, HOME

ROOT = Path(__file__).resolve().parents[2]
GO1_IDS = ("cpg_env/Go1-v0", "cpg_env/Go1Raw-v0", "cpg_env/Go1Foot-v0")
STILL = {"reset_noise_scale": 0.0, "command": (0.0, 0.0, 0.0)}


def perturbed(env_id: str, *texts: str, **kwargs) -> gym.Env:
    return make_env(env_id, kwargs, [parse_perturbation(t) for t in texts])


def robot(env: gym.Env):
    return env.unwrapped.model, env.unwrapped.data


# ---------------------------------------------------------------------------- payload
@pytest.mark.parametrize("env_id", [*GO1_IDS, "cpg_env/Ant-v0"])
@pytest.mark.parametrize("fraction", [0.25, 1.0])
def test_payload_adds_its_fraction_of_the_torsos_mass(env_id, fraction):
    nominal, _ = robot(gym.make(env_id))
    model, _ = robot(perturbed(env_id, f"payload={fraction}"))
    torso = nominal.body_mass[1]
    expected = mujoco.mj_getTotalmass(nominal) + fraction * torso
    assert mujoco.mj_getTotalmass(model) == pytest.approx(expected, rel=1e-12)
    np.testing.assert_allclose(model.body_inertia[1], (1 + fraction) * nominal.body_inertia[1])
    # the derived constants follow (mj_setConst): the world's subtree holds every body
    assert model.body_subtreemass[0] == pytest.approx(expected, rel=1e-12)
    # the edit is the env's own: a new env has the nominal mass
    assert robot(gym.make(env_id))[0].body_mass[1] == torso


# ---------------------------------------------------------------------------- pushes
def _momentum(model, data, scratch) -> np.ndarray:
    """Linear momentum sum_i m_i v_i of the robot's bodies, of the state in ``data`` (N s)."""
    scratch.qpos[:], scratch.qvel[:] = data.qpos, data.qvel
    mujoco.mj_forward(model, scratch)  # cvel of this state, not of the last physics step's
    out, velocity = np.zeros(3), np.zeros(6)
    for body in range(1, model.nbody):
        mujoco.mj_objectVelocity(model, scratch, mujoco.mjtObj.mjOBJ_BODY, body, velocity, 0)
        out += model.body_mass[body] * velocity[3:]
    return out


def _lifted(env: gym.Env, seed: int) -> None:
    """Reset, then float the robot 1 m up, at rest, gravity off: no contact, no outside force."""
    model, data = robot(env)
    model.opt.gravity[:] = 0.0
    env.reset(seed=seed)
    data.qpos[2] += 1.0
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)


@pytest.mark.parametrize("direction", ["longitudinal", "lateral", "random"])
def test_a_push_changes_the_robots_momentum_by_its_impulse(direction):
    name = "push" if direction == "random" else f"push_{direction}"
    env = perturbed("cpg_env/Go1Raw-v0", f"{name}=7.5", **STILL)
    model, data = robot(env)
    scratch = mujoco.MjData(model)
    _lifted(env, seed=0)
    pushed, dt = [], env.unwrapped.dt
    for step in range(1, 451):
        heading = data.xmat[1].reshape(3, 3)[:2, 0].copy()
        before = _momentum(model, data, scratch)
        *_, info = env.step(np.zeros(12, dtype=np.float32))
        change = _momentum(model, data, scratch) - before
        if info["push"].any():
            pushed.append(step)
            # within 0.1 % of the push: Euler steps conserve momentum only to O(dt^2)
            np.testing.assert_allclose(change, info["push"], atol=7.5e-3)
            assert np.linalg.norm(info["push"]) == pytest.approx(7.5)
            assert info["push"][2] == 0.0
            along = abs(info["push"][:2] @ heading) / np.linalg.norm(heading)
            if direction == "longitudinal":
                assert along == pytest.approx(7.5)
            elif direction == "lateral":
                assert along == pytest.approx(0.0, abs=1e-9)
        else:
            np.testing.assert_allclose(change, 0.0, atol=7.5e-3)  # nothing else pushes it
        assert not data.xfrc_applied.any()  # the force lasts one env step
    # every 2 to 4 s, the first 2 to 4 s after the reset
    gaps = np.diff([0, *pushed]) * dt
    assert len(pushed) >= 2 and np.all((gaps >= 2.0 - 1e-9) & (gaps <= 4.0 + 1e-9))


@pytest.mark.slow  # whole episodes on three ids
def test_pushes_are_seeded_and_act_alike_on_the_cpg_and_foot_space_ids():
    def push_steps(env_id: str, seed: int) -> list[tuple[int, tuple[float, ...]]]:
        env = perturbed(env_id, "push=5", **STILL)
        env.reset(seed=seed)
        out = []
        for step in range(1, 301):
            *_, info = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
            if info["push"].any():
                out.append((step, tuple(info["push"])))
        return out

    first = push_steps("cpg_env/Go1-v0", 3)
    assert first and first == push_steps("cpg_env/Go1-v0", 3) != push_steps("cpg_env/Go1-v0", 4)
    # the CPG and foot-space ids get their momentum change too: against an unpushed twin
    for env_id in ("cpg_env/Go1-v0", "cpg_env/Go1Foot-v0"):
        plain, pushed = gym.make(env_id, **STILL), perturbed(env_id, "push_lateral=5", **STILL)
        model_a, data_a = robot(plain)
        model_b, data_b = robot(pushed)
        scratch_a, scratch_b = mujoco.MjData(model_a), mujoco.MjData(model_b)
        _lifted(plain, seed=1)
        _lifted(pushed, seed=1)
        action = np.zeros(plain.action_space.shape, dtype=np.float32)
        for _ in range(200):
            p_a, p_b = _momentum(model_a, data_a, scratch_a), _momentum(model_b, data_b, scratch_b)
            plain.step(action)
            *_, info = pushed.step(action)
            if info["push"].any():
                gained = _momentum(model_b, data_b, scratch_b) - p_b
                gained -= _momentum(model_a, data_a, scratch_a) - p_a
                np.testing.assert_allclose(gained, info["push"], atol=2e-3)
                break
        else:
            pytest.fail(f"{env_id}: no push in 200 steps")


# ---------------------------------------------------------------------------- friction
def _floor_contact_friction(env: gym.Env, steps: int = 25) -> set[float]:
    model, data = robot(env)
    floor = model.geom("floor").id
    env.reset(seed=0)
    seen = set()
    for _ in range(steps):
        env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        for c in data.contact[: data.ncon]:
            if floor in (c.geom1, c.geom2):
                seen.add(round(float(c.friction[0]), 12))
    return seen


@pytest.mark.parametrize("env_id", GO1_IDS)
@pytest.mark.parametrize("value", [0.4, 1.25])
def test_friction_is_the_sliding_friction_of_every_floor_contact(env_id, value):
    env = perturbed(env_id, f"friction={value}", **STILL)
    assert robot(env)[0].geom("floor").friction[0] == value
    assert _floor_contact_friction(env) == {value}


def test_without_the_feet_the_floors_friction_alone_would_not_do():
    # Negative control: Menagerie's feet have priority 1, so their 0.8 wins over the floor's
    # 1.0; setting only the floor's friction would change nothing.
    env = gym.make("cpg_env/Go1Raw-v0", **STILL)
    assert robot(env)[0].geom("floor").friction[0] == 1.0
    assert _floor_contact_friction(env) == {0.8}
    robot(env)[0].geom("floor").friction[0] = 0.4
    assert _floor_contact_friction(env) == {0.8}


def test_friction_reaches_the_rough_terrain_too():
    env = perturbed("cpg_env/Go1Raw-v0", "terrain", "friction=0.6", **STILL)
    assert robot(env)[0].geom("floor").type == mujoco.mjtGeom.mjGEOM_HFIELD
    assert _floor_contact_friction(env) == {0.6}


# ---------------------------------------------------------------------------- motors
def _servo_force(model, data) -> np.ndarray:
    """A position servo's force, written out: clip(kp (ctrl - q) - kd q', forcerange)."""
    q = data.qpos[model.jnt_qposadr[model.actuator_trnid[:, 0]]]
    qd = data.qvel[model.jnt_dofadr[model.actuator_trnid[:, 0]]]
    kp, kd = model.actuator_gainprm[:, 0], -model.actuator_biasprm[:, 2]
    low, high = model.actuator_forcerange.T
    return np.clip(kp * (data.ctrl - q) - kd * qd, low, high)


@pytest.mark.parametrize("env_id", [*GO1_IDS, "cpg_env/HalfCheetahRaw-v0"])
def test_motor_strength_scales_the_actuator_force_at_a_fixed_state(env_id):
    rng = np.random.default_rng(0)
    nominal = gym.make(env_id)
    weak = perturbed(env_id, "motor=0.8")
    (m0, d0), (m1, d1) = robot(nominal), robot(weak)
    for env in (nominal, weak):
        env.reset(seed=0)
    qpos, qvel = d0.qpos.copy(), rng.normal(0.0, 2.0, m0.nv)
    qpos[-m0.nu :] += rng.normal(0.0, 0.3, m0.nu)
    ctrl = rng.uniform(*m0.actuator_ctrlrange.T) if m0.actuator_ctrllimited.all() else qpos[-12:]
    for model, data in ((m0, d0), (m1, d1)):
        data.qpos[:], data.qvel[:], data.ctrl[:] = qpos, qvel, ctrl
        mujoco.mj_forward(model, data)
    if "Cheetah" in env_id:  # motors: force = gain * ctrl, gain 1
        expected = 0.8 * ctrl
    else:
        expected = 0.8 * _servo_force(m0, d0)
        np.testing.assert_allclose(d0.actuator_force, _servo_force(m0, d0), atol=1e-9)
        assert np.any(np.abs(d0.actuator_force) >= m0.actuator_forcerange[:, 1] - 1e-9)
    np.testing.assert_allclose(d1.actuator_force, expected, atol=1e-9)
    np.testing.assert_allclose(d1.qfrc_actuator, 0.8 * d0.qfrc_actuator, atol=1e-9)


# ---------------------------------------------------------------------------- latency
def test_latency_applies_the_action_of_d_steps_before():
    env = perturbed("cpg_env/Go1Raw-v0", "latency=40", **STILL)  # 2 env steps at 50 Hz
    _, data = robot(env)
    env.reset(seed=0)
    actions = env.np_random.uniform(-1.0, 1.0, (12, 12)).astype(np.float32)
    for k, action in enumerate(actions):
        env.step(action)
        sent = actions[k - 2] if k >= 2 else np.zeros(12)
        np.testing.assert_allclose(data.ctrl, HOME + ACTION_SCALE * sent, atol=1e-6)


@pytest.mark.parametrize("env_id", ["cpg_env/Go1-v0", "cpg_env/Go1Foot-v0"])
def test_latency_of_a_cpg_robot_is_its_action_sequence_shifted(env_id):
    delayed, plain = perturbed(env_id, "latency=20"), gym.make(env_id)
    delayed.reset(seed=5)
    plain.reset(seed=5)
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1.0, 1.0, (15, *delayed.action_space.shape)).astype(np.float32)
    shifted = [np.zeros_like(actions[0]), *actions[:-1]]
    for a, b in zip(actions, shifted, strict=True):
        obs_delayed, *_ = delayed.step(a)
        obs_plain, *_ = plain.step(b)
        np.testing.assert_array_equal(obs_delayed, obs_plain)


# ---------------------------------------------------------------------------- noise
def test_observation_noise_has_its_std_and_is_seeded():
    def noise(seed: int) -> np.ndarray:
        noisy, clean = perturbed("cpg_env/Go1Raw-v0", "noise=0.1"), gym.make("cpg_env/Go1Raw-v0")
        rows = [noisy.reset(seed=seed)[0] - clean.reset(seed=seed)[0]]
        for _ in range(100):  # the noise leaves the physics alone: same states, obs apart
            rows.append(noisy.step(np.zeros(12))[0] - clean.step(np.zeros(12))[0])
        return np.array(rows)

    deviation = noise(0)
    assert deviation.std() == pytest.approx(0.1, rel=0.03)  # 101 x 52 draws
    assert abs(deviation.mean()) < 0.005
    assert np.all(deviation.std(axis=0) > 0.06)  # on every component
    np.testing.assert_array_equal(deviation, noise(0))
    assert not np.array_equal(deviation, noise(1))


# ---------------------------------------------------------------------------- terrain
def test_rough_terrain_puts_the_go1_on_playgrounds_height_field():
    flat, rough = gym.make("cpg_env/Go1-v0"), perturbed("cpg_env/Go1-v0", "terrain")
    assert robot(flat)[0].geom("floor").type == mujoco.mjtGeom.mjGEOM_PLANE
    model, data = robot(rough)
    assert model.geom("floor").type == mujoco.mjtGeom.mjGEOM_HFIELD
    assert model.hfield_size[0].tolist() == [10.0, 10.0, 0.05, 1.0]
    assert model.hfield_data.min() == 0.0 and model.hfield_data.max() == 1.0
    obs, _ = rough.reset(seed=0)
    for _ in range(50):
        obs, _, terminated, _, _ = rough.step(np.zeros(rough.action_space.shape))
    assert not terminated and obs[48:52].sum() >= 2  # it stands, its feet on the terrain


# ---------------------------------------------------------------------------- errors
@pytest.mark.parametrize(
    "text, message",
    [
        ("paylod=0.5", "unknown perturbation 'paylod'; valid: forward_command, friction, "
         "latency, motor, noise, payload, push, push_lateral, push_longitudinal, terrain (as "
         "NAME or NAME=VALUE)"),
        ("payload=-0.1", "payload must be a number >= 0 (fraction of the torso's mass), got "
         "'-0.1'"),
        ("friction=0", "friction must be a number > 0 (sliding friction coefficient), got '0'"),
        ("noise=abc", "noise must be a number >= 0 (std, observation units), got 'abc'"),
        ("push=inf", "push must be a number >= 0 (N s), got 'inf'"),
        ("terrain=icy", "terrain must be one of rough, got 'icy'"),
    ],
)  # fmt: skip
def test_bad_names_and_values_give_one_line(text, message):
    with pytest.raises(PerturbationError) as err:
        parse_perturbation(text)
    assert str(err.value) == message


@pytest.mark.parametrize(
    "env_id, texts, message",
    [
        ("cpg_env/Go1-v0", ["latency=30"], "latency must be a whole number of cpg_env/Go1-v0's "
         "env steps of 20 ms (0, 20, 40, ...), got 30 ms"),
        ("cpg_env/Ant-v0", ["terrain"], "terrain=rough: cpg_env/Ant-v0 takes no 'scene' keyword; "
         "the Go1's ids do: cpg_env/Go1-v0, cpg_env/Go1Raw-v0, cpg_env/Go1Foot-v0"),
        ("cpg_env/Swimmer-v0", ["forward_command=0.5"], "forward_command=0.5: "
         "cpg_env/Swimmer-v0 takes no 'command' keyword; the Go1's ids do: cpg_env/Go1-v0, "
         "cpg_env/Go1Raw-v0, cpg_env/Go1Foot-v0"),
        ("cpg_env/Go1-v0", ["payload", "payload=1"], "each perturbation may be given once, got "
         "payload twice"),
    ],
)  # fmt: skip
def test_perturbations_a_robot_cannot_take_give_one_line(env_id, texts, message):
    with pytest.raises(PerturbationError) as err:
        perturbed(env_id, *texts)
    assert str(err.value) == message


def test_every_default_parses_and_builds_on_the_go1():
    for name, spec in PERTURBATIONS.items():
        p = parse_perturbation(name)
        assert p.value == spec.default and p.label.startswith(f"{name}=")
        env = perturbed("cpg_env/Go1-v0", name)
        env.reset(seed=0)
        env.step(env.action_space.sample())


def test_forward_command_fixes_every_episodes_command():
    env = perturbed("cpg_env/Go1Foot-v0", "forward_command=0.7")
    for seed in (0, 1):
        _, info = env.reset(seed=seed)
        np.testing.assert_array_equal(info["command"], [0.7, 0.0, 0.0])
    _, info = perturbed("cpg_env/Go1Foot-v0").reset(seed=0)
    assert not np.array_equal(info["command"], [0.7, 0.0, 0.0])  # random without it


def test_the_foot_space_id_reports_the_joint_power_that_evaluate_needs():
    # agents.evaluate's cost of transport reads info["actuator_velocity"] of every physics step
    env = gym.make("cpg_env/Go1Foot-v0", max_episode_steps=30)
    _, data = robot(env)
    env.reset(seed=0)
    *_, info = env.step(env.action_space.sample())
    assert info["actuator_velocity"].shape == info["actuator_force"].shape == (10, 12)
    np.testing.assert_array_equal(info["actuator_velocity"][-1], data.actuator_velocity)
    from agents.episodes import run_episode
    from agents.open_loop import OpenLoopAgent

    agent = OpenLoopAgent("cpg_env/Go1Foot-v0", {}, np.zeros(8, dtype=np.float32))
    assert np.isfinite(run_episode(env, agent, seed=0, deterministic=True)["cost_of_transport"])


# ---------------------------------------------------------------------------- the CLI
@pytest.mark.slow
def test_evaluate_runs_with_a_perturbation_end_to_end(tmp_path):
    out = tmp_path / "eval.json"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    command = [sys.executable, "-m", "agents.evaluate", "--open-loop", "cpg_env/Go1-v0",
               "--episodes", "1", "--perturb", "payload=0.5", "--perturb", "push_lateral=2",
               "--json", str(out)]  # fmt: skip
    done = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "perturbed: payload=0.5, push_lateral=2" in done.stdout.splitlines()[0]
    result = json.loads(out.read_text())
    assert result["perturbations"] == [
        {"name": "payload", "value": 0.5, "unit": "fraction of the torso's mass"},
        {"name": "push_lateral", "value": 2.0, "unit": "N s"},
    ]
    assert len(result["episodes"]) == 1 and "fall_rate" in result
    bad = subprocess.run(command[:-4] + ["--perturb", "payload=x"], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=60)  # fmt: skip
    assert bad.returncode == 2
    assert "payload must be a number >= 0 (fraction of the torso's mass), got 'x'" in bad.stderr
