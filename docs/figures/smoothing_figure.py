"""Joint commands of Swimmer5 under an action that jumps, CPG robot against its raw twin.

    python docs/figures/smoothing_figure.py [--out docs/smoothing.png]

Both robots get the same schedule: one random action, switched to another every 25 env steps
(1 s). The raw twin applies each action as motor commands; the CPG robot takes it as new CPG
targets. Top: the CPG's joint-angle targets at every physics step. Bottom: the actuator
command actually applied (force / gear, the raw action's unit) of joint 3, both robots.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import cpg_env  # noqa: E402, F401

ENV_ID, STEPS, HOLD = "cpg_env/Swimmer5-v0", 100, 25


def commands(env_id: str, seed: int = 0) -> tuple[np.ndarray, np.ndarray | None]:
    env = gym.make(env_id)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    applied, targets = [], []
    for t in range(STEPS):
        if t % HOLD == 0:
            action = rng.uniform(-1, 1, env.action_space.shape)
        _, _, _, _, info = env.step(action)
        applied.extend(info["actuator_force"])
        targets.extend(info.get("cpg_output", ()))
    return np.array(applied), (np.array(targets) if targets else None)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    default = Path(__file__).resolve().parents[1] / "smoothing.png"
    parser.add_argument("--out", type=Path, default=default, help="the PNG to write")
    args = parser.parse_args()

    cpg_applied, targets = commands(ENV_ID)
    raw_applied, _ = commands(cpg_env.RAW_TWIN[ENV_ID])
    dt = gym.make(ENV_ID).unwrapped.model.opt.timestep
    t = dt * np.arange(len(cpg_applied))

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 5), dpi=80, sharex=True)
    for ch in range(targets.shape[1]):
        top.plot(t, targets[:, ch], lw=1.2, label=f"joint {ch + 1}")
    top.set(ylabel="CPG target (rad)", title="Swimmer5: the action jumps every 1 s")
    top.legend(loc="upper right", ncols=5, fontsize=7)
    bottom.plot(t, raw_applied[:, 2], lw=1.0, color="0.5", label="raw twin")
    bottom.plot(t, cpg_applied[:, 2], lw=1.2, color="C3", label="CPG robot")
    bottom.set(xlabel="time (s)", ylabel="applied command, joint 3", ylim=(-1.1, 1.1))
    bottom.legend(loc="upper right", fontsize=7)
    for ax in (top, bottom):
        for k in range(HOLD, STEPS, HOLD):
            ax.axvline(k * 4 * dt, color="0.7", ls="--", lw=0.8)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out)
    print(args.out)
    for name, forces in (("raw twin", raw_applied), ("CPG robot", cpg_applied)):
        jump = np.abs(np.diff(forces[:, 2])).max()
        print(f"{name}: largest change of joint 3's command in one physics step {jump:.3f}")


if __name__ == "__main__":
    main()
