"""The gait as a command, on trained Go1 policies: does a policy trained with random gait
switches follow each gait and the velocity command, and how smooth is its switch against
swapping per-gait policies and against an instantaneous phase reset?

    python -m benchmarks.gait_command --gaits-run RUN \\
        --twins trot=RUN walk=RUN bound=RUN [--out docs] [--seconds 4] [--seed 0]

``--gaits-run``: a run of ``configs/go1_gaits_cpg.yaml`` (the foot-space CPG around the
command prior, its gait part of the command). ``--twins``: runs of the joint-target twin around
the prior (``configs/go1_prior_raw.yaml``), one per gait, trained in that gait alone.

**Per gait** (every gait of the gaits run): 9 commands held for 10 s each (standing, forward
0.4, 0.8 and 1.2 m/s, backward 0.4, left and right 0.4, turning at +-0.6 rad/s), the gait held
too.
Reported: planar and yaw-rate errors, falls, the share of moving episodes whose footfalls
(:mod:`agents.gait`, the last 6 s) are classified as the commanded gait, and at the forward
commands the speed walked and the cost of transport (agents.evaluate's: the actuators'
absolute mechanical work over the weight times the path walked). The per-gait twins run
the same commands in their own gait.

**Switches**: 0.4 m/s forward, the gait switching every ``--seconds`` through the gaits and
back to the first (trot, walk, bound, trot). Three ways:

* **coupled**: the gaits policy; the gait command switches (the CPG's target phase shifts move
  to the new pattern, the coupling carries the legs there);
* **reset**: the same, and the CPG's phases jump to the new pattern at once;
* **swap**: the twin env (the prior's own CPG switches coupled) and its policy swapped for that
  gait's twin at the switch, as a controller holding one policy per gait would.

From the servo targets of every physics step (2 ms): the peak target rate ``max |dq/dt|``
(rad/s) and peak jerk ``max |d3q/dt3|`` (rad/s^3) in the second after each switch against the
second before it, the worst switch kept (``per_switch``: each switch's rate and jerk before
and after); falls; the planar error over the sequence; the gait
classified in the last 2 s before each switch. Writes ``gait_command.json`` and
``gait_command.png`` (the front-right and rear-right thighs' targets around the first switch)
into ``--out``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

import cpg_env  # noqa: F401  registers the ids
from agents import gait as gait_analysis
from agents import metrics
from agents.episodes import trunk_velocity
from agents.errors import ConfigError
from cpg_env.contract import layer_of
from cpg_env.cpg import phases_for_shifts
from cpg_env.foot_space import LEG_COUPLING

COMMANDS = {
    "stand": (0.0, 0.0, 0.0),
    "forward 0.4": (0.4, 0.0, 0.0),
    "forward 0.8": (0.8, 0.0, 0.0),
    "forward 1.2": (1.2, 0.0, 0.0),
    "backward 0.4": (-0.4, 0.0, 0.0),
    "left 0.4": (0.0, 0.4, 0.0),
    "right 0.4": (0.0, -0.4, 0.0),
    "turn +0.6": (0.0, 0.0, 0.6),
    "turn -0.6": (0.0, 0.0, -0.6),
}
SPEEDS = (0.2, 0.4, 0.8, 1.2, 1.5)  # m/s forward, of the learned-phases check
FORWARD = ("forward 0.4", "forward 0.8", "forward 1.2")  # the cost of transport's speeds
EPISODE_S = 10.0
CLASSIFY_S = 6.0  # the last seconds of a held episode whose footfalls are classified
SWITCH_COMMAND = (0.4, 0.0, 0.0)
WAYS = ("coupled", "reset", "swap")


def _agent(run_dir: Path) -> Any:
    from agents.backends import load_agent

    if not run_dir.is_dir():
        raise ConfigError(f"run directory not found: {run_dir}")
    return load_agent(run_dir)


def _env(agent: Any, steps: int) -> gym.Env:
    kwargs = {**agent.env_kwargs, "command_schedule": "episode"}
    return gym.make(agent.env_id, max_episode_steps=steps, **kwargs)


class Episode:
    """One episode, stepped by hand: servo targets, contacts and tracking errors recorded."""

    def __init__(self, env: gym.Env, seed: int, command: Any, gait: str | None) -> None:
        self.env, self.layer = env, layer_of(env)
        self.robot: Any = env.unwrapped  # a MujocoEnv
        self.schedule = self.layer.gait_schedule
        options: dict[str, Any] = {"command": command}
        if self.schedule is not None and gait is not None:
            options["gait"] = gait
        self.obs, _ = env.reset(seed=seed, options=options)
        if self.schedule is None and gait is not None:
            self.layer.set_gait(gait)
        self.feet = gait_analysis.feet_of(self.robot)
        self.targets: list[np.ndarray] = []
        self.contacts: list[np.ndarray] = []
        self.planar: list[float] = []
        self.yaw: list[float] = []
        self.speed: list[float] = []
        self.forces: list[np.ndarray] = []
        self.velocities: list[np.ndarray] = []
        self.path = 0.0
        self.fell = False

    def switch(self, gait: str, how: str) -> None:
        self.layer.set_gait(gait)
        if self.schedule is not None:
            self.obs = np.array(self.obs)
            self.obs[-len(self.schedule.gaits) :] = self.schedule.one_hot()[0]
        if how == "reset":  # the phases jump to the new lags; the first leg keeps its phase
            cpg = self.layer.cpg
            arrays = cpg.state_arrays()
            phi = arrays["zu"][: cpg.n, 0]
            target = self.layer.u0[cpg.input_slices["dp"]]
            arrays["zu"][: cpg.n, 0] = phases_for_shifts(
                target, [list(p) for p in LEG_COUPLING], phi[0]
            )
            cpg.load_state_arrays(arrays)

    def step(self, agent: Any) -> bool:
        before = self.robot.data.qpos[:2].copy()
        self.obs, _, terminated, truncated, info = self.env.step(agent.act(self.obs, True))
        self.path += float(np.linalg.norm(self.robot.data.qpos[:2] - before))
        self.forces.append(info["actuator_force"])
        self.velocities.append(info["actuator_velocity"])
        self.targets.append(self.layer.servo_targets)
        assert self.feet is not None
        self.contacts.append(gait_analysis.contacts_of(self.robot.data, self.feet))
        self.planar.append(float(info["tracking_error_lin_vel"]))
        self.yaw.append(float(info["tracking_error_ang_vel"]))
        self.speed.append(float(np.linalg.norm(trunk_velocity(self.robot.data)[:2])))
        self.fell |= bool(terminated)
        return bool(terminated or truncated)

    def cost_of_transport(self) -> float:
        """Over the path walked in the plane, whichever way (agents.evaluate's definition)."""
        model = self.robot.model
        return metrics.cost_of_transport(
            np.concatenate(self.forces), np.concatenate(self.velocities),
            dt=float(model.opt.timestep), mass=mujoco.mj_getTotalmass(model),
            gravity=float(np.linalg.norm(model.opt.gravity)), distance=self.path,
        )  # fmt: skip

    def analysis(self, start: int, stop: int) -> dict[str, Any]:
        """:func:`agents.gait.analyse` of the steps ``start:stop``."""
        assert self.feet is not None
        contacts = np.array(self.contacts[start:stop])
        speed = float(np.mean(self.speed[start:stop]))
        return gait_analysis.analyse(contacts, self.robot.dt, speed, self.feet)

    def gait_of(self, start: int, stop: int) -> str:
        if stop - start < 10:
            return "none"
        return str(self.analysis(start, stop)["gait"])


def held(agent: Any, gait: str, seed: int) -> dict[str, Any]:
    """The commands of :data:`COMMANDS`, each held with ``gait`` for :data:`EPISODE_S`."""
    rows: list[dict[str, Any]] = []
    for k, (label, command) in enumerate(COMMANDS.items()):
        env = _env(agent, round(EPISODE_S / 0.02))
        ep = Episode(env, seed + k, command, gait)
        while not ep.step(agent):
            pass
        steps = len(ep.planar)
        start = max(0, steps - round(CLASSIFY_S / ep.robot.dt))
        rows.append({
            "command": label, "planar": float(np.mean(ep.planar)),
            "yaw": float(np.mean(ep.yaw)), "fell": ep.fell,
            "speed": float(np.mean(ep.speed)), "cost_of_transport": ep.cost_of_transport(),
            "classified": ep.gait_of(start, steps),
        })  # fmt: skip
        env.close()
    moving = [r for r in rows if r["command"] != "stand"]
    return {
        "gait": gait,
        "planar": float(np.mean([r["planar"] for r in rows])),
        "yaw": float(np.mean([r["yaw"] for r in rows])),
        "falls": sum(r["fell"] for r in rows),
        "agreement": float(np.mean([r["classified"] == gait for r in moving])),
        "rows": rows,
    }


def by_speed(agent: Any, seed: int) -> list[dict[str, Any]]:
    """A policy that picks its own phase shifts (``gait=None``) at the forward speeds of
    :data:`SPEEDS`, each held for :data:`EPISODE_S`: the gait its footfalls make (the last
    :data:`CLASSIFY_S`), duty factors, stride frequencies, speed and cost of transport."""
    rows = []
    for k, speed in enumerate(SPEEDS):
        env = _env(agent, round(EPISODE_S / 0.02))
        ep = Episode(env, seed + k, (speed, 0.0, 0.0), None)
        while not ep.step(agent):
            pass
        steps = len(ep.planar)
        start = max(0, steps - round(CLASSIFY_S / ep.robot.dt))
        found = ep.analysis(start, steps)
        rows.append({
            "command": speed, "speed": float(np.mean(ep.speed)), "fell": ep.fell,
            "planar": float(np.mean(ep.planar)), "gait": found["gait"],
            "duty_factor": found["duty_factor"], "stride_frequency": found["stride_frequency"],
            "phase_lag": found["phase_lag"], "cost_of_transport": ep.cost_of_transport(),
        })  # fmt: skip
        env.close()
    return rows


def switches(agents: dict[str, Any], order: list[str], how: str, seconds: float, seed: int
             ) -> dict[str, Any]:  # fmt: skip
    """The switch sequence ``order`` (a gait every ``seconds``) played ``how``."""
    per = round(seconds / 0.02)
    first = agents[order[0]]
    env = _env(first, per * len(order) + 1)
    ep = Episode(env, seed, SWITCH_COMMAND, order[0])
    physics_dt = float(ep.robot.model.opt.timestep)
    frame_skip = round(ep.robot.dt / physics_dt)
    agent, classified = first, []
    for k, gait in enumerate(order):
        if k > 0:
            classified.append(ep.gait_of(len(ep.planar) - round(2.0 / ep.robot.dt),
                                         len(ep.planar)))  # fmt: skip
            ep.switch(gait, "coupled" if how == "swap" else how)
            agent = agents[gait]
        for _ in range(per):
            if ep.step(agent):
                break
        if ep.fell:
            break
    classified.append(ep.gait_of(len(ep.planar) - round(2.0 / ep.robot.dt), len(ep.planar)))
    q = np.concatenate(ep.targets)[:, ep.layer.servos]
    window = round(1.0 / physics_dt)

    def peaks(part: np.ndarray) -> tuple[float, float]:
        rate = np.abs(np.diff(part, axis=0)).max() / physics_dt
        jerk = np.abs(np.diff(part, n=3, axis=0)).max() / physics_dt**3
        return float(rate), float(jerk)

    before, after = [], []
    for k in range(1, len(order)):
        cut = k * per * frame_skip
        if cut + window > len(q):
            break
        before.append(peaks(q[cut - window : cut]))
        after.append(peaks(q[cut - 3 : cut + window]))
    cut = per * frame_skip
    env.close()
    return {
        "how": how, "order": order, "fell": ep.fell,
        "planar": float(np.mean(ep.planar)), "classified": classified,
        "rate_before": max((b[0] for b in before), default=float("nan")),
        "rate_after": max((a[0] for a in after), default=float("nan")),
        "jerk_before": max((b[1] for b in before), default=float("nan")),
        "jerk_after": max((a[1] for a in after), default=float("nan")),
        "per_switch": [[*b, *a] for b, a in zip(before, after, strict=True)],
        "trace": q[cut - window // 2 : cut + window][:, [1, 7]].round(4).tolist(),  # FR, RR thighs
    }  # fmt: skip


def tables(result: dict[str, Any]) -> str:
    lines = [
        "| policy | gait | planar error (m/s) | yaw error (rad/s) | falls | footfalls classified "
        "as the gait |",
        "| --- | --- | ---: | ---: | ---: | ---: |",
    ]
    for who in ("gaits", "twins"):
        name = "gait command (one CPG policy)" if who == "gaits" else "per-gait twin"
        for r in result[who]:
            lines.append(
                f"| {name} | {r['gait']} | {r['planar']:.3f} | {r['yaw']:.3f} | "
                f"{r['falls']} of {len(r['rows'])} | {r['agreement']:.0%} |"
            )
    lines += ["", "| policy | gait | " + " | ".join(f"{c}: speed (m/s), CoT" for c in FORWARD)
              + " |", "| --- | --- |" + " ---: |" * len(FORWARD)]  # fmt: skip
    for who in ("gaits", "twins"):
        name = "gait command (one CPG policy)" if who == "gaits" else "per-gait twin"
        for r in result[who]:
            rows = {row["command"]: row for row in r["rows"]}
            cells = [f"{rows[c]['speed']:.2f}, {rows[c]['cost_of_transport']:.2f}"
                     + (" (fell)" if rows[c]["fell"] else "") for c in FORWARD]  # fmt: skip
            lines.append(f"| {name} | {r['gait']} | " + " | ".join(cells) + " |")
    if result.get("learned"):
        lines += ["", "| commanded (m/s) | walked (m/s) | gait | duty factor (mean) | stride "
                  "frequency (Hz, mean) | lags FL, RR, RL (cycles) | CoT | fell |",
                  "| ---: | ---: | --- | ---: | ---: | --- | ---: | --- |"]  # fmt: skip
        for r in result["learned"]:
            lags = ", ".join(f"{x:.2f}" for x in r["phase_lag"][1:])
            lines.append(
                f"| {r['command']:.1f} | {r['speed']:.2f} | {r['gait']} | "
                f"{_mean(r['duty_factor']):.2f} | {_mean(r['stride_frequency']):.2f} | "
                f"{lags} | {r['cost_of_transport']:.2f} | {'yes' if r['fell'] else 'no'} |"
            )
    lines += [
        "",
        "| switch | peak rate before -> after (rad/s) | peak jerk before -> after (rad/s^3) | "
        "planar error (m/s) | gait before each switch and at the end | fell |",
        "| --- | ---: | ---: | ---: | --- | --- |",
    ]
    names = {"coupled": "gait command, coupled", "reset": "gait command, phase reset",
             "swap": "per-gait twins swapped"}  # fmt: skip
    for r in result["switches"]:
        lines.append(
            f"| {names[r['how']]} | {r['rate_before']:.1f} -> {r['rate_after']:.1f} | "
            f"{r['jerk_before']:.3g} -> {r['jerk_after']:.3g} | {r['planar']:.3f} | "
            f"{', '.join(r['classified'])} | {'yes' if r['fell'] else 'no'} |"
        )
    return "\n".join(lines)


def _mean(values: list[float]) -> float:
    """The mean of the finite values (nan if none: no leg stepped)."""
    finite = [v for v in values if np.isfinite(v)]
    return float(np.mean(finite)) if finite else float("nan")


def figure(result: dict[str, Any], path: Path, dt: float = 0.002) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 3.4))
    styles = {"coupled": "-", "reset": "--", "swap": ":"}
    order = result["switches"][0]["order"]
    # the reset keeps the front-right leg's phase: its jumps are in the other legs
    for ax, (leg, column) in zip(axes, (("front-right", 0), ("rear-right", 1)), strict=True):
        for r in result["switches"]:
            trace = np.asarray(r["trace"])[:, column]
            t = (np.arange(len(trace)) - len(trace) / 3) * dt
            ax.plot(t, trace, styles[r["how"]], lw=1.2, label=r["how"])
        ax.axvline(0.0, color="k", lw=0.8)
        ax.set_title(f"{order[0]} to {order[1]} at t = 0, 0.4 m/s: {leg} thigh target")
        ax.set_xlabel("time from the switch (s)")
        ax.set_ylabel("servo target (rad)")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _twins(specs: list[str]) -> dict[str, Path]:
    out = {}
    for spec in specs:
        gait, eq, path = spec.partition("=")
        if not eq or not gait or not path:
            raise ConfigError(f"--twins takes GAIT=RUN_DIR, got {spec!r}")
        out[gait] = Path(path)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    parser.add_argument("--gaits-run", type=Path, required=True, help="a go1_gaits_cpg run")
    parser.add_argument("--twins", nargs="+", required=True, help="GAIT=RUN_DIR, one per gait")
    parser.add_argument("--out", type=Path, default=Path("docs"), help="folder of the outputs")
    parser.add_argument("--seconds", type=float, default=4.0, help="of each gait in a switch")
    parser.add_argument("--seed", type=int, default=0, help="first episode seed")
    parser.add_argument("--learned", type=Path, help="a run with learned phase shifts "
                        "(gait=None): which gait it walks at each speed")  # fmt: skip
    args = parser.parse_args(argv)
    try:
        gaits_agent = _agent(args.gaits_run)
        schedule = getattr(layer_of(_env(gaits_agent, 1)), "gait_schedule", None)
        if schedule is None:
            raise ConfigError(f"{args.gaits_run} was not trained with gaits (a gait command)")
        order = [*schedule.gaits, schedule.gaits[0]]
        twin_dirs = _twins(args.twins)
        missing = sorted(set(schedule.gaits) - set(twin_dirs))
        if missing:
            raise ConfigError(f"--twins lacks a run for {missing}")
        twins = {g: _agent(twin_dirs[g]) for g in schedule.gaits}
        learned = None if args.learned is None else _agent(args.learned)
    except (ConfigError, OSError) as err:
        print(f"benchmarks.gait_command: error: {err}", file=sys.stderr)
        return 2
    result: dict[str, Any] = {
        "gaits_run": str(args.gaits_run),
        "twins": [],
        "gaits": [held(gaits_agent, g, args.seed) for g in schedule.gaits],
    }
    result["twins"] = [held(twins[g], g, args.seed) for g in schedule.gaits]
    same = {g: gaits_agent for g in schedule.gaits}
    result["switches"] = [
        switches(same, order, "coupled", args.seconds, args.seed),
        switches(same, order, "reset", args.seconds, args.seed),
        switches(twins, order, "swap", args.seconds, args.seed),
    ]
    if learned is not None:
        result["learned_run"] = str(args.learned)
        result["learned"] = by_speed(learned, args.seed)
    print(tables(result))
    args.out.mkdir(parents=True, exist_ok=True)
    figure(result, args.out / "gait_command.png")
    (args.out / "gait_command.json").write_text(json.dumps(result) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
