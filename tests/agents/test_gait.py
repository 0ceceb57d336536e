"""agents.gait against footfalls written here: each gait's lags, duty factor and stride
frequency, built exactly, come back within a sample; bouncing contacts are cleaned; and the
foot-space Go1's open-loop trot is read as a trot at its CPG's frequency."""

from __future__ import annotations

import numpy as np
import pytest

import cpg_env  # noqa: F401  registers the ids
from agents import gait

DT = 0.02
# legs in the Go1's order FR, FL, RR, RL; lags (cycles) of each gait, the reference leg FR at 0
PATTERNS = {
    "pronk": (0.0, 0.0, 0.0, 0.0),
    "trot": (0.0, 0.5, 0.5, 0.0),
    "pace": (0.0, 0.5, 0.0, 0.5),
    "bound": (0.0, 0.0, 0.5, 0.5),
    "walk": (0.0, 0.5, 0.75, 0.25),  # RL, FL, RR, FR... a lateral-sequence walk
    "gallop": (0.0, 0.2, 0.55, 0.75),  # transverse: each pair's lead 0.2 cycles ahead
}
FEET = gait.Feet(np.arange(4), ("FR", "FL", "RR", "RL"), np.array([1, 1, 0, 0], bool),
                 np.array([0, 1, 0, 1], bool), floor=-1)  # fmt: skip


def footfalls(lags, frequency=2.0, duty=0.6, seconds=10.0):
    """Contacts (steps, 4): leg i touches down at phase lag_i of each cycle, for duty of it."""
    t = np.arange(int(seconds / DT)) * DT
    phase = (t[:, None] * frequency - np.asarray(lags)[None, :]) % 1.0
    return phase < duty


@pytest.mark.parametrize("name", list(PATTERNS))
def test_each_gait_is_read_back_with_its_numbers(name):
    result = gait.analyse(footfalls(PATTERNS[name]), DT, speed=0.8, feet=FEET)
    assert result["gait"] == name
    np.testing.assert_allclose(result["stride_frequency"], 2.0, rtol=0.01)
    np.testing.assert_allclose(result["duty_factor"], 0.6, atol=0.02)
    np.testing.assert_allclose(result["stride_length"], 0.4, rtol=0.01)  # 0.8 m/s at 2 Hz
    apart = (np.asarray(result["phase_lag"]) - PATTERNS[name] + 0.5) % 1.0 - 0.5
    np.testing.assert_allclose(apart, 0.0, atol=DT * 2.0 + 1e-9)  # one sample of the cycle


def test_standing_and_out_of_step_legs():
    assert gait.analyse(np.ones((500, 4), bool), DT, 0.0, FEET)["gait"] == "standing"
    mixed = footfalls(PATTERNS["trot"])
    mixed[:, 3] = footfalls(PATTERNS["trot"], frequency=3.0)[:, 3]  # one leg 50 % faster
    assert gait.analyse(mixed, DT, 0.5, FEET)["gait"] == "irregular"
    shifted = np.array(PATTERNS["trot"]) + [0.0, 0.0, 0.25, 0.0]  # RR a quarter off
    assert gait.analyse(footfalls(shifted), DT, 0.5, FEET)["gait"] == "irregular"


def test_a_bouncing_foot_is_one_contact():
    clean = footfalls(PATTERNS["trot"])
    bouncy = clean.copy()
    rng = np.random.default_rng(0)
    stance = np.argwhere(bouncy & np.roll(bouncy, 1, 0) & np.roll(bouncy, -1, 0))
    for step, leg in stance[rng.choice(len(stance), 40, replace=False)]:
        bouncy[step, leg] = False  # one-step breaks in stance
    np.testing.assert_array_equal(gait.clean(bouncy, DT), gait.clean(clean, DT))
    assert gait.analyse(bouncy, DT, 0.5, FEET) == gait.analyse(clean, DT, 0.5, FEET)


def test_the_foot_space_open_loop_trot_is_a_trot_at_its_frequency():
    from agents.episodes import evaluate
    from agents.open_loop import open_loop_agent

    result = evaluate(open_loop_agent("cpg_env/Go1Foot-v0"), 1, seed=0, episode_steps=500)
    found = result["episodes"][0]["gait"]
    assert found["gait"] == "trot" and found["legs"] == ["FR", "FL", "RR", "RL"]
    # the preset's 3 Hz: each leg within 0.2 Hz (a foot may skip a touchdown while the trot
    # starts up), their mean within 0.1
    np.testing.assert_allclose(found["stride_frequency"], 3.0, atol=0.2)
    assert abs(np.mean(found["stride_frequency"]) - 3.0) < 0.1
    # stance is half the CPG's cycle; the rear feet land early and stay longer
    assert all(0.45 < d < 0.75 for d in found["duty_factor"])
    assert result["gaits"] == {"trot": 1}


def test_the_feet_are_placed_from_the_model():
    import gymnasium as gym

    for env_id, front, left in [
        ("cpg_env/Go1Raw-v0", [1, 1, 0, 0], [0, 1, 0, 1]),  # FR, FL, RR, RL
        ("cpg_env/AntRaw-v0", [1, 0, 0, 1], [1, 1, 0, 0]),  # front left, back left, ...
    ]:
        feet = gait.feet_of(gym.make(env_id).unwrapped)
        assert feet.front.tolist() == [bool(x) for x in front]
        assert feet.left.tolist() == [bool(x) for x in left]
    assert gait.feet_of(gym.make("cpg_env/SwimmerRaw-v0").unwrapped) is None
