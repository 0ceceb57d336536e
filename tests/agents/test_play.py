"""``python -m agents.play``: what its keys change in the env, its one line without a display,
and a real MuJoCo viewer under Xvfb with keys sent to its window and screenshots read back."""

from __future__ import annotations

import os
import shutil
import struct
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import cpg_env  # noqa: F401
from agents.play import DELETE, DOWN, END, HOME, INSERT, PAGE_UP, UP, Keyboard
from tests.agents.test_cli import ROOT

PRIOR = ["--open-loop", "cpg_env/Go1Foot-v0", "--params", "{make_kwargs: {command_prior: true}}"]


def test_keys_change_the_envs_live_command_within_its_ranges_and_the_priors_frequency():
    env = gym.make("cpg_env/Go1Foot-v0", command_prior=True)
    env.reset(seed=0)
    keyboard = Keyboard(env)
    for key in (UP, UP, UP, PAGE_UP, INSERT):
        keyboard.press(key)
    assert keyboard.apply()
    task, layer = env.unwrapped.task, env.get_wrapper_attr("prior")
    np.testing.assert_allclose(task.command[0], [0.3, 0.0, 0.2])
    assert layer.frequency == 3.25
    for _ in range(40):
        keyboard.press(DOWN)
    keyboard.apply()
    assert task.command[0, 0] == env.unwrapped.task_settings.command_low[0]
    keyboard.press(HOME)
    keyboard.apply()
    np.testing.assert_array_equal(task.command[0], 0.0)
    keyboard.press(DELETE)
    keyboard.press(12345)  # a key of the viewer's own: nothing here
    keyboard.apply()
    assert env.get_wrapper_attr("prior").frequency == 3.0
    assert keyboard.reset_options()["command"].tolist() == [0.0, 0.0, 0.0]


@pytest.mark.parametrize("env_id", ["cpg_env/Go1Foot-v0", "cpg_env/Go1-v0"])
def test_end_cycles_the_gait_presets_into_the_cpgs_targets(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    keyboard = Keyboard(env)
    assert keyboard.gait == "trot"
    dp = env.get_wrapper_attr("cpg").input_slices["dp"]
    for expected in ("pace", "bound", "walk", "pronk", "trot"):
        keyboard.press(END)
        assert keyboard.apply()
        assert keyboard.gait == expected
        if env_id.endswith("Foot-v0"):
            assert env.get_wrapper_attr("gait") == expected
        else:
            u0 = env.get_wrapper_attr("action_map").u0
            shifts = cpg_env.robots.robot_for(env_id).gait_phase_shifts(expected)
            # the same pattern, each shift within pi of the one before (nearest_shifts)
            np.testing.assert_allclose(np.angle(np.exp(1j * (u0[dp] - shifts))), 0, atol=1e-12)


@pytest.mark.parametrize("env_id", ["cpg_env/Go1Foot-v0", "cpg_env/Go1-v0"])
def test_end_cycles_a_gait_commands_own_gaits_into_its_observation(env_id):
    env = gym.make(env_id, gaits=["trot", "walk"])
    env.reset(seed=0, options={"gait": "trot"})
    keyboard = Keyboard(env)
    assert keyboard.gaits == ("trot", "walk") and keyboard.gait == "trot"
    for expected in ("walk", "trot", "walk"):
        keyboard.press(END)
        assert keyboard.apply()
        assert keyboard.gait == env.get_wrapper_attr("gait") == expected
        obs, *_ = env.step(np.zeros(env.action_space.shape))
        np.testing.assert_array_equal(obs[-2:], [0.0, 1.0] if expected == "walk" else [1.0, 0.0])


def test_keys_say_once_what_they_cannot_change(capsys):
    swimmer = Keyboard(gym.make("cpg_env/Swimmer-v0"))
    for _ in range(3):
        swimmer.press(UP)
    assert not swimmer.apply()
    go1 = Keyboard(gym.make("cpg_env/Go1-v0"))
    go1.press(INSERT)
    assert not go1.apply()
    learned = Keyboard(gym.make("cpg_env/Go1Foot-v0", gait=None))
    learned.press(END)
    assert not learned.apply()
    out = capsys.readouterr().out.splitlines()
    assert out == [
        "agents.play: this robot has no velocity command: the keys change nothing",
        "agents.play: the policy sets the gait's frequency on this arm (no command prior)",
        "agents.play: this arm has no gait preset to switch (its phase shifts are learned, or "
        "its robot has none)",
    ]


def test_without_a_display_it_says_so_in_one_line_and_names_the_headless_way(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    done = subprocess.run([sys.executable, "-m", "agents.play", *PRIOR], capture_output=True,
                          text=True, timeout=60, cwd=tmp_path, env=env)  # fmt: skip
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1
    assert "no display" in done.stderr and "DISPLAY is not set" in done.stderr
    assert "agents.evaluate --open-loop cpg_env/Go1Foot-v0 --commands" in done.stderr
    assert "--video" in done.stderr


def test_a_bad_command_is_refused_in_one_line(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "agents.play", *PRIOR, "--command", "0.5,nan"],
        capture_output=True, text=True, timeout=60, cwd=tmp_path,
        env={**os.environ, "DISPLAY": ":0"},  # checked before any window opens
    )  # fmt: skip
    assert done.returncode == 2
    assert done.stderr.strip() == (
        "agents.play: error: --command must be three finite numbers VX,VY,WZ, got '0.5,nan'"
    )


def read_xwd(data: bytes) -> np.ndarray:
    """An ``xwd`` screenshot (ZPixmap, 32 bits per pixel, as Xvfb's 24-bit screens give) as
    ``(height, width, 3)`` RGB."""
    header = struct.unpack(">25I", data[:100])
    size, width, height = header[0], header[4], header[5]
    bits, line, colours = header[11], header[12], header[19]
    assert header[2] == 2 and bits == 32, "a ZPixmap of 32 bits per pixel"
    start = size + 12 * colours
    pixels = np.frombuffer(data[start : start + line * height], dtype=np.uint8)
    return pixels.reshape(height, line)[:, : 4 * width].reshape(height, width, 4)[..., 2::-1]


def robot_share(patch: np.ndarray) -> float:
    """Share of a patch's pixels that are the Go1's neutral grey; Menagerie's floor and sky are
    blue (blue above red)."""
    rgb = patch.astype(int)
    neutral = np.abs(rgb[..., 2] - rgb[..., 0]) < 6
    return float((neutral & (rgb.max(axis=-1) < 160) & (rgb.max(axis=-1) > 20)).mean())


def _free_display() -> int:
    for number in range(91, 140):
        if not Path(f"/tmp/.X{number}-lock").exists():
            return number
    pytest.skip("no free X display number")


@pytest.fixture
def xvfb():
    missing = [t for t in ("Xvfb", "xdotool", "xwd") if shutil.which(t) is None]
    if missing:
        pytest.skip(f"{', '.join(missing)} not installed (Debian: xvfb, xdotool, x11-apps)")
    display = f":{_free_display()}"
    server = subprocess.Popen(
        ["Xvfb", display, "-screen", "0", "1024x768x24", "-nolisten", "tcp"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    time.sleep(1.0)
    yield display
    server.terminate()
    server.wait(timeout=10)


def _x(display: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(list(args), capture_output=True, timeout=30,
                          env={**os.environ, "DISPLAY": display})  # fmt: skip


def _wait_for(process, predicate, timeout: float) -> list[str]:
    """Lines of ``process``'s stdout until one satisfies ``predicate``."""
    lines, end = [], time.monotonic() + timeout
    while time.monotonic() < end:
        line = process.stdout.readline()
        if not line:
            break
        lines.append(line)
        if predicate(line):
            return lines
    raise AssertionError(f"no such line in {lines}")


@pytest.mark.slow
def test_a_real_viewer_takes_keys_changes_the_command_and_shows_the_robot(xvfb, tmp_path):
    env = {**os.environ, "DISPLAY": xvfb, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    env.pop("MUJOCO_GL", None)
    play = subprocess.Popen([sys.executable, "-m", "agents.play", *PRIOR, "--seconds", "60"],
                            cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)  # fmt: skip
    try:
        _wait_for(play, lambda line: "measured" in line, timeout=50)
        window = _x(xvfb, "xdotool", "search", "--sync", "--name", "MuJoCo").stdout.split()
        assert window, "no MuJoCo window"
        _x(xvfb, "xdotool", "windowfocus", "--sync", window[0])
        _x(xvfb, "xdotool", "key", "Up", "Up", "Prior", "Insert", "End")
        lines = _wait_for(play, lambda line: "gait pace 3.25 Hz" in line, timeout=30)
        changed = lines[-1]
        assert "command vx +0.20  vy +0.00  wz +0.20" in changed
        time.sleep(3.0)  # a few frames of the robot walking at the new command
        shot = read_xwd(_x(xvfb, "xwd", "-id", window[0], "-silent").stdout)
        height, width, _ = shot.shape
        centre = shot[height // 3 : 2 * height // 3, width // 3 : 2 * width // 3]
        corner = shot[-height // 6 :, : width // 6]
        # the tracking camera holds the robot at the centre; the corner is floor
        assert robot_share(centre) > 0.15, robot_share(centre)
        assert robot_share(corner) < 0.02, robot_share(corner)
    finally:
        play.kill()
        play.wait(timeout=60)  # a killed viewer under Xvfb can take a while to go on a busy machine
