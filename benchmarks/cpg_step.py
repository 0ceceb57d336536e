"""Speed of one CPG update()+output(), against the reference Euler update, in one run.

    python benchmarks/cpg_step.py [--repeats 7]

Prints microseconds per call (best of repeats) and the ratios the CPG-core issue asks for:
single CPG vs the reference's explicit Euler update (n = 5 and n = 8), and a batch of 1024
CPGs x 8 channels per call vs looping the single CPG 1024 times. The batch's torch kernels run
on ``--threads`` threads (default 1, the single CPG's one core: a per-core comparison).
"""

from __future__ import annotations

import argparse
import math
import timeit

import numpy as np
import torch

from cpg_env import CPG


class ReferenceEuler:
    """The reference code's update, written out: explicit Euler, unit step, (n, 1) arrays."""

    def __init__(self, n: int) -> None:
        self.R = np.ones((n, 1))
        self.omega = np.full((n, 1), 0.1)
        self.a = np.full((n, 1), 0.1)
        self.mu = np.full((n, 1), 0.5)
        self.dp = np.full((n - 1, 1), math.pi / 5)
        self.offset = np.zeros((n, 1))
        B = np.zeros((n, n - 1))
        B[np.arange(n - 1), np.arange(n - 1)] = 1.0
        B[np.arange(1, n), np.arange(n - 1)] = -1.0
        self.B = B
        self.A = -self.mu * (B @ B.T)
        self.phi = np.zeros((n, 1))
        self.r = self.R.copy()
        self.dr = np.zeros((n, 1))

    def update(self) -> None:
        self.phi += self.omega + self.A @ self.phi + self.B @ (self.dp / 2)
        self.dr += self.a * (self.a * (self.R - self.r) - self.dr)
        self.r += self.dr

    def output(self) -> np.ndarray:
        return self.r * np.sin(self.phi) + self.offset


def make_cpg(n: int, batch_size: int | None = None) -> CPG:
    return CPG(n, R=1.0, omega=0.1, mu=0.5, a=0.1, dp=math.pi / 5, batch_size=batch_size)


def per_call(obj, number: int, repeats: int) -> float:
    """Best-of-repeats seconds for one update()+output()."""

    def step() -> None:
        obj.update()
        obj.output()

    return min(timeit.repeat(step, number=number, repeat=repeats)) / number


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--threads", type=int, default=1, help="torch threads for the batch")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    print(f"{'case':<44}{'us/call':>10}{'ratio':>10}")
    for n in (5, 8):
        ref = per_call(ReferenceEuler(n), 20000, args.repeats)
        ours = per_call(make_cpg(n), 20000, args.repeats)
        print(f"{f'reference Euler, n={n}':<44}{ref * 1e6:>10.2f}")
        print(f"{f'CPG (exact), n={n}':<44}{ours * 1e6:>10.2f}{ref / ours:>9.2f}x")

    batch = 1024
    single = per_call(make_cpg(8), 20000, args.repeats)
    batched = per_call(make_cpg(8, batch_size=batch), 500, args.repeats)
    print(f"{f'single CPG n=8, looped {batch} times':<44}{single * batch * 1e6:>10.1f}")
    print(
        f"{f'batch of {batch} CPGs x 8, one call ({args.threads} thr)':<44}{batched * 1e6:>10.1f}"
        f"{single * batch / batched:>9.1f}x"
    )


if __name__ == "__main__":
    main()
