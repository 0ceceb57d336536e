"""Ray itself: joining a cluster or starting a local instance, the env creator every worker
runs, where the env runners ran, and the loopback-only check the Ray tests need."""

from __future__ import annotations

import contextlib
import os
import socket
from collections.abc import Iterator
from typing import Any

from agents.config import registry_id
from agents.errors import ConfigError
from agents.rllib.schema import ENV_NAME
from agents.threads import set_torch_threads

__all__ = ["connect", "env_runner_nodes", "in_loopback_namespace", "make_env", "ray_session"]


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
    return gym.make(registry_id(env_config["env_id"]), **kwargs)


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


def env_runner_nodes(algo: Any) -> list[str]:
    """The node id of each remote env runner (of the driver if there are none)."""
    import ray

    nodes = algo.env_runner_group.foreach_env_runner(
        lambda runner: ray.get_runtime_context().get_node_id(), local_env_runner=False
    )
    return list(nodes) or [ray.get_runtime_context().get_node_id()]


@contextlib.contextmanager
def ray_session(address: str | None, config: dict[str, Any]) -> Iterator[bool]:
    """Connected to Ray for the block (yields whether a local instance was started here,
    which is shut down after it)."""
    import ray

    local = connect(address, num_cpus=int(config["rllib"].get("num_env_runners", 2)))
    try:
        yield local
    finally:
        if local:
            ray.shutdown()
