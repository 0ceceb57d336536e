"""The Central Pattern Generator: coupled phase oscillators with smooth amplitudes and offsets.

The network is linear in its state while its inputs are held, so one update is one precomputed
affine map, exact for any step length. See the README's CPG section for the equations as
implemented and the errata of the document they come from.

NumPy throughout, with one exception: a batch (``batch_size=...``) takes its sines from torch,
whose float64 ``sin`` is vectorised (NumPy's is not: 50 to 130 us for 8192 values on the
development machine, against 7.5 us), and its amplitude step from one fused torch ``addcmul``.
torch is imported only when a batch is made.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["CPG", "chain_pairs", "incidence_matrix", "phase_shifts_for"]

TWO_PI = 2.0 * np.pi
# Phases grow without bound; every this many updates all channels of a CPG are shifted by the
# same multiple of 2*pi (outputs and lags unchanged) so sin() stays fast and precise.
_WRAP_EVERY = 64


def chain_pairs(n: int) -> list[tuple[int, int]]:
    """Nearest-neighbour coupling of the document: pairs (0, 1), (1, 2), ..., (n-2, n-1)."""
    return [(i, i + 1) for i in range(n - 1)]


def incidence_matrix(n: int, pairs: Sequence[tuple[int, int]]) -> np.ndarray:
    """The (n, m) matrix B of the coupling graph: column k is +1 at pairs[k][0], -1 at [1].

    ``B.T @ phi`` are the lags ``phi_i - phi_j`` of the coupled pairs, the quantities the phase
    shifts ``dp`` set. For the chain this is the document's B.
    """
    B = np.zeros((n, len(pairs)))
    for k, (i, j) in enumerate(pairs):
        B[i, k] = 1.0
        B[j, k] = -1.0
    return B


def phase_shifts_for(phases: Sequence[float] | np.ndarray, coupling="chain") -> np.ndarray:
    """Phase shifts ``dp`` (shape (m,)) that lock the network to the given relative phases.

    On a graph with cycles only such shifts are consistent: their signed sum around every cycle
    is zero. Gait presets are written as phases per channel and turned into ``dp`` here.

    Example:
        >>> phase_shifts_for([0.0, np.pi, np.pi, 0.0], coupling=[(0, 1), (1, 2), (2, 3), (3, 0)])
        array([-3.14159265,  0.        ,  3.14159265,  0.        ])
    """
    phases = np.asarray(phases, dtype=float).reshape(-1)
    pairs = _coupling_pairs(phases.size, coupling)
    return incidence_matrix(phases.size, pairs).T @ phases


def _coupling_pairs(n: int, coupling) -> list[tuple[int, int]]:
    if isinstance(coupling, str):
        if coupling != "chain":
            raise ValueError(
                f"coupling must be 'chain' or a list of (i, j) pairs, got {coupling!r}"
            )
        return chain_pairs(n)
    pairs = []
    for pair in coupling:
        if len(pair) != 2:
            raise ValueError(f"coupling pairs must be (i, j), got {pair!r}")
        i, j = (int(v) for v in pair)
        if not (0 <= i < n and 0 <= j < n) or i == j:
            raise ValueError(
                f"coupling pair {pair!r} must join two different channels in [0, {n - 1}]"
            )
        if (i, j) in pairs or (j, i) in pairs:
            raise ValueError(f"coupling pair {pair!r} appears twice")
        pairs.append((i, j))
    return pairs


def _phi1(x: np.ndarray) -> np.ndarray:
    """(exp(x) - 1) / x, equal to 1 at x = 0."""
    safe = np.where(x == 0.0, 1.0, x)
    return np.where(x == 0.0, 1.0, np.expm1(x) / safe)


class CPG:
    """A network of ``n`` phase oscillators, or a batch of independent such networks.

    Dynamics (inputs held constant between updates; time in units of ``dt`` per update)::

        phi'   = omega - diag(mu) B (B^T phi - dp)        phase, B: incidence of the coupling
        r''    = a (a/4 (R - r) - r')                     amplitude, critically damped
        delta''= b (b/4 (offset - delta) - delta')        offset state, critically damped
        x      = r sin(phi) + delta                       output

    Each ``update()`` advances the state by ``dt`` with the exact solution of these linear
    equations (one precomputed affine map; a batch applies it block by block), so the result
    does not depend on how often it is called, and it is stable for any ``dt``. ``dp[k]`` is
    the settled lag ``phi_i - phi_j`` of the k-th coupled pair, for any ``mu > 0``.

    Args:
        n: number of channels, ``n >= 1``.
        R: target amplitudes, >= 0. Per-channel arrays accept a scalar, shape ``(n,)`` or
            ``(n, 1)`` (shared by every row of a batch), or ``(batch_size, n)``.
        omega: frequencies in rad per unit time (rad per update when ``dt == 1``).
        mu: phase convergence rates, > 0, shared by the batch.
        a: amplitude convergence rates, > 0, shared by the batch.
        dp: phase shifts, one per coupled pair (``n - 1`` for the chain); default zeros.
        init_phi: initial phases in rad; default zeros.
        offset: target offsets; default zeros.
        dt: length of one update in the time unit of ``omega``, ``mu`` and ``a``; with
            ``dt=0.01`` and rates in 1/s, ``omega`` is in rad/s.
        b: offset convergence rates, > 0; default ``a``.
        coupling: ``"chain"`` (the document's nearest-neighbour chain) or a list of ``(i, j)``
            pairs, each with its own phase shift ``phi_i - phi_j``.
        batch_size: ``None`` for one CPG with the document's ``(n, 1)`` shapes, or the number
            of independent CPGs stepped together, with ``(batch_size, n)`` arrays.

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
        >>> batch = CPG(n=3, R=[[1.0], [2.0], [0.5]], omega=0.1, mu=0.5, a=0.1, batch_size=4)
        >>> batch.update()
        >>> batch.output().shape
        (4, 3)
    """

    def __init__(
        self,
        n: int,
        R,
        omega,
        mu,
        a,
        dp=None,
        init_phi=None,
        offset=None,
        *,
        dt: float = 1.0,
        b=None,
        coupling="chain",
        batch_size: int | None = None,
    ) -> None:
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"n must be an integer >= 1, got {n!r}")
        if batch_size is not None and (
            isinstance(batch_size, bool)
            or not isinstance(batch_size, (int, np.integer))
            or batch_size < 1
        ):
            raise ValueError(f"batch_size must be None or an integer >= 1, got {batch_size!r}")
        if not np.isfinite(dt) or dt <= 0:
            raise ValueError(f"dt must be a finite number > 0, got {dt!r}")
        self.n = int(n)
        self.batch_size = None if batch_size is None else int(batch_size)
        self.dt = float(dt)
        self.pairs = _coupling_pairs(self.n, coupling)
        self.m = len(self.pairs)
        self.coupling_matrix = incidence_matrix(self.n, self.pairs)
        self.coupling_matrix.setflags(write=False)
        self._rows = 1 if batch_size is None else self.batch_size

        self.mu = self._shared("mu", mu)
        self.a = self._shared("a", a)
        self.b = self.a.copy() if b is None else self._shared("b", b)
        for arr in (self.mu, self.a, self.b):
            arr.setflags(write=False)

        n, m = self.n, self.m
        # Amplitude and offset rates lam = rate / 2 (the double root of their dynamics), and
        # kappa = lam * dt: the state stores h = dt * y' + kappa * y instead of y' (see
        # _transition), in which one exact step is y <- d (y + h) + c, h <- d h + c'.
        self._lam = np.concatenate([self.a, self.b]) / 2.0
        self._kappa = self._lam * self.dt
        self._kappa_col = self._kappa[:, None]
        # The one map back to physical rates, y' = (h - kappa y) / dt: state, r_dot, delta_dot.
        self._to_physical = np.eye(5 * n)
        self._to_physical[3 * n :, 3 * n :] /= self.dt
        self._to_physical[3 * n :, n : 3 * n] = np.diag(-self._lam)
        # Inputs u = [omega | dp | R | offset]; state z = [phi | r | delta | h_r | h_delta].
        # Channel-major: one column per CPG of the batch, so every block below is a contiguous
        # (size, rows) array, and [z | u] is one buffer so that a rollout is a single product.
        self._zu = np.zeros((8 * n + m, self._rows))
        self._z = self._zu[: 5 * n]
        self._u = self._zu[5 * n :]
        self._omega = self._u[:n]
        self._dp = self._u[n : n + m]
        self._R = self._u[n + m : 2 * n + m]
        self._offset = self._u[2 * n + m :]
        self._phi = self._z[:n]
        self._y = self._z[n : 3 * n]  # [r | delta]
        self._r = self._z[n : 2 * n]
        self._delta = self._z[2 * n : 3 * n]
        self._h = self._z[3 * n :]
        self._M, self._N = self._transition(self.dt)
        self._rollouts: dict[int, np.ndarray] = {}
        self._c = np.zeros((5 * n, self._rows))
        self._tmp = np.empty((5 * n, self._rows))
        self._dirty = True
        self._updates = 0
        self._next_wrap = _WRAP_EVERY
        if self.batch_size is not None:
            self._init_batch_kernel()

        self.set_freq(omega)
        self.set_amp(R)
        self.set_phase_shift(np.zeros(m) if dp is None else dp)
        self.set_offset(np.zeros(n) if offset is None else offset)
        self.reset(init_phi)

    def _init_batch_kernel(self) -> None:
        """Structured update for batches: the phase block, then 2n decoupled 2x2 blocks.

        The dense product ``M @ z`` spends most of its work on zeros; for a batch the update
        is the (n, n) phase product plus two elementwise passes, and the sines come from torch
        (vectorised float64, unlike NumPy's). torch views share memory with the NumPy buffers.
        """
        import torch  # only batches need it; importing it costs about 2 s

        n = self.n
        self._torch = torch
        self._P = np.ascontiguousarray(self._M[:n, :n])
        self._t_W = torch.from_numpy(self._z[n:])  # [y | h]
        self._t_C = torch.from_numpy(self._c[n:])
        # W <- D W + C after y += h: D is the diagonal of M's amplitude and offset blocks.
        self._t_D = torch.from_numpy(np.diag(self._M)[n:, None].copy())
        self._phi_next = self._tmp[:n]
        self._c_phi = self._c[:n]
        self._t_phi = torch.from_numpy(self._phi)
        self._sin_phi = np.empty((n, self._rows))
        self._t_sin_phi = torch.from_numpy(self._sin_phi)

    def __getstate__(self) -> dict:
        """Pickling and ``copy.deepcopy``: the settings and the one buffer; views are rebuilt."""
        return {
            "settings": dict(
                n=self.n,
                mu=self.mu,
                a=self.a,
                b=self.b,
                dt=self.dt,
                coupling=self.pairs,
                batch_size=self.batch_size,
            ),
            "zu": self._zu,
            "updates": self._updates,
            "next_wrap": self._next_wrap,
        }

    def __setstate__(self, state: dict) -> None:
        self.__init__(R=0.0, omega=0.0, **state["settings"])
        self._zu[...] = state["zu"]
        self._updates = state["updates"]
        self._next_wrap = state["next_wrap"]

    # ---------------------------------------------------------------- validation
    def _shape_text(self, size: int) -> str:
        rows = "" if self.batch_size is None else f" or ({self.batch_size}, {size})"
        return f"a scalar, ({size},), ({size}, 1){rows}"

    def _finite(self, name: str, arr: np.ndarray) -> None:
        if not np.all(np.isfinite(arr)):
            bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
            where = f" at index {bad[0] if len(bad) == 1 else bad}" if bad else ""
            raise ValueError(f"{name} must be finite, got {arr[bad]}{where}")

    def _as_array(self, name: str, value) -> np.ndarray:
        try:
            return np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a number or numeric array, got {value!r}") from None

    def _shared(self, name: str, value) -> np.ndarray:
        """A parameter shared by the batch: scalar, (n,) or (n, 1); > 0 and finite."""
        arr = self._as_array(name, value)
        if arr.ndim == 0 or arr.shape in ((self.n,), (self.n, 1)):
            arr = np.broadcast_to(arr.reshape(-1), (self.n,)).copy()
        else:
            raise ValueError(
                f"{name} must be a scalar, ({self.n},) or ({self.n}, 1), got shape {arr.shape}"
            )
        self._finite(name, arr)
        if np.any(arr <= 0):
            raise ValueError(f"{name} must be > 0, got {arr.min()}")
        return arr

    def _columns(self, name: str, value, size: int) -> np.ndarray:
        """A per-channel input in the internal (size, rows) layout, one column per CPG."""
        arr = self._as_array(name, value)
        if arr.ndim == 0 or arr.shape in ((size,), (size, 1)):
            self._finite(name, arr.reshape(-1) if arr.ndim else arr)
            return np.broadcast_to(arr.reshape(-1, 1), (size, self._rows))
        if self.batch_size is None or arr.shape != (self.batch_size, size):
            raise ValueError(f"{name} must be {self._shape_text(size)}, got shape {arr.shape}")
        self._finite(name, arr)
        return arr.T

    def _shaped(self, arr: np.ndarray) -> np.ndarray:
        """Internal (k, rows) array in the caller's convention, (k, 1) or (batch_size, k)."""
        return arr.copy() if self.batch_size is None else arr.T.copy()

    # ---------------------------------------------------------------- exact transition
    def _transition(self, duration: float) -> tuple[np.ndarray, np.ndarray]:
        """Exact map over ``duration``: ``z_next = M @ z + N @ u``."""
        n, m = self.n, self.m
        # Phase: phi' = A phi + omega + diag(mu) B dp with A = -diag(mu) B B^T. A is similar to
        # the symmetric S = -M^(1/2) B B^T M^(1/2), so expm follows from one eigh.
        sqrt_mu = np.sqrt(self.mu)
        Bm = self.coupling_matrix
        S = -(sqrt_mu[:, None] * (Bm @ Bm.T) * sqrt_mu[None, :])
        lam, Q = np.linalg.eigh(S)
        lam = np.minimum(lam, 0.0)
        left = sqrt_mu[:, None] * Q
        right = Q.T / sqrt_mu[None, :]
        E = left @ (np.exp(lam * duration)[:, None] * right)
        F = left @ ((duration * _phi1(lam * duration))[:, None] * right)

        # Amplitude and offset: y'' = lam^2 (Y - y) - 2 lam y'. With g = y' + lam y this is
        # g' = -lam g + lam^2 Y and y' = g - lam y: a Jordan block with the double root -lam,
        # solved in closed form (D = exp(-lam t)). The state holds h = dt g.
        lam_y, kappa = self._lam, self._kappa
        D = np.exp(-lam_y * duration)
        M = np.zeros((5 * n, 5 * n))
        N = np.zeros((5 * n, 3 * n + m))
        M[:n, :n] = E
        N[:n, :n] = F
        N[:n, n : n + m] = F @ (self.mu[:, None] * Bm)
        y = np.arange(n, 3 * n)
        h = y + 2 * n
        u_y = np.arange(n + m, 3 * n + m)
        M[y, y] = D
        M[y, h] = (duration / self.dt) * D
        M[h, h] = D
        N[y, u_y] = 1.0 - D - lam_y * duration * D
        N[h, u_y] = kappa * (1.0 - D)
        return M, N

    # ---------------------------------------------------------------- inputs
    def set_amp(self, R) -> None:
        """Set new target amplitudes (>= 0)."""
        arr = self._columns("R", R, self.n)
        if np.any(arr < 0):
            raise ValueError(f"R must be >= 0, got {arr.min()}")
        self._R[...] = arr
        self._dirty = True

    def set_freq(self, omega) -> None:
        """Set new frequencies in rad per unit time."""
        self._omega[...] = self._columns("omega", omega, self.n)
        self._dirty = True

    def set_phase_shift(self, dp) -> None:
        """Set new phase shifts, one per coupled pair: the settled ``phi_i - phi_j``."""
        self._dp[...] = self._columns("dp", dp, self.m)
        self._dirty = True

    def set_offset(self, offset) -> None:
        """Set new target offsets."""
        self._offset[...] = self._columns("offset", offset, self.n)
        self._dirty = True

    @property
    def input_slices(self) -> dict[str, slice]:
        """Where each input lies in the vector taken by :meth:`set_inputs`."""
        n, m = self.n, self.m
        return {
            "omega": slice(0, n),
            "dp": slice(n, n + m),
            "R": slice(n + m, 2 * n + m),
            "offset": slice(2 * n + m, 3 * n + m),
        }

    def set_inputs(self, u: np.ndarray, *, validate: bool = True) -> None:
        """Set all inputs at once from one vector ``[omega | dp | R | offset]``.

        The fast path for callers that set every input each step (the Gymnasium wrapper):
        shape ``(3n + m,)`` or ``(batch_size, 3n + m)``. With ``validate=False`` the caller
        guarantees finite values, ``R >= 0`` and the right shape, and nothing is checked.
        """
        if validate:
            size = 3 * self.n + self.m
            arr = self._as_array("u", u)
            if arr.shape != (size,) and arr.shape != (self._rows, size):
                raise ValueError(
                    f"u must have shape ({size},) or ({self._rows}, {size}), got {arr.shape}"
                )
            self._finite("u", arr)
            if np.any(arr[..., self.input_slices["R"]] < 0):
                raise ValueError("u: the amplitudes R must be >= 0")
            u = arr
        self._u[...] = u[:, None] if u.ndim == 1 else u.T
        self._dirty = True

    # ---------------------------------------------------------------- state
    def reset(self, init_phi=None, *, at_rest: bool = False) -> None:
        """Reset the state: ``phi = init_phi`` (default zeros), rates zero.

        Amplitudes and offset states start at their targets, or at zero with ``at_rest=True``
        (a robot then starts still and ramps up smoothly).
        """
        phi = self._columns("init_phi", 0.0 if init_phi is None else init_phi, self.n)
        self._phi[...] = phi
        self._r[...] = 0.0 if at_rest else self._R
        self._delta[...] = 0.0 if at_rest else self._offset
        np.multiply(self._kappa_col, self._y, out=self._h)  # y' = 0
        self._wrap()

    def _wrap(self) -> None:
        self._phi -= TWO_PI * np.floor(self._phi[:1] / TWO_PI)
        self._next_wrap = self._updates + _WRAP_EVERY

    def update(self) -> None:
        """Advance the state by one step of length ``dt``, exactly."""
        if self._dirty:
            np.matmul(self._N, self._u, out=self._c)
            self._dirty = False
        if self.batch_size is None:
            np.matmul(self._M, self._z, out=self._tmp)
            np.add(self._tmp, self._c, out=self._z)
        else:  # the same map, block by block (see _init_batch_kernel)
            np.matmul(self._P, self._phi, out=self._phi_next)
            np.add(self._phi_next, self._c_phi, out=self._phi)
            np.add(self._y, self._h, out=self._y)
            self._torch.addcmul(self._t_C, self._t_W, self._t_D, out=self._t_W)
        self._updates += 1
        if self._updates >= self._next_wrap:
            self._wrap()

    def output(self) -> np.ndarray:
        """The outputs ``x = r sin(phi) + delta``: shape (n, 1), or (batch_size, n)."""
        if self.batch_size is None:
            x = np.sin(self._phi)
            x *= self._r
        else:
            self._torch.sin(self._t_phi, out=self._t_sin_phi)
            x = self._sin_phi * self._r
        x += self._delta
        return x if self.batch_size is None else x.T

    def rollout(self, steps: int) -> np.ndarray:
        """Advance ``steps`` updates in one vectorised call; return the output after each.

        Equal to calling ``update(); output()`` ``steps`` times (to rounding), with shape
        ``(steps, n)``, or ``(steps, batch_size, n)`` for a batch. The per-``steps`` maps
        are computed once and cached.
        """
        W = self._rollouts.get(steps)
        if W is None:
            if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
                raise ValueError(f"steps must be an integer >= 1, got {steps!r}")
            # W @ [z | u] gives the states after 1, ..., steps updates stacked.
            W = np.vstack([np.hstack(self._transition(self.dt * (k + 1))) for k in range(steps)])
            self._rollouts[steps] = W
        n = self.n
        Z = (W @ self._zu).reshape(steps, 5 * n, self._rows)
        if self.batch_size is None:
            x = np.sin(Z[:, :n])
        else:
            x = np.empty((steps, n, self._rows))
            self._torch.sin(self._torch.from_numpy(Z[:, :n]), out=self._torch.from_numpy(x))
        x *= Z[:, n : 2 * n]
        x += Z[:, 2 * n : 3 * n]
        self._z[...] = Z[-1]
        self._updates += steps
        if self._updates >= self._next_wrap:
            self._wrap()
        return x[:, :, 0] if self.batch_size is None else x.transpose(0, 2, 1)

    def _physical(self) -> np.ndarray:
        """The state ``[phi | r | delta | r' | delta']``, (5n, rows), from the stored one."""
        return self._to_physical @ self._z

    @property
    def phi(self) -> np.ndarray:
        """Phases in rad (a copy): (n, 1), or (batch_size, n)."""
        return self._shaped(self._phi)

    @property
    def r(self) -> np.ndarray:
        """Amplitude states (a copy)."""
        return self._shaped(self._r)

    @property
    def r_dot(self) -> np.ndarray:
        """Amplitude rates per unit time (a copy)."""
        return self._shaped(self._physical()[3 * self.n : 4 * self.n])

    @property
    def delta(self) -> np.ndarray:
        """Offset states (a copy)."""
        return self._shaped(self._delta)

    @property
    def delta_dot(self) -> np.ndarray:
        """Offset rates per unit time (a copy)."""
        return self._shaped(self._physical()[4 * self.n :])

    @property
    def R(self) -> np.ndarray:
        """Target amplitudes (a copy)."""
        return self._shaped(self._R)

    @property
    def omega(self) -> np.ndarray:
        """Frequencies (a copy)."""
        return self._shaped(self._omega)

    @property
    def dp(self) -> np.ndarray:
        """Phase shifts (a copy), one per coupled pair."""
        return self._shaped(self._dp)

    @property
    def offset(self) -> np.ndarray:
        """Target offsets (a copy)."""
        return self._shaped(self._offset)

    @property
    def state(self) -> np.ndarray:
        """The whole state ``[phi | r | delta | r' | delta']`` as a (rows, 5n) array."""
        return self._physical().T
