"""The Stable-Baselines3 and sb3-contrib algorithms a config may pick (``algo:``), what each
takes in its config section, and how a section becomes the class's arguments.

Every algorithm has a section named after it (``ppo``, ``sac``, ``td3``, ``tqc``, ``crossq``,
``recurrent_ppo``) whose keys are that class's ``__init__`` arguments by their SB3 names,
read from its signature; train.py wires the rest (policy, env, seed, device, logging). The
off-policy ones take ``action_noise`` as a mapping, ``{sigma: 0.1}`` (Gaussian noise of that
standard deviation on every action, SB3's ``NormalActionNoise``), and ``train_freq`` as a
number of steps or ``[n, step|episode]``.

Nothing here imports Stable-Baselines3, sb3-contrib or torch at import time: a config's other
mistakes are found without them.
"""

from __future__ import annotations

import copy
import functools
import importlib
import inspect
import math
from dataclasses import dataclass
from typing import Any

__all__ = [
    "ALGOS",
    "ACTIVATIONS",
    "Algo",
    "algo_class",
    "algo_gamma",
    "algo_kwargs",
    "algo_of",
    "algo_parameters",
    "check_ranges",
]


@dataclass(frozen=True)
class Algo:
    """One algorithm: its class (module and name), the policy it builds, how it learns."""

    name: str
    module: str
    cls: str
    policy: str
    on_policy: bool
    extra: str  # the pip extra that installs its module

    @property
    def recurrent(self) -> bool:
        return self.policy.endswith("LstmPolicy")


ALGOS: dict[str, Algo] = {
    algo.name: algo
    for algo in (
        Algo("ppo", "stable_baselines3", "PPO", "MlpPolicy", True, "train"),
        Algo("sac", "stable_baselines3", "SAC", "MlpPolicy", False, "train"),
        Algo("td3", "stable_baselines3", "TD3", "MlpPolicy", False, "train"),
        Algo("tqc", "sb3_contrib", "TQC", "MlpPolicy", False, "train"),
        Algo("crossq", "sb3_contrib", "CrossQ", "MlpPolicy", False, "train"),
        Algo("recurrent_ppo", "sb3_contrib", "RecurrentPPO", "MlpLstmPolicy", True, "train"),
    )
}

ACTIVATIONS = ("tanh", "relu", "elu", "leaky_relu", "gelu", "silu")

# Arguments a config does not set: what train.py wires itself, and classes (a YAML file
# cannot name one).
_WIRED = {"self", "policy", "env", "tensorboard_log", "seed", "device", "verbose"}
_CLASSES = {"replay_buffer_class", "rollout_buffer_class"}


def algo_of(config: dict[str, Any]) -> Algo:
    return ALGOS[config.get("algo", "ppo")]


def algo_class(name: str) -> Any:
    """The algorithm's class (imports its package)."""
    algo = ALGOS[name]
    return getattr(importlib.import_module(algo.module), algo.cls)


@functools.cache
def algo_parameters(name: str) -> dict[str, inspect.Parameter]:
    """The ``__init__`` parameters of algorithm ``name`` that its config section may set."""
    return {
        key: p
        for key, p in inspect.signature(algo_class(name).__init__).parameters.items()
        if key not in _WIRED and key not in _CLASSES and not key.startswith("_")
    }


def algo_gamma(config: dict[str, Any]) -> float:
    """The discount of the config's algorithm (VecNormalize's reward scaling uses it)."""
    return float(config.get(algo_of(config).name, {}).get("gamma", 0.99))


def algo_kwargs(config: dict[str, Any], action_shape: tuple[int, ...] | None = None) -> dict:
    """The config's algorithm arguments: activation functions resolved from their names,
    ``action_noise`` built for actions of ``action_shape``, ``train_freq`` as SB3 takes it."""
    import torch

    activations = {
        "tanh": torch.nn.Tanh,
        "relu": torch.nn.ReLU,
        "elu": torch.nn.ELU,
        "leaky_relu": torch.nn.LeakyReLU,
        "gelu": torch.nn.GELU,
        "silu": torch.nn.SiLU,
    }
    kwargs = copy.deepcopy(config[algo_of(config).name])
    policy_kwargs = kwargs.get("policy_kwargs")
    if policy_kwargs and "activation_fn" in policy_kwargs:
        policy_kwargs["activation_fn"] = activations[policy_kwargs["activation_fn"]]
    if isinstance(kwargs.get("train_freq"), list):
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    noise = kwargs.get("action_noise")
    if noise is not None:
        import numpy as np
        from stable_baselines3.common.noise import NormalActionNoise

        shape = action_shape or (1,)
        kwargs["action_noise"] = NormalActionNoise(
            mean=np.zeros(shape), sigma=float(noise["sigma"]) * np.ones(shape)
        )
    return kwargs


# ---------------------------------------------------------------------------- ranges
# key -> (lowest, lowest allowed, highest, highest allowed); SB3 checks few of these, and a
# wrong one trains into NaN or fails deep inside the first update.
_COMMON = {
    "learning_rate": (0.0, False, math.inf, False),
    "gamma": (0.0, False, 1.0, True),
    "batch_size": (1, True, math.inf, False),
}
_ON_POLICY = {
    **_COMMON,
    "gae_lambda": (0.0, True, 1.0, True),
    "n_steps": (1, True, math.inf, False),
    "n_epochs": (1, True, math.inf, False),
    "clip_range": (0.0, False, math.inf, False),
    "clip_range_vf": (0.0, False, math.inf, False),
    "ent_coef": (0.0, True, math.inf, False),
    "vf_coef": (0.0, True, math.inf, False),
    "max_grad_norm": (0.0, False, math.inf, False),
    "target_kl": (0.0, False, math.inf, False),
}
_OFF_POLICY = {
    **_COMMON,
    "buffer_size": (1, True, math.inf, False),
    "learning_starts": (0, True, math.inf, False),
    "tau": (0.0, False, 1.0, True),
    "n_steps": (1, True, math.inf, False),
    "policy_delay": (1, True, math.inf, False),
    "target_update_interval": (1, True, math.inf, False),
    "target_policy_noise": (0.0, True, math.inf, False),
    "target_noise_clip": (0.0, True, math.inf, False),
    "top_quantiles_to_drop_per_net": (0, True, math.inf, False),
}
RANGES = {name: _ON_POLICY if algo.on_policy else _OFF_POLICY for name, algo in ALGOS.items()}


def range_text(low: float, low_in: bool, high: float, high_in: bool) -> str:
    if high == math.inf:
        return f"{'>=' if low_in else '>'} {low:g} and finite"
    return f"in {'[' if low_in else '('}{low:g}, {high:g}{']' if high_in else ')'}"


def check_ranges(section: str, values: dict[str, Any]) -> str | None:
    """The first problem with the numbers of section ``section`` (one line), or None."""
    for key, (low, low_in, high, high_in) in RANGES[section].items():
        value = values.get(key)
        if value is None or (key == "ent_coef" and isinstance(value, str)):
            continue  # unset, None where SB3 takes it as off, or SAC's "auto"
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return f"{section}.{key} must be a number, got {value!r}"
        above = value >= low if low_in else value > low
        below = value <= high if high_in else value < high
        if not (above and below and math.isfinite(value)):
            allowed = range_text(low, low_in, high, high_in)
            return f"{section}.{key} must be {allowed}, got {value!r}"
    if ALGOS[section].on_policy:
        return None
    return _check_off_policy(section, values)


def _check_off_policy(section: str, values: dict[str, Any]) -> str | None:
    ent = values.get("ent_coef")
    if isinstance(ent, str) and not _is_auto(ent):
        return f"{section}.ent_coef must be a number > 0, 'auto' or 'auto_<initial>', got {ent!r}"
    if isinstance(ent, (int, float)) and not isinstance(ent, bool) and not ent > 0:
        return f"{section}.ent_coef must be a number > 0, 'auto' or 'auto_<initial>', got {ent!r}"
    steps = values.get("gradient_steps")
    if steps is not None and (isinstance(steps, bool) or not isinstance(steps, int) or steps < -1):
        return (
            f"{section}.gradient_steps must be an integer >= 0, or -1 (as many as env steps), "
            f"got {steps!r}"
        )
    freq = values.get("train_freq")
    if freq is not None:
        if isinstance(freq, list) and len(freq) == 2:
            count, unit = freq
        else:
            count, unit = freq, "step"
        if (
            isinstance(count, bool)
            or not isinstance(count, int)
            or count < 1
            or unit not in ("step", "episode")
        ):
            return (
                f"{section}.train_freq must be an integer >= 1 or [n, step|episode], got {freq!r}"
            )
    noise = values.get("action_noise")
    if noise is not None:
        if not isinstance(noise, dict) or set(noise) != {"sigma"}:
            return (
                f"{section}.action_noise must be a mapping {{sigma: <std>}} (Gaussian noise on "
                f"every action), got {noise!r}"
            )
        sigma = noise["sigma"]
        if isinstance(sigma, bool) or not isinstance(sigma, (int, float)) or not sigma > 0:
            return f"{section}.action_noise.sigma must be a number > 0, got {sigma!r}"
    if values.get("optimize_memory_usage") and values.get("n_steps", 1) > 1:
        return f"{section}.optimize_memory_usage does not combine with n_steps > 1 (SB3)"
    return None


def _is_auto(text: str) -> bool:
    if text == "auto":
        return True
    if not text.startswith("auto_"):
        return False
    try:
        return float(text[5:]) > 0
    except ValueError:
        return False
