"""Experiment configs: the defaults (in one place), loading YAML, overrides and validation.

A config is a nested dict whose keys match the Python names they set: top-level keys are this
module's, ``ppo`` keys are Stable-Baselines3 ``PPO`` arguments, ``env_kwargs`` go to
``gymnasium.make``. Every problem raises :class:`ConfigError` with one readable line.
"""

from __future__ import annotations

import copy
import inspect
from pathlib import Path
from typing import Any

import gymnasium as gym
import yaml
from stable_baselines3 import PPO

__all__ = ["ConfigError", "default_config", "load_config", "apply_overrides", "validate"]


class ConfigError(ValueError):
    """A config that cannot be used; the message says what and where."""


def default_config() -> dict[str, Any]:
    """The defaults every config starts from (a new dict each call)."""
    return {
        "env_id": "cpg_env/Swimmer-v0",
        "env_kwargs": {},
        "n_envs": 4,
        "vec_env": "dummy",  # dummy | subproc
        "normalize": True,  # VecNormalize; its gamma is PPO's
        "normalize_kwargs": {"norm_obs": True, "norm_reward": True, "clip_obs": 10.0},
        "total_timesteps": 200_000,
        "seed": 0,
        "device": "cpu",  # cpu | cuda | auto
        "ppo": {},  # any PPO argument by its SB3 name, e.g. learning_rate, n_steps
        "eval": {"freq": 10_000, "episodes": 5},  # freq in env steps, summed over envs
        "checkpoint_freq": 50_000,  # env steps, summed over envs
    }


# PPO arguments a config may set (everything but what train.py wires itself).
PPO_KEYS = tuple(
    name
    for name in inspect.signature(PPO.__init__).parameters
    if name not in {"self", "policy", "env", "tensorboard_log", "seed", "device", "verbose"}
    and not name.startswith("_")
)
ACTIVATIONS = ("tanh", "relu", "elu", "leaky_relu", "gelu", "silu")
SECTION_KEYS = {
    "normalize_kwargs": ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "epsilon"),
    "eval": ("freq", "episodes"),
    "ppo": PPO_KEYS,
}
CHOICES = {"vec_env": ("dummy", "subproc"), "device": ("cpu", "cuda", "auto")}


def load_config(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> dict[str, Any]:
    """Read a YAML config over the defaults, apply ``key.sub=value`` overrides, validate."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config file not found: {path}")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(
            f"{path} is not valid YAML{where}: {getattr(err, 'problem', err)}"
        ) from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path} must hold a mapping of keys, got {type(data).__name__}")
    config = merge(default_config(), data)
    apply_overrides(config, overrides)
    return validate(config)


def _deep_update(target: dict[str, Any], data: dict[str, Any]) -> None:
    for key, value in data.items():
        if isinstance(value, dict) and isinstance(target.get(key), dict):
            _deep_update(target[key], value)
        else:
            target[key] = copy.deepcopy(value)


def merge(base: dict[str, Any], data: dict[str, Any]) -> dict[str, Any]:
    """Deep-merge ``data`` into a copy of ``base``; unknown keys are errors."""
    out = copy.deepcopy(base)
    for key, value in data.items():
        if key not in base:
            raise ConfigError(f"unknown config key {key!r}; valid keys: {', '.join(base)}")
        if isinstance(base[key], dict):
            if not isinstance(value, dict):
                raise ConfigError(f"{key} must be a mapping, got {value!r}")
            valid = SECTION_KEYS.get(key)
            for sub in value if valid else ():
                if sub not in valid:
                    raise ConfigError(
                        f"unknown config key '{key}.{sub}'; valid keys: {', '.join(valid)}"
                    )
            _deep_update(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def apply_overrides(config: dict[str, Any], overrides) -> dict[str, Any]:
    """Apply ``a.b=value`` strings (values parsed as YAML) to ``config`` in place."""
    for item in overrides:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"--set takes key=value, got {item!r}")
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            raise ConfigError(f"--set {key}: cannot parse value {text!r}") from None
        parts = key.split(".")
        data: Any = value
        for part in reversed(parts[1:]):
            data = {part: data}
        merged = merge(config, {parts[0]: data})
        config.clear()
        config.update(merged)
    return config


def _number(name: str, value, kind: type) -> float | int:
    # PyYAML reads 3e-4 (no dot) as a string; accept numeric strings for numbers.
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            raise ConfigError(f"{name} must be a number, got {value!r}") from None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{name} must be a number, got {value!r}")
    if kind is int:
        if float(value) != int(value):
            raise ConfigError(f"{name} must be an integer, got {value!r}")
        return int(value)
    return float(value)


def validate(config: dict[str, Any]) -> dict[str, Any]:
    """Check types and choices against the defaults; return the config with numbers coerced."""
    defaults = default_config()
    for key, default in defaults.items():
        value = config[key]
        if isinstance(default, bool):
            if not isinstance(value, bool):
                raise ConfigError(f"{key} must be true or false, got {value!r}")
        elif isinstance(default, (int, float)):
            config[key] = _number(key, value, type(default))
        elif isinstance(default, str) and not isinstance(value, str):
            raise ConfigError(f"{key} must be a string, got {value!r}")
        elif isinstance(default, dict) and not isinstance(value, dict):
            raise ConfigError(f"{key} must be a mapping, got {value!r}")
    for key, choices in CHOICES.items():
        if config[key] not in choices:
            raise ConfigError(f"{key} must be one of {', '.join(choices)}, got {config[key]!r}")
    for key in ("n_envs", "total_timesteps", "checkpoint_freq"):
        if config[key] < 1:
            raise ConfigError(f"{key} must be >= 1, got {config[key]}")
    for sub in ("freq", "episodes"):
        config["eval"][sub] = _number(f"eval.{sub}", config["eval"][sub], int)
    for key, value in config["ppo"].items():
        if key not in PPO_KEYS:
            raise ConfigError(f"unknown config key 'ppo.{key}'; valid keys: {', '.join(PPO_KEYS)}")
        default = inspect.signature(PPO.__init__).parameters[key].default
        if isinstance(default, (int, float)) and not isinstance(default, bool):
            config["ppo"][key] = _number(f"ppo.{key}", value, type(default))
    activation = config["ppo"].get("policy_kwargs", {}).get("activation_fn")
    if activation is not None and activation not in ACTIVATIONS:
        raise ConfigError(
            f"ppo.policy_kwargs.activation_fn must be one of {', '.join(ACTIVATIONS)}, "
            f"got {activation!r}"
        )
    env_id = config["env_id"]
    registry_id = env_id.split(":", 1)[-1]
    import cpg_env  # noqa: F401  registers the ids

    if registry_id not in gym.registry:
        known = ", ".join(sorted(i for i in gym.registry if i.startswith("cpg_env/")))
        raise ConfigError(f"unknown env_id {env_id!r}; registered cpg_env ids: {known}")
    return config
