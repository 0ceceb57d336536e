"""Experiment configs: the defaults (in one place), loading YAML, overrides and validation.

A config is a nested dict whose keys match the Python names they set: top-level keys are this
module's, ``ppo`` keys are Stable-Baselines3 ``PPO`` arguments (and ``sac``, ``td3``, ``tqc``,
``crossq``, ``recurrent_ppo`` those of the algorithm ``algo`` picks: agents.sb3.algorithms),
``rllib`` keys RLlib
``PPOConfig`` settings (``backend: rllib``), ``env_kwargs`` go to ``gymnasium.make``. Every
problem raises :class:`ConfigError` with one readable line.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import yaml

from agents.errors import ConfigError, as_number
from agents.sb3.algorithms import ACTIVATIONS, ALGOS, algo_parameters, check_ranges

__all__ = [
    "ConfigError",
    "apply_overrides",
    "default_config",
    "load_config",
    "read_mapping",
    "registry_id",
    "validate",
]


def default_config() -> dict[str, Any]:
    """The defaults every config starts from (a new dict each call)."""
    return {
        "env_id": "cpg_env/Swimmer-v0",
        "env_kwargs": {},
        "n_envs": 4,
        "vec_env": "dummy",  # dummy | subproc | batched (native vector env, cpg_env.vector)
        "normalize": True,  # VecNormalize; its gamma is PPO's
        "normalize_kwargs": {"norm_obs": True, "norm_reward": True, "clip_obs": 10.0},
        "total_timesteps": 200_000,
        "seed": 0,
        "device": "cpu",  # cpu | cuda | auto
        # torch's CPU threads (agents.threads): 1 stays fast on cores that other jobs share;
        # 0 is torch's own default, one per core
        "torch_threads": 1,
        "backend": "sb3",  # sb3 (Stable-Baselines3) | rllib (Ray RLlib)
        # the SB3 algorithm: ppo | sac | td3 | tqc | crossq | recurrent_ppo; its arguments go
        # in the section of its name, by their SB3 names
        "algo": "ppo",
        "ppo": {},  # any PPO argument by its SB3 name, e.g. learning_rate, n_steps
        "sac": {},
        "td3": {},
        "tqc": {},
        "crossq": {},
        "recurrent_ppo": {},
        # off-policy algorithms: the replay buffer goes into every snapshot (so that a resume
        # is exact); false keeps snapshots small, and a resumed run refills its buffer first
        "buffer_in_snapshots": True,
        # Exploration noise on a schedule instead of learned (SB3): {start, end, steps}, the
        # policy's log std going linearly from start to end over the first `steps` env steps.
        "log_std_schedule": {},
        "rllib": {},  # backend rllib: PPOConfig settings by their RLlib names, e.g. lr, lambda_
        "eval": {"freq": 10_000, "episodes": 5},  # freq in env steps, summed over envs
        "checkpoint_freq": 50_000,  # env steps, summed over envs
    }


# Evaluation episodes reset with seeds from this (plus the run's seed, and k for episode k),
# apart from the seeds training draws: the periodic evaluation of both backends, the
# benchmarks' fresh evaluations.
EVAL_SEED = 10_000
MAX_ENVS = 4096  # a bound on n_envs: a Go1 env holds about 1 MB, and each needs its own state
MAX_SEED = 2**32 - 1

# The algorithms' sections (agents.sb3.algorithms): their keys are read from the classes'
# signatures on first use, so that a config without such a section, and every error found
# before it, answers without importing Stable-Baselines3 and torch (seconds).
ALGO_SECTIONS = tuple(ALGOS)


def section_keys(section: str) -> tuple[str, ...] | None:
    """The keys a section of the config may hold, as far as known without importing a trainer
    (``None``: any, as ``env_kwargs``; ``ppo`` and ``rllib`` are checked last by
    :func:`validate`, against Stable-Baselines3's and RLlib's signatures)."""
    return {
        "normalize_kwargs": ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "epsilon"),
        "eval": ("freq", "episodes"),
        "log_std_schedule": ("start", "end", "steps"),
    }.get(section)


CHOICES = {
    "backend": ("sb3", "rllib"),
    "vec_env": ("dummy", "subproc", "batched"),
    "device": ("cpu", "cuda", "auto"),
    "algo": tuple(ALGOS),
}


def registry_id(env_id: str) -> str:
    """``env_id`` without its module prefix: the id in Gymnasium's registry.

    Example:
        >>> registry_id("cpg_env:cpg_env/Swimmer-v0"), registry_id("cpg_env/Swimmer-v0")
        ('cpg_env/Swimmer-v0', 'cpg_env/Swimmer-v0')
    """
    return env_id.split(":", 1)[-1]


def read_mapping(path: str | Path, what: str = "config") -> dict[str, Any]:
    """The YAML mapping in ``path``; a missing, unreadable, empty or non-mapping file is a
    :class:`ConfigError` that names the file."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{what} file not found: {path}")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(
            f"{path} is not valid YAML{where}: {getattr(err, 'problem', err)}"
        ) from None
    except UnicodeDecodeError:
        raise ConfigError(f"{path} is not a text file (expected a YAML {what})") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path} must hold a mapping of keys, got {type(data).__name__}")
    return data


def load_config(path: str | Path, overrides: Sequence[str] = ()) -> dict[str, Any]:
    """Read a YAML config over the defaults, apply ``key.sub=value`` overrides, validate."""
    config = merge(default_config(), read_mapping(path))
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
            valid = section_keys(key) if value else None
            unknown = [sub for sub in value if valid is not None and sub not in valid]
            if valid is not None and unknown:
                raise ConfigError(
                    f"unknown config key '{key}.{unknown[0]}'; valid keys: {', '.join(valid)}"
                )
            _deep_update(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def apply_overrides(config: dict[str, Any], overrides: Iterable[str]) -> dict[str, Any]:
    """Apply ``a.b=value`` strings (values parsed as YAML) to ``config`` in place.

    A mapping merges into a section (``env_kwargs={kp: 200}`` sets one keyword and keeps the
    others); an empty one, ``a={}``, empties the section. ``~a.b`` removes key ``b`` of
    section ``a`` (Hydra's syntax), so that a keyword goes back to its default: the env's or
    PPO's.
    """
    for item in overrides:
        if item.startswith("~"):
            _remove(config, item)
            continue
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"--set takes key=value, got {item!r}")
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            raise ConfigError(f"--set {key}: cannot parse value {text!r}") from None
        parts = key.split(".")
        if value == {}:
            _clear(config, parts)
            continue
        merged = merge(config, _nested(parts, value))
        config.clear()
        config.update(merged)
    return config


def _clear(config: dict[str, Any], parts: list[str]) -> None:
    """``--set a.b={}``: the mapping at ``a.b`` emptied (merging ``{}`` would keep it)."""
    merged = merge(config, _nested(parts, {}))  # sets it where absent; unknown keys stop here
    node: Any = merged
    for part in parts[:-1]:
        node = node[part]
    if isinstance(node.get(parts[-1]), dict):
        node[parts[-1]] = {}
    config.clear()
    config.update(merged)


def _nested(parts: list[str], value: Any) -> dict[str, Any]:
    """``{a: {b: value}}`` of ``parts`` ``[a, b]``."""
    data: Any = value
    for part in reversed(parts[1:]):
        data = {part: data}
    return {parts[0]: data}


def _remove(config: dict[str, Any], item: str) -> None:
    key = item[1:]
    parts = key.split(".")
    if "=" in key or len(parts) < 2 or not all(parts):
        raise ConfigError(
            f"--set ~KEY removes a key of a section (e.g. ~env_kwargs.kp), got {item!r}"
        )
    node: Any = config
    for depth, part in enumerate(parts[:-1]):
        node = node.get(part) if isinstance(node, dict) else None
        if not isinstance(node, dict):
            raise ConfigError(f"--set {item}: {'.'.join(parts[: depth + 1])} is not a section")
    if parts[-1] not in node:
        present = ", ".join(node) or "none"
        raise ConfigError(f"--set {item}: {key} is not set (keys set there: {present})")
    del node[parts[-1]]


_number = as_number


def validate(config: dict[str, Any]) -> dict[str, Any]:
    """Check types and choices against the defaults, build the env once from ``env_id`` and
    ``env_kwargs``; return the config with numbers coerced."""
    _check_types(config)
    for key, choices in CHOICES.items():
        if config[key] not in choices:
            raise ConfigError(f"{key} must be one of {', '.join(choices)}, got {config[key]!r}")
    for key in ("n_envs", "total_timesteps", "checkpoint_freq"):
        if config[key] < 1:
            raise ConfigError(f"{key} must be >= 1, got {config[key]}")
    if config["n_envs"] > MAX_ENVS:
        raise ConfigError(
            f"n_envs must be at most {MAX_ENVS} (each env is a MuJoCo model in memory), got "
            f"{config['n_envs']}"
        )
    if not 0 <= config["seed"] <= MAX_SEED:
        raise ConfigError(f"seed must lie in 0 .. 2**32 - 1 (NumPy's seeds), got {config['seed']}")
    if config["torch_threads"] < 0:
        raise ConfigError(
            f"torch_threads must be >= 0 (0: torch's default), got {config['torch_threads']}"
        )
    missing = [sub for sub in ("freq", "episodes") if sub not in config["eval"]]
    if missing:
        raise ConfigError(f"eval needs freq and episodes, got {config['eval']!r}")
    for sub in ("freq", "episodes"):
        config["eval"][sub] = _number(f"eval.{sub}", config["eval"][sub], int)
        if config["eval"][sub] < 1:
            raise ConfigError(f"eval.{sub} must be >= 1, got {config['eval'][sub]}")
    _check_env_kwargs(config["env_kwargs"])
    _check_log_std_schedule(config)
    _check_env(config["env_id"], config["env_kwargs"], config["vec_env"])
    # Last: these sections are checked against the trainers' own signatures, which imports
    # Stable-Baselines3 (and torch) or Ray, seconds on a busy machine; every other mistake
    # answers before that.
    _check_algo_sections(config)
    _check_rllib(config)
    return config


def _check_types(config: dict[str, Any]) -> None:
    for key, default in default_config().items():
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


def _check_algo_sections(config: dict[str, Any]) -> None:
    """The chosen algorithm's section against its class's signature and ranges; any other
    algorithm's section must be empty (its settings would be ignored)."""
    algo = config["algo"]
    for name in ALGO_SECTIONS:
        if name != algo and config[name]:
            raise ConfigError(
                f"the config has a {name} section but algo {algo}: {name} settings would be "
                f"ignored; put them in a {algo} section (SB3's names for {ALGOS[algo].cls}) "
                f"or set algo: {name}"
            )
    if config["backend"] == "rllib" and algo != "ppo":
        raise ConfigError(f"backend rllib trains PPO only, got algo {algo!r}; use backend sb3")
    _check_section(algo, config[algo])
    if ALGOS[algo].on_policy:
        _check_rollout_sizes(algo, config)


def _check_section(name: str, section: dict[str, Any]) -> None:
    if not section:
        return
    try:
        parameters = algo_parameters(name)
    except ImportError as err:
        raise ConfigError(
            f"algo {name} needs {ALGOS[name].module} ({err.name or err}); install cpg-env's "
            f"'{ALGOS[name].extra}' extra"
        ) from None
    for key, value in section.items():
        if key not in parameters:
            others = [n for n in ALGO_SECTIONS if n != name and key in _known_keys(n)]
            hint = f" ({key} is a setting of {', '.join(others)})" if others else ""
            raise ConfigError(
                f"unknown config key '{name}.{key}'{hint}; valid keys: {', '.join(parameters)}"
            )
        default = parameters[key].default
        if key == "train_freq" and isinstance(value, list):
            continue  # [n, step|episode]: checked with the ranges
        if isinstance(default, (int, float)) and not isinstance(default, bool):
            section[key] = _number(f"{name}.{key}", value, type(default))
    policy_kwargs = section.get("policy_kwargs") or {}
    if not isinstance(policy_kwargs, dict):
        raise ConfigError(f"{name}.policy_kwargs must be a mapping, got {policy_kwargs!r}")
    activation = policy_kwargs.get("activation_fn")
    if activation is not None and activation not in ACTIVATIONS:
        raise ConfigError(
            f"{name}.policy_kwargs.activation_fn must be one of {', '.join(ACTIVATIONS)}, "
            f"got {activation!r}"
        )
    problem = check_ranges(name, section)
    if problem:
        raise ConfigError(problem)


def _known_keys(name: str) -> dict[str, Any]:
    try:
        return algo_parameters(name)
    except ImportError:
        return {}


def _check_rollout_sizes(name: str, config: dict[str, Any]) -> None:
    """SB3's own requirements on PPO's rollout and minibatch sizes, before anything is built."""
    section = config[name]
    n_steps = section.get("n_steps", 2048 if name == "ppo" else 128)
    if section.get("normalize_advantage", True):
        if section.get("batch_size", 2) < 2:
            raise ConfigError(
                f"{name}.batch_size must be >= 2 with advantage normalisation (SB3), got "
                f"{section['batch_size']}"
            )
        if n_steps * config["n_envs"] < 2:
            raise ConfigError(
                f"{name}.n_steps x n_envs must be > 1 with advantage normalisation (SB3), got "
                f"{n_steps} x {config['n_envs']}"
            )


def _check_env_kwargs(env_kwargs: dict[str, Any]) -> None:
    if "frame_skip" in env_kwargs:
        env_kwargs["frame_skip"] = _number("env_kwargs.frame_skip", env_kwargs["frame_skip"], int)
        if env_kwargs["frame_skip"] < 1:
            raise ConfigError(
                f"env_kwargs.frame_skip must be >= 1 (physics steps per env step), got "
                f"{env_kwargs['frame_skip']}"
            )


def _check_log_std_schedule(config: dict[str, Any]) -> None:
    schedule = config["log_std_schedule"]
    if not schedule:
        return
    missing = [k for k in ("start", "end", "steps") if k not in schedule]
    if missing:
        raise ConfigError(
            f"log_std_schedule needs start, end and steps, got {schedule!r} (missing "
            f"{', '.join(missing)})"
        )
    schedule["start"] = _number("log_std_schedule.start", schedule["start"], float)
    schedule["end"] = _number("log_std_schedule.end", schedule["end"], float)
    schedule["steps"] = _number("log_std_schedule.steps", schedule["steps"], int)
    if schedule["steps"] < 1:
        raise ConfigError(f"log_std_schedule.steps must be >= 1, got {schedule['steps']}")
    algo = config["algo"]
    if not ALGOS[algo].on_policy:
        raise ConfigError(
            f"log_std_schedule sets a Gaussian policy's fixed log std (PPO, RecurrentPPO); "
            f"algo {algo} learns its noise (or adds action_noise), so remove it"
        )
    if config[algo].get("use_sde"):
        raise ConfigError(f"log_std_schedule does not apply with {algo}.use_sde: true (gSDE)")
    if config["backend"] != "sb3":
        raise ConfigError(f"log_std_schedule needs backend sb3, got {config['backend']!r}")


def _check_rllib(config: dict[str, Any]) -> None:
    """The ``rllib`` section, checked against RLlib's PPOConfig where Ray is installed (an SB3
    run's unused section is not checked where it is not)."""
    from importlib.util import find_spec

    if config["backend"] != "rllib" and (not config["rllib"] or find_spec("ray") is None):
        return
    from agents.rllib.schema import check_rllib, require_ray

    require_ray()
    if config["backend"] == "rllib" and config["ppo"] and not config["rllib"]:
        raise ConfigError(
            "backend rllib takes its PPO settings from an rllib section (RLlib's names), and "
            "this config has only a ppo section (SB3's); use a config with an rllib section, "
            "such as configs/swimmer_cpg_rllib.yaml"
        )
    check_rllib(config["rllib"])


def _check_env(env_id: str, env_kwargs: dict[str, Any], vec_env: str = "dummy") -> None:
    """Build the env once, so that a bad keyword or value stops here, in one line, rather
    than in a vectorised worker with a traceback; ``vec_env: batched`` needs an id with a
    native vector env."""
    import cpg_env  # noqa: F401  registers the ids

    module, _, registry_id = env_id.rpartition(":")
    if module not in ("", "cpg_env"):
        # Gymnasium imports the module before the colon: any module, any code.
        raise ConfigError(
            f"env_id may only carry the module prefix 'cpg_env:', got {env_id!r} (Gymnasium "
            "would import that module)"
        )
    if registry_id not in gym.registry or not registry_id.startswith("cpg_env/"):
        known = ", ".join(sorted(i for i in gym.registry if i.startswith("cpg_env/")))
        raise ConfigError(f"unknown env_id {env_id!r}; registered cpg_env ids: {known}")
    entry = gym.spec(registry_id).vector_entry_point
    if vec_env == "batched" and not (
        isinstance(entry, str) and entry.startswith("cpg_env.vector:")
    ):
        raise ConfigError(
            f"vec_env: batched needs an id with a native vector env (cpg_env.vector); {env_id} "
            "has none: use vec_env dummy or subproc"
        )
    try:
        env = gym.make(registry_id, **env_kwargs)
    except (TypeError, ValueError, AssertionError, ZeroDivisionError) as err:
        # gymnasium.make appends the creator and all its kwargs to a TypeError; the env's own
        # message already names the keyword and the valid ones.
        message = str(err).split(" was raised from the environment creator", 1)[0]
        raise ConfigError(f"env_kwargs: {message}") from None
    env.close()
