"""Frames of the Go1, Spot and Barkour under their foot-space open loops (docs/quadrupeds.md):
one row per robot, four frames 0.2 s apart after 2 s of walking, from each robot's tracking
camera.

    python docs/figures/quadruped_frames.py [--out docs/quadruped_frames.png]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def frames(name: str, start: int = 100, every: int = 10, count: int = 4) -> list:
    import gymnasium as gym

    import cpg_env  # noqa: F401  registers the ids
    from agents.open_loop import open_loop_agent

    agent = open_loop_agent(f"cpg_env/{name}Foot-v0")
    env = gym.make(agent.env_id, render_mode="rgb_array", camera_name="track", width=320,
                   height=240, **agent.env_kwargs)  # fmt: skip
    obs, _ = env.reset(seed=0, options={"command": (0.0, 0.0, 0.0)})
    out = []
    for step in range(start + every * count):
        obs, *_ = env.step(agent.act(obs))
        if step >= start and (step - start) % every == 0:
            out.append(env.render())
    env.close()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "quadruped_frames.png",
                        help="the figure")  # fmt: skip
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    robots = ("Go1", "Spot", "Barkour")
    fig, axes = plt.subplots(len(robots), 4, figsize=(10, 2.0 * len(robots) + 0.3))
    for row, name in zip(axes, robots, strict=True):
        for k, (ax, image) in enumerate(zip(row, frames(name), strict=True)):
            ax.imshow(image)
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(f"{name}, t = {2.0 + 0.2 * k:.1f} s", fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out, dpi=100)


if __name__ == "__main__":
    main()
