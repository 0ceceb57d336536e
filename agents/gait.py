"""Gait analysis of a legged robot's episode from its feet's floor contacts: per leg the duty
factor, stride frequency, stride length and phase lag to a reference leg, and the gait these
make (trot, pace, bound, pronk, walk, gallop, or irregular; standing when no leg steps).

Definitions (Hildebrand's, for contacts sampled at every env step, cleaned first: breaks of
a contact shorter than 0.1 s are closed, then contacts shorter than 0.06 s dropped):

- a **touchdown** is a step whose contact follows one without; a **stride** of a leg runs from
  one touchdown to the next;
- **stride frequency** (Hz): a leg's strides per second between its first and last touchdown;
- **duty factor**: the share of that time the foot is on the floor;
- **stride length** (m): the trunk's mean planar speed over the episode over the leg's
  stride frequency;
- **phase lag** (cycles, in ``[0, 1)``): the circular mean, over a leg's touchdowns, of the
  time since the reference leg's last touchdown over the reference leg's median stride
  period. The reference leg is the first one (the Go1's FR, the Ant's front left).

The gait is read from the lags of the legs named by their place on the body at the reset
pose (front or hind, left or right). With ``t = LAG_TOLERANCE`` (0.125 cycles, 45 degrees),
two legs are "together" when their lag differs by less than ``t`` from 0 and "opposite" when
by less than ``t`` from 0.5, and, checked in this order:

- **pronk**: all four together;
- **trot**: each diagonal pair together, the two pairs opposite;
- **pace**: each same-side pair together, the sides opposite;
- **bound**: the front pair together, the hind pair together, front and hind opposite;
- **walk**: the front pair opposite, the hind pair opposite, and each side's fore and hind
  legs a quarter cycle apart (within ``t``): four beats;
- **gallop**: the front pair apart by more than ``t`` and less than ``0.5 - t``, the hind pair
  too, and front and hind more than ``t`` apart;
- **irregular**: any other, or a leg whose strides differ from the reference leg's frequency
  by more than 20 %.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

__all__ = [
    "GAIT_NAMES",
    "LAG_TOLERANCE",
    "Feet",
    "analyse",
    "classify",
    "contacts_of",
    "feet_of",
]

LAG_TOLERANCE = 0.125  # cycles
MIN_GAP_S = 0.1  # s: shorter breaks of a contact are closed (a bouncing foot)
MIN_CONTACT_S = 0.06  # s: shorter contacts are dropped (a foot brushing the floor)
FREQUENCY_TOLERANCE = 0.2  # relative, of each leg's stride frequency to the reference leg's
GAIT_NAMES = ("standing", "pronk", "trot", "pace", "bound", "walk", "gallop", "irregular")


@dataclass(frozen=True)
class Feet:
    """A robot's feet: their geoms, names and places on the body, and the floor's geom."""

    geoms: NDArray[np.intp]
    names: tuple[str, ...]
    front: NDArray[np.bool_]
    left: NDArray[np.bool_]
    floor: int


def feet_of(robot: Any) -> Feet | None:
    """The feet a robot's env declares (``foot_geoms``, in leg order), placed front or hind and
    left or right by their position in the trunk's frame at the model's reference pose
    (``qpos0``, or the ``home`` keyframe); None for a robot without feet or without four."""
    names = tuple(getattr(robot, "foot_geoms", ()))
    model = robot.model
    if len(names) != 4:
        return None
    data = mujoco.MjData(model)
    if model.nkey and any(model.key(k).name == "home" for k in range(model.nkey)):
        mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_kinematics(model, data)
    geoms = np.array([model.geom(name).id for name in names])
    trunk = 1  # every robot's first body is its trunk
    rel = (data.geom_xpos[geoms] - data.xpos[trunk]) @ data.xmat[trunk].reshape(3, 3)
    return Feet(geoms, names, rel[:, 0] > 0.0, rel[:, 1] > 0.0, model.geom("floor").id)


def contacts_of(data: mujoco.MjData, feet: Feet) -> NDArray[np.bool_]:
    """Which feet touch the floor now, ``(4,)``."""
    touching = np.zeros(len(feet.geoms), dtype=bool)
    if data.ncon == 0:
        return touching
    g1, g2 = data.contact.geom1[: data.ncon], data.contact.geom2[: data.ncon]
    other = np.concatenate([g2[g1 == feet.floor], g1[g2 == feet.floor]])
    return np.isin(feet.geoms, other)


def _runs(x: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """``(start, stop)`` of each run of True."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], x.astype(np.int8), [0]])))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


def clean(contacts: NDArray[np.bool_], dt: float) -> NDArray[np.bool_]:
    """Contacts ``(steps, legs)`` with breaks shorter than :data:`MIN_GAP_S` closed, then
    contacts shorter than :data:`MIN_CONTACT_S` dropped (breaks at the ends are kept).

    Example:
        >>> x = np.array([1, 1, 0, 1, 1, 0, 0, 0, 1, 0, 0, 0], bool)[:, None]
        >>> clean(x, 0.05)[:, 0].astype(int).tolist()
        [1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0]
    """
    out = np.array(contacts, dtype=bool, copy=True)
    gap, short = MIN_GAP_S / dt, MIN_CONTACT_S / dt
    for leg in range(out.shape[1]):
        x = out[:, leg]
        for start, stop in _runs(~x):
            if 0 < start and stop < len(x) and stop - start < gap:
                x[start:stop] = True
        for start, stop in _runs(x):
            if stop - start < short:
                x[start:stop] = False
    return out


def _touchdowns(contact: NDArray[np.bool_]) -> NDArray[np.intp]:
    return np.flatnonzero(contact[1:] & ~contact[:-1]) + 1


def analyse(contacts: NDArray[np.bool_], dt: float, speed: float, feet: Feet) -> dict[str, Any]:
    """The gait of contacts ``(steps, 4)`` sampled every ``dt`` s, the trunk moving at ``speed``
    m/s on average: per leg (lists in leg order) ``duty_factor``, ``stride_frequency`` (Hz),
    ``stride_length`` (m), ``phase_lag`` (cycles), and ``gait``. Legs with fewer than two
    touchdowns get ``nan``; with none stepping, the gait is ``"standing"``."""
    contacts = clean(contacts, dt)
    n = contacts.shape[1]
    duty, freq, lag = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
    downs = [_touchdowns(contacts[:, i]) for i in range(n)]
    for i, d in enumerate(downs):
        if len(d) >= 2:
            freq[i] = (len(d) - 1) / ((d[-1] - d[0]) * dt)
            duty[i] = contacts[d[0] : d[-1], i].mean()
    ref = downs[0]
    if len(ref) >= 2:
        period = float(np.median(np.diff(ref)))
        for i, d in enumerate(downs):
            after = d[d >= ref[0]]
            if len(after) == 0:
                continue
            last = ref[np.searchsorted(ref, after, side="right") - 1]
            angle = 2 * np.pi * (after - last) / period
            lag[i] = (np.angle(np.exp(1j * angle).mean()) / (2 * np.pi)) % 1.0
    length = speed / freq
    return {
        "gait": classify(lag, freq, feet),
        "legs": list(feet.names),
        "duty_factor": duty.tolist(),
        "stride_frequency": freq.tolist(),
        "stride_length": length.tolist(),
        "phase_lag": lag.tolist(),
    }


WINDOW_S = 2.0  # s: the footfall diagram's gait labels are of windows this long


def windows(contacts: NDArray[np.bool_], dt: float, feet: Feet) -> list[tuple[float, float, str]]:
    """The gait of each :data:`WINDOW_S` window of an episode's contacts: ``(start s, stop s,
    name)`` (a last window shorter than half of it joins the one before)."""
    size = max(int(round(WINDOW_S / dt)), 1)
    starts = list(range(0, len(contacts), size))
    if len(starts) > 1 and len(contacts) - starts[-1] < size // 2:
        starts.pop()
    out = []
    for k, start in enumerate(starts):
        stop = starts[k + 1] if k + 1 < len(starts) else len(contacts)
        name = analyse(contacts[start:stop], dt, 0.0, feet)["gait"]
        out.append((start * dt, stop * dt, name))
    return out


def _apart(a: float, b: float) -> float:
    """Circular distance of two lags, cycles, in ``[0, 0.5]``."""
    d = abs(a - b) % 1.0
    return min(d, 1.0 - d)


def classify(lag: NDArray[np.float64], freq: NDArray[np.float64], feet: Feet) -> str:
    """The gait of the legs' lags and stride frequencies (rules in the module's docstring).

    Example:
        >>> feet = Feet(np.arange(4), ("FR", "FL", "RR", "RL"), np.array([1, 1, 0, 0], bool),
        ...             np.array([0, 1, 0, 1], bool), 0)
        >>> f = np.full(4, 3.0)
        >>> classify(np.array([0.0, 0.5, 0.5, 0.0]), f, feet)
        'trot'
        >>> classify(np.array([0.0, 0.5, 0.0, 0.5]), f, feet), classify(np.zeros(4), f, feet)
        ('pace', 'pronk')
        >>> classify(np.array([0.0, 0.5, 0.75, 0.25]), f, feet)
        'walk'
    """
    if np.all(np.isnan(freq)):
        return "standing"
    if np.any(np.isnan(lag)) or np.any(np.isnan(freq)):
        return "irregular"
    if np.any(np.abs(freq / freq[0] - 1.0) > FREQUENCY_TOLERANCE):
        return "irregular"
    places = list(zip(feet.front.tolist(), feet.left.tolist(), strict=True))
    if len(set(places)) != 4:
        return "irregular"
    where = {place: i for i, place in enumerate(places)}
    fl, fr, hl, hr = (float(lag[where[k]]) for k in ((1, 1), (1, 0), (0, 1), (0, 0)))
    return _pattern(fl, fr, hl, hr)


def _pattern(fl: float, fr: float, hl: float, hr: float) -> str:
    """The gait of the front-left, front-right, hind-left and hind-right legs' lags."""
    t = LAG_TOLERANCE
    # the pairs: front (F), hind (H), left side (L), right side (R), the two diagonals (D, E)
    near = {"F": _apart(fl, fr), "H": _apart(hl, hr), "L": _apart(fl, hl), "R": _apart(fr, hr),
            "D": _apart(fl, hr), "E": _apart(fr, hl)}  # fmt: skip
    together = {k for k, d in near.items() if d < t}
    opposite = {k for k, d in near.items() if d > 0.5 - t}
    # (gait, pairs together, pairs opposite), checked in order
    rules = (("pronk", "FHLR", ""), ("trot", "DE", "F"), ("pace", "LR", "F"), ("bound", "FH", "L"))
    for name, joined, split in rules:
        if set(joined) <= together and set(split) <= opposite:
            return name
    quarter = {k for k, d in near.items() if abs(d - 0.25) < t}
    if {"F", "H"} <= opposite and {"L", "R"} <= quarter:
        return "walk"
    if t < near["F"] < 0.5 - t and t < near["H"] < 0.5 - t and near["L"] > t:
        return "gallop"
    return "irregular"
