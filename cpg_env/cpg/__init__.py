"""The Central Pattern Generator: coupled phase oscillators with smooth amplitudes and offsets.

``CPG`` is one network of ``n`` channels with ``(n, 1)`` arrays; ``BatchCPG`` steps
``batch_size`` independent networks together with ``(batch_size, n)`` arrays. The network is
linear in its state while its inputs are held, so one update is one precomputed affine map,
exact for any step length. Equations, units and errata of the original formulation: docs/cpg.md.

``CPG`` is pure NumPy. ``BatchCPG`` takes its sines and its amplitude step from torch when torch
can be imported, because torch's float64 ``sin`` is vectorised and NumPy's is not (50 to 130 us
for 8192 values on the development machine, against 7.5 us); without torch it uses NumPy, with
the same results to rounding. Importing this module never imports torch.

The parts: coupling graphs and the phase shifts of gaits (:mod:`cpg_env.cpg.coupling`), the
network's maths (:mod:`cpg_env.cpg.network`), the single CPG (:mod:`cpg_env.cpg.single`), the
batch (:mod:`cpg_env.cpg.batch`) and its torch or NumPy kernels (:mod:`cpg_env.cpg.kernels`).
"""

from cpg_env.cpg.batch import BatchCPG
from cpg_env.cpg.coupling import (
    Coupling,
    chain_pairs,
    incidence_matrix,
    nearest_shifts,
    phase_shifts_for,
    phases_for_shifts,
)
from cpg_env.cpg.single import CPG

__all__ = [
    "CPG",
    "BatchCPG",
    "Coupling",
    "chain_pairs",
    "incidence_matrix",
    "nearest_shifts",
    "phase_shifts_for",
    "phases_for_shifts",
]
