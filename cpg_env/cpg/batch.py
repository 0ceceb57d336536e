"""``batch_size`` independent CPG networks stepped together with ``(batch_size, n)`` arrays."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cpg_env.cpg import kernels
from cpg_env.cpg.coupling import Coupling, FloatArray
from cpg_env.cpg.network import TWO_PI, WRAP_EVERY, Network, is_count
from cpg_env.cpg.single import CPG

__all__ = ["BACKENDS", "BatchCPG"]

BACKENDS = ("auto", "torch", "numpy")


class BatchCPG(Network):
    """``batch_size`` independent CPG networks of ``n`` channels, stepped together.

    Each row is a :class:`CPG` with the same ``n``, ``mu``, ``a``, ``b``, ``dt`` and coupling;
    every input (``R``, ``omega``, ``dp``, ``offset``) and the state may differ per row. Arrays
    are ``(batch_size, n)``: per-channel inputs accept a scalar, ``(n,)`` or ``(n, 1)`` (the
    same for every row) or ``(batch_size, n)``; ``mu``, ``a`` and ``b`` a scalar, ``(n,)`` or
    ``(n, 1)``. :meth:`set_inputs` takes ``(batch_size, 3n + m)`` or one ``(3n + m,)`` row for
    all, :meth:`rollout` returns ``(steps, batch_size, n)`` and ``state`` is
    ``(batch_size, 5n)``. Every row equals a single CPG stepped alone, to rounding; with
    ``exact=True``, bit for bit. Each row wraps its phases on its own schedule, counted from its
    last reset as a single CPG counts, and :meth:`reset` can reset some rows only.

    The same exact map as the single CPG, applied block by block: the dense product spends most
    of its work on zeros, so a batch update is the ``(n, n)`` phase product plus two elementwise
    passes over the amplitude and offset pairs. The sines and one fused multiply-add come from
    torch when it is installed (``backend == "torch"``), from NumPy otherwise
    (``backend == "numpy"``, several times slower for large batches); ``backend="numpy"`` asks
    for NumPy's even with torch installed, ``backend="torch"`` fails without it. ``exact=True``
    computes every row as :class:`CPG` does instead, one matrix-vector product per row and
    NumPy's sines: a vector env needs that to reproduce single envs whose physics amplifies a
    rounding difference in a command (the HalfCheetah's turns one ulp into O(1) within 1000
    steps).

    Example:
        >>> batch = BatchCPG(n=3, R=[[1.0], [2.0], [0.5]], omega=0.1, mu=0.5, a=0.1, batch_size=4)
        >>> batch.update()
        >>> batch.output().shape
        (4, 3)
        >>> batch.set_amp(np.arange(12.0).reshape(4, 3))
        >>> batch.rollout(5).shape, batch.state.shape
        ((5, 4, 3), (4, 15))
    """

    batch_size: int
    backend: str
    _step_rates: Callable[[], object]
    _sin_phases: Callable[[], object]
    _sin: Callable[[FloatArray, FloatArray], None]

    def __init__(
        self,
        n: int,
        R: ArrayLike,
        omega: ArrayLike,
        mu: ArrayLike,
        a: ArrayLike,
        dp: ArrayLike | None = None,
        init_phi: ArrayLike | None = None,
        offset: ArrayLike | None = None,
        *,
        batch_size: int,
        dt: float = 1.0,
        b: ArrayLike | None = None,
        coupling: Coupling = "chain",
        exact: bool = False,
        backend: str = "auto",
    ) -> None:
        if not is_count(batch_size):
            raise ValueError(f"batch_size must be an integer >= 1, got {batch_size!r}")
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
        if exact and backend == "torch":
            raise ValueError("backend='torch' cannot be exact: exact=True computes with NumPy")
        self.exact = bool(exact)
        self._requested_backend = backend
        self._setup(n, mu, a, b, dt, coupling, rows=int(batch_size))
        self._start(R, omega, dp, init_phi, offset)

    @classmethod
    def like(cls, cpg: CPG, batch_size: int, *, exact: bool = False) -> BatchCPG:
        """A batch of ``batch_size`` rows with ``cpg``'s settings (``n``, ``mu``, ``a``,
        ``b``, ``dt``, coupling), its inputs at zero: a vector env's batch of its single env's
        CPG (set the inputs, then reset)."""
        return cls(
            cpg.n,
            R=0.0,
            omega=0.0,
            mu=cpg.mu,
            a=cpg.a,
            b=cpg.b,
            dt=cpg.dt,
            coupling=cpg.pairs,
            batch_size=batch_size,
            exact=exact,
        )

    def _setup(
        self,
        n: int,
        mu: ArrayLike,
        a: ArrayLike,
        b: ArrayLike | None,
        dt: float,
        coupling: Coupling,
        rows: int,
    ) -> None:
        super()._setup(n, mu, a, b, dt, coupling, rows)
        self.batch_size = rows
        # The update count at which each row next wraps its phases, as its own CPG would.
        self._row_next_wrap = np.full(rows, WRAP_EVERY)
        self._bind_kernel()

    def __getstate__(self) -> dict[str, Any]:
        state = super().__getstate__()
        state["exact"], state["row_next_wrap"] = self.exact, self._row_next_wrap.copy()
        state["backend"] = self._requested_backend
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.exact = state["exact"]
        self._requested_backend = state.get("backend", "auto")
        super().__setstate__(state)
        self._row_next_wrap[...] = state["row_next_wrap"]
        self._next_wrap = int(self._row_next_wrap.min())

    def state_arrays(self) -> dict[str, FloatArray]:
        """:meth:`CPG.state_arrays` and each row's phase-wrap schedule."""
        return {**super().state_arrays(), "row_next_wrap": self._row_next_wrap.copy()}

    def load_state_arrays(self, arrays: dict[str, Any]) -> None:
        super().load_state_arrays(arrays)
        self._row_next_wrap[...] = arrays["row_next_wrap"]
        self._next_wrap = int(self._row_next_wrap.min())

    def _bind_kernel(self) -> None:
        """Structured update: the phase block, then the decoupled amplitude and offset pairs.

        In the stored coordinates one exact step of every pair is ``y += h`` followed by
        ``W <- D W + C`` on ``W = [y | h]``, with ``D`` the diagonal of the map's amplitude and
        offset blocks. The torch calls work on views of the NumPy buffers (shared memory).
        """
        n = self.n
        self._P = np.ascontiguousarray(self._M[:n, :n])
        self._phi_next = self._tmp[:n]
        self._c_phi = self._c[:n]
        W, C = self._z[n:], self._c[n:]
        D = np.diag(self._M)[n:, None].copy()
        self._sin_phi = np.empty((n, self._rows))
        torch = None
        if not self.exact and self._requested_backend != "numpy":
            torch = kernels.import_torch()
            if torch is None and self._requested_backend == "torch":
                raise ValueError("backend='torch' needs torch installed (pip install torch)")
        self.backend, self._step_rates, self._sin_phases, self._sin = kernels.structured_kernels(
            W, C, D, self._phi, self._sin_phi, torch
        )

    def _shape_text(self, size: int) -> str:
        return f"{super()._shape_text(size)} or ({self.batch_size}, {size})"

    def _columns(self, name: str, value: ArrayLike, size: int) -> FloatArray:
        """A per-channel input: one row per network, or one for all (see the base class)."""
        arr = self._as_array(name, value)
        if arr.shape == (self.batch_size, size):
            self._finite(name, arr)
            return arr.T
        return super()._columns(name, arr, size)

    def _shaped(self, arr: FloatArray) -> FloatArray:
        return arr.T.copy()

    def update(self) -> None:
        """Advance every network by one step of length ``dt``, exactly."""
        if self.exact:
            self._advance(1)
            return
        if self._dirty:
            self._refresh_input_term()
        np.matmul(self._P, self._phi, out=self._phi_next)
        np.add(self._phi_next, self._c_phi, out=self._phi)
        np.add(self._y, self._h, out=self._y)
        self._step_rates()
        self._updates += 1
        if self._updates >= self._next_wrap:
            self._wrap()

    def output(self) -> FloatArray:
        """The outputs ``x = r sin(phi) + delta``, shape (batch_size, n)."""
        self._sin_phases()
        x = self._sin_phi * self._r
        x += self._delta
        return x.T

    def rollout(self, steps: int) -> FloatArray:
        """Advance ``steps`` updates in one vectorised call; return the output after each.

        Equal to calling ``update(); output()`` ``steps`` times (to rounding), with shape
        ``(steps, batch_size, n)``. The maps of each ``steps`` up to 64 are computed once and
        cached; longer rollouts chain blocks of 64.
        """
        Z = self._advance(steps)
        n = self.n
        x = np.empty((steps, n, self._rows))
        self._sin(Z[:, :n], x)
        x *= Z[:, n : 2 * n]
        x += Z[:, 2 * n : 3 * n]
        return x.transpose(0, 2, 1)

    def rollout_states(self, steps: int) -> FloatArray:
        """:meth:`rollout`, returning the whole state of every row after each update,
        ``(steps, batch_size, 5n)``. With ``exact=True`` phases, amplitudes and offsets equal
        :meth:`CPG.rollout_states` bit for bit (the rates to rounding)."""
        return (self._to_physical @ self._advance(steps)).transpose(0, 2, 1)

    def _product(self, W: FloatArray) -> FloatArray:
        if not self.exact:
            return super()._product(W)
        # One matrix-vector product per row, (rows, k, 1): NumPy takes the same BLAS call as
        # for a single CPG's (k, 1) column, where one product over all columns would not.
        return np.matmul(W, self._zu.T[:, :, None])[:, :, 0].T

    def reset(
        self,
        init_phi: ArrayLike | None = None,
        *,
        at_rest: bool = False,
        rows: ArrayLike | None = None,
        rest_offset: ArrayLike | None = None,
    ) -> None:
        """Reset the state of every row, or of ``rows`` only (indices or a boolean mask).

        As :meth:`CPG.reset`: ``phi = init_phi``, rates zero, amplitudes and offsets at their
        targets (at zero with ``at_rest=True``, or at ``rest_offset``, a scalar or ``(n,)``).
        ``init_phi`` is a scalar, ``(n,)``, or one row per reset row, ``(len(rows), n)``. The
        other rows are left exactly as they were.
        """
        cols = np.arange(self._rows) if rows is None else np.arange(self._rows)[np.asarray(rows)]
        value = 0.0 if init_phi is None else init_phi
        arr = self._as_array("init_phi", value)
        if arr.shape == (cols.size, self.n):
            self._finite("init_phi", arr)
            phi = arr.T
        else:
            phi = super()._columns("init_phi", arr, self.n)[:, : cols.size]
        self._phi[:, cols] = phi
        self._r[:, cols] = 0.0 if at_rest else self._R[:, cols]
        if not at_rest:
            self._delta[:, cols] = self._offset[:, cols]
        elif rest_offset is None:
            self._delta[:, cols] = 0.0
        else:
            self._delta[:, cols] = super()._columns("rest_offset", rest_offset, self.n)[:, :1]
        self._h[:, cols] = self._kappa_col * self._y[:, cols]  # y' = 0
        self._wrap_rows(cols)

    def _wrap(self) -> None:
        self._wrap_rows(np.flatnonzero(self._row_next_wrap <= self._updates))

    def _wrap_rows(self, cols: NDArray[np.intp]) -> None:
        """Wrap the phases of some rows, with a single CPG's arithmetic, and reschedule them."""
        phi = self._phi[:, cols]
        phi -= TWO_PI * np.floor(phi[:1] / TWO_PI)
        self._phi[:, cols] = phi
        self._row_next_wrap[cols] = self._updates + WRAP_EVERY
        self._next_wrap = int(self._row_next_wrap.min())
