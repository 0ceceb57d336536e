"""The maths both CPG classes share: the exact transition of the network's linear dynamics
while its inputs are held, the state and input buffers, validation of inputs, resets, phase
wrapping and the cached maps of rollouts. ``CPG`` (cpg_env.cpg.single) and ``BatchCPG``
(cpg_env.cpg.batch) set the public shapes and the update kernels."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from cpg_env.cpg.coupling import Coupling, FloatArray, coupling_pairs, incidence_matrix

__all__ = ["ROLLOUT_BLOCK", "TWO_PI", "WRAP_EVERY", "Network", "is_count"]

TWO_PI = 2.0 * np.pi
# Phases grow without bound; every this many updates all channels of a network are shifted by
# the same multiple of 2*pi (outputs and lags unchanged) so sin() stays fast and precise.
WRAP_EVERY = 64
# Longer rollouts chain blocks of this many updates: a rollout's cached map grows with its length
# (steps x 5n x (5n + m) numbers) and costs far more to build than the updates it replaces.
ROLLOUT_BLOCK = 64


def _phi1(x: FloatArray) -> FloatArray:
    """(exp(x) - 1) / x, equal to 1 at x = 0."""
    safe = np.where(x == 0.0, 1.0, x)
    return np.where(x == 0.0, 1.0, np.expm1(x) / safe)


def is_count(value: object) -> bool:
    """An integer >= 1 (bool excluded, although it is an int)."""
    return not isinstance(value, bool) and isinstance(value, (int, np.integer)) and bool(value >= 1)


class Network:
    """What ``CPG`` and ``BatchCPG`` share: validation, the exact transition, inputs, state.

    Inputs ``u = [omega | dp | R | offset]`` and the state ``z = [phi | r | delta | h_r |
    h_delta]`` live in one ``(8n + m, rows)`` buffer ``[z | u]``, one column per network, so
    every block is a contiguous ``(size, rows)`` array and a rollout is a single product.
    Subclasses set the public shapes (``_shaped``, ``_columns``) and the update kernels.
    """

    n: int
    m: int
    dt: float
    pairs: list[tuple[int, int]]
    coupling_matrix: FloatArray
    mu: FloatArray
    a: FloatArray
    b: FloatArray
    _rows: int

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
        """The structure: settings, precomputed maps and buffers, with all inputs zero."""
        if not is_count(n):
            raise ValueError(f"n must be an integer >= 1, got {n!r}")
        if not np.isfinite(dt) or dt <= 0:
            raise ValueError(f"dt must be a finite number > 0, got {dt!r}")
        self.n = n = int(n)
        self._rows = rows
        self.dt = float(dt)
        self.pairs = coupling_pairs(n, coupling)
        self.m = m = len(self.pairs)
        self.coupling_matrix = incidence_matrix(n, self.pairs)
        self.coupling_matrix.setflags(write=False)

        self.mu = self._shared("mu", mu)
        self.a = self._shared("a", a)
        self.b = self.a.copy() if b is None else self._shared("b", b)
        for arr in (self.mu, self.a, self.b):
            arr.setflags(write=False)

        # Amplitude and offset rates lam = rate / 2 (the double root of their dynamics), and
        # kappa = lam * dt: the state stores h = dt * y' + kappa * y instead of y' (see
        # _transition), in which one exact step is y <- d (y + h) + c, h <- d h + c'.
        self._lam = np.concatenate([self.a, self.b]) / 2.0
        self._kappa_col = (self._lam * self.dt)[:, None]
        # The one map back to physical rates, y' = (h - kappa y) / dt: state, r_dot, delta_dot.
        self._to_physical = np.eye(5 * n)
        self._to_physical[3 * n :, 3 * n :] /= self.dt
        self._to_physical[3 * n :, n : 3 * n] = np.diag(-self._lam)

        self._zu = np.zeros((8 * n + m, rows))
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
        self._rollouts: dict[int, FloatArray] = {}
        self._c = np.zeros((5 * n, rows))  # the input term N @ u, recomputed when u changes
        self._tmp = np.empty((5 * n, rows))
        self._dirty = True
        self._updates = 0
        self._next_wrap = WRAP_EVERY

    def _start(
        self,
        R: ArrayLike,
        omega: ArrayLike,
        dp: ArrayLike | None,
        init_phi: ArrayLike | None,
        offset: ArrayLike | None,
    ) -> None:
        """Set the inputs, then start at the targets."""
        self.set_freq(omega)
        self.set_amp(R)
        self.set_phase_shift(np.zeros(self.m) if dp is None else dp)
        self.set_offset(np.zeros(self.n) if offset is None else offset)
        self.reset(init_phi)

    def __getstate__(self) -> dict[str, Any]:
        """Pickling and ``copy.deepcopy``: the settings and the one buffer; views are rebuilt."""
        return {
            "settings": dict(
                n=self.n,
                mu=self.mu,
                a=self.a,
                b=self.b,
                dt=self.dt,
                coupling=self.pairs,
                rows=self._rows,
            ),
            "zu": self._zu,
            "updates": self._updates,
            "next_wrap": self._next_wrap,
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        self._setup(**state["settings"])
        self._zu[...] = state["zu"]
        self._updates = state["updates"]
        self._next_wrap = state["next_wrap"]

    def state_arrays(self) -> dict[str, FloatArray]:
        """What changes as the network runs (state, inputs, update count), as arrays: an
        exact resume's part of the CPG (cpg_env.state). Settings are not included."""
        return {
            "zu": self._zu.copy(),
            "updates": np.array([self._updates, self._next_wrap], dtype=np.int64),
        }

    def load_state_arrays(self, arrays: dict[str, Any]) -> None:
        """Put :meth:`state_arrays` of a network with the same settings back."""
        zu = np.asarray(arrays["zu"], dtype=np.float64)
        if zu.shape != self._zu.shape:
            raise ValueError(f"CPG state must have shape {self._zu.shape}, got {zu.shape}")
        self._zu[...] = zu
        self._updates, self._next_wrap = (int(v) for v in arrays["updates"])
        self._dirty = True

    # ---------------------------------------------------------------- validation
    def _shape_text(self, size: int) -> str:
        return f"a scalar, ({size},), ({size}, 1)"

    def _finite(self, name: str, arr: FloatArray) -> None:
        if not np.all(np.isfinite(arr)):
            bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
            where = f" at index {bad[0] if len(bad) == 1 else bad}" if bad else ""
            raise ValueError(f"{name} must be finite, got {arr[bad]}{where}")

    def _as_array(self, name: str, value: ArrayLike) -> FloatArray:
        try:
            return np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a number or numeric array, got {value!r}") from None

    def _shared(self, name: str, value: ArrayLike) -> FloatArray:
        """A parameter of every channel (shared by a batch): scalar, (n,) or (n, 1); > 0."""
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

    def _columns(self, name: str, value: ArrayLike, size: int) -> FloatArray:
        """A per-channel input, the same for every column, in the internal (size, rows) layout."""
        arr = self._as_array(name, value)
        if arr.ndim == 0 or arr.shape in ((size,), (size, 1)):
            self._finite(name, arr.reshape(-1) if arr.ndim else arr)
            return np.broadcast_to(arr.reshape(-1, 1), (size, self._rows))
        raise ValueError(f"{name} must be {self._shape_text(size)}, got shape {arr.shape}")

    def _shaped(self, arr: FloatArray) -> FloatArray:
        """An internal (k, rows) block as a copy in the public layout."""
        return arr.copy()

    # ---------------------------------------------------------------- exact transition
    def _transition(self, duration: float) -> tuple[FloatArray, FloatArray]:
        """Exact map over ``duration``: ``z_next = M @ z + N @ u``."""
        n, m = self.n, self.m
        # Phase: phi' = A phi + omega + diag(mu) B dp with A = -diag(mu) B B^T. A is similar to
        # the symmetric S = -M^(1/2) B B^T M^(1/2), so expm follows from one eigh.
        sqrt_mu = np.sqrt(self.mu)
        Bm = self.coupling_matrix
        S = -(sqrt_mu[:, None] * (Bm @ Bm.T) * sqrt_mu[None, :])
        lam, Q = np.linalg.eigh(S)
        lam = np.minimum(lam, 0.0)  # B B^T is positive semidefinite; drop rounding above 0
        left = sqrt_mu[:, None] * Q
        right = Q.T / sqrt_mu[None, :]
        E = left @ (np.exp(lam * duration)[:, None] * right)
        F = left @ ((duration * _phi1(lam * duration))[:, None] * right)

        # Amplitude and offset: y'' = lam^2 (Y - y) - 2 lam y'. With g = y' + lam y this is
        # g' = -lam g + lam^2 Y and y' = g - lam y: a Jordan block with the double root -lam,
        # solved in closed form (D = exp(-lam t)). The state holds h = dt g.
        lam_y, kappa = self._lam, self._kappa_col[:, 0]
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

    def _refresh_input_term(self) -> None:
        np.matmul(self._N, self._u, out=self._c)
        self._dirty = False

    # ---------------------------------------------------------------- inputs
    def set_amp(self, R: ArrayLike) -> None:
        """Set new target amplitudes (>= 0)."""
        arr = self._columns("R", R, self.n)
        if np.any(arr < 0):
            raise ValueError(f"R must be >= 0, got {arr.min()}")
        self._R[...] = arr
        self._dirty = True

    def set_freq(self, omega: ArrayLike) -> None:
        """Set new frequencies in rad per unit time."""
        self._omega[...] = self._columns("omega", omega, self.n)
        self._dirty = True

    def set_phase_shift(self, dp: ArrayLike) -> None:
        """Set new phase shifts, one per coupled pair: the settled ``phi_i - phi_j``."""
        self._dp[...] = self._columns("dp", dp, self.m)
        self._dirty = True

    def set_offset(self, offset: ArrayLike) -> None:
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

    def set_inputs(self, u: FloatArray, *, validate: bool = True) -> None:
        """Set all inputs at once from one vector ``[omega | dp | R | offset]``.

        The fast path for callers that set every input each step (the Gymnasium wrapper):
        shape ``(3n + m,)``, or one such row per network. With ``validate=False`` the caller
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
    def reset(
        self,
        init_phi: ArrayLike | None = None,
        *,
        at_rest: bool = False,
        rest_offset: ArrayLike | None = None,
    ) -> None:
        """Reset the state: ``phi = init_phi`` (default zeros), rates zero.

        Amplitudes and offset states start at their targets, or at zero with ``at_rest=True``
        (a robot then starts still and ramps up smoothly); with ``at_rest`` and
        ``rest_offset`` (a scalar or ``(n,)``) the offset states start there instead of zero
        (a position-controlled robot's outputs then start at its standing pose).
        """
        phi = self._columns("init_phi", 0.0 if init_phi is None else init_phi, self.n)
        self._phi[...] = phi
        self._r[...] = 0.0 if at_rest else self._R
        rest = 0.0 if rest_offset is None else self._columns("rest_offset", rest_offset, self.n)
        self._delta[...] = rest if at_rest else self._offset
        np.multiply(self._kappa_col, self._y, out=self._h)  # y' = 0
        self._wrap()

    def _wrap(self) -> None:
        self._phi -= TWO_PI * np.floor(self._phi[:1] / TWO_PI)
        self._next_wrap = self._updates + WRAP_EVERY

    def wrap_offsets(self) -> None:
        """Move each offset state and its target together by whole turns, the state into
        ``[-pi, pi)``: for offsets that are angles (the foot-space CPG's step directions). The
        rates and the dynamics stay as they were; the outputs move by the same whole turns. A
        no-op where every state lies there."""
        turns = np.floor((self._delta + np.pi) / TWO_PI)
        if not turns.any():
            return
        shift = TWO_PI * turns
        self._delta -= shift
        self._h[self.n :] -= self._kappa_col[self.n :] * shift  # h = dt delta' + kappa delta
        self._offset -= shift
        self._dirty = True

    def _advance(self, steps: int) -> FloatArray:
        """Advance ``steps`` updates; return the states after each, (steps, 5n, rows)."""
        W = self._rollouts.get(steps)
        if W is None:
            if not is_count(steps):
                raise ValueError(f"steps must be an integer >= 1, got {steps!r}")
            if steps > ROLLOUT_BLOCK:  # in blocks: bounded maps, phases wrapped between them
                blocks = range(0, steps, ROLLOUT_BLOCK)
                return np.concatenate(
                    [self._advance(min(ROLLOUT_BLOCK, steps - k)) for k in blocks]
                )
            # W @ [z | u] gives the states after 1, ..., steps updates stacked.
            W = np.vstack([np.hstack(self._transition(self.dt * (k + 1))) for k in range(steps)])
            self._rollouts[steps] = W
        Z = self._product(W).reshape(steps, 5 * self.n, self._rows)
        self._z[...] = Z[-1]
        self._updates += steps
        if self._updates >= self._next_wrap:
            self._wrap()
        return Z

    def _product(self, W: FloatArray) -> FloatArray:
        """``W @ [z | u]``, the states after the updates of a rollout map ``W``."""
        return W @ self._zu

    def _physical(self) -> FloatArray:
        """The state ``[phi | r | delta | r' | delta']``, (5n, rows), from the stored one."""
        return self._to_physical @ self._z

    @property
    def phi(self) -> FloatArray:
        """Phases in rad (a copy)."""
        return self._shaped(self._phi)

    @property
    def r(self) -> FloatArray:
        """Amplitude states (a copy)."""
        return self._shaped(self._r)

    @property
    def r_dot(self) -> FloatArray:
        """Amplitude rates per unit time (a copy)."""
        return self._shaped(self._physical()[3 * self.n : 4 * self.n])

    @property
    def delta(self) -> FloatArray:
        """Offset states (a copy)."""
        return self._shaped(self._delta)

    @property
    def delta_dot(self) -> FloatArray:
        """Offset rates per unit time (a copy)."""
        return self._shaped(self._physical()[4 * self.n :])

    @property
    def R(self) -> FloatArray:
        """Target amplitudes (a copy)."""
        return self._shaped(self._R)

    @property
    def omega(self) -> FloatArray:
        """Frequencies (a copy)."""
        return self._shaped(self._omega)

    @property
    def dp(self) -> FloatArray:
        """Phase shifts (a copy), one per coupled pair."""
        return self._shaped(self._dp)

    @property
    def offset(self) -> FloatArray:
        """Target offsets (a copy)."""
        return self._shaped(self._offset)

    @property
    def state(self) -> FloatArray:
        """The whole state ``[phi | r | delta | r' | delta']``, one row per network."""
        return self._physical().T
