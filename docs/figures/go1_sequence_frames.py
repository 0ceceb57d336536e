"""Frames of a trained Go1 playing the README's command sequence (README.md, docs/go1.md): the
policy of a run directory, five frames 4 s apart from 2 s, from the robot's tracking camera.

    python docs/figures/go1_sequence_frames.py \
        benchmarks/results/runs/go1_prior_cpg_short_logstd_m2__s1 \
        [--out docs/go1_sequence_frames.png]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SEQUENCE = "0.6,0,0; 0,0.4,0@4; 0,0,0.8@8; -0.5,0.2,0@12; 0,0,0@16"
TIMES = (2.0, 6.0, 10.0, 14.0, 18.0)  # s, one frame in each part of the sequence


def frames(run_dir: Path) -> list:
    import gymnasium as gym

    import cpg_env  # noqa: F401  registers the ids
    from agents.backends import load_agent
    from agents.commands import parse_commands
    from agents.episodes import _Player

    agent = load_agent(run_dir)
    env = gym.make(agent.env_id, render_mode="rgb_array", camera_name="track", width=320,
                   height=240, **agent.env_kwargs)  # fmt: skip
    player = _Player(env, parse_commands(SEQUENCE))
    obs, _ = env.reset(seed=0, options=player.reset_options(None))
    player.started()
    agent.reset()
    dt = env.unwrapped.dt
    wanted = {round(t / dt) for t in TIMES}
    out = []
    for step in range(max(wanted) + 1):
        obs = player.at(step * dt, obs)
        obs, *_ = env.step(agent.act(obs))
        if step + 1 in wanted:
            out.append(env.render())
    env.close()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path, help="a trained Go1's run directory")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "go1_sequence_frames.png",
                        help="the figure")  # fmt: skip
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from agents.commands import parse_commands

    sequence = parse_commands(SEQUENCE)
    fig, axes = plt.subplots(1, len(TIMES), figsize=(2.4 * len(TIMES), 2.3))
    for ax, t, image in zip(axes, TIMES, frames(args.run_dir), strict=True):
        vx, vy, wz = sequence.at(t)
        ax.imshow(image)
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(f"t = {t:.0f} s: ({vx:g}, {vy:g}, {wz:g})", fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out, dpi=100)


if __name__ == "__main__":
    main()
