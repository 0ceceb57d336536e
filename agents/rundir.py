"""The files of a run directory, and how they are written so that a kill cannot spoil them.

Every model is a *snapshot directory* (``model/``, ``best_model/``,
``checkpoints/step_000050000/``) of plain data files and a ``manifest.json`` written last (each
file's size and sha256, the step count, the format version): written under a temporary name
and renamed into place, so that a complete snapshot is only ever replaced by another complete
one. Other files (``config.yaml``, ``eval/evaluations.npz``) are replaced atomically. One
process at a time writes a run directory: :class:`RunLock`. Nothing here unpickles anything.
Both backends write and read ``config.yaml`` (the resolved config with the package versions)
and check that a new run directory is fresh here.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import hashlib
import json
import os
import platform
import shutil
import time
from collections.abc import Iterator
from importlib import metadata
from pathlib import Path
from typing import Any, NamedTuple

import yaml

from agents.config import default_config, merge, read_mapping, validate
from agents.errors import ConfigError, SnapshotError

__all__ = [
    "CONFIG",
    "FORMAT_VERSION",
    "MANIFEST",
    "RunLock",
    "Snapshot",
    "SnapshotError",
    "atomic_write",
    "check_fresh",
    "checkpoint_dir",
    "find_snapshot",
    "has_model",
    "load_run_config",
    "read_snapshot",
    "remove_leftovers",
    "snapshots",
    "versions",
    "write_config",
    "write_snapshot",
]

FORMAT = "cpg-env-snapshot"
FORMAT_VERSION = 1
MANIFEST = "manifest.json"
MODEL, BEST, CHECKPOINTS, LOCK = "model", "best_model", "checkpoints", ".lock"
TMP, ASIDE = ".tmp-", ".old-"  # name parts of snapshots being written and being replaced
LEGACY = ("model.zip", "vecnormalize.pkl")  # the pickle format, before snapshots
CONFIG = "config.yaml"  # the resolved config the run trains with, and the package versions
PACKAGES = ("cpg-env", "gymnasium", "mujoco", "stable-baselines3", "torch", "numpy", "ray")


class Snapshot(NamedTuple):
    """A complete snapshot: its directory, step count and manifest."""

    path: Path
    steps: int
    manifest: dict[str, Any]


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _write_synced(path: Path, data: bytes) -> None:
    with open(path, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())


def atomic_write(path: str | Path, data: bytes | str) -> None:
    """Replace ``path`` by ``data`` at once: readers see the old file or the new one, never
    a part (a temporary file beside it, synced, then ``os.replace``)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}{TMP}{os.getpid()}")
    try:
        _write_synced(tmp, data.encode() if isinstance(data, str) else data)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_dir(path.parent)


def _cpu() -> str:
    """The processor's model name (Linux), else the architecture: results trained on another
    processor may differ in the last bits (docs/training.md, "Same seed, same numbers")."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.machine() or "unknown"


def versions() -> dict[str, str]:
    """Python and package versions and the processor, recorded in every run directory."""
    found = {"python": platform.python_version(), "cpu": _cpu()}
    for name in PACKAGES:
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            found[name] = "not installed"
    return found


def write_config(config: dict[str, Any], run_dir: str | Path) -> None:
    """``run_dir/config.yaml``: ``config`` with the package versions, replaced atomically."""
    record = {**config, "versions": versions()}
    atomic_write(Path(run_dir) / CONFIG, yaml.safe_dump(record, sort_keys=False))


def load_run_config(run_dir: str | Path) -> dict[str, Any]:
    """The resolved config a run directory was trained with (its ``config.yaml``), validated."""
    path = Path(run_dir) / CONFIG
    if not path.is_file():
        raise ConfigError(f"not a run directory (no {CONFIG}): {run_dir}")
    data = read_mapping(path, "run config")
    if not data:
        raise ConfigError(f"{path} is empty; expected the run's resolved config")
    data.pop("versions", None)
    try:
        return validate(merge(default_config(), data))
    except ConfigError as err:
        raise ConfigError(f"{path}: {err}") from None


def check_fresh(run_dir: str | Path) -> None:
    """ConfigError unless ``run_dir`` is missing or empty (but for a lock file): a new run
    never writes over another."""
    run_dir = Path(run_dir)
    if run_dir.exists() and any(p.name != LOCK for p in run_dir.iterdir()):
        raise ConfigError(f"run directory exists and is not empty: {run_dir} (use --resume)")


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def write_snapshot(
    dest: str | Path, files: dict[str, bytes], steps: int, info: dict[str, Any] | None = None
) -> None:
    """Write ``files`` (name: content) as the snapshot ``dest`` of ``steps`` env steps.

    The files and then the manifest go into ``.<name>.tmp-<pid>`` beside ``dest``; a
    ``dest`` already there is renamed aside, the new one renamed into place, the old one
    removed. A failure (a full disk) removes the temporary directory and leaves ``dest`` as
    it was. ``info``: more entries of the manifest (the wall time the snapshot belongs to).
    """
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = dest.with_name(f".{dest.name}{TMP}{os.getpid()}")
    aside = dest.with_name(f".{dest.name}{ASIDE}{os.getpid()}")
    shutil.rmtree(tmp, ignore_errors=True)
    try:
        tmp.mkdir()
        entries = {}
        for name, data in files.items():
            _write_synced(tmp / name, data)
            entries[name] = {"size": len(data), "sha256": _sha256(data)}
        manifest = {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "num_timesteps": int(steps),
            **(info or {}),
            "files": entries,
        }
        _write_synced(tmp / MANIFEST, json.dumps(manifest, indent=1).encode())
        _fsync_dir(tmp)
        if dest.exists():
            shutil.rmtree(aside, ignore_errors=True)
            os.rename(dest, aside)
        os.rename(tmp, dest)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        if aside.exists() and not dest.exists():
            os.rename(aside, dest)
        raise
    _fsync_dir(dest.parent)
    shutil.rmtree(aside, ignore_errors=True)


def drop_file(path: str | Path, name: str) -> int:
    """Remove file ``name`` from the complete snapshot at ``path``: the manifest rewritten
    without it (atomically), then the file deleted; returns the bytes freed (0 where the
    snapshot has no such file or is not complete). A kill in between leaves a file the
    manifest no longer lists, which loading ignores."""
    path = Path(path)
    manifest_path = path / MANIFEST
    try:
        manifest = json.loads(manifest_path.read_bytes())
        entry = manifest["files"].pop(name)
    except (OSError, ValueError, KeyError, TypeError):
        return 0
    manifest["dropped"] = [*manifest.get("dropped", []), name]
    tmp = path / f".{MANIFEST}{TMP}{os.getpid()}"
    _write_synced(tmp, json.dumps(manifest, indent=1).encode())
    os.replace(tmp, manifest_path)
    _fsync_dir(path)
    (path / name).unlink(missing_ok=True)
    return int(entry.get("size", 0))


def read_snapshot(path: str | Path) -> tuple[Snapshot, dict[str, bytes]]:
    """The snapshot at ``path`` and its files' contents, each checked against the manifest.

    Raises :class:`SnapshotError` naming the file that is missing, of the wrong size or
    content, or a manifest that is not one.
    """
    path = Path(path)
    manifest_path = path / MANIFEST
    if not manifest_path.is_file():
        raise SnapshotError(f"{manifest_path} is missing: {path} is not a complete snapshot")
    try:
        manifest = json.loads(manifest_path.read_bytes())
        if manifest.get("format") != FORMAT:
            raise ValueError("not a snapshot manifest")
        entries = manifest["files"]
        steps = int(manifest["num_timesteps"])
        assert isinstance(entries, dict)
    except (ValueError, KeyError, TypeError, AssertionError, AttributeError):
        raise SnapshotError(f"{manifest_path} is damaged (not a snapshot manifest)") from None
    if manifest["version"] != FORMAT_VERSION:
        raise SnapshotError(
            f"{manifest_path}: format version {manifest['version']!r}, this cpg-env reads "
            f"version {FORMAT_VERSION}"
        )
    contents = {}
    for name, entry in entries.items():
        file = path / name
        if Path(name).name != name or not file.is_file():
            raise SnapshotError(f"{file} is missing from the snapshot")
        data = file.read_bytes()
        if len(data) != entry.get("size"):
            raise SnapshotError(
                f"{file} is damaged: {len(data)} bytes, the manifest says {entry.get('size')}"
            )
        if _sha256(data) != entry.get("sha256"):
            raise SnapshotError(f"{file} is damaged: its sha256 differs from the manifest's")
        contents[name] = data
    return Snapshot(path, steps, manifest), contents


def checkpoint_dir(run_dir: str | Path, steps: int) -> Path:
    """``checkpoints/step_000050000``: zero-padded, so that names sort as step counts."""
    return Path(run_dir) / CHECKPOINTS / f"step_{steps:09d}"


def snapshots(run_dir: str | Path) -> list[Path]:
    """The places a run's latest state may be: ``model/``, a ``model/`` caught while being
    replaced (renamed aside, a kill before the new one took its place), the checkpoints,
    newest first."""
    run_dir = Path(run_dir)
    places = [run_dir / MODEL, *sorted(run_dir.glob(f".{MODEL}{ASIDE}*"))]
    places += sorted((run_dir / CHECKPOINTS).glob("step_*"), reverse=True)
    return places


def find_snapshot(run_dir: str | Path, best: bool = False) -> tuple[Snapshot, list[str]]:
    """The newest complete snapshot of a run: the one with the most env steps among
    ``model/`` and the checkpoints (``model/`` on a tie), or with ``best`` ``best_model/``.

    Returns it with a line for each newer one that was skipped as damaged. Raises
    :class:`SnapshotError` when there is none.
    """
    run_dir = Path(run_dir)
    if best:
        return read_snapshot(run_dir / BEST)[0], []
    found: Snapshot | None = None
    skipped = []
    for place in snapshots(run_dir):
        if not place.exists():
            continue
        try:
            snapshot = read_snapshot(place)[0]
        except SnapshotError as err:
            skipped.append(str(err))
            continue
        if found is None or snapshot.steps > found.steps:
            found = snapshot
    if found is None:
        legacy = [name for name in LEGACY if (run_dir / name).is_file()]
        if legacy:
            raise SnapshotError(
                f"{run_dir} holds {' and '.join(legacy)} of an older cpg-env: they are pickles, "
                "which can run any code when loaded; load them only if you trust who wrote "
                "them, with --trust-pickle"
            )
        why = f" ({skipped[0]})" if skipped else ""
        raise SnapshotError(f"no complete saved model in {run_dir}{why}")
    return found, skipped


def has_model(run_dir: str | Path) -> bool:
    """Whether a run directory holds a saved model: a snapshot (by its manifest; not
    checked) or the older ``model.zip``."""
    run_dir = Path(run_dir)
    legacy = (run_dir / LEGACY[0]).is_file()
    return legacy or any((p / MANIFEST).is_file() for p in snapshots(run_dir))


def remove_leftovers(run_dir: str | Path) -> None:
    """Temporary files and snapshots of a writer that was killed (call with the lock held);
    a ``model/`` renamed aside goes back in place if the new one never arrived."""
    run_dir = Path(run_dir)
    for folder in (run_dir, run_dir / CHECKPOINTS, run_dir / "eval", run_dir / BEST):
        for path in folder.glob(f".*{TMP}*") if folder.is_dir() else ():
            shutil.rmtree(path) if path.is_dir() else path.unlink()
    for folder in (run_dir, run_dir / CHECKPOINTS):
        for aside in sorted(folder.glob(f".*{ASIDE}*")) if folder.is_dir() else ():
            dest = aside.with_name(aside.name[1:].split(ASIDE)[0])
            if not dest.exists() and (aside / MANIFEST).is_file():
                os.rename(aside, dest)
            else:
                shutil.rmtree(aside)


class RunLock:
    """The one writer of a run directory: ``fcntl.flock`` on ``run_dir/.lock``, held while
    the ``with`` block runs, with the holder's pid written in the file.

    A second process is refused with a :class:`ConfigError` naming the holder. The kernel
    releases the lock when its process dies, however it dies, so a stale ``.lock`` file
    never blocks.

    Example:
        >>> import tempfile
        >>> with tempfile.TemporaryDirectory() as folder, RunLock(folder):
        ...     (Path(folder) / ".lock").read_text().strip() == str(os.getpid())
        True
    """

    def __init__(self, run_dir: str | Path) -> None:
        self.path = Path(run_dir) / LOCK
        self._fd: int | None = None

    def __enter__(self) -> RunLock:
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as err:
            os.close(fd)
            if err.errno not in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                raise
            holder = self._holder()
            raise ConfigError(
                f"run directory {self.path.parent} is in use by process {holder} (another "
                "train.py writes it; wait for it to end, or stop it)"
            ) from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._fd = fd
        return self

    def _holder(self) -> str:
        # The holder writes its pid just after taking the lock: wait a moment for it.
        for _ in range(20):
            with contextlib.suppress(OSError):
                text = self.path.read_text().strip()
                if text:
                    return text
            time.sleep(0.05)
        return "unknown"

    def __exit__(self, *exc: object) -> None:
        if self._fd is not None:
            os.close(self._fd)  # releases the lock; the file stays, harmless
            self._fd = None


@contextlib.contextmanager
def locked(run_dir: str | Path) -> Iterator[RunLock]:
    """:class:`RunLock` of ``run_dir`` with the leftovers of a killed writer cleared."""
    with RunLock(run_dir) as lock:
        remove_leftovers(run_dir)
        yield lock
