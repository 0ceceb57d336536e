"""The CPG against independent references: analytic solutions and an RK4 integrator written here."""

from __future__ import annotations

import copy
import math
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import cpg_env.cpg.kernels as kernels_module
import cpg_env.cpg.network as network_module
from cpg_env.cpg import CPG, BatchCPG, phase_shifts_for

README = Path(__file__).resolve().parents[2] / "README.md"


def chain_matrices(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The chain's B (n, n-1) and the tridiagonal pattern B B^T, written out by hand."""
    B = np.zeros((n, n - 1))
    for i in range(n - 1):
        B[i, i] = 1.0
        B[i + 1, i] = -1.0
    L = np.zeros((n, n))
    for i in range(n):
        L[i, i] = 2.0 if 0 < i < n - 1 else 1.0
        if i > 0:
            L[i, i - 1] = -1.0
        if i < n - 1:
            L[i, i + 1] = -1.0
    if n == 1:
        L[0, 0] = 0.0
    return B, L


class RK4Reference:
    """The equations of docs/cpg.md for the chain, integrated with RK4 and many substeps."""

    def __init__(self, n, R, omega, mu, a, dp, phi0, offset, b=None, substeps=400):
        self.B, L = chain_matrices(n)
        self.A = -np.diag(mu) @ L
        self.mu, self.a = np.asarray(mu, float), np.asarray(a, float)
        self.b = self.a if b is None else np.asarray(b, float)
        self.R, self.omega, self.dp, self.offset = (
            np.array(v, float) for v in (R, omega, dp, offset)
        )
        self.phi = np.array(phi0, float)
        self.r, self.dr = self.R.copy(), np.zeros(n)
        self.d, self.dd = self.offset.copy(), np.zeros(n)
        self.substeps = substeps

    def deriv(self, s):
        phi, r, dr, d, dd = s
        dphi = self.omega + self.A @ phi + self.mu * (self.B @ self.dp)
        ddr = self.a * (self.a / 4 * (self.R - r) - dr)
        ddd = self.b * (self.b / 4 * (self.offset - d) - dd)
        return np.array([dphi, dr, ddr, dd, ddd])

    def step(self, dt):
        s = np.array([self.phi, self.r, self.dr, self.d, self.dd])
        h = dt / self.substeps
        for _ in range(self.substeps):
            k1 = self.deriv(s)
            k2 = self.deriv(s + h / 2 * k1)
            k3 = self.deriv(s + h / 2 * k2)
            k4 = self.deriv(s + h * k3)
            s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        self.phi, self.r, self.dr, self.d, self.dd = s

    def output(self):
        return self.r * np.sin(self.phi) + self.d


def example_cpg(n=5, **kwargs) -> CPG:
    """The original formulation's example: (n, 1) column vectors, typical mu and a."""
    defaults = dict(
        n=n,
        R=np.ones((n, 1)),
        omega=np.full((n, 1), 0.1),
        mu=np.full((n, 1), 0.5),
        a=np.full((n, 1), 0.1),
        dp=np.full((n - 1, 1), math.pi / 5),
        init_phi=np.zeros((n, 1)),
        offset=np.zeros((n, 1)),
    )
    defaults.update(kwargs)
    return CPG(**defaults)


def test_column_vector_example_verbatim():
    """The usage example of the original formulation, with its (n, 1) arrays, unchanged."""
    n_joints = 5
    cpg = CPG(
        n=n_joints,
        R=np.array([[1.0], [1.0], [1.0], [1.0], [1.0]]),
        omega=np.array([[0.1], [0.1], [0.1], [0.1], [0.1]]),
        mu=np.array([[0.5], [0.5], [0.5], [0.5], [0.5]]),
        a=np.array([[0.1], [0.1], [0.1], [0.1], [0.1]]),
        dp=np.array([[math.pi / 5], [math.pi / 5], [math.pi / 5], [math.pi / 5]]),
        init_phi=np.zeros((n_joints, 1)),
        offset=np.zeros((n_joints, 1)),
    )
    for _ in range(200):
        cpg.update()
        x = cpg.output()
    assert isinstance(x, np.ndarray) and x.shape == (n_joints, 1)
    assert np.all(np.isfinite(x)) and np.all(np.abs(x) <= 1.0 + 1e-12)


@pytest.mark.parametrize("mu", [0.3, 0.5, 1.0])
def test_phase_lock_to_dp_for_any_mu(mu):
    rng = np.random.default_rng(0)
    n = 6
    dp = rng.uniform(-1.0, 1.0, n - 1)
    for _ in range(5):
        cpg = CPG(n, R=1.0, omega=0.3, mu=mu, a=0.1, dp=dp, init_phi=rng.uniform(-10, 10, n))
        for _ in range(2000):
            cpg.update()
        phi = cpg.phi.ravel()
        np.testing.assert_allclose(phi[:-1] - phi[1:], dp, atol=1e-8)


def test_amplitude_step_is_critically_damped_and_monotone():
    a, dt = 0.4, 0.05
    cpg = CPG(3, R=1.0, omega=1.0, mu=0.5, a=a, dt=dt)
    cpg.set_amp(np.array([2.0, 0.5, 1.0]))
    t = dt * np.arange(1, 801)
    r = np.empty((t.size, 3))
    for k in range(t.size):
        cpg.update()
        r[k] = cpg.r.ravel()
    lam = a / 2
    for ch, (r0, R1) in enumerate([(1.0, 2.0), (1.0, 0.5), (1.0, 1.0)]):
        analytic = R1 + (r0 - R1) * (1 + lam * t) * np.exp(-lam * t)
        np.testing.assert_allclose(r[:, ch], analytic, atol=1e-12)
    assert np.all(np.diff(r[:, 0]) > 0) and np.all(r[:, 0] <= 2.0)
    assert np.all(np.diff(r[:, 1]) < 0) and np.all(r[:, 1] >= 0.5)


def test_frequency_sets_zero_crossings():
    dt, steps = 0.01, 20000
    for omega in (2.0, 5.0):
        cpg = CPG(2, R=1.0, omega=omega, mu=1.0, a=1.0, dp=0.5, dt=dt)
        x = cpg.rollout(steps)[:, 0]
        crossings = np.count_nonzero(np.signbit(x[1:]) != np.signbit(x[:-1]))
        expected = omega * dt * steps / math.pi
        assert abs(crossings - expected) <= 1


@pytest.mark.slow
def test_matches_fine_reference_through_switches_of_all_inputs():
    n, rng = 5, np.random.default_rng(1)
    mu, a, b = rng.uniform(0.2, 1.0, n), rng.uniform(0.05, 0.3, n), rng.uniform(0.05, 0.3, n)
    R, omega, dp, off = np.ones(n), np.full(n, 0.1), np.full(n - 1, math.pi / 5), np.zeros(n)
    phi0 = rng.uniform(-1, 1, n)
    cpg = CPG(n, R, omega, mu, a, dp, phi0, off, b=b)
    ref = RK4Reference(n, R, omega, mu, a, dp, phi0, off, b=b)
    worst = 0.0
    for k in range(600):
        if k in (100, 250, 400, 500):
            R, omega = rng.uniform(0, 3, n), rng.uniform(0.02, 0.3, n)
            dp, off = rng.uniform(-3, 3, n - 1), rng.uniform(-1, 1, n)
            cpg.set_amp(R), cpg.set_freq(omega), cpg.set_phase_shift(dp), cpg.set_offset(off)
            ref.R, ref.omega, ref.dp, ref.offset = R, omega, dp, off
        cpg.update()
        ref.step(1.0)
        worst = max(worst, np.abs(cpg.output().ravel() - ref.output()).max())
        rates = np.concatenate([cpg.r_dot.ravel(), cpg.delta_dot.ravel()])
        worst = max(worst, np.abs(rates - np.concatenate([ref.dr, ref.dd])).max())
    assert worst < 1e-6


def test_reference_euler_is_not_exact():
    """The test above can fail: explicit Euler at dt = 1 (the original update) drifts far."""
    n = 5
    ref = RK4Reference(
        n,
        np.ones(n),
        np.full(n, 0.1),
        np.full(n, 0.5),
        np.full(n, 0.1),
        np.full(n - 1, 0.6),
        np.linspace(0, 3, n),
        np.zeros(n),
        substeps=40,  # RK4 to about 1e-8 per step: far finer than the 1e-2 drift it shows
    )
    B, L = chain_matrices(n)
    phi, worst = np.linspace(0, 3, n), 0.0
    for _ in range(50):
        phi = phi + 0.1 + (-0.5 * L) @ phi + 0.5 * B @ np.full(n - 1, 0.6)
        ref.step(1.0)
        worst = max(worst, np.abs(phi - ref.phi).max())
    assert worst > 1e-2


@pytest.mark.parametrize("dt", [2.0, 5.0, 50.0])
def test_stable_and_convergent_at_large_dt(dt):
    n = 8
    cpg = CPG(n, R=2.0, omega=0.1, mu=0.5, a=0.1, dp=0.4, init_phi=np.arange(n) * 3.0, dt=dt)
    cpg.set_amp(3.0)
    cpg.set_offset(-1.0)
    for _ in range(400):
        cpg.update()
        assert np.all(np.abs(cpg.output()) < 10)
    phi = cpg.phi.ravel()
    np.testing.assert_allclose(phi[:-1] - phi[1:], 0.4, atol=1e-9)
    np.testing.assert_allclose(cpg.r, 3.0, atol=1e-9)
    np.testing.assert_allclose(cpg.delta, -1.0, atol=1e-9)


def test_explicit_euler_is_unstable_where_exact_is_not():
    """Euler at dt = 5 with mu = 0.5 on a chain of 8 diverges; the exact update does not."""
    n = 8
    _, L = chain_matrices(n)
    phi = np.arange(n) * 0.3
    for _ in range(100):
        phi = phi + 5.0 * (-0.5 * L @ phi)
    assert np.abs(phi).max() > 1e6


@pytest.mark.parametrize("kind", ["amp", "freq", "phase_shift", "offset"])
def test_outputs_continuous_at_each_kind_of_switch(kind):
    """At a switch the output moves by O(dt), never by the size of the switch."""
    dt = 1e-3
    cpg = CPG(4, R=1.0, omega=2.0, mu=5.0, a=5.0, dp=math.pi / 5, dt=dt)
    cpg.rollout(5000)
    before = cpg.output().ravel()
    {
        "amp": lambda: cpg.set_amp(3.0),
        "freq": lambda: cpg.set_freq(8.0),
        "phase_shift": lambda: cpg.set_phase_shift(math.pi),
        "offset": lambda: cpg.set_offset(2.0),
    }[kind]()
    x = np.vstack([before, cpg.rollout(5000)])
    assert np.abs(np.diff(x, axis=0)).max() < 0.05
    assert np.abs(x[-1] - before).max() > 0.5  # the switch did take effect


def test_two_channel_example_locks_to_a_common_frequency():
    """docs/cpg.md, erratum 4: omega = [3, 4] cannot keep two frequencies; both lock to one."""
    mu, dt = np.array([0.5, 2.0]), 0.01
    cpg = CPG(2, R=[1, 2], omega=[3, 4], mu=mu, a=1.0, dp=math.pi, offset=[5, 6], dt=dt)
    cpg.rollout(5000)
    travelled = np.zeros(2)
    for _ in range(1000):  # sum of per-update increments, immune to the 2 pi shifts
        before = cpg.phi.ravel()
        cpg.update()
        travelled += (cpg.phi.ravel() - before + math.pi) % (2 * math.pi) - math.pi
    speed = travelled
    expected = (3 / mu[0] + 4 / mu[1]) / (1 / mu[0] + 1 / mu[1])
    np.testing.assert_allclose(speed / (1000 * dt), expected, rtol=1e-9)
    lag = cpg.phi.ravel()[0] - cpg.phi.ravel()[1]
    np.testing.assert_allclose(lag, math.pi + (3 - 4) / mu.sum(), atol=1e-9)


@pytest.mark.parametrize("batch", [False, True], ids=["CPG", "BatchCPG"])
def test_long_rollouts_chain_blocks_and_equal_repeated_updates(batch):
    """A rollout longer than one cached block (and than the wrap interval) is still exact and
    keeps no map longer than a block."""
    kw = dict(R=[0.5, 1.0, 1.5], omega=0.4, mu=0.5, a=0.3, dp=0.6, dt=0.5)
    make = (lambda: BatchCPG(3, **kw, batch_size=2)) if batch else (lambda: CPG(3, **kw))
    long, stepped = make(), make()
    xs = long.rollout(300)
    ys = []
    for _ in range(300):
        stepped.update()
        ys.append(stepped.output())
    np.testing.assert_allclose(xs.reshape(300, -1), np.reshape(ys, (300, -1)), atol=1e-10)
    assert max(long._rollouts) == network_module.ROLLOUT_BLOCK
    assert long.rollout_states(130).shape[0] == 130


def test_rollout_equals_repeated_updates():
    rng = np.random.default_rng(2)
    a = CPG(5, R=rng.uniform(0, 2, 5), omega=0.2, mu=0.5, a=0.1, dp=0.3, dt=0.7)
    b = CPG(5, R=rng.uniform(0, 2, 5), omega=0.2, mu=0.5, a=0.1, dp=0.3, dt=0.7)
    for cpg in (a, b):
        cpg.reset(rng.uniform(0, 1, 5) if cpg is a else a.phi, at_rest=True)
        cpg.set_amp(1.5)
    b.reset(a.phi, at_rest=True)
    b.set_amp(1.5)
    for _ in range(10):
        xs = a.rollout(7)
        ys = []
        for _ in range(7):
            b.update()
            ys.append(b.output().ravel())
        np.testing.assert_allclose(xs, np.array(ys), atol=1e-11)
        # Phases may differ by a common multiple of 2 pi (wrapped at different times).
        sa, sb = a.state, b.state
        np.testing.assert_allclose(sa[:, 5:], sb[:, 5:], atol=1e-10)
        np.testing.assert_allclose(np.sin(sa[:, :5]), np.sin(sb[:, :5]), atol=1e-10)
        np.testing.assert_allclose(np.diff(sa[:, :5]), np.diff(sb[:, :5]), atol=1e-10)
        a.set_offset(rng.uniform(-1, 1, 5))
        b.set_offset(a.offset)


@pytest.fixture(params=["torch", "numpy"])
def backend(request, monkeypatch):
    """Each batch test runs on both kernels: torch's, and the NumPy fallback without torch."""
    if request.param == "torch":
        pytest.importorskip("torch")
    else:
        monkeypatch.setattr(kernels_module, "import_torch", lambda: None)
    return request.param


@pytest.mark.parametrize("coupling", ["chain", [(0, 1), (1, 2), (2, 3), (3, 0), (0, 2)]])
def test_batch_rows_equal_single_cpgs(coupling, backend):
    """The batch's structured update gives each row exactly what a single CPG computes."""
    rng = np.random.default_rng(3)
    rows, n = 6, 4
    m = n - 1 if coupling == "chain" else len(coupling)
    shared = dict(
        mu=rng.uniform(0.2, 2, n), a=rng.uniform(0.5, 5, n), b=rng.uniform(0.5, 5, n), dt=0.3
    )
    shared["coupling"] = coupling

    def inputs():
        return (
            rng.uniform(0, 2, (rows, n)),
            rng.uniform(0.05, 2, (rows, n)),
            rng.uniform(-1, 1, (rows, m)),
            rng.uniform(-1, 1, (rows, n)),
        )

    R, omega, dp, off = inputs()
    phi0 = rng.uniform(0, 6, (rows, n))
    batch = BatchCPG(n, R, omega, dp=dp, init_phi=phi0, offset=off, batch_size=rows, **shared)
    assert batch.backend == backend
    singles = [
        CPG(n, R[i], omega[i], dp=dp[i], init_phi=phi0[i], offset=off[i], **shared)
        for i in range(rows)
    ]

    def check():
        for name in ("output", "phi", "r", "r_dot", "delta", "delta_dot", "state"):
            got = getattr(batch, name)
            got = got() if callable(got) else got
            want = [getattr(s, name) for s in singles]
            want = np.array([(w() if callable(w) else w).ravel() for w in want])
            np.testing.assert_allclose(got, want, atol=1e-12, err_msg=name)

    for k in range(300):
        if k in (60, 120, 180):
            R, omega, dp, off = inputs()
            batch.set_amp(R), batch.set_freq(omega)
            batch.set_phase_shift(dp), batch.set_offset(off)
            for i, s in enumerate(singles):
                s.set_amp(R[i]), s.set_freq(omega[i]), s.set_phase_shift(dp[i])
                s.set_offset(off[i])
        if k == 240:
            u = np.hstack([omega, dp, R, off]) * rng.uniform(0.5, 1.5, (rows, 1))
            phi0 = rng.uniform(0, 6, (rows, n))
            batch.set_inputs(u)
            batch.reset(phi0, at_rest=True)
            for i, s in enumerate(singles):
                s.set_inputs(u[i])
                s.reset(phi0[i], at_rest=True)
        batch.update()
        for s in singles:
            s.update()
        check()
    traj = batch.rollout(5)
    assert traj.shape == (5, rows, n)
    for i, s in enumerate(singles):
        np.testing.assert_allclose(traj[:, i], s.rollout(5), atol=1e-12)
    check()
    # One row of inputs for all: every row then follows the same targets.
    u = np.hstack([omega[0], dp[0], R[0], off[0]])
    batch.set_inputs(u, validate=False)
    batch.rollout(3)
    for s in singles:
        s.set_inputs(u, validate=False)
        s.rollout(3)
    check()


def test_batch_matches_the_fine_reference(backend):
    """Rows of a batch against the RK4 reference directly, not only against single CPGs."""
    rows, n, rng = 3, 5, np.random.default_rng(5)
    mu, a = rng.uniform(0.2, 1.0, n), rng.uniform(0.05, 0.3, n)
    R, omega = rng.uniform(0.5, 2, (rows, n)), rng.uniform(0.05, 0.2, (rows, n))
    dp, phi0 = rng.uniform(-2, 2, (rows, n - 1)), rng.uniform(-1, 1, (rows, n))
    off = rng.uniform(-1, 1, (rows, n))
    batch = BatchCPG(n, R, omega, mu, a, dp, phi0, off, batch_size=rows)
    refs = [
        RK4Reference(n, R[i], omega[i], mu, a, dp[i], phi0[i], off[i], substeps=100)
        for i in range(rows)
    ]
    batch.set_amp(R[::-1])
    for i, ref in enumerate(refs):
        ref.R = R[rows - 1 - i]
    worst = 0.0
    for _ in range(40):
        batch.update()
        for ref in refs:
            ref.step(1.0)
        want = np.array([ref.output() for ref in refs])
        worst = max(worst, np.abs(batch.output() - want).max())
    assert worst < 1e-6


def test_batch_backends_agree_to_rounding():
    pytest.importorskip("torch")
    kwargs = dict(n=6, R=np.linspace(0, 2, 6), omega=0.3, mu=0.7, a=0.4, dp=0.5, batch_size=50)
    fast = BatchCPG(**kwargs)
    plain = BatchCPG(**kwargs, backend="numpy")
    assert (fast.backend, plain.backend) == ("torch", "numpy")
    assert pickle.loads(pickle.dumps(plain)).backend == "numpy"
    rng = np.random.default_rng(6)
    for cpg in (fast, plain):
        cpg.reset(np.linspace(0, 3, 6), at_rest=True)
    for _ in range(20):
        u = rng.uniform(0.1, 1.0, (50, 3 * 6 + 5))
        for cpg in (fast, plain):
            cpg.set_inputs(u)
            cpg.update()
        np.testing.assert_allclose(fast.output(), plain.output(), rtol=0, atol=1e-13)
        np.testing.assert_allclose(fast.rollout(4), plain.rollout(4), rtol=0, atol=1e-13)
        np.testing.assert_allclose(fast.state, plain.state, rtol=0, atol=1e-13)


def test_batch_backend_choice_is_checked(monkeypatch):
    kwargs = dict(n=2, R=1.0, omega=0.3, mu=0.7, a=0.4, batch_size=2)
    with pytest.raises(ValueError, match="backend must be one of auto, torch, numpy, got 'cuda'"):
        BatchCPG(**kwargs, backend="cuda")
    with pytest.raises(ValueError, match="backend='torch' cannot be exact"):
        BatchCPG(**kwargs, backend="torch", exact=True)
    monkeypatch.setattr(kernels_module, "import_torch", lambda: None)  # as without torch
    with pytest.raises(ValueError, match="backend='torch' needs torch installed"):
        BatchCPG(**kwargs, backend="torch")
    assert BatchCPG(**kwargs).backend == "numpy"


@pytest.mark.parametrize(
    "make",
    [
        lambda: CPG(4, R=1.5, omega=0.3, mu=0.5, a=0.2, dp=0.4, dt=0.5),
        lambda: BatchCPG(4, R=1.5, omega=0.3, mu=0.5, a=0.2, dp=0.4, dt=0.5, batch_size=3),
    ],
    ids=["CPG", "BatchCPG"],
)
def test_pickle_and_deepcopy_continue_identically(make):
    """Copies own their state: views into the internal buffer are rebuilt, not detached."""
    cpg = make()
    cpg.set_offset(0.7)
    for _ in range(70):  # past a phase wrap
        cpg.update()
    copies = [copy.deepcopy(cpg), pickle.loads(pickle.dumps(cpg))]
    for c in copies:
        assert type(c) is type(cpg)
    for _ in range(100):
        cpg.update()
        for c in copies:
            c.update()
            np.testing.assert_array_equal(c.output(), cpg.output())
    xs = cpg.rollout(3)
    for c in copies:
        np.testing.assert_array_equal(c.rollout(3), xs)
        np.testing.assert_array_equal(c.state, cpg.state)


def test_shapes_accepted():
    n = 3
    for R in (1.0, np.ones(n), np.ones((n, 1))):
        cpg = CPG(n, R=R, omega=0.1, mu=0.5, a=0.1, dp=np.zeros((n - 1, 1)))
        assert cpg.output().shape == (n, 1)
        assert cpg.R.shape == (n, 1)
        assert cpg.state.shape == (1, 5 * n)
        assert cpg.rollout(4).shape == (4, n)
    for R in (1.0, np.ones(n), np.ones((n, 1)), np.ones((7, n))):
        batch = BatchCPG(n, R=R, omega=0.1, mu=0.5, a=0.1, batch_size=7)
        assert batch.output().shape == (7, n) and batch.dp.shape == (7, n - 1)
        assert batch.R.shape == (7, n) and batch.state.shape == (7, 5 * n)
        assert batch.rollout(4).shape == (4, 7, n)


def test_single_channel_is_valid():
    cpg = CPG(1, R=2.0, omega=0.25, mu=0.5, a=0.1)
    for _ in range(10):
        cpg.update()
    np.testing.assert_allclose(cpg.output(), [[2.0 * math.sin(2.5)]], atol=1e-12)
    assert cpg.dp.shape == (0, 1)


def test_no_aliasing_of_caller_or_returned_arrays():
    R = np.ones((3, 1))
    off = np.zeros(3)
    cpg = CPG(3, R=R, omega=0.1, mu=0.5, a=0.1, dp=[0.1, 0.2], offset=off)
    R[:] = 5.0
    off[:] = 7.0
    np.testing.assert_array_equal(cpg.R, 1.0)
    np.testing.assert_array_equal(cpg.r, 1.0)  # state and target are separate arrays
    np.testing.assert_array_equal(cpg.offset, 0.0)
    cpg.set_amp(2.0)
    np.testing.assert_array_equal(cpg.r, 1.0)
    for name in ("phi", "r", "r_dot", "delta", "delta_dot", "R", "omega", "dp", "offset"):
        before = getattr(cpg, name).copy()
        getattr(cpg, name)[...] = 123.0
        np.testing.assert_array_equal(getattr(cpg, name), before)
    x = cpg.output()
    x[:] = 99.0
    assert np.all(cpg.output() != 99.0)


def test_start_at_targets_and_from_rest():
    cpg = CPG(3, R=2.0, omega=0.1, mu=0.5, a=0.1, offset=0.5, init_phi=[0.1, 0.2, 0.3])
    np.testing.assert_allclose(cpg.r, 2.0)
    np.testing.assert_allclose(cpg.delta, 0.5)
    np.testing.assert_allclose(cpg.phi.ravel(), [0.1, 0.2, 0.3])
    cpg.update()
    cpg.reset([0.0, 0.0, 0.0], at_rest=True)
    np.testing.assert_array_equal(cpg.r, 0.0)
    np.testing.assert_array_equal(cpg.delta, 0.0)
    np.testing.assert_array_equal(cpg.output(), 0.0)
    cpg.reset([1.0, 1.0, 1.0])
    np.testing.assert_allclose(cpg.r, 2.0)
    np.testing.assert_allclose(cpg.r_dot, 0.0, atol=1e-15)


def test_graph_coupling_locks_consistent_ring():
    pairs = [(0, 1), (1, 2), (2, 3), (3, 0)]
    trot = np.array([0.0, math.pi, 0.0, math.pi])
    dp = phase_shifts_for(trot, coupling=pairs)
    assert abs(dp.sum()) < 1e-12  # consistent: zero sum around the cycle
    rng = np.random.default_rng(4)
    cpg = CPG(
        4, R=1.0, omega=0.2, mu=0.5, a=0.1, dp=dp, init_phi=rng.uniform(0, 6, 4), coupling=pairs
    )
    for _ in range(1000):
        cpg.update()
    phi = cpg.phi.ravel()
    lags = np.array([phi[i] - phi[j] for i, j in pairs])
    np.testing.assert_allclose(lags, dp, atol=1e-8)


def test_inconsistent_ring_settles_to_the_projection():
    """Shifts that do not sum to zero around a cycle settle to their consistent part."""
    pairs = [(0, 1), (1, 2), (2, 0)]
    dp = np.array([1.0, 1.0, 1.0])  # sums to 3 around the cycle
    cpg = CPG(3, R=1.0, omega=0.2, mu=0.5, a=0.1, dp=dp, coupling=pairs)
    for _ in range(1000):
        cpg.update()
    phi = cpg.phi.ravel()
    lags = np.array([phi[i] - phi[j] for i, j in pairs])
    np.testing.assert_allclose(lags, dp - dp.mean(), atol=1e-8)


def test_long_runs_keep_phases_small_and_outputs_exact():
    cpg = CPG(2, R=1.0, omega=1.0, mu=0.5, a=0.1, dp=0.5)
    for _ in range(100_000):
        cpg.update()
    phi = cpg.phi.ravel()
    assert 0 <= phi[0] < 80  # unwrapped it would be 1e5
    np.testing.assert_allclose(phi[0] - phi[1], 0.5, atol=1e-9)
    np.testing.assert_allclose(cpg.output().ravel()[0], math.sin(100_000.0 + 0.25), atol=1e-8)


BAD = [
    (dict(R=np.ones((4, 1))), r"R must be .*\(5, 1\).*got shape \(4, 1\)"),
    (dict(R=-np.ones(5)), "R must be >= 0, got -1.0"),
    (dict(R=[1, 1, np.nan, 1, 1]), "R must be finite, got nan at index 2"),
    (dict(omega=[1, 1, np.inf, 1, 1]), "omega must be finite"),
    (dict(omega=np.ones((5, 2))), r"omega must be .*got shape \(5, 2\)"),
    (dict(mu=0.0), "mu must be > 0, got 0.0"),
    (dict(mu=np.ones(4)), r"mu must be a scalar, \(5,\) or \(5, 1\), got shape \(4,\)"),
    (dict(a=-0.1), "a must be > 0, got -0.1"),
    (dict(a=np.nan), "a must be finite"),
    (dict(dp=np.ones((5, 1))), r"dp must be .*\(4, 1\).*got shape \(5, 1\)"),
    (dict(init_phi=np.ones(6)), r"init_phi must be .*got shape \(6,\)"),
    (dict(offset=[[np.nan]] * 5), "offset must be finite"),
    (dict(dt=0.0), "dt must be a finite number > 0"),
    (dict(R="big"), "R must be a number or numeric array, got 'big'"),
    (dict(coupling=[(0, 5)]), r"coupling pair \(0, 5\) must join two different channels"),
    (dict(coupling="ring"), "coupling must be 'chain' or a list of"),
]


@pytest.mark.parametrize("kwargs, message", BAD)
def test_bad_constructor_input_raises(kwargs, message):
    with pytest.raises(ValueError, match=message):
        example_cpg(**kwargs)


@pytest.mark.parametrize("n", [0, -1, 2.5, True])
def test_bad_channel_count_raises(n):
    with pytest.raises(ValueError, match=f"n must be an integer >= 1, got {n!r}"):
        CPG(n, R=1.0, omega=0.1, mu=0.5, a=0.1)


def test_bad_setter_input_raises_and_keeps_state():
    cpg = example_cpg()
    state = cpg.state
    for call, message in [
        (lambda: cpg.set_amp(np.ones((4, 1))), "R must be"),
        (lambda: cpg.set_amp(-1.0), "R must be >= 0"),
        (lambda: cpg.set_freq([np.nan] * 5), "omega must be finite"),
        (lambda: cpg.set_phase_shift(np.ones(5)), r"dp must be .*got shape \(5,\)"),
        (lambda: cpg.set_offset(np.ones((2, 5))), "offset must be"),
        (lambda: cpg.reset(np.ones(3)), "init_phi must be"),
        (lambda: cpg.rollout(0), "steps must be an integer >= 1"),
        (lambda: cpg.set_inputs(np.ones(3)), r"u must have shape \(19,\)"),
    ]:
        with pytest.raises(ValueError, match=message):
            call()
    np.testing.assert_array_equal(cpg.state, state)
    np.testing.assert_array_equal(cpg.R, 1.0)


def test_batch_shape_errors_name_the_batch():
    with pytest.raises(ValueError, match=r"\(3, 4\), got shape \(2, 4\)"):
        BatchCPG(4, R=np.ones((2, 4)), omega=0.1, mu=0.5, a=0.1, batch_size=3)
    for bad in (0, -2, 2.0, True, None):
        with pytest.raises(ValueError, match=f"batch_size must be an integer >= 1, got {bad!r}"):
            BatchCPG(4, R=1.0, omega=0.1, mu=0.5, a=0.1, batch_size=bad)
    with pytest.raises(TypeError, match="batch_size"):
        BatchCPG(4, R=1.0, omega=0.1, mu=0.5, a=0.1)
    with pytest.raises(TypeError, match="batch_size"):
        CPG(4, R=1.0, omega=0.1, mu=0.5, a=0.1, batch_size=3)


def test_bad_batch_setter_input_raises_and_keeps_state():
    batch = BatchCPG(4, R=1.0, omega=0.1, mu=0.5, a=0.1, dp=0.2, batch_size=3)
    state = batch.state
    for call, message in [
        (lambda: batch.set_amp(np.ones((4, 3))), r"R must be .* or \(3, 4\), got shape \(4, 3\)"),
        (lambda: batch.set_amp(-np.ones((3, 4))), "R must be >= 0, got -1.0"),
        (lambda: batch.set_phase_shift(np.ones((3, 4))), r"dp must be .*got shape \(3, 4\)"),
        (lambda: batch.set_offset([[np.nan] * 4] * 3), r"offset must be finite.*\(0, 0\)"),
        (lambda: batch.reset(np.ones((2, 4))), "init_phi must be"),
        (lambda: batch.rollout(True), "steps must be an integer >= 1, got True"),
        (lambda: batch.set_inputs(np.ones((2, 15))), r"u must have shape \(15,\) or \(3, 15\)"),
    ]:
        with pytest.raises(ValueError, match=message):
            call()
    np.testing.assert_array_equal(batch.state, state)
    np.testing.assert_array_equal(batch.R, 1.0)


@pytest.mark.slow  # a fresh interpreter importing torch: seconds
def test_torch_is_imported_by_batches_only():
    """The single CPG and the module are pure NumPy; only a batch reaches for torch."""
    script = (
        "import sys, pickle\n"
        "import cpg_env.cpg as c\n"
        "cpg = c.CPG(3, R=1.0, omega=0.1, mu=0.5, a=0.1)\n"
        "cpg.update(); cpg.output(); cpg.rollout(5); pickle.loads(pickle.dumps(cpg))\n"
        "assert 'torch' not in sys.modules, 'the single CPG imported torch'\n"
        "batch = c.BatchCPG(3, R=1.0, omega=0.1, mu=0.5, a=0.1, batch_size=2)\n"
        "print(batch.backend)\n"
    )
    root = Path(__file__).resolve().parents[2]
    done = subprocess.run(
        [sys.executable, "-c", script], cwd=root, capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stderr
    try:
        import torch  # noqa: F401
    except ImportError:
        assert done.stdout.strip() == "numpy"
    else:
        assert done.stdout.strip() == "torch"


def test_readme_cpg_example_runs():
    """The README's CPG example is executed here, so it cannot drift from the code."""
    text = README.read_text()
    section = text[text.index("## The CPG") :]
    code = section[section.index("```python\n") + 10 :]
    code = code[: code.index("```")]
    namespace: dict = {}
    exec(compile(code, str(README), "exec"), namespace)
    assert namespace["x"].shape == (5, 1)
    assert namespace["xs"].shape == (10, 5)
    assert namespace["batch"].output().shape == (64, 5)
    phi = namespace["cpg"].phi.ravel()
    np.testing.assert_allclose(phi[:-1] - phi[1:], math.pi / 5, atol=1e-6)


@pytest.mark.parametrize("module", ["cpg_env.cpg", "cpg_env"])
def test_import_loads_no_mujoco(module):
    """The CPG maths and the registration are light: MuJoCo loads when an env is made."""
    code = f"import sys, {module}; assert 'mujoco' not in sys.modules, sorted(sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr[-2000:]


def test_reset_at_rest_can_start_the_offsets_at_a_given_pose():
    """With ``rest_offset`` the offsets start there (amplitudes at zero) and then follow the
    critically damped approach to their targets, ``delta'' = b (b/4 (c - delta) - delta')``:
    ``delta(t) = c + (d0 - c)(1 + b t / 2) e^(-b t / 2)``, the closed form written here."""
    b, dt, rest, target = 4.0, 0.01, np.array([1.0, -1.8]), np.array([0.5, -1.2])
    cpg = CPG(2, R=0.3, omega=2.0, mu=1.0, a=5.0, b=b, dt=dt, offset=target)
    cpg.reset([0.0, 1.0], at_rest=True, rest_offset=rest)
    np.testing.assert_array_equal(cpg.delta[:, 0], rest)
    np.testing.assert_array_equal(cpg.r[:, 0], 0.0)
    np.testing.assert_allclose(cpg.output()[:, 0], rest, rtol=0, atol=1e-15)  # r = 0
    for k in range(1, 30):
        cpg.update()
        t = k * dt
        closed = target + (rest - target) * (1 + b * t / 2) * np.exp(-b * t / 2)
        np.testing.assert_allclose(cpg.delta[:, 0], closed, rtol=0, atol=1e-12)
    cpg.reset(at_rest=True)  # without it: zero, as before
    np.testing.assert_array_equal(cpg.delta[:, 0], 0.0)
    batch = BatchCPG(2, R=0.3, omega=2.0, mu=1.0, a=5.0, b=b, dt=dt, offset=target, batch_size=3)
    batch.reset(0.0, at_rest=True)
    batch.reset(0.0, at_rest=True, rows=[1], rest_offset=rest)
    np.testing.assert_array_equal(batch.state[1, 4:6], rest)  # [phi | r | delta | ...]
    np.testing.assert_array_equal(batch.state[[0, 2], 4:6], 0.0)
    with pytest.raises(ValueError, match=r"rest_offset must be .*got shape \(3,\)"):
        cpg.reset(at_rest=True, rest_offset=[0.0, 1.0, 2.0])
    with pytest.raises(ValueError, match="rest_offset"):
        cpg.reset(at_rest=True, rest_offset=[0.0, np.nan])


def test_wrap_offsets_moves_angle_offsets_by_whole_turns_and_nothing_else():
    """``wrap_offsets`` brings each offset state into [-pi, pi) with its target, by whole
    turns: the offsets then follow the same closed-form approach, 2 pi k apart, at the same
    rates, against an unwrapped copy; a batch row equals the single network as it did."""
    b, dt, start, target = 6.0, 0.01, np.array([3.0, -3.0, 0.2]), np.array([3.5, -4.0, 0.1])
    kwargs = dict(R=0.3, omega=2.0, mu=1.0, a=5.0, b=b, dt=dt)
    cpg = CPG(3, offset=target, **kwargs)
    cpg.reset([0.0, 1.0, 2.0], at_rest=True, rest_offset=start)
    batch = BatchCPG(3, offset=target, batch_size=2, exact=True, **kwargs)
    batch.reset([0.0, 1.0, 2.0], at_rest=True, rest_offset=start)
    for _ in range(8):  # rollouts of 5 updates, as the foot-space envs step
        cpg.rollout_states(5)
        batch.rollout_states(5)
    before = copy.deepcopy(cpg)
    assert cpg.delta[0, 0] > np.pi and cpg.delta[1, 0] < -np.pi  # past the turn both ways
    cpg.wrap_offsets()
    batch.wrap_offsets()
    turns = np.array([1.0, -1.0, 0.0])
    np.testing.assert_allclose(cpg.delta[:, 0], before.delta[:, 0] - 2 * np.pi * turns, atol=1e-12)
    np.testing.assert_allclose(cpg.offset[:, 0], target - 2 * np.pi * turns, atol=1e-12)
    assert np.all((cpg.delta >= -np.pi) & (cpg.delta < np.pi))
    np.testing.assert_allclose(cpg.delta_dot, before.delta_dot, rtol=0, atol=1e-9)
    for k in range(5, 60, 5):
        cpg.rollout_states(5)
        before.rollout_states(5)
        batch.rollout_states(5)
        t = (40 + k) * dt
        closed = target + (start - target) * (1 + b * t / 2) * np.exp(-b * t / 2)
        np.testing.assert_allclose(before.delta[:, 0], closed, rtol=0, atol=1e-12)
        np.testing.assert_allclose(cpg.delta[:, 0] + 2 * np.pi * turns, closed, atol=1e-12)
        np.testing.assert_allclose(cpg.delta_dot, before.delta_dot, rtol=0, atol=1e-9)
        # phases, amplitudes and offsets bit for bit, the rates to rounding (as unwrapped)
        np.testing.assert_array_equal(batch.state[0, :9], cpg.state[0, :9])
        np.testing.assert_allclose(batch.state[0, 9:], cpg.state[0, 9:], rtol=0, atol=1e-12)
    untouched = copy.deepcopy(cpg.state)
    cpg.wrap_offsets()  # all within [-pi, pi) already: nothing moves
    np.testing.assert_array_equal(cpg.state, untouched)
