"""The RLlib backend: the same configs trained by RLlib's PPO (new API stack, Torch) on a local
Ray instance or on a cluster, into a run directory laid out like a Stable-Baselines3 run, and
loaded back as an agent with ``act(obs, deterministic)``.

Ray is imported inside the functions that need it, so that this module (and a config that does
not use it) loads where Ray is not installed.
"""

from __future__ import annotations

import contextlib
import functools
import inspect
import json
import os
import shutil
import socket
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from agents.config import ConfigError, _number, load_run_config
from agents.interrupt import StopRequest
from agents.progress import ProgressLines, progress_mode
from agents.threads import set_torch_threads

__all__ = [
    "RLlibAgent",
    "RunError",
    "check_rllib",
    "connect",
    "load_rllib_agent",
    "ppo_config",
    "resume_run",
    "rllib_parameters",
    "start_run",
]

ENV_NAME = "cpg_env_rllib"  # the env creator every worker looks up (see make_env)
CHECKPOINT = "checkpoint"  # the latest complete checkpoint (SB3: model.zip)
BEST = "best_checkpoint"  # the checkpoint of the best evaluation (SB3: best_model.zip)
STATE = "run_state.json"  # written into a checkpoint before it is renamed into place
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


class RunError(RuntimeError):
    """Training could not go on (the cluster lost what it needs); one readable line."""


def in_loopback_namespace() -> bool:
    """True if no network interface but loopback is up (as in a fresh ``unshare -n``): where
    the tests and benchmarks that start Ray must run."""
    import fcntl
    import struct

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        for _, name in socket.if_nameindex():
            request = struct.pack("16sH14s", name.encode()[:15], 0, b"")
            flags = struct.unpack("16sH14s", fcntl.ioctl(sock, 0x8913, request))[1]
            if name != "lo" and flags & 0x1:  # SIOCGIFFLAGS, IFF_UP
                return False
    return True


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
                section[key] = _number(f"rllib.{key}", value, type(default))
    if not isinstance(section.get("model_config", {}), dict):
        raise ConfigError(f"rllib.model_config must be a mapping, got {section['model_config']!r}")
    for key, least in (("num_env_runners", 0), ("num_envs_per_env_runner", 1)):
        if key in section and section[key] < least:
            raise ConfigError(f"rllib.{key} must be >= {least}, got {section[key]}")


# ------------------------------------------------------------------------------ the env
def make_env(env_config: dict[str, Any]) -> Any:
    """The env of one RLlib worker: ``env_config`` holds ``env_id`` and ``env_kwargs``. Runs
    in every worker process, so it imports cpg_env itself; frames render headless (EGL)
    unless the worker's environment chose another ``MUJOCO_GL``."""
    import gymnasium as gym

    import cpg_env  # noqa: F401  registers the ids in this worker

    set_torch_threads(int(env_config.get("torch_threads", 0)))
    kwargs = dict(env_config.get("env_kwargs", {}))
    if "render_mode" in kwargs:
        os.environ.setdefault("MUJOCO_GL", "egl")
    return gym.make(env_config["env_id"].split(":", 1)[-1], **kwargs)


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


# ------------------------------------------------------------------------------ Ray itself
def _reachable(address: str) -> None:
    """A quick TCP check of ``host:port``, so that a wrong address answers in seconds."""
    host, sep, port = address.rpartition(":")
    if not sep or not port.isdigit():
        raise ConfigError(
            f"--ray-address must be host:port (as ray start --head prints it), 'auto' or "
            f"ray://host:port, got {address!r}"
        )
    try:
        socket.create_connection((host, int(port)), timeout=5).close()
    except OSError as err:
        raise ConfigError(
            f"--ray-address: no Ray cluster answers at {address} ({err.strerror or err}); "
            "expected the address of a running head node (ray start --head)"
        ) from None


def connect(address: str | None, num_cpus: int) -> bool:
    """Join the cluster at ``address`` (or ``RAY_ADDRESS``), or start a local Ray instance
    with at least ``num_cpus`` CPUs. Returns whether a local instance was started (the
    caller shuts it down)."""
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    # Ray's C++ core logs warnings such as the outside address it cannot find in a
    # loopback-only namespace on stderr, through the progress bar; errors still show
    os.environ.setdefault("RAY_BACKEND_LOG_LEVEL", "error")
    import logging

    import ray

    logging.getLogger("ray.rllib").setLevel(logging.ERROR)

    address = address or os.environ.get("RAY_ADDRESS") or None
    if address is not None and address != "auto" and not address.startswith("ray://"):
        _reachable(address)
    kwargs: dict[str, Any] = {"logging_level": "ERROR", "log_to_driver": False}
    if address is None:
        # a new instance even where a cluster runs on this machine ("local"), with a CPU for
        # each env runner, so that they do not wait for each other
        kwargs.update(num_cpus=max(os.cpu_count() or 1, num_cpus), include_dashboard=False)
    try:
        ray.init(address=address or "local", **kwargs)
    except Exception as err:  # Ray raises many kinds here (auth, connection, version)
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        where = f"the Ray cluster at {address}" if address else "a local Ray instance"
        raise ConfigError(f"cannot connect to {where}: {first}") from None
    from ray.tune.registry import register_env

    register_env(ENV_NAME, make_env)
    return address is None


def _env_runner_nodes(algo: Any) -> list[str]:
    """The node id of each remote env runner (of the driver if there are none)."""
    import ray

    nodes = algo.env_runner_group.foreach_env_runner(
        lambda runner: ray.get_runtime_context().get_node_id(), local_env_runner=False
    )
    return list(nodes) or [ray.get_runtime_context().get_node_id()]


# ------------------------------------------------------------------------------ checkpoints
def save_checkpoint(algo: Any, target: Path, state: dict[str, Any]) -> None:
    """Save ``algo`` into ``target`` atomically: written under a temporary name with
    ``run_state.json`` last, then renamed into place; a complete checkpoint is never
    replaced by a partial one."""
    tmp = target.with_name(f".{target.name}.tmp")
    old = target.with_name(f".{target.name}.old")
    shutil.rmtree(tmp, ignore_errors=True)
    algo.save_to_path(str(tmp.resolve()))
    (tmp / STATE).write_text(json.dumps(state))
    if target.exists():
        target.rename(old)
    tmp.rename(target)
    shutil.rmtree(old, ignore_errors=True)


def complete_checkpoint(target: Path) -> Path | None:
    """``target`` if it holds a complete checkpoint; after a crash between the two renames
    of :func:`save_checkpoint`, the previous one, moved back into place."""
    old = target.with_name(f".{target.name}.old")
    if not (target / STATE).is_file() and (old / STATE).is_file():
        shutil.rmtree(target, ignore_errors=True)
        old.rename(target)
    return target if (target / STATE).is_file() else None


# ------------------------------------------------------------------------------ the agent
class RLlibAgent:
    """A trained RLlib policy with the observation filter of its checkpoint: ``act(obs)``.

    Observations go through the checkpoint's MeanStdFilter without updating it, actions are
    the distribution's mode (``deterministic``) or a sample, then unsquashed or clipped into
    the action space as RLlib's env runners do.
    """

    def __init__(self, checkpoint: Path, config: dict[str, Any], device: str = "cpu") -> None:
        import gymnasium as gym
        import torch
        from ray.rllib.core.rl_module.rl_module import RLModule

        self.config = config
        self.env_id: str = config["env_id"]
        self.env_kwargs: dict[str, Any] = config["env_kwargs"]
        base = checkpoint / "learner_group" / "learner" / "rl_module" / "default_policy"
        self.module = RLModule.from_checkpoint(str(base.resolve()))
        self.module.to(torch.device(device))
        self.module.eval()
        self.device = device
        probe = gym.make(self.env_id.split(":", 1)[-1], **self.env_kwargs)
        self.action_space = probe.action_space
        self.filter = None
        if config["normalize"]:
            from ray.rllib.connectors.env_to_module import MeanStdFilter

            path = checkpoint / "env_runner" / "env_to_module_connector" / "MeanStdFilter"
            connector = MeanStdFilter()
            # set after construction: MeanStdFilter's constructor reads its clip setting
            # before it has stored it when given a space
            connector.input_observation_space = probe.observation_space
            connector.restore_from_path(str(path.resolve()))  # the training run's statistics
            self.filter = connector._filters[None]  # its single agent's filter
        probe.close()
        self.normalize_actions = config["rllib"].get("normalize_actions", True)
        self.clip_actions = config["rllib"].get("clip_actions", False)

    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        import torch
        from ray.rllib.utils.spaces.space_utils import clip_action, unsquash_action

        obs = np.asarray(obs, dtype=np.float32)
        single = obs.ndim == 1
        batch = obs[None] if single else obs
        if self.filter is not None:
            batch = np.stack([self.filter(row, update=False) for row in batch])
        with torch.no_grad():
            tensor = torch.as_tensor(batch, dtype=torch.float32, device=self.device)
            out = self.module.forward_inference({"obs": tensor})
            dist_cls = (
                self.module.get_inference_action_dist_cls()
                if deterministic
                else self.module.get_exploration_action_dist_cls()
            )
            dist = dist_cls.from_logits(out["action_dist_inputs"])
            if deterministic:
                dist = dist.to_deterministic()
            actions = dist.sample().cpu().numpy()
        space = self.action_space
        fixed = [
            unsquash_action(a, space)
            if self.normalize_actions
            else clip_action(a, space)
            if self.clip_actions
            else a
            for a in actions
        ]
        action = np.asarray(fixed, dtype=space.dtype)
        return action[0] if single else action


def load_rllib_agent(run_dir: str | Path, best: bool = False, device: str = "cpu") -> RLlibAgent:
    """The agent of an RLlib run directory: its latest (or best) complete checkpoint."""
    run_dir = Path(run_dir)
    config = load_run_config(run_dir)
    name = BEST if best else CHECKPOINT
    checkpoint = complete_checkpoint(run_dir / name)
    if checkpoint is None:
        raise ConfigError(f"no complete {name}/ in {run_dir}")
    return RLlibAgent(checkpoint, config, device)


# ------------------------------------------------------------------------------ training
def _write_config(config: dict[str, Any], run_dir: Path) -> None:
    import yaml

    from agents.training import versions

    record = {**config, "versions": versions()}
    (run_dir / "config.yaml").write_text(yaml.safe_dump(record, sort_keys=False))


def _evaluate(agent: RLlibAgent, config: dict[str, Any]) -> tuple[list[float], list[int]]:
    """Deterministic episodes of the periodic evaluation (seeds from the config's + 10000)."""
    import gymnasium as gym

    env = gym.make(agent.env_id.split(":", 1)[-1], **agent.env_kwargs)
    returns, lengths = [], []
    for k in range(config["eval"]["episodes"]):
        obs, _ = env.reset(seed=config["seed"] + 10_000 + k)
        total, length, done = 0.0, 0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(agent.act(obs))
            total, length, done = total + float(reward), length + 1, terminated or truncated
        returns.append(total)
        lengths.append(length)
    env.close()
    return returns, lengths


class _Run:
    """The bookkeeping of one session of a run: counters, evaluation log, TensorBoard."""

    def __init__(self, config: dict[str, Any], run_dir: Path, state: dict[str, Any]) -> None:
        from torch.utils.tensorboard import SummaryWriter

        self.config, self.run_dir = config, run_dir
        self.steps = int(state.get("timesteps", 0))
        self.iterations = int(state.get("iterations", 0))
        self.log_path = run_dir / "eval" / "evaluations.npz"
        self.timesteps: list[int] = []
        self.results: list[list[float]] = []
        self.lengths: list[list[int]] = []
        if self.log_path.is_file():
            with np.load(self.log_path) as old:
                self.timesteps = [int(t) for t in old["timesteps"]]
                self.results = [list(map(float, r)) for r in old["results"]]
                self.lengths = [list(map(int, r)) for r in old["ep_lengths"]]
        # a log written after the checkpoint resumed from holds evaluations it no longer has
        keep = [k for k, t in enumerate(self.timesteps) if t <= self.steps]
        self.timesteps = [self.timesteps[k] for k in keep]
        self.results = [self.results[k] for k in keep]
        self.lengths = [self.lengths[k] for k in keep]
        freq, every = config["eval"]["freq"], config["checkpoint_freq"]
        self.next_eval = (self.steps // freq + 1) * freq
        self.next_checkpoint = (self.steps // every + 1) * every
        self.writer = SummaryWriter(str(run_dir / "tb" / "RLlib_PPO"), purge_step=self.steps)

    def state(self) -> dict[str, Any]:
        return {"timesteps": self.steps, "iterations": self.iterations}

    @property
    def best(self) -> float:
        return max((float(np.mean(r)) for r in self.results), default=-np.inf)

    def record(self, result: dict[str, Any]) -> None:
        """Count the iteration's env steps and log its learning curves."""
        runners, learner = result["env_runners"], result["learners"].get("default_policy", {})
        self.steps += int(runners["num_env_steps_sampled"])
        self.iterations += 1
        scalars = {
            "rollout/ep_rew_mean": runners.get("episode_return_mean"),
            "rollout/ep_len_mean": runners.get("episode_len_mean"),
            "time/iteration_s": result.get("time_this_iter_s"),
            "time/fps": runners["num_env_steps_sampled"] / max(result["time_this_iter_s"], 1e-9),
            **{f"train/{k}": learner.get(k) for k in LEARNER_SCALARS},
        }
        for tag, value in scalars.items():
            if value is not None and np.isfinite(value):
                self.writer.add_scalar(tag, float(value), self.steps)

    def evaluate(self, algo: Any) -> None:
        """Save the latest checkpoint, evaluate it as load_agent would, keep the best."""
        latest = self.run_dir / CHECKPOINT
        save_checkpoint(algo, latest, self.state())
        returns, lengths = _evaluate(RLlibAgent(latest, self.config), self.config)
        new_best = float(np.mean(returns)) > self.best
        self.timesteps.append(self.steps)
        self.results.append(returns)
        self.lengths.append(lengths)
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.log_path.with_name("evaluations.tmp.npz")
        np.savez(tmp, timesteps=self.timesteps, results=self.results, ep_lengths=self.lengths)
        tmp.replace(self.log_path)
        self.writer.add_scalar("eval/mean_reward", float(np.mean(returns)), self.steps)
        if new_best:
            save_checkpoint(algo, self.run_dir / BEST, self.state())


LEARNER_SCALARS = ("total_loss", "policy_loss", "vf_loss", "entropy", "mean_kl_loss")


class _Progress:
    """A tqdm bar on a terminal, :class:`~agents.progress.ProgressLines` elsewhere."""

    def __init__(self, total: int, start: int, enabled: bool) -> None:
        from tqdm import tqdm

        mode = progress_mode(enabled)
        self.total = total
        self.bar = tqdm(total=total, initial=min(start, total), unit="step", disable=mode != "bar")
        self.lines = ProgressLines(total, start) if mode == "lines" else None

    def update(self, before: int, steps: int, last_eval: float | None) -> None:
        self.bar.update(min(steps, self.total) - min(before, self.total))
        if last_eval is not None:
            self.bar.set_postfix(eval=f"{last_eval:.1f}")
        if self.lines is not None:
            self.lines.update(steps, last_eval)

    def close(self) -> None:
        self.bar.close()


def _train_loop(algo: Any, run: _Run, progress_bar: bool) -> bool:
    """Train whole iterations up to ``total_timesteps``; True if interrupted by Ctrl-C.

    Ctrl-C ends the loop after the iteration under way (agents.interrupt); a second one
    raises ``KeyboardInterrupt`` at once.
    """
    bar = _Progress(run.config["total_timesteps"], run.steps, progress_bar)
    try:
        with StopRequest() as stop:
            while run.steps < run.config["total_timesteps"] and not stop.requested:
                _iteration(algo, run, bar)
    except KeyboardInterrupt:
        return True
    finally:
        bar.close()
    return stop.requested


def _iteration(algo: Any, run: _Run, bar: _Progress) -> None:
    """One training iteration, then the evaluation and the checkpoint that are due."""
    import ray

    config = run.config
    try:
        result = algo.train()
    except ray.exceptions.RayError as err:
        last = complete_checkpoint(run.run_dir / CHECKPOINT)
        kept = json.loads((last / STATE).read_text())["timesteps"] if last else 0
        first = (str(err).strip().splitlines() or [type(err).__name__])[0]
        raise RunError(
            f"training stopped at {run.steps} steps: {type(err).__name__}: {first}; "
            f"the last complete checkpoint ({kept} steps) is in {run.run_dir / CHECKPOINT}"
            f", continue with train.py --resume {run.run_dir}"
        ) from None
    before = run.steps
    run.record(result)
    if run.steps >= run.next_eval:
        run.evaluate(algo)
        run.next_eval = (run.steps // config["eval"]["freq"] + 1) * config["eval"]["freq"]
    bar.update(before, run.steps, float(np.mean(run.results[-1])) if run.results else None)
    if run.steps >= run.next_checkpoint:
        every = config["checkpoint_freq"]
        name = f"step_{run.steps:09d}"
        save_checkpoint(algo, run.run_dir / "checkpoints" / name, run.state())
        run.next_checkpoint = (run.steps // every + 1) * every


@contextlib.contextmanager
def _ray(address: str | None, config: dict[str, Any]) -> Iterator[bool]:
    """Connected to Ray for the block (yields whether a local instance was started here,
    which is shut down after it)."""
    import ray

    local = connect(address, num_cpus=int(config["rllib"].get("num_env_runners", 2)))
    try:
        yield local
    finally:
        if local:
            ray.shutdown()


def _session(
    config: dict[str, Any],
    run_dir: Path,
    state: dict[str, Any],
    checkpoint: Path | None,
    *,
    local: bool,
    progress_bar: bool,
) -> dict[str, Any]:
    """Build (and restore) the algorithm, train, save: one session on a connected Ray."""
    import ray

    set_torch_threads(config["torch_threads"])  # the learner's, in this process
    run = _Run(config, run_dir, state)
    algo, interrupted, nodes, start_steps, start = None, False, [], run.steps, time.perf_counter()
    try:
        try:
            algo = ppo_config(config).build_algo()
        except ray.exceptions.RayError as err:
            first = (str(err).strip().splitlines() or [type(err).__name__])[0]
            raise RunError(f"RLlib could not start its workers: {first}") from None
        if checkpoint is not None:
            algo.restore_from_path(str(checkpoint.resolve()))
        nodes = _env_runner_nodes(algo)
        (run_dir / "cluster.json").write_text(
            json.dumps({"env_runner_nodes": nodes, "nodes": len(set(nodes)), "local": local})
        )
        start_steps, start = run.steps, time.perf_counter()  # as SB3's: training, not set-up
        interrupted = _train_loop(algo, run, progress_bar)
        save_checkpoint(algo, run_dir / CHECKPOINT, run.state())
    finally:
        run.writer.close()
        if algo is not None:
            algo.stop()
    batch = int(config["rllib"].get("train_batch_size_per_learner", 4000))
    return {
        "run_dir": str(run_dir),
        "timesteps": run.steps,
        "requested_timesteps": int(config["total_timesteps"]),
        "start_timesteps": start_steps,
        "rollout_steps": batch * max(int(config["rllib"].get("num_learners", 0)), 1),
        "rollout_text": "RLlib trains whole iterations of train_batch_size_per_learner",
        "wall_time_s": time.perf_counter() - start,
        "last_eval": None if not run.results else float(np.mean(run.results[-1])),
        "interrupted": interrupted,
        "env_runner_nodes": len(set(nodes)),
    }


def start_run(
    config: dict[str, Any],
    run_dir: str | Path,
    *,
    ray_address: str | None = None,
    progress_bar: bool = True,
) -> dict[str, Any]:
    """Train a fresh RLlib PPO agent on ``config`` (``backend: rllib``) into ``run_dir``.

    ``ray_address`` (or ``RAY_ADDRESS``): the cluster to join; without it a local Ray
    instance is started and shut down. Returns the summary ``agents.training`` returns.
    """
    run_dir = Path(run_dir)
    if run_dir.exists() and any(run_dir.iterdir()):
        raise ConfigError(f"run directory exists and is not empty: {run_dir} (use --resume)")
    with _ray(ray_address, config) as local:  # an unreachable cluster leaves no run directory
        run_dir.mkdir(parents=True, exist_ok=True)
        _write_config(config, run_dir)
        return _session(config, run_dir, {}, None, local=local, progress_bar=progress_bar)


def resume_run(
    run_dir: str | Path,
    *,
    total_timesteps: int | None = None,
    overrides: dict[str, Any] | None = None,
    torch_threads: int | None = None,
    ray_address: str | None = None,
    progress_bar: bool = True,
) -> dict[str, Any]:
    """Continue the RLlib run in ``run_dir`` from its latest complete checkpoint, up to
    ``total_timesteps`` (default: its config's). ``overrides``: ``rllib`` keys to change for
    this and later sessions (the sampling fan-out, ``num_env_runners`` and
    ``num_envs_per_env_runner``). A new ``torch_threads`` is recorded too."""
    run_dir = Path(run_dir)
    config = load_run_config(run_dir)
    checkpoint = complete_checkpoint(run_dir / CHECKPOINT)
    if checkpoint is None:
        raise ConfigError(f"cannot resume {run_dir}: no complete {CHECKPOINT}/")
    if total_timesteps is not None:
        config["total_timesteps"] = int(total_timesteps)
    config["rllib"].update(overrides or {})
    if torch_threads is not None:
        config["torch_threads"] = int(torch_threads)
    state = json.loads((checkpoint / STATE).read_text())
    with _ray(ray_address, config) as local:
        _write_config(config, run_dir)
        return _session(config, run_dir, state, checkpoint, local=local, progress_bar=progress_bar)
