"""Plots of one evaluated episode: CPG outputs (or raw motor commands) and joint angles over
time, a quadruped's channels one panel per joint type; of a robot that follows a velocity
command, first its commanded against its achieved forward and lateral velocity and yaw rate.
Matplotlib is imported on first use."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from cpg_env.action_map import SERVO, actuator_kinds

__all__ = ["channel_groups", "plot_episode"]

ZOOM_S = 3.0  # seconds shown in the plots' zoomed panels: a few gait cycles
# A commanded robot's tracked velocities (agents.episodes.trunk_velocity), in order.
TRACKED = ("forward", "lateral", "yaw")
TRACKED_UNITS = ("velocity (m/s)", "velocity (m/s)", "rate (rad/s)")


def output_label(env: gym.Env) -> str:
    """What the top panels show, with its unit: a joint-space CPG's outputs, else MuJoCo's
    ``actuator_force`` (a raw motor's command; a servo's force, in N m at gear 1)."""
    try:
        mode = env.get_wrapper_attr("mode")
    except AttributeError:
        model = env.unwrapped.model  # type: ignore[attr-defined]
        if not np.any(actuator_kinds(model) == SERVO):
            return "motor command\n(action units)"
        unit = "N m" if np.all(model.actuator_gear[:, 0] == 1.0) else "actuator units"
        return f"servo force\n({unit})"
    return "CPG output (rad)" if mode == "position" else "CPG output\n(x half ctrlrange)"


LEG_WORDS = {"fr", "fl", "rr", "rl", "front", "back", "rear", "left", "right", "joint"}
MAX_TRACES = 6  # traces one panel can hold and stay readable


def channel_groups(names: list[str]) -> list[tuple[str, list[int]]]:
    """Channels split into panels of at most :data:`MAX_TRACES` traces: by joint type where
    the names say it (the Ant's ``hip_1 .. hip_4`` and ``ankle_1 .. ankle_4``, a Go1's
    ``FR_hip_joint`` ...), else in order. Returns ``(group name, channel indices)`` pairs.

    Example:
        >>> channel_groups(["hip_1", "ankle_1", "hip_2", "ankle_2"] * 2)[0]
        ('hip', [0, 2, 4, 6])
        >>> channel_groups(["bthigh", "bshin", "bfoot"])
        [('', [0, 1, 2])]
    """
    if len(names) <= MAX_TRACES:
        return [("", list(range(len(names))))]
    kinds: dict[str, list[int]] = {}
    for k, name in enumerate(names):
        words = [w for w in name.lower().split("_") if not w.isdigit() and w not in LEG_WORDS]
        kinds.setdefault("_".join(words) or name, []).append(k)
    if 1 < len(kinds) < len(names) and all(len(c) <= MAX_TRACES for c in kinds.values()):
        return list(kinds.items())
    chunks = range(0, len(names), MAX_TRACES)
    return [(f"{k + 1}-{min(k + MAX_TRACES, len(names))}", list(range(k, k + MAX_TRACES))[
        : len(names) - k]) for k in chunks]  # fmt: skip


GAIT_COLOURS = {"trot": 0, "pace": 1, "bound": 2, "walk": 3, "pronk": 4, "gallop": 5}


def draw_footfalls(axes: Any, trace: dict[str, Any], dt: float, zoom_start: float,
                   colours: list[str]) -> None:  # fmt: skip
    """A footfall (Hildebrand) diagram on a row of two axes: each leg's floor contacts as bars
    against time, coloured by the gait of the window they fall in (grey: standing or
    irregular)."""
    from matplotlib.patches import Patch

    contacts, legs = trace["contacts"], list(trace["feet"])
    windows = trace.get("gait_windows", [])

    def colour_at(t: float) -> str:
        for start, stop, name in windows:
            if start <= t < stop and name in GAIT_COLOURS:
                return colours[GAIT_COLOURS[name] % len(colours)]
        return "grey"

    for col, since in enumerate((0.0, zoom_start)):
        ax = axes[col]
        for leg in range(contacts.shape[1]):
            x = contacts[:, leg].astype(np.int8)
            edges = np.flatnonzero(np.diff(np.concatenate([[0], x, [0]])))
            for start, stop in zip(edges[::2], edges[1::2], strict=True):
                t0, t1 = start * dt, stop * dt
                if t1 >= since:
                    ax.broken_barh([(max(t0, since), t1 - max(t0, since))], (leg - 0.4, 0.8),
                                   color=colour_at(t0))  # fmt: skip
        ax.set_yticks(range(len(legs)), legs)
        ax.set_ylim(len(legs) - 0.5, -0.5)
        ax.grid(alpha=0.3, axis="x")
    axes[0].set_ylabel("footfalls\n(foot on the floor)", fontsize=10)
    seen = sorted({name for *_, name in windows}, key=lambda n: (n not in GAIT_COLOURS, n))
    handles = [Patch(color=colours[GAIT_COLOURS[n] % len(colours)] if n in GAIT_COLOURS
                     else "grey", label=n) for n in seen]  # fmt: skip
    if handles:
        axes[1].legend(handles=handles, fontsize=8, loc="center left", bbox_to_anchor=(1.02, 0.5),
                       title="gait (2 s windows)", title_fontsize=8)  # fmt: skip


def plot_episode(trace: dict[str, np.ndarray], env: gym.Env, path: Path, names: list[str]) -> None:
    """CPG outputs (or raw motor commands) and joint angles of one episode over time: the
    whole episode on the left, its last :data:`ZOOM_S` seconds on the right; a quadruped's
    channels one panel per joint type, legs told apart by colour. ``names``: the joint of
    each channel."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    robot: Any = env.unwrapped
    model = robot.model
    outputs = trace["targets"] if trace["targets"].size else trace["commands"]
    t_out = model.opt.timestep * np.arange(1, len(outputs) + 1)
    t_angle = robot.dt * np.arange(1, len(trace["angles"]) + 1)
    groups = channel_groups(names)
    rows = [(g, members, outputs, t_out, output_label(env)) for g, members in groups]
    rows += [(g, members, trace["angles"], t_angle, "joint angle (rad)") for g, members in groups]
    tracking = "command" in trace and len(trace["command"]) > 0
    if tracking:  # a commanded robot: commanded against achieved, on top
        achieved = trace["achieved"]
        rows = [(TRACKED[k], [k], achieved, t_angle, TRACKED_UNITS[k]) for k in range(3)] + rows
    footfall = "contacts" in trace and len(trace["contacts"]) > 0
    fig, axes = plt.subplots(
        len(rows) + footfall, 2, figsize=(12, 1.0 + 2.2 * (len(rows) + footfall)), dpi=100,
        sharex="col",
        sharey="row", gridspec_kw={"width_ratios": (3, 1)}, layout="constrained", squeeze=False,
    )  # fmt: skip
    zoom_start = max(t_angle[-1] - ZOOM_S, 0.0)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    first = 3 if tracking else 0  # the rows of the channels start here
    for row, (group, members, values, times, label) in enumerate(rows):
        for col, since in enumerate((0.0, zoom_start)):
            ax, shown = axes[row, col], times >= since
            if row < first:
                k = members[0]
                ax.plot(times[shown], trace["command"][shown, k], lw=1.5, color="black",
                        ls="--", label="commanded")  # fmt: skip
                ax.plot(times[shown], values[shown, k], lw=1, color=colours[0], label="achieved")
            else:
                for n, k in enumerate(members):
                    ax.plot(times[shown], values[shown, k], lw=1,
                            color=colours[n % len(colours)], label=names[k])  # fmt: skip
            ax.grid(alpha=0.3)
        title = f"{group}: {label}" if group else label
        axes[row, 0].set_ylabel(title, fontsize=10)
        if row == 0 and tracking:
            axes[row, 1].legend(fontsize=8, loc="center left", bbox_to_anchor=(1.02, 0.5))
        elif row >= first and (group or row in (first, first + len(groups))):
            axes[row, 1].legend(fontsize=8, loc="center left", bbox_to_anchor=(1.02, 0.5),
                                title="joint", title_fontsize=8)  # fmt: skip
    if footfall:
        draw_footfalls(axes[-1], trace, robot.dt, zoom_start, colours)
    for col in range(2):
        axes[-1, col].set_xlabel("time (s)", fontsize=10)
    spec = env.spec.id if env.spec else "episode"
    axes[0, 0].set_title(f"{spec}: whole episode ({t_angle[-1]:.1f} s)", fontsize=11)
    axes[0, 1].set_title(f"last {t_angle[-1] - zoom_start:.1f} s", fontsize=11)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
