"""The ``rllib`` section of a config, checked against RLlib's ``PPOConfig`` signatures, and
the ``PPOConfig`` of a validated config. Imports Ray only inside the functions."""

from __future__ import annotations

import functools
import inspect
from typing import Any

from agents.errors import ConfigError, as_number

__all__ = ["ENV_NAME", "check_rllib", "ppo_config", "require_ray", "rllib_parameters"]

ENV_NAME = "cpg_env_rllib"  # the env creator every worker looks up (agents.rllib.cluster)
INSTALL_HINT = (
    "install it with pip install -e '.[rllib]' (in its own virtual environment: "
    "ray[rllib] pins gymnasium==1.2.2)"
)
# PPOConfig methods whose keyword arguments an ``rllib`` section may set, and the keywords
# this module wires itself or that belong to RLlib's old API stack.
METHODS = ("training", "env_runners", "learners", "fault_tolerance")
_WIRED = {
    "self", "env_runner_cls", "env_to_module_connector", "module_to_env_connector",
    "learner_class", "learner_connector", "model", "exploration_config", "sample_collector",
    "observation_filter", "preprocessor_pref", "enable_tf1_exec_eagerly", "optimizer",
    "remote_worker_envs", "remote_env_batch_wait_ms", "synchronize_filter",
    "enable_connectors", "learner_config_dict",
}  # fmt: skip


def require_ray() -> None:
    """ConfigError unless Ray RLlib can be imported here."""
    try:
        import ray.rllib  # noqa: F401
    except ImportError:
        raise ConfigError(
            f"backend rllib needs Ray RLlib, which is not installed; {INSTALL_HINT}"
        ) from None


@functools.cache
def rllib_parameters() -> dict[str, tuple[str, Any]]:
    """The keys an ``rllib`` section may hold: ``{name: (PPOConfig method, default)}``, read
    from the signatures of PPOConfig's ``training``, ``env_runners``, ``learners`` and
    ``fault_tolerance``, plus ``model_config`` (of ``rl_module``)."""
    require_ray()
    from ray._common.deprecation import DEPRECATED_VALUE
    from ray.rllib.algorithms.ppo import PPOConfig

    config = PPOConfig()
    found: dict[str, tuple[str, Any]] = {}
    for method in METHODS:
        # PPOConfig.training adds PPO's keywords to AlgorithmConfig's (passed on as **kwargs)
        for cls in (c for c in PPOConfig.__mro__ if method in vars(c)):
            for name, p in inspect.signature(vars(cls)[method]).parameters.items():
                deprecated = isinstance(p.default, int) and p.default == DEPRECATED_VALUE
                if p.kind == p.VAR_KEYWORD or name in _WIRED or name in found or deprecated:
                    continue
                found[name] = (method, getattr(config, name, None))
    found["model_config"] = ("rl_module", {})
    return found


def check_rllib(section: dict[str, Any]) -> None:
    """Unknown keys of an ``rllib`` section are a ConfigError listing the valid ones; numbers
    are coerced to the type of RLlib's default."""
    parameters = rllib_parameters()
    for key, value in section.items():
        if key not in parameters:
            raise ConfigError(
                f"unknown config key 'rllib.{key}'; valid keys (PPOConfig): {', '.join(parameters)}"
            )
        default = parameters[key][1]
        if isinstance(default, (int, float)) and not isinstance(default, bool):
            if not (key == "rollout_fragment_length" and value == "auto"):
                section[key] = as_number(f"rllib.{key}", value, type(default))
    if not isinstance(section.get("model_config", {}), dict):
        raise ConfigError(f"rllib.model_config must be a mapping, got {section['model_config']!r}")
    for key, least in (("num_env_runners", 0), ("num_envs_per_env_runner", 1)):
        if key in section and section[key] < least:
            raise ConfigError(f"rllib.{key} must be >= {least}, got {section[key]}")


def observation_filter(
    env: Any = None, spaces: Any = None, device: Any = None, *, clip: float
) -> Any:
    """The env-to-module connector that normalises observations (RLlib's MeanStdFilter)."""
    from ray.rllib.connectors.env_to_module import MeanStdFilter

    return MeanStdFilter(clip_by_value=clip)


def ppo_config(config: dict[str, Any]) -> Any:
    """RLlib's ``PPOConfig`` of a validated config (``backend: rllib``)."""
    from ray.rllib.algorithms.ppo import PPOConfig

    ppo = (
        PPOConfig()
        .api_stack(enable_rl_module_and_learner=True, enable_env_runner_and_connector_v2=True)
        .framework("torch")
        .environment(
            ENV_NAME,
            env_config={
                "env_id": config["env_id"],
                "env_kwargs": config["env_kwargs"],
                "torch_threads": config["torch_threads"],  # each env runner's torch
            },
        )
        .debugging(seed=config["seed"], log_level="ERROR")
        .reporting(metrics_num_episodes_for_smoothing=20)
    )
    if config["normalize"]:
        clip = float(config["normalize_kwargs"].get("clip_obs", 10.0))
        ppo.env_runners(env_to_module_connector=functools.partial(observation_filter, clip=clip))
    if config["device"] == "cuda":
        ppo.learners(num_gpus_per_learner=1)
    parameters = rllib_parameters()
    for key, value in config["rllib"].items():
        getattr(ppo, parameters[key][0])(**{key: value})
    return ppo
