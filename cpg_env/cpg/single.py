"""One CPG network: ``n`` channels with ``(n, 1)`` arrays, pure NumPy (docs/cpg.md)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from cpg_env.cpg.coupling import Coupling, FloatArray
from cpg_env.cpg.network import Network

__all__ = ["CPG"]


class CPG(Network):
    """A network of ``n`` phase oscillators with smooth amplitudes and offsets.

    Dynamics (inputs held constant between updates; time in units of ``dt`` per update)::

        phi'   = omega - diag(mu) B (B^T phi - dp)        phase, B: incidence of the coupling
        r''    = a (a/4 (R - r) - r')                     amplitude, critically damped
        delta''= b (b/4 (offset - delta) - delta')        offset state, critically damped
        x      = r sin(phi) + delta                       output

    Each ``update()`` advances the state by ``dt`` with the exact solution of these linear
    equations (one precomputed affine map), so the result does not depend on how often it is
    called, and it is stable for any ``dt``. ``dp[k]`` is the settled lag ``phi_i - phi_j`` of
    the k-th coupled pair, for any ``mu > 0``. Arrays are ``(n, 1)`` column vectors; for many
    independent networks stepped together use :class:`BatchCPG`.

    Args:
        n: number of channels, ``n >= 1``.
        R: target amplitudes, >= 0. Per-channel arrays accept a scalar, ``(n,)`` or ``(n, 1)``.
        omega: frequencies in rad per unit time (rad per update when ``dt == 1``).
        mu: phase convergence rates, > 0.
        a: amplitude convergence rates, > 0.
        dp: phase shifts, one per coupled pair (``n - 1`` for the chain); default zeros.
        init_phi: initial phases in rad; default zeros.
        offset: target offsets; default zeros.
        dt: length of one update in the time unit of ``omega``, ``mu`` and ``a``; with
            ``dt=0.01`` and rates in 1/s, ``omega`` is in rad/s.
        b: offset convergence rates, > 0; default ``a``.
        coupling: ``"chain"`` (nearest neighbours, pairs ``(i, i + 1)``) or a list of
            ``(i, j)`` pairs, each with its own phase shift ``phi_i - phi_j``.

    A new CPG starts at its targets (``r = R``, ``r' = 0``, ``delta = offset``) with
    ``phi = init_phi``; ``reset(at_rest=True)`` starts from ``r = delta = 0`` instead.

    Example:
        >>> cpg = CPG(n=3, R=1.0, omega=0.1, mu=0.5, a=0.1, dp=np.pi / 5)
        >>> for _ in range(200):
        ...     cpg.update()
        >>> cpg.output().shape
        (3, 1)
        >>> np.round(cpg.phi[0] - cpg.phi[1], 6)
        array([0.628319])
        >>> cpg.rollout(4).shape
        (4, 3)
    """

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
        dt: float = 1.0,
        b: ArrayLike | None = None,
        coupling: Coupling = "chain",
    ) -> None:
        self._setup(n, mu, a, b, dt, coupling, rows=1)
        self._start(R, omega, dp, init_phi, offset)

    def update(self) -> None:
        """Advance the state by one step of length ``dt``, exactly."""
        if self._dirty:
            self._refresh_input_term()
        np.matmul(self._M, self._z, out=self._tmp)
        np.add(self._tmp, self._c, out=self._z)
        self._updates += 1
        if self._updates >= self._next_wrap:
            self._wrap()

    def output(self) -> FloatArray:
        """The outputs ``x = r sin(phi) + delta``, shape (n, 1)."""
        x = np.sin(self._phi)
        x *= self._r
        x += self._delta
        return x

    def rollout(self, steps: int) -> FloatArray:
        """Advance ``steps`` updates in one vectorised call; return the output after each.

        Equal to calling ``update(); output()`` ``steps`` times (to rounding), with shape
        ``(steps, n)``. The maps of each ``steps`` up to 64 are computed once and cached; longer
        rollouts chain blocks of 64.
        """
        Z = self._advance(steps)[:, :, 0]
        n = self.n
        x = np.sin(Z[:, :n])
        x *= Z[:, n : 2 * n]
        x += Z[:, 2 * n : 3 * n]
        return x

    def rollout_states(self, steps: int) -> FloatArray:
        """:meth:`rollout`, returning the whole state ``[phi | r | delta | r' | delta']``
        after each update, ``(steps, 5n)``."""
        return (self._to_physical @ self._advance(steps))[:, :, 0]
