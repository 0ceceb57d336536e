"""Gaits switched at run time (FootSpaceCPG.set_gait, CPGAction.set_phase_shift): the phases
move to the new pattern through the coupling with no jump in any servo target, where an
instantaneous phase reset jumps (benchmarks/gait_switch.py measures both); bad input is refused
with the valid choices."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import cpg_env  # noqa: F401
from benchmarks.gait_switch import run_case
from cpg_env.cpg import phase_shifts_for
from cpg_env.robots import go1


@pytest.mark.parametrize("env_id", ["cpg_env/Go1Foot-v0", "cpg_env/Go1-v0"])
def test_a_coupled_switch_has_no_jump_where_a_phase_reset_jumps(env_id):
    coupled = run_case(env_id, "bound", "coupled", seconds=1.0)
    reset = run_case(env_id, "bound", "reset", seconds=1.0)
    # the steady trot's peak target rate, then the switch's: no jump, a few rad/s more at most
    assert coupled["rate_after"] < 2.5 * coupled["rate_before"]
    assert reset["rate_after"] > 15 * reset["rate_before"]  # one physics step covers the jump
    assert reset["rate_before"] == coupled["rate_before"]  # same trot up to the switch


def test_the_foot_space_lags_reach_the_new_pattern_at_the_documented_rate():
    # slowest mode: coupling rate 5 times 0.586, a time constant of 0.34 s; a lag error of up
    # to pi falls below 0.1 rad within about 3.4 time constants, 1.2 s
    case = run_case("cpg_env/Go1Foot-v0", "pace", "coupled", seconds=1.0)
    assert case["locked_s"] is not None and case["locked_s"] < 1.3
    assert case["lag_error_end"] < 0.02  # 2 s later: about pi exp(-2.93 * 2)


def test_a_switch_changes_the_targets_the_env_steps_toward_and_the_reset_pattern():
    env = gym.make("cpg_env/Go1Foot-v0")
    env.reset(seed=0)
    layer = env.unwrapped
    wrapper = env
    while not hasattr(wrapper, "set_gait"):
        wrapper = wrapper.env
    dp = wrapper.cpg.input_slices["dp"]
    bound = phase_shifts_for(np.array([0.0, 0.0, np.pi, np.pi]), [[0, 1], [0, 2], [1, 3]])
    before = wrapper.u0[dp].copy()
    wrapper.set_gait("bound")
    np.testing.assert_allclose(np.angle(np.exp(1j * (wrapper.u0[dp] - bound))), 0, atol=1e-12)
    np.testing.assert_array_equal(wrapper.u_reset[dp], wrapper.u0[dp])
    assert np.all(np.abs(wrapper.u0[dp] - before) <= np.pi + 1e-12)  # no whole extra cycle
    phase = wrapper.draw_phase(np.random.default_rng(0))
    np.testing.assert_allclose(np.angle(np.exp(1j * (phase - phase[0]))), [0, 0, np.pi, np.pi],
                               atol=1e-12)  # fmt: skip
    # a reset starts the legs at lags equal to the shifts themselves: the coupling at rest
    lags = np.array([phase[i] - phase[j] for i, j in wrapper.cpg.pairs])
    np.testing.assert_allclose(lags, wrapper.u0[dp], atol=1e-12)
    assert layer is env.unwrapped


def test_bad_switches_are_refused_with_the_choices():
    foot = gym.make("cpg_env/Go1Foot-v0")
    with pytest.raises(ValueError, match=r"gait must be one of \['bound', 'pace', 'pronk', 'tr"):
        foot.get_wrapper_attr("set_gait")("gallop")
    learned = gym.make("cpg_env/Go1Foot-v0", gait=None)
    with pytest.raises(ValueError, match="gait=None learns the phase shifts.*make the env with"):
        learned.get_wrapper_attr("set_gait")("trot")
    joint = gym.make("cpg_env/Go1-v0")
    set_phase_shift = joint.get_wrapper_attr("set_phase_shift")
    with pytest.raises(
        ValueError, match="phase_shift must be 12 finite values.*got \\[1.0, 2.0\\]"
    ):
        set_phase_shift([1.0, 2.0])
    set_phase_shift(phase_shifts_for(go1.GAITS["walk"], go1.COUPLING))
    with pytest.raises(ValueError, match="the phase shifts are learned here"):
        gym.make("cpg_env/Go1-v0", gait=None).get_wrapper_attr("set_phase_shift")(0.0)
