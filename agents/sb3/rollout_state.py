"""What an exact resume needs beyond the weights: the random generators, the training envs
mid-episode and PPO's place in the rollout, as arrays (a snapshot's ``rollout.npz``).

A snapshot is taken at the start of a rollout. Saved with it here: the global generators of
torch, NumPy (SB3 shuffles minibatches and samples replay buffers with it) and Python; the
algorithm's last observation, episode starts and episode-info buffer (and an off-policy
algorithm's last unnormalised observation and episode count, a recurrent policy's LSTM
states); and every training env's state (:mod:`cpg_env.state`: physics,
CPG, task, generators, time limits), with SB3's ``Monitor`` or ``VecMonitor`` accumulators.
Put back into a PPO rebuilt from the run's config, training continues as if it never
stopped: the same parameters, bit for bit, on the same machine and thread count.

Envs in subprocesses (``vec_env: subproc``) cannot be read from here: such snapshots get no
rollout state, and their resume is not exact (it says so).
"""

from __future__ import annotations

import json
import random
from collections import deque
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecEnvWrapper, VecMonitor

from agents.sb3.batched import BatchedVecEnv

__all__ = ["apply", "capture", "why_not_exact"]


def why_not_exact(venv: VecEnv) -> str | None:
    """Why the rollout state of ``venv`` cannot be saved, or None if it can."""
    inner = _innermost(venv)
    if isinstance(inner, (DummyVecEnv, BatchedVecEnv)):
        return None
    return f"its envs run in a {type(inner).__name__}, whose env states cannot be read"


def _innermost(venv: VecEnv) -> VecEnv:
    while isinstance(venv, VecEnvWrapper):
        venv = venv.venv
    return venv


# ---------------------------------------------------------------------------- generators
def _rng_arrays() -> dict[str, np.ndarray]:
    # SB3 draws its minibatch permutations from NumPy's legacy global generator.
    name, keys, pos, has_gauss, cached = np.random.get_state()  # noqa: NPY002
    assert name == "MT19937"
    version, internal, gauss_next = random.getstate()
    return {
        "rng.torch": torch.get_rng_state().numpy().copy(),
        "rng.numpy_keys": np.array(keys, dtype=np.uint32),
        "rng.numpy_rest": np.array([pos, has_gauss, cached], dtype=np.float64),
        "rng.python": np.array([version, *internal], dtype=np.int64),
        "rng.python_gauss": np.array(np.nan if gauss_next is None else gauss_next),
    }


def _load_rngs(arrays: dict[str, np.ndarray]) -> None:
    torch.set_rng_state(torch.from_numpy(np.array(arrays["rng.torch"], dtype=np.uint8)))
    pos, has_gauss, cached = arrays["rng.numpy_rest"].tolist()
    legacy = ("MT19937", arrays["rng.numpy_keys"], int(pos), int(has_gauss), cached)
    np.random.set_state(legacy)  # noqa: NPY002
    version, *internal = (int(v) for v in arrays["rng.python"])
    gauss = float(arrays["rng.python_gauss"])
    random.setstate((version, tuple(internal), None if np.isnan(gauss) else gauss))


# ---------------------------------------------------------------------------- envs
def _env_arrays(venv: VecEnv) -> dict[str, np.ndarray]:
    from cpg_env.state import get_state

    arrays: dict[str, np.ndarray] = {}
    layer: Any = venv
    while isinstance(layer, VecEnvWrapper):
        if isinstance(layer, VecMonitor):
            arrays["vecmonitor.returns"] = np.array(layer.episode_returns)
            arrays["vecmonitor.lengths"] = np.array(layer.episode_lengths)
            arrays["vecmonitor.count"] = np.array(layer.episode_count)
        layer = layer.venv
    if isinstance(layer, BatchedVecEnv):
        native: Any = layer.venv  # cpg-env's vector envs (cpg_env.vector)
        arrays.update({f"vector.{k}": v for k, v in native.state_arrays().items()})
        return arrays
    assert isinstance(layer, DummyVecEnv)
    per_env = []
    for env in layer.envs:
        state = {}
        if isinstance(env, Monitor):
            state["monitor.rewards"] = np.array(env.rewards, dtype=np.float64)
            state["monitor.needs_reset"] = np.array(env.needs_reset)
            state["monitor.total_steps"] = np.array(env.total_steps)
            env = env.env
        state.update({f"env.{k}": v for k, v in get_state(env).items()})
        per_env.append(state)
    # One array per key over the envs (same layers each), but where the shapes differ (a
    # Monitor's episode so far, MuJoCo's arrays sized by the contacts of the moment) one per env.
    for key in per_env[0]:
        values = [state[key] for state in per_env]
        if len({value.shape for value in values}) == 1:
            arrays[f"dummy.{key}"] = np.stack(values)
        else:
            arrays.update({f"dummy.{i}.{key}": value for i, value in enumerate(values)})
    return arrays


def _load_envs(venv: VecEnv, arrays: dict[str, np.ndarray]) -> None:
    from cpg_env.state import set_state

    layer: Any = venv
    while isinstance(layer, VecEnvWrapper):
        if isinstance(layer, VecMonitor):
            layer.episode_returns = np.array(arrays["vecmonitor.returns"])
            layer.episode_lengths = np.array(arrays["vecmonitor.lengths"])
            layer.episode_count = int(arrays["vecmonitor.count"])
        layer = layer.venv
    # Seeds given when the env was built apply at its next reset; the run that never
    # stopped had used them at step 0.
    layer._reset_seeds()  # noqa: SLF001
    layer._reset_options()  # noqa: SLF001
    if isinstance(layer, BatchedVecEnv):
        prefix = "vector."
        native: Any = layer.venv
        native.load_state_arrays(
            {k[len(prefix) :]: v for k, v in arrays.items() if k.startswith(prefix)}
        )
        return
    assert isinstance(layer, DummyVecEnv)
    dummy = {k[len("dummy.") :]: v for k, v in arrays.items() if k.startswith("dummy.")}
    for i, env in enumerate(layer.envs):
        own = f"{i}."
        state = {k: v[i] for k, v in dummy.items() if not k[0].isdigit()}
        state.update({k[len(own) :]: v for k, v in dummy.items() if k.startswith(own)})
        if isinstance(env, Monitor):
            env.rewards = [float(r) for r in state["monitor.rewards"]]
            env.needs_reset = bool(state["monitor.needs_reset"])
            env.total_steps = int(state["monitor.total_steps"])
            env = env.env
        set_state(env, {k[4:]: v for k, v in state.items() if k.startswith("env.")})


# ---------------------------------------------------------------------------- PPO
def capture(model: BaseAlgorithm) -> dict[str, np.ndarray] | None:
    """The rollout state of ``model`` now (at a rollout's start), or None where it cannot be
    saved: before the first reset of the envs, or envs in subprocesses."""
    venv = model.get_env()
    if venv is None or model._last_obs is None or why_not_exact(venv) is not None:  # noqa: SLF001
        return None
    episodes = [(e["r"], e["l"], e["t"]) for e in (model.ep_info_buffer or [])]
    arrays = {
        **_rng_arrays(),
        "ppo.last_obs": np.array(model._last_obs),  # noqa: SLF001
        "ppo.last_episode_starts": np.array(model._last_episode_starts),  # noqa: SLF001
        "ppo.episodes": np.array(episodes, dtype=np.float64).reshape(-1, 3),
        **_env_arrays(venv),
    }
    space = model.action_space.np_random.bit_generator.state  # warm-up's random actions
    arrays["action_space.rng"] = np.array(json.dumps(space))
    original = getattr(model, "_last_original_obs", None)
    if original is not None:
        arrays["offpolicy.last_original_obs"] = np.array(original)
    if hasattr(model, "_episode_num"):
        arrays["offpolicy.episode_num"] = np.array(model._episode_num)  # noqa: SLF001
    lstm = getattr(model, "_last_lstm_states", None)
    if lstm is not None:
        for part, (h, c) in zip(("pi", "vf"), lstm, strict=True):
            arrays[f"lstm.{part}_h"], arrays[f"lstm.{part}_c"] = (
                h.cpu().numpy().copy(),
                c.cpu().numpy().copy(),
            )
    return arrays


def apply(model: BaseAlgorithm, arrays: dict[str, np.ndarray]) -> None:
    """Put :func:`capture`'s arrays into ``model`` (rebuilt from the run's config, its
    weights already loaded) and its envs; ``learn`` then continues without a reset."""
    venv = model.get_env()
    assert venv is not None
    _load_envs(venv, arrays)
    model._last_obs = np.array(arrays["ppo.last_obs"])  # noqa: SLF001
    model._last_episode_starts = np.array(arrays["ppo.last_episode_starts"])  # noqa: SLF001
    buffer: deque[dict[str, float]] = deque(maxlen=model._stats_window_size)  # noqa: SLF001
    for r, length, t in arrays["ppo.episodes"].tolist():
        buffer.append({"r": r, "l": int(length), "t": t})
    model.ep_info_buffer = buffer
    model.ep_success_buffer = deque(maxlen=model._stats_window_size)  # noqa: SLF001
    if "action_space.rng" in arrays:
        model.action_space.np_random.bit_generator.state = json.loads(
            str(arrays["action_space.rng"])
        )
    if "offpolicy.last_original_obs" in arrays:
        model._last_original_obs = np.array(arrays["offpolicy.last_original_obs"])  # noqa: SLF001
    if "offpolicy.episode_num" in arrays:
        model._episode_num = int(arrays["offpolicy.episode_num"])  # noqa: SLF001
    if "lstm.pi_h" in arrays:
        from sb3_contrib.common.recurrent.type_aliases import RNNStates

        def tensors(part: str) -> tuple[torch.Tensor, torch.Tensor]:
            return tuple(  # type: ignore[return-value]
                torch.from_numpy(np.array(arrays[f"lstm.{part}_{k}"])).to(model.device)
                for k in "hc"
            )

        model._last_lstm_states = RNNStates(tensors("pi"), tensors("vf"))  # type: ignore[attr-defined]  # noqa: SLF001
    _load_rngs(arrays)
