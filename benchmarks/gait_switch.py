"""Gaits switched at run time: how smooth the CPG's switch is, against an instantaneous phase
reset, on the Go1's open-loop gaits (the foot-space CPG and the joint-space CPG).

    python -m benchmarks.gait_switch [--out docs] [--seconds 2]

Each case runs the robot's open-loop trot (``cpg_env/Go1Foot-v0`` at its preset, ``mu`` 1.6
and 3 Hz; ``cpg_env/Go1-v0`` at its preset) for ``--seconds``, then switches to another gait
and runs as long again, seed 0. Two ways to switch:

* **coupled**: the new pattern's phase shifts become the CPG's targets
  (``FootSpaceCPG.set_gait``, ``CPGAction.set_phase_shift``); the coupling carries the phases
  there.
* **reset**: the same, and the phases jump to the new pattern at once (the front-right leg
  keeps its phase), as a controller that restarts its pattern generator would do.

From the servo targets of every physics step (2 ms) it reports, over the second after the
switch and over the second before it (steady trot): the peak target rate ``max |dq/dt|``
(rad/s), the peak jerk ``max |d3q/dt3|`` (rad/s^3, third differences), the time until every
phase lag is within 0.1 rad of the new pattern (or what is left after twice ``--seconds``), and
whether the robot fell after the switch. Writes ``gait_switch.json`` and ``gait_switch.png``
(the front-right and rear-right thigh targets around the switch) into ``--out``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any, cast

import gymnasium as gym
import numpy as np

import cpg_env  # noqa: F401  registers the ids
from agents.open_loop import open_loop_agent
from cpg_env.contract import layer_of
from cpg_env.cpg import phase_shifts_for, phases_for_shifts
from cpg_env.foot_space import GAITS as FOOT_GAITS
from cpg_env.foot_space import LEG_COUPLING
from cpg_env.robots import go1

TARGETS = ("pace", "bound", "walk")
LAYERS = {"foot-space CPG": "cpg_env/Go1Foot-v0", "joint-space CPG": "cpg_env/Go1-v0"}
LOCKED_RAD = 0.1  # a lag this close to the new pattern counts as switched
SECONDS = 2.0  # of steady trot before the switch; twice as long after it


def _pattern(env_id: str, gait: str) -> tuple[np.ndarray, np.ndarray]:
    """The oscillators' phases of ``gait`` and the phase shifts on the layer's coupling."""
    if env_id.endswith("Foot-v0"):
        phases = np.asarray(FOOT_GAITS[gait], dtype=float)
        return phases, phase_shifts_for(phases, [list(p) for p in LEG_COUPLING])
    return go1.GAITS[gait], phase_shifts_for(go1.GAITS[gait], go1.COUPLING)


def _switch(env: gym.Env, env_id: str, gait: str, how: str) -> None:
    layer = layer_of(env)
    phases, shifts = _pattern(env_id, gait)
    if env_id.endswith("Foot-v0"):
        layer.set_gait(gait)  # each lag's target within pi of the last (the legs' tree)
    else:
        layer.set_phase_shift(shifts)
    if how == "reset":  # the phases jump to the targets' lags; the first oscillator keeps its own
        arrays = layer.cpg.state_arrays()
        n = layer.cpg.n
        phi = arrays["zu"][:n, 0]
        if env_id.endswith("Foot-v0"):
            target = layer.u0[layer.cpg.input_slices["dp"]]
            arrays["zu"][:n, 0] = phases_for_shifts(target, [list(p) for p in LEG_COUPLING],
                                                    phi[0])  # fmt: skip
        else:
            arrays["zu"][:n, 0] = phases + (phi[0] - phases[0])
        layer.cpg.load_state_arrays(arrays)


def _targets(layer: Any, info: dict[str, Any]) -> np.ndarray:
    """The servo targets of the step's physics steps, ``(frame_skip, 12)``, leg order."""
    if "foot_target" in info:
        return layer.legs.ik(info["foot_target"]).q.reshape(len(info["foot_target"]), -1)
    return np.asarray(info["cpg_output"])


def _lags_error(layer: Any, shifts: np.ndarray) -> float:
    cpg = layer.cpg
    phi = cpg.state[0][: cpg.n]
    lags = np.array([phi[i] - phi[j] for i, j in cpg.pairs])
    return float(np.abs(np.angle(np.exp(1j * (lags - shifts)))).max())


def run_case(env_id: str, gait: str, how: str, seconds: float) -> dict[str, Any]:
    agent = open_loop_agent(env_id)
    env = gym.make(env_id, max_episode_steps=100_000, **agent.env_kwargs)
    layer, robot = layer_of(env), cast(Any, env.unwrapped)  # a MujocoEnv
    obs, _ = env.reset(seed=0)
    steps = round(seconds / robot.dt)
    physics_dt = float(robot.model.opt.timestep)
    _, shifts = _pattern(env_id, gait)
    rows, fell, locked_at = [], False, None
    for k in range(3 * steps):  # as long before, twice as long after
        if k == steps:
            _switch(env, env_id, gait, how)
        obs, _, terminated, _, info = env.step(agent.act(obs))
        rows.append(_targets(layer, info))
        fell |= bool(terminated) and k >= steps
        if k >= steps and locked_at is None and _lags_error(layer, shifts) < LOCKED_RAD:
            locked_at = (k + 1 - steps) * robot.dt
        if terminated:
            break
    q = np.concatenate(rows)
    per_step = round(robot.dt / physics_dt)
    cut = steps * per_step
    window = round(1.0 / physics_dt)

    def peaks(part: np.ndarray) -> tuple[float, float]:
        rate = np.abs(np.diff(part, axis=0)).max() / physics_dt
        jerk = np.abs(np.diff(part, n=3, axis=0)).max() / physics_dt**3
        return float(rate), float(jerk)

    before = peaks(q[cut - window : cut])  # the last targets before the switch
    after = peaks(q[cut - 3 : cut + window])
    return {
        "layer": env_id, "to": gait, "how": how,
        "rate_before": before[0], "rate_after": after[0],
        "jerk_before": before[1], "jerk_after": after[1],
        "locked_s": locked_at, "lag_error_end": _lags_error(layer, shifts), "fell": fell,
        "trace": q[cut - window // 2 : cut + window, [1, 7]].tolist(),  # FR and RR thighs
    }  # fmt: skip


def table(results: list[dict[str, Any]]) -> str:
    lines = [
        "| layer | to | switch | peak rate before -> after (rad/s) | peak jerk before -> after "
        "(rad/s^3) | lags within 0.1 rad after | fell |",
        "| --- | --- | --- | ---: | ---: | ---: | --- |",
    ]
    names = {v: k for k, v in LAYERS.items()}
    for r in results:
        locked = (f"not in {2 * SECONDS:g} s ({r['lag_error_end']:.2f} rad left)"
                  if r["locked_s"] is None else f"{r['locked_s']:.2f} s")  # fmt: skip
        lines.append(
            f"| {names[r['layer']]} | {r['to']} | {r['how']} | {r['rate_before']:.1f} -> "
            f"{r['rate_after']:.1f} | {r['jerk_before']:.3g} -> {r['jerk_after']:.3g} | "
            f"{locked} | {'yes' if r['fell'] else 'no'} |"
        )
    return "\n".join(lines)


def figure(results: list[dict[str, Any]], path: Path, dt: float = 0.002) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = {v: k for k, v in LAYERS.items()}
    cases = [r for r in results if r["to"] == "pace"]
    fig, axes = plt.subplots(1, len(LAYERS), figsize=(11, 3.4), sharey=False)
    for ax, env_id in zip(np.atleast_1d(axes), LAYERS.values(), strict=True):
        for r in (c for c in cases if c["layer"] == env_id):
            trace = np.asarray(r["trace"])
            t = (np.arange(len(trace)) - len(trace) / 3) * dt
            style = "-" if r["how"] == "coupled" else "--"
            for leg, column in (("FR", 0), ("RR", 1)):
                ax.plot(t, trace[:, column], style, lw=1.2, label=f"{leg} thigh, {r['how']}")
        ax.axvline(0.0, color="k", lw=0.8)
        ax.set_title(f"{names[env_id]}: trot to pace at t = 0")
        ax.set_xlabel("time from the switch (s)")
        ax.set_ylabel("servo target (rad)")
        ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    parser.add_argument("--out", type=Path, default=Path("docs"), help="folder of the outputs")
    parser.add_argument("--seconds", type=float, default=SECONDS, help="of trot before the "
                        "switch (twice as long after)")  # fmt: skip
    args = parser.parse_args(argv)
    results = [
        run_case(env_id, gait, how, args.seconds)
        for env_id in LAYERS.values()
        for gait in TARGETS
        for how in ("coupled", "reset")
    ]
    print(table(results))
    args.out.mkdir(parents=True, exist_ok=True)
    figure(results, args.out / "gait_switch.png")
    for r in results:  # the JSON keeps the figure's traces (to 0.1 mrad), not every case's
        r["trace"] = np.round(r["trace"], 4).tolist() if r["to"] == "pace" else None
    (args.out / "gait_switch.json").write_text(json.dumps(results) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
