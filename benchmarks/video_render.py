"""What a video costs: ``agents.evaluate``'s video path at ``full`` quality, every env step
(the look and the frame rate before agents.video), against the new default, ``fast`` quality
at 25 frames per simulated second, on the same episode steps, side by side in one process.

    python -m benchmarks.video_render [--steps 50] [--out DIR]

Per robot (the Swimmer, the Ant, the Go1; the open-loop agent of its CPG id, seed 0): the wall
time of ``--steps`` env steps with a video of each, and their ratio; ``--out`` keeps three
frames of each fast video (first, middle, last) for a look by eye. The videos are rendered
headless (``MUJOCO_GL=egl``).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

ROBOTS = ("cpg_env/Swimmer-v0", "cpg_env/Ant-v0", "cpg_env/Go1-v0")


def timed(env_id: str, steps: int, quality: str, fps: float, path: Path) -> float:
    from agents.episodes import evaluate
    from agents.open_loop import open_loop_agent

    agent = open_loop_agent(env_id)
    start = time.perf_counter()
    evaluate(agent, 1, 0, video=path, video_frames=steps, video_quality=quality, video_fps=fps)
    return time.perf_counter() - start


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.video_render")
    parser.add_argument("--steps", type=int, default=50, help="env steps with a video (default 50)")
    parser.add_argument("--out", type=Path, help="keep three frames of each fast video here")
    args = parser.parse_args(argv)
    import imageio.v2 as imageio

    print(f"{args.steps} env steps with a video, one process (wall s)")
    print(f"{'robot':<22}{'full, every step':>18}{'fast, 25 fps':>14}{'ratio':>8}")
    with tempfile.TemporaryDirectory() as tmp:
        for env_id in ROBOTS:
            full = timed(env_id, args.steps, "full", 1e9, Path(tmp) / "full.mp4")
            fast = timed(env_id, args.steps, "fast", 25.0, Path(tmp) / "fast.mp4")
            print(f"{env_id:<22}{full:>18.1f}{fast:>14.1f}{full / fast:>7.1f}x", flush=True)
            if args.out is not None:
                frames = imageio.mimread(Path(tmp) / "fast.mp4")
                args.out.mkdir(parents=True, exist_ok=True)
                stem = env_id.split("/")[1]
                for k in (0, len(frames) // 2, len(frames) - 1):
                    imageio.imwrite(args.out / f"{stem}_{k}.png", frames[k])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
