"""How many CPU threads torch computes with: one by default.

torch starts one intra-op thread per core. On cores that other jobs share (a cluster node, a
laptop running tests, two training runs on two cores) those threads wait for each other at
every small matrix product: a 256 x 256 matmul took 20x longer on 2 threads than on 1 at load
4, and a PPO run 11x longer. PPO's networks here are small, so one thread loses nothing on an
idle machine either (docs/benchmarks.md, "Torch threads on shared cores").
"""

from __future__ import annotations

import os

__all__ = ["DEFAULT_TORCH_THREADS", "set_torch_threads"]

DEFAULT_TORCH_THREADS = 1  # 0: torch's own default, one thread per core


def set_torch_threads(count: int) -> None:
    """Compute with ``count`` torch threads in this process, and in the processes it starts
    (subprocess env workers inherit ``OMP_NUM_THREADS``); ``0`` keeps torch's default."""
    if count < 0:
        raise ValueError(f"torch threads must be >= 0 (0: torch's default), got {count}")
    if count == 0:
        return
    import torch

    os.environ["OMP_NUM_THREADS"] = str(count)
    if torch.get_num_threads() != count:
        torch.set_num_threads(count)
