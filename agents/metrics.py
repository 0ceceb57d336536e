"""Smoothness and energy numbers of one episode: pure functions, arrays in, a number out.

Force signals are ``(T, nu)`` arrays, one row per physics step, one column per actuator (the
``info["actuator_force"]`` rows of an episode stacked), in the raw action's unit.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "command_change",
    "command_jerk",
    "cost_of_transport",
    "max_command_jump",
    "saturated_fraction",
    "smoothness_sm",
    "smoothness_spectrum",
]


def _signal(forces: np.ndarray, min_length: int) -> np.ndarray:
    forces = np.asarray(forces, dtype=np.float64)
    if forces.ndim == 1:
        forces = forces[:, None]
    if forces.ndim != 2 or len(forces) < min_length:
        raise ValueError(
            f"forces must have shape (T, nu) with T >= {min_length}, got {forces.shape}"
        )
    return forces


def smoothness_spectrum(forces: np.ndarray, sample_rate: float) -> tuple[np.ndarray, np.ndarray]:
    """The terms of CAPS smoothness Sm by frequency: ``(f_i, 2 M_i f_i / (n f_s))``, averaged
    over actuators; their sum is :func:`smoothness_sm`.

    A signal's Sm split into frequency bands says what makes it rough: a gait puts its terms at
    the gait frequency and its first harmonics, while jumps and switching (a force held at its
    limits and flipped, as a bang-bang controller does) spread theirs up to the Nyquist
    frequency, where the weight ``f_i`` is largest. A square wave of frequency ``f`` has
    ``M_k = 4 A / (pi k)`` at its odd harmonics ``k f``, so every harmonic adds the same term and
    its Sm grows with the sample rate, about ``f_s / (pi f)`` times a sine's of the same
    amplitude.

    Example:
        >>> t = np.arange(400) / 100.0
        >>> f, terms = smoothness_spectrum(2.0 * np.sin(2 * np.pi * 5.0 * t), 100.0)
        >>> float(f[terms.argmax()]), round(float(terms.sum()), 6)
        (5.0, 0.001)
    """
    x = _signal(forces, 2)
    if not sample_rate > 0:
        raise ValueError(f"sample_rate must be > 0 Hz, got {sample_rate}")
    length = len(x)
    n = length // 2
    amplitudes = 2.0 * np.abs(np.fft.rfft(x, axis=0)[:n]) / length
    frequencies = np.arange(n) * sample_rate / length
    terms = 2.0 / (n * sample_rate) * frequencies[:, None] * amplitudes
    return frequencies, terms.mean(axis=1)


def smoothness_sm(forces: np.ndarray, sample_rate: float) -> float:
    """CAPS smoothness Sm of a force signal, averaged over actuators (lower is smoother).

    Mysore, Mabsout, Mancuso and Saenko (2021), "Regularizing Action Policies for Smooth
    Control with Reinforcement Learning", ICRA: ``Sm = 2 / (n f_s) * sum_i M_i f_i``.

    Here, for each actuator's signal ``x`` of ``N`` samples at ``f_s = sample_rate`` Hz, the
    spectrum is the one-sided DFT ``X = rfft(x)`` restricted to its first ``n = N // 2`` bins
    (frequencies ``f_i = i f_s / N``, ``i = 0 .. n - 1``, the Nyquist bin left out), and
    ``M_i = 2 |X_i| / N`` is the single-sided amplitude spectrum: a sine ``A sin(2 pi f t)``
    whose frequency is a bin's gives ``M = A`` in that bin and 0 elsewhere, so its
    ``Sm = 2 A f / (n f_s)``. The constant part (``f_0 = 0``) has weight 0, so an offset does
    not count. ``Sm`` has the unit of the signal; for a fixed spectrum shape it scales as
    ``1 / n``, so compare only signals of the same length and rate (whole episodes of the same
    robot).

    Args:
        forces: ``(T, nu)`` (or ``(T,)``) samples at ``sample_rate``, ``T >= 2``.
        sample_rate: ``f_s`` in Hz (the physics rate, ``1 / model.opt.timestep``).

    Example:
        >>> t = np.arange(400) / 100.0                     # 4 s at 100 Hz
        >>> round(smoothness_sm(2.0 * np.sin(2 * np.pi * 5.0 * t), 100.0), 6)
        0.001
    """
    return float(smoothness_spectrum(forces, sample_rate)[1].sum())


def command_change(forces: np.ndarray) -> float:
    """Mean |first difference| of the forces per physics step, over steps and actuators."""
    return float(np.abs(np.diff(_signal(forces, 2), axis=0)).mean())


def command_jerk(forces: np.ndarray) -> float:
    """Mean |second difference| of the forces per physics step, over steps and actuators.

    Zero for a force that changes at a steady rate, large at jumps: a unit step gives two
    second differences of size 1 (into the step and out of it).
    """
    return float(np.abs(np.diff(_signal(forces, 3), n=2, axis=0)).mean())


def max_command_jump(forces: np.ndarray) -> float:
    """The largest single-physics-step |change| of any actuator's force."""
    return float(np.abs(np.diff(_signal(forces, 2), axis=0)).max())


def cost_of_transport(
    forces: np.ndarray,
    velocities: np.ndarray,
    dt: float,
    mass: float,
    gravity: float,
    distance: float,
) -> float:
    """Dimensionless cost of transport ``sum_t sum_i |F_i v_i| dt / (m g d)``.

    Args:
        forces: ``(T, nu)`` actuator forces (``data.actuator_force``), one row per sample.
        velocities: ``(T, nu)`` actuator velocities (``data.actuator_velocity``, which is gear
            times joint velocity, so ``F v`` is the joint's mechanical power in W).
        dt: seconds each sample stands for (the physics timestep for samples at every step).
        mass: total mass in kg; gravity: ``|g|`` in m/s^2; distance: forward distance in m.

    Absolute power is summed, so braking (negative work) costs as much as driving, as for a
    motor without energy recovery. A robot that did not move forward (``distance <= 0``) has
    no finite cost per metre: the result is ``inf``.

    Example:
        >>> # 2 actuators at 3 N x 0.5 m/s for 10 samples of 0.5 s: 15 J; m g d = 2 * 10 * 1.5
        >>> cost_of_transport(np.full((10, 2), 3.0), np.full((10, 2), 0.5), 0.5, 2.0, 10.0, 1.5)
        0.5
    """
    forces = _signal(forces, 1)
    velocities = _signal(velocities, 1)
    if forces.shape != velocities.shape:
        raise ValueError(
            f"velocities must have the forces' shape {forces.shape}, got {velocities.shape}"
        )
    if not (dt > 0 and mass > 0 and gravity > 0):
        raise ValueError(f"dt, mass and gravity must be > 0, got {dt}, {mass}, {gravity}")
    if distance <= 0:
        return float("inf")
    energy = float(np.abs(forces * velocities).sum()) * dt
    return energy / (mass * gravity * distance)


def saturated_fraction(forces: np.ndarray, limits: np.ndarray | float, tol: float = 1e-3) -> float:
    """Share of samples, over steps and actuators, with the force at its limit.

    A force counts as at its limit when ``|F| >= (1 - tol) * limit``; ``limits`` is one number
    or one per actuator (``inf`` for an actuator without a limit, never counted). A policy that
    holds its torques at the limits (bang-bang) has a share near 1.

    Example:
        >>> saturated_fraction(np.array([[1.0, 0.2], [-1.0, 0.5], [0.3, 0.5]]), 1.0)
        0.3333333333333333
    """
    forces = _signal(forces, 1)
    limits = np.broadcast_to(np.asarray(limits, dtype=np.float64), forces.shape[1:])
    if not (np.all(limits > 0) and 0 <= tol < 1):
        raise ValueError(f"limits must be > 0 and tol in [0, 1), got {limits} and {tol}")
    return float((np.abs(forces) >= (1.0 - tol) * limits).mean())
