"""RLlib checkpoints in a run directory, written so that a crash never leaves a partial one
in place: ``checkpoint/`` (the latest), ``best_checkpoint/``, ``checkpoints/step_<N>/``."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

__all__ = ["BEST", "CHECKPOINT", "STATE", "complete_checkpoint", "save_checkpoint"]

CHECKPOINT = "checkpoint"  # the latest complete checkpoint (SB3: model/)
BEST = "best_checkpoint"  # the checkpoint of the best evaluation (SB3: best_model/)
STATE = "run_state.json"  # written into a checkpoint before it is renamed into place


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
