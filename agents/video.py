"""Videos of evaluated episodes that render quickly on a CPU: the render quality, the frame
stride and progress that a log file can hold.

On software OpenGL (Mesa's llvmpipe, which is what ``MUJOCO_GL=egl`` or ``osmesa`` gives on a
machine without a GPU) shadows, reflections and multisample anti-aliasing cost most of a
frame: on the Go1 at 480x480 from its ``track`` camera, 0.7 frames/s with them and 7.7 without
(benchmarks/video_render.py). ``quality="fast"`` turns the three off in the render env's model
(visual fields only: the physics is unchanged); ``"full"`` keeps MuJoCo's look; ``"auto"``, the
default, is ``"fast"`` on software GL and ``"full"`` elsewhere. Frames are drawn every
``stride`` env steps, so that the video runs at about ``fps`` frames per second of simulated
time, and the MP4 says its true rate: playback is real time.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path
from typing import Any, TextIO

import gymnasium as gym
import mujoco

from agents.progress import format_duration

__all__ = [
    "DEFAULT_VIDEO_FPS",
    "VIDEO_QUALITIES",
    "Recorder",
    "apply_quality",
    "resolve_quality",
    "software_gl",
]

VIDEO_QUALITIES = ("auto", "fast", "full")
DEFAULT_VIDEO_FPS = 25.0
PROGRESS_EVERY_S = 10.0


def software_gl(environ: dict[str, str] | None = None) -> bool:
    """Whether MuJoCo renders on software OpenGL: ``MUJOCO_GL`` is ``osmesa``, or ``egl`` on a
    machine without an NVIDIA device (Mesa's EGL then falls back to llvmpipe).

    Example:
        >>> software_gl({"MUJOCO_GL": "osmesa"}), software_gl({"MUJOCO_GL": "glfw"})
        (True, False)
    """
    backend = (os.environ if environ is None else environ).get("MUJOCO_GL", "").lower()
    if backend == "osmesa":
        return True
    return backend == "egl" and not Path("/dev/nvidia0").exists()


def resolve_quality(quality: str, environ: dict[str, str] | None = None) -> str:
    """``"fast"`` or ``"full"`` of a requested quality (``"auto"`` by :func:`software_gl`)."""
    if quality not in VIDEO_QUALITIES:
        choices = ", ".join(VIDEO_QUALITIES)
        raise ValueError(f"video quality must be one of {choices}, got {quality!r}")
    if quality == "auto":
        return "fast" if software_gl(environ) else "full"
    return quality


def apply_quality(model: mujoco.MjModel, quality: str) -> None:
    """Set a render env's model for ``quality`` (``"fast"``: no shadows, no reflections, no
    multisampling; ``"full"``: as it is). Before its first frame: MuJoCo reads the
    multisampling when it makes the render context."""
    if quality == "fast":
        model.vis.quality.offsamples = 0
        model.light_castshadow[:] = 0
        model.mat_reflectance[:] = 0.0


def stride_for(render_fps: float, fps: float) -> int:
    """Env steps per frame for about ``fps`` frames per simulated second.

    Example:
        >>> stride_for(50, 25), stride_for(25, 25), stride_for(50, 30), stride_for(20, 60)
        (2, 1, 2, 1)
    """
    if not fps > 0:
        raise ValueError(f"video fps must be > 0, got {fps!r}")
    return max(1, round(render_fps / fps))


class Recorder:
    """Frames of the first ``limit`` env steps of an episode, one every ``stride`` steps, with
    progress on ``stream``: a bar on a terminal, else a line every 10 s."""

    def __init__(self, limit: int, stride: int = 1, stream: TextIO | None = None) -> None:
        self.limit, self.stride, self.steps = limit, stride, 0
        self.total = -(-limit // stride)  # frames
        self.frames: list[Any] = []  # RGB arrays, as imageio's stubs type them
        self.stream = sys.stderr if stream is None else stream
        self.bar: Any = None
        if self.stream.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=self.total, desc="rendering video", unit="frame",
                            file=self.stream)  # fmt: skip
        self.t0 = self.last = time.monotonic()

    def add(self, env: gym.Env) -> None:
        if self.steps < self.limit and self.steps % self.stride == 0:
            self.frames.append(env.render())
            self._progress()
        self.steps += 1

    def _progress(self) -> None:
        if self.bar is not None:
            self.bar.update()
            return
        now = time.monotonic()
        done = len(self.frames)
        if now - self.last < PROGRESS_EVERY_S and done < self.total:
            return
        self.last = now
        rate = done / max(now - self.t0, 1e-9)
        left = ""
        if done < self.total:
            left = f", about {format_duration((self.total - done) / rate)} left"
        print(f"rendering video: {done}/{self.total} frames ({100 * done // self.total} %), "
              f"{rate:.1f} frames/s{left}", file=self.stream, flush=True)  # fmt: skip

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


class EpisodeLines:
    """``evaluating: 12/100 episodes, 1.3 episodes/s, about 1 min 8 s left`` on ``stream``
    every 10 s, where it is no terminal (a terminal gets a bar)."""

    def __init__(self, total: int, stream: TextIO | None = None) -> None:
        self.total, self.done = total, 0
        self.stream = sys.stderr if stream is None else stream
        self.bar: Any = None
        if self.stream.isatty() and total > 1:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc="evaluating", unit="episode", file=self.stream,
                            leave=False)  # fmt: skip
        self.t0 = self.last = time.monotonic()

    def update(self) -> None:
        self.done += 1
        if self.bar is not None:
            self.bar.update()
            return
        now = time.monotonic()
        if now - self.last < PROGRESS_EVERY_S or self.done == self.total:
            return
        self.last = now
        rate = self.done / max(now - self.t0, 1e-9)
        print(f"evaluating: {self.done}/{self.total} episodes, {rate:.2f} episodes/s, about "
              f"{format_duration((self.total - self.done) / rate)} left", file=self.stream,
              flush=True)  # fmt: skip

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
