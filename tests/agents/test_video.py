"""agents.video: the render quality, the frame stride, the MP4's true frame rate and progress
lines a log can hold."""

from __future__ import annotations

import io

import gymnasium as gym
import numpy as np
import pytest

import cpg_env  # noqa: F401  registers the ids
from agents import video
from agents.episodes import evaluate


class _Frames:
    """A stand-in env whose frames count themselves."""

    def __init__(self) -> None:
        self.count = 0

    def render(self):
        self.count += 1
        return np.full((4, 4, 3), self.count, dtype=np.uint8)


def test_every_stride_th_step_is_drawn_and_a_log_gets_lines_not_bars():
    out = io.StringIO()
    recorder = video.Recorder(limit=9, stride=2, stream=out)
    env = _Frames()
    for _ in range(12):  # past the limit: no more frames
        recorder.add(env)
    recorder.close()
    assert [int(f[0, 0, 0]) for f in recorder.frames] == [1, 2, 3, 4, 5]
    assert recorder.total == 5 and env.count == 5
    text = out.getvalue()
    assert "\r" not in text
    assert text.strip().splitlines()[-1].startswith("rendering video: 5/5 frames (100 %), ")


def test_long_evaluations_print_where_they_are(monkeypatch):
    monkeypatch.setattr(video, "PROGRESS_EVERY_S", 0.0)
    out = io.StringIO()
    lines = video.EpisodeLines(4, stream=out)
    for _ in range(4):
        lines.update()
    printed = out.getvalue().splitlines()
    assert printed[0].startswith("evaluating: 1/4 episodes, ") and "left" in printed[0]
    assert len(printed) == 3 and "\r" not in out.getvalue()  # the last one is the table's


def test_fast_quality_changes_the_look_only():
    def rollout(quality):
        env = gym.make("cpg_env/Go1Raw-v0")
        video.apply_quality(env.unwrapped.model, quality)
        env.reset(seed=0)
        for _ in range(20):
            env.step(np.full(12, 0.3))
        return env.unwrapped.data.qpos.copy(), env.unwrapped.model

    (fast, model), (full, full_model) = rollout("fast"), rollout("full")
    np.testing.assert_array_equal(fast, full)
    assert model.vis.quality.offsamples == 0 and not model.light_castshadow.any()
    assert not model.mat_reflectance.any() and full_model.vis.quality.offsamples > 0


def test_auto_is_fast_on_software_gl_only():
    assert video.resolve_quality("auto", {"MUJOCO_GL": "osmesa"}) == "fast"
    assert video.resolve_quality("auto", {"MUJOCO_GL": "glfw"}) == "full"
    assert video.resolve_quality("full", {"MUJOCO_GL": "osmesa"}) == "full"
    with pytest.raises(ValueError, match="video quality must be one of auto, fast, full"):
        video.resolve_quality("pretty")
    with pytest.raises(ValueError, match="video fps must be > 0"):
        video.stride_for(50, 0.0)


@pytest.mark.parametrize(
    ("fps", "frames", "rate"),
    [pytest.param(25.0, 8, 25.0, marks=pytest.mark.slow), (12.5, 4, 12.5)],  # one quick
)
def test_the_mp4_says_its_true_frame_rate(tmp_path, fps, frames, rate):
    imageio = pytest.importorskip("imageio.v2")
    from agents.open_loop import open_loop_agent

    path = tmp_path / "swimmer.mp4"
    evaluate(open_loop_agent("cpg_env/Swimmer-v0"), 1, video=path, video_frames=8,
             video_quality="fast", video_fps=fps)  # fmt: skip
    with imageio.get_reader(path) as reader:
        assert reader.count_frames() == frames  # the Swimmer steps at 25 Hz
        assert reader.get_meta_data()["fps"] == pytest.approx(rate)
