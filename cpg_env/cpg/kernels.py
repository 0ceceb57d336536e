"""The batch's update kernels: its sines and its amplitude and offset step, from torch when
torch can be imported (its float64 ``sin`` is vectorised and NumPy's is not), else from NumPy,
with the same results to rounding. Importing this module never imports torch."""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from types import ModuleType
from typing import Any

import numpy as np

from cpg_env.cpg.coupling import FloatArray

__all__ = ["Kernels", "import_torch", "structured_kernels"]

Kernels = tuple[str, Callable[[], object], Callable[[], object],
                Callable[[FloatArray, FloatArray], None]]  # fmt: skip


def import_torch() -> ModuleType | None:
    """torch if it is installed, else None. Tests replace this to force the NumPy path."""
    try:
        import torch  # importing it costs about 2 s, so only batches do
    except ImportError:
        return None
    return torch


def _numpy_sin(src: FloatArray, out: FloatArray) -> None:
    np.sin(src, out=out)


def _torch_sin(torch: Any, src: FloatArray, out: FloatArray) -> None:
    torch.sin(torch.from_numpy(src), out=torch.from_numpy(out))


def structured_kernels(
    W: FloatArray,
    C: FloatArray,
    D: FloatArray,
    phi: FloatArray,
    sin_phi: FloatArray,
    torch: Any | None,
) -> Kernels:
    """``(backend, step_rates, sin_phases, sin)`` on the batch's buffers: ``step_rates`` does
    ``W <- D W + C`` in place, ``sin_phases`` writes ``sin(phi)`` into ``sin_phi``, ``sin(src,
    out)`` any sine; torch's calls work on views of the NumPy buffers (shared memory), NumPy's
    without ``torch``."""
    if torch is None:

        def step_rates() -> None:
            np.multiply(W, D, out=W)
            np.add(W, C, out=W)

        return "numpy", step_rates, partial(np.sin, phi, out=sin_phi), _numpy_sin
    t_W = torch.from_numpy(W)
    step = partial(torch.addcmul, torch.from_numpy(C), t_W, torch.from_numpy(D), out=t_W)
    sines = partial(torch.sin, torch.from_numpy(phi), out=torch.from_numpy(sin_phi))
    return "torch", step, sines, partial(_torch_sin, torch)
