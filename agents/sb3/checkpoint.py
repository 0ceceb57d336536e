"""An SB3 agent as a snapshot of plain data (agents.rundir), and back, with no pickle.

A snapshot holds:

- ``policy.pt`` and ``optimizer.pt``: ``torch.save`` of the state dicts, read back with
  ``torch.load(..., weights_only=True)``, which refuses anything but tensors and plain
  containers. PPO's ``optimizer.pt`` is its optimizer's state dict; an off-policy algorithm's
  maps each optimizer's SB3 name to its state dict, and ``tensors`` to its learned tensors
  (SAC's entropy coefficient);
- ``vecnormalize.npz``: the observation and return statistics and the per-env return
  accumulators, read with ``allow_pickle=False``;
- ``state.json``: the step and update counters;
- in the snapshots training writes, ``rollout.npz``: the generators, the envs mid-episode and
  the algorithm's last observation (:mod:`agents.sb3.rollout_state`);
- for an off-policy algorithm with ``buffer_in_snapshots``, ``replay.npz``: the replay
  buffer's filled part.

Loading rebuilds the model from the run's config (:func:`agents.sb3.model.make_model`) and
loads these into it.
"""

from __future__ import annotations

import io
import json
import time
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.save_util import recursive_getattr
from stable_baselines3.common.vec_env import VecNormalize

from agents.rundir import Snapshot, SnapshotError, read_snapshot, write_snapshot

__all__ = [
    "NORMALIZER_KEYS",
    "load_normalizer",
    "normalizer_arrays",
    "read_replay",
    "read_rollout",
    "replay_arrays",
    "restore",
    "save",
    "snapshot_files",
]

POLICY, OPTIMIZER, STATS, STATE = "policy.pt", "optimizer.pt", "vecnormalize.npz", "state.json"
#: the rest of an exact resume (agents.sb3.rollout_state), in snapshots of a rollout's start
ROLLOUT = "rollout.npz"
#: an off-policy algorithm's replay buffer (its filled part), in snapshots training writes
REPLAY = "replay.npz"
_REPLAY_FIELDS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")
NORMALIZER_KEYS = ("obs_mean", "obs_var", "obs_count", "ret_mean", "ret_var", "ret_count")


def normalizer_arrays(normalizer: VecNormalize) -> dict[str, np.ndarray]:
    """VecNormalize's statistics as arrays (copies): what ``vecnormalize.npz`` holds."""
    obs, ret = normalizer.obs_rms, normalizer.ret_rms
    if isinstance(obs, dict):
        raise TypeError("dict observation spaces are not supported by the snapshot format")
    return {
        "obs_mean": np.array(obs.mean),
        "obs_var": np.array(obs.var),
        "obs_count": np.array(obs.count, dtype=np.float64),
        "ret_mean": np.array(ret.mean),
        "ret_var": np.array(ret.var),
        "ret_count": np.array(ret.count, dtype=np.float64),
        "returns": np.array(normalizer.returns),
    }


def load_normalizer(normalizer: VecNormalize, arrays: dict[str, np.ndarray]) -> None:
    """Put saved statistics into ``normalizer`` (built from the run's config)."""
    obs, ret = normalizer.obs_rms, normalizer.ret_rms
    assert not isinstance(obs, dict)
    if np.shape(arrays["obs_mean"]) != np.shape(obs.mean):
        raise ValueError(
            f"observation statistics of shape {np.shape(arrays['obs_mean'])}, the env's "
            f"observations have shape {np.shape(obs.mean)}"
        )
    obs.mean, obs.var = np.array(arrays["obs_mean"]), np.array(arrays["obs_var"])
    obs.count = float(arrays["obs_count"])
    ret.mean, ret.var = np.array(arrays["ret_mean"]), np.array(arrays["ret_var"])
    ret.count = float(arrays["ret_count"])
    returns = np.array(arrays["returns"])
    if returns.shape == normalizer.returns.shape:
        normalizer.returns = returns


def _torch_bytes(state: dict[str, Any]) -> bytes:
    buffer = io.BytesIO()
    torch.save(state, buffer)
    return buffer.getvalue()


def _npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)  # type: ignore[arg-type]
    return buffer.getvalue()


def _torch_parts(model: BaseAlgorithm) -> tuple[list[str], list[str]]:
    """SB3's names of ``model``'s optimizers and learned tensors besides the policy."""
    state_dicts, tensors = model._get_torch_save_params()  # noqa: SLF001
    return [name for name in state_dicts if name != "policy"], list(tensors or [])


def optimizer_state(model: BaseAlgorithm) -> dict[str, Any]:
    """What ``optimizer.pt`` holds: PPO's optimizer state dict, or every optimizer's by name
    and the learned tensors (an off-policy algorithm)."""
    optimizers, tensors = _torch_parts(model)
    if optimizers == ["policy.optimizer"] and not tensors:
        return model.policy.optimizer.state_dict()
    state: dict[str, Any] = {
        name: recursive_getattr(model, name).state_dict() for name in optimizers
    }
    state["tensors"] = {name: recursive_getattr(model, name).detach().clone() for name in tensors}
    return state


def replay_arrays(model: BaseAlgorithm) -> dict[str, np.ndarray] | None:
    """The filled part of ``model``'s replay buffer as arrays (None: it has none)."""
    buffer = getattr(model, "replay_buffer", None)
    if buffer is None:
        return None
    filled = buffer.buffer_size if buffer.full else buffer.pos
    arrays = {
        field: np.array(getattr(buffer, field)[:filled])
        for field in _REPLAY_FIELDS
        if getattr(buffer, field, None) is not None
    }
    arrays["pos"], arrays["full"] = np.array(buffer.pos), np.array(buffer.full)
    return arrays


def snapshot_files(
    model: BaseAlgorithm,
    stats: dict[str, np.ndarray] | None,
    steps: int,
    extra: dict[str, Any] | None,
    rollout: dict[str, np.ndarray] | None = None,
    replay: dict[str, np.ndarray] | None = None,
) -> dict[str, bytes]:
    """The files of a snapshot of ``model`` at ``steps`` env steps with statistics ``stats``
    (and ``rollout``, the state for an exact resume; ``replay``, its replay buffer)."""
    files = {
        POLICY: _torch_bytes(model.policy.state_dict()),
        OPTIMIZER: _torch_bytes(optimizer_state(model)),
        STATE: json.dumps(
            {
                "num_timesteps": int(steps),
                "n_updates": int(getattr(model, "_n_updates", 0)),
                **(extra or {}),
            }
        ).encode(),
    }
    if stats is not None:
        files[STATS] = _npz_bytes(stats)
    if rollout is not None:
        files[ROLLOUT] = _npz_bytes(rollout)
    if replay is not None:
        files[REPLAY] = _npz_bytes(replay)
    return files


def save(
    model: BaseAlgorithm,
    dest: Any,
    *,
    stats: dict[str, np.ndarray] | None = None,
    steps: int | None = None,
    wall_time: float | None = None,
    info: dict[str, Any] | None = None,
) -> None:
    """Write ``model`` as the snapshot ``dest``: by default as it is now (its step count and
    its VecNormalize's statistics); ``stats``, ``steps`` and ``wall_time`` give those of an
    earlier moment (the start of the rollout under way, whose weights these still are)."""
    if stats is None and (normalizer := model.get_vec_normalize_env()) is not None:
        stats = normalizer_arrays(normalizer)
    steps = int(model.num_timesteps if steps is None else steps)
    wall = time.time() if wall_time is None else wall_time
    files = snapshot_files(model, stats, steps, None)
    write_snapshot(dest, files, steps, {"wall_time": wall, **(info or {})})


def _load_torch(snapshot: Snapshot, files: dict[str, bytes], name: str, device: Any) -> Any:
    try:
        return torch.load(io.BytesIO(files[name]), map_location=device, weights_only=True)
    except KeyError:
        raise SnapshotError(f"{snapshot.path / name} is missing from the snapshot") from None
    except Exception as err:  # torch raises many kinds for a file that is not its own
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise SnapshotError(f"{snapshot.path / name} cannot be loaded: {first}") from None


def read_stats(snapshot: Snapshot, files: dict[str, bytes]) -> dict[str, np.ndarray]:
    """The statistics of a snapshot (``vecnormalize.npz``), without pickle."""
    path = snapshot.path / STATS
    if STATS not in files:
        raise SnapshotError(f"{path} is missing (the run normalises observations)")
    try:
        with np.load(io.BytesIO(files[STATS]), allow_pickle=False) as data:
            arrays = {key: np.array(data[key]) for key in data.files}
    except Exception as err:
        raise SnapshotError(f"{path} cannot be loaded: {type(err).__name__}: {err}") from None
    missing = [key for key in (*NORMALIZER_KEYS, "returns") if key not in arrays]
    if missing:
        raise SnapshotError(f"{path} lacks {', '.join(missing)}")
    return arrays


def _read_arrays(path: Any, name: str) -> dict[str, np.ndarray] | None:
    snapshot, files = read_snapshot(path)
    if name not in files:
        return None
    try:
        with np.load(io.BytesIO(files[name]), allow_pickle=False) as data:
            return {key: np.array(data[key]) for key in data.files}
    except Exception as err:
        raise SnapshotError(
            f"{snapshot.path / name} cannot be loaded: {type(err).__name__}: {err}"
        ) from None


def read_rollout(path: Any) -> dict[str, np.ndarray] | None:
    """The rollout state of the snapshot at ``path`` (None if it has none), without pickle."""
    return _read_arrays(path, ROLLOUT)


def read_replay(path: Any) -> dict[str, np.ndarray] | None:
    """The replay buffer of the snapshot at ``path`` (None if it has none), without pickle."""
    return _read_arrays(path, REPLAY)


def load_replay(model: BaseAlgorithm, arrays: dict[str, np.ndarray]) -> None:
    """Put :func:`replay_arrays`' arrays into ``model``'s (new, empty) replay buffer."""
    buffer = model.replay_buffer  # type: ignore[attr-defined]
    for field in _REPLAY_FIELDS:
        target = getattr(buffer, field, None)
        if target is None or field not in arrays:
            continue
        saved = arrays[field]
        if saved.shape[1:] != target.shape[1:] or len(saved) > len(target):
            raise ValueError(
                f"replay {field} of shape {saved.shape}, the run's buffer holds "
                f"{target.shape} (another buffer_size or n_envs?)"
            )
        target[: len(saved)] = saved
    buffer.pos, buffer.full = int(arrays["pos"]), bool(arrays["full"])


def _load_optimizers(model: BaseAlgorithm, state: dict[str, Any]) -> None:
    optimizers, tensors = _torch_parts(model)
    if optimizers == ["policy.optimizer"] and not tensors:
        model.policy.optimizer.load_state_dict(state)
        return
    for name in optimizers:
        recursive_getattr(model, name).load_state_dict(state[name])
    with torch.no_grad():
        for name in tensors:
            recursive_getattr(model, name).copy_(state["tensors"][name])


def restore(model: BaseAlgorithm, path: Any, *, optimizer: bool = True) -> Snapshot:
    """Load the snapshot at ``path`` into ``model`` (built from the run's config) and into its
    VecNormalize, if it has one; returns the snapshot. Any damage is a :class:`SnapshotError`
    that names the file."""
    snapshot, files = read_snapshot(path)
    weights = _load_torch(snapshot, files, POLICY, model.device)
    try:
        model.policy.load_state_dict(weights)
    except (RuntimeError, TypeError, AttributeError) as err:
        first = str(err).strip().splitlines()[0]
        raise SnapshotError(
            f"{snapshot.path / POLICY} does not fit the run's policy: {first}"
        ) from None
    if optimizer:
        try:
            _load_optimizers(model, _load_torch(snapshot, files, OPTIMIZER, model.device))
        except (ValueError, KeyError, TypeError, AttributeError, RuntimeError) as err:
            raise SnapshotError(
                f"{snapshot.path / OPTIMIZER} does not fit the run's optimizer: {err}"
            ) from None
    try:
        state = json.loads(files[STATE])
        model.num_timesteps = int(state["num_timesteps"])
        model._n_updates = int(state["n_updates"])  # noqa: SLF001  SB3 has no setter
    except (KeyError, ValueError, TypeError):
        raise SnapshotError(f"{snapshot.path / STATE} is missing or damaged") from None
    normalizer = model.get_vec_normalize_env()
    if normalizer is not None:
        try:
            load_normalizer(normalizer, read_stats(snapshot, files))
        except (ValueError, TypeError) as err:
            raise SnapshotError(f"{snapshot.path / STATS}: {err}") from None
    return snapshot
