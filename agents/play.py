"""Play a trained run, or the open-loop CPG, in MuJoCo's interactive viewer, the command set
from the keyboard.

    python -m agents.play RUN_DIR [--best] [--seed S] [--command VX,VY,WZ] [--seconds T]
    python -m agents.play --open-loop ENV_ID [--params YAML] [...]

Keys (on a commanded robot, the Go1): arrow up and down change the forward velocity by 0.1 m/s,
arrow left and right the lateral one, Page Up and Page Down the yaw rate by 0.2 rad/s, Home
stands still (zero command). On a foot-space CPG around the command prior, Insert and Delete
change the gait's frequency by 0.25 Hz. On a CPG arm with a gait preset (the foot-space CPG,
the Go1's and the Ant's joint-space CPGs), End switches to the next preset, which the coupling
carries the legs into smoothly (docs/gaits.md). Commands stay within the task's ranges; the episode
restarts with the same command when it ends. The top left shows the env's live command and the
measured velocity (trunk frame, averaged over about 0.5 s); the terminal prints both once a
second and on every change. The viewer's
own keys and mouse work as in MuJoCo's ``simulate``.

Needs a display. Without one it says so in one line, exit 2, and names the headless way:
``agents.evaluate --commands ... --video``.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from typing import Any

import numpy as np

from agents.arguments import add_policy_arguments, check_policy_arguments, integer_at_least
from agents.errors import ConfigError
from agents.protocols import start_episode

__all__ = ["KEYS", "Keyboard", "main"]

# GLFW key codes (what mujoco.viewer's key_callback receives)
UP, DOWN, LEFT, RIGHT = 265, 264, 263, 262
PAGE_UP, PAGE_DOWN, HOME, END, INSERT, DELETE = 266, 267, 268, 269, 260, 261
LINEAR_STEP, YAW_STEP, FREQUENCY_STEP = 0.1, 0.2, 0.25  # m/s, rad/s, Hz
FREQUENCY_RANGE = (1.0, 5.0)  # Hz, of the prior's gait
SMOOTHING_S = 0.5  # the measured velocity shown: an exponential average over about this long
KEYS = {
    UP: ("vx", LINEAR_STEP), DOWN: ("vx", -LINEAR_STEP),
    LEFT: ("vy", LINEAR_STEP), RIGHT: ("vy", -LINEAR_STEP),
    PAGE_UP: ("wz", YAW_STEP), PAGE_DOWN: ("wz", -YAW_STEP),
    HOME: ("stand", 0.0), INSERT: ("frequency", FREQUENCY_STEP),
    DELETE: ("frequency", -FREQUENCY_STEP), END: ("gait", 1),
}  # fmt: skip
HEADLESS = (
    "no display to open MuJoCo's viewer on ({why}); record a video instead: python -m "
    "agents.evaluate {run} --commands '0.5,0,0@0; 0,0,0.6@4; 0,0,0@8' --video play.mp4"
)


class Keyboard:
    """What the keys change: the live command of a commanded robot (within its task's
    ranges) and, on a foot-space CPG around the command prior, the prior's frequency.

    :meth:`press` is called from the viewer's thread and only queues the key; :meth:`apply`,
    from the loop that steps the env, makes the change; both are cheap.
    """

    def __init__(self, env: Any, command: Any = None) -> None:
        from cpg_env.contract import layer_of

        self.robot, self.layer = env.unwrapped, layer_of(env)
        settings = getattr(self.robot, "task_settings", None)
        self.commanded = hasattr(self.robot, "hold_command") and settings is not None
        self.low = np.asarray(getattr(settings, "command_low", np.zeros(3)), dtype=float)
        self.high = np.asarray(getattr(settings, "command_high", np.zeros(3)), dtype=float)
        start = np.zeros(3) if command is None else np.asarray(command, dtype=float)
        self.command = np.clip(start, self.low, self.high)
        self.prior = getattr(self.layer, "prior", None)
        self.gaits, self.gait = self._gait_presets(env)
        self._queue: list[int] = []
        self.notes: list[str] = []  # what a key could not change, said once each

    def press(self, key: int) -> None:
        self._queue.append(key)

    @property
    def frequency(self) -> float | None:
        return None if self.prior is None else float(self.layer.prior.frequency)

    def apply(self) -> bool:
        """Make the queued changes; whether the command or the frequency changed."""
        keys, self._queue = self._queue, []
        changed = False
        for key in keys:
            if key not in KEYS:
                continue
            what, step = KEYS[key]
            if what == "frequency":
                changed |= self._frequency(step)
            elif what == "gait":
                changed |= self._next_gait()
            elif not self.commanded:
                self._note("this robot has no velocity command: the keys change nothing")
            else:
                before = self.command.copy()
                if what == "stand":
                    self.command[:] = 0.0
                else:
                    i = "vx vy wz".split().index(what)
                    self.command[i] = round(self.command[i] + step, 6)
                self.command = np.clip(self.command, self.low, self.high)
                changed |= not np.array_equal(before, self.command)
        if changed and self.commanded:
            self.robot.hold_command(self.command)
        return changed

    def _gait_presets(self, env: Any) -> tuple[tuple[str, ...], str | None]:
        """The presets End cycles through and the current one (none where phase shifts are
        learned or the robot has no presets)."""
        from cpg_env.foot_space import GAITS, FootSpaceCPG
        from cpg_env.robots import robot_for

        if isinstance(self.layer, FootSpaceCPG):
            gait = self.layer.gait
            schedule = self.layer.gait_schedule  # a gait command: its gaits only
            names = tuple(GAITS) if schedule is None else schedule.gaits
            return (names, gait) if gait is not None else ((), None)
        if self.layer is None or env.spec is None:
            return (), None
        if self.layer.gait_schedule is not None:  # a joint-space gait command
            return self.layer.gait_schedule.gaits, self.layer.gait
        gait = env.spec.kwargs.get("gait", "trot")
        names = robot_for(env.spec.id).gaits
        learned = any(b.name == "phase_shift" for b in self.layer.action_layout)
        return (names, gait) if names and gait in names and not learned else ((), None)

    def _next_gait(self) -> bool:
        if not self.gaits or self.gait is None:
            self._note("this arm has no gait preset to switch (its phase shifts are learned, or "
                       "its robot has none)")  # fmt: skip
            return False
        from cpg_env.foot_space import FootSpaceCPG
        from cpg_env.robots import robot_for

        gait = self.gaits[(self.gaits.index(self.gait) + 1) % len(self.gaits)]
        if isinstance(self.layer, FootSpaceCPG) or self.layer.gait_schedule is not None:
            self.layer.set_gait(gait)
        else:
            shifts = robot_for(self.robot.spec.id).gait_phase_shifts(gait)
            self.layer.set_phase_shift(shifts)
        self.gait = gait
        return True

    def _frequency(self, step: float) -> bool:
        if self.prior is None:
            self._note("the policy sets the gait's frequency on this arm (no command prior)")
            return False
        prior = self.layer.prior
        f = float(np.clip(prior.frequency + step, *FREQUENCY_RANGE))
        self.layer.prior = dataclasses.replace(prior, frequency=f)
        return f != prior.frequency

    def _note(self, text: str) -> None:
        if text not in self.notes:
            self.notes.append(text)
            print(f"agents.play: {text}", flush=True)

    def reset_options(self) -> dict[str, Any] | None:
        return {"command": self.command.copy()} if self.commanded else None


def measured(robot: Any, obs: np.ndarray) -> np.ndarray:
    """``(vx, vy, wz)`` of the trunk in its own frame, from the robot's observation blocks
    ``linear_velocity`` and ``gyro`` where it has them; else the world's ``qvel[0:2]`` and 0."""
    structure = getattr(robot, "observation_structure", {})
    starts, start = {}, 0
    for name, size in structure.items():
        if not name.startswith("skipped"):
            starts[name] = start
            start += int(size)
    if "linear_velocity" in starts and "gyro" in starts:
        v, g = starts["linear_velocity"], starts["gyro"]
        return np.array([obs[v], obs[v + 1], obs[g + 2]])
    qvel = robot.data.qvel
    return np.array([qvel[0], qvel[1] if robot.model.nv > 1 else 0.0, 0.0])


def status(robot: Any, keyboard: Keyboard, velocity: np.ndarray, t: float) -> tuple[str, str]:
    """What the viewer shows, as its two columns (labels, values): the env's live command,
    the measured velocity, the prior's frequency."""
    labels, values = ["time"], [f"{t:.1f} s"]
    if keyboard.commanded:
        c = robot.task.command[0]
        labels.append("command")
        values.append(f"vx {c[0]:+.2f}  vy {c[1]:+.2f}  wz {c[2]:+.2f}")
    labels.append("measured")
    values.append(f"vx {velocity[0]:+.2f}  vy {velocity[1]:+.2f}  wz {velocity[2]:+.2f}")
    if keyboard.gait is not None or keyboard.frequency is not None:
        labels.append("gait")
        parts = [keyboard.gait or "", "" if keyboard.frequency is None else
                 f"{keyboard.frequency:.2f} Hz"]  # fmt: skip
        values.append(" ".join(p for p in parts if p))
    return "\n".join(labels), "\n".join(values)


class Overlay:
    """The viewer's text, set from a thread of its own: ``set_texts`` waits for the viewer's
    next frame (about a second on software OpenGL), which the physics loop must not."""

    def __init__(self, viewer: Any) -> None:
        import threading

        import mujoco

        self.viewer, self.grid = viewer, mujoco.mjtGridPos.mjGRID_TOPLEFT
        self.text: tuple[str, str] | None = None
        self.shown: tuple[str, str] | None = None
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while not self.stop.wait(0.1):
            text = self.text
            if text is not None and text != self.shown and self.viewer.is_running():
                self.viewer.set_texts((None, self.grid, *text))
                self.shown = text

    def close(self) -> None:
        self.stop.set()
        self.thread.join(timeout=5)


def _follow(viewer: Any, robot: Any) -> None:
    """The viewer's camera as the robot's own: tracking its body at its distance."""
    import mujoco

    config = getattr(getattr(robot, "mujoco_renderer", None), "default_cam_config", None) or {}
    if "trackbodyid" in config:
        viewer.cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        viewer.cam.trackbodyid = int(config["trackbodyid"])
    for key in ("distance", "elevation", "azimuth"):
        if key in config:
            setattr(viewer.cam, key, float(config[key]))


def display_problem() -> str | None:
    """Why no window can open, or None."""
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        return "DISPLAY is not set"
    return None


def play(agent: Any, command: Any, seed: int, seconds: float | None, ui: bool = False) -> None:
    """Run ``agent`` in the viewer until its window closes (or ``seconds`` of wall time), at
    real time or slower: frames are skipped, not physics, when rendering cannot keep up."""
    import gymnasium as gym
    import mujoco
    import mujoco.viewer

    import cpg_env  # noqa: F401  registers the ids
    from agents.config import registry_id

    env = gym.make(registry_id(agent.env_id), **agent.env_kwargs)
    keyboard = Keyboard(env, command)
    robot: Any = env.unwrapped  # a MujocoEnv
    obs, _ = env.reset(seed=seed, options=keyboard.reset_options())
    start_episode(agent)
    dt = float(robot.dt)
    try:
        viewer = mujoco.viewer.launch_passive(
            robot.model, robot.data, key_callback=keyboard.press, show_left_ui=ui,
            show_right_ui=ui,
        )  # fmt: skip
    except Exception as error:  # GLFW's failure to open a window is a RuntimeError or worse
        raise ConfigError(HEADLESS.format(why=str(error).splitlines()[0], run="RUN_DIR")) from None
    start = time.perf_counter()
    printed = synced = -1.0
    sim_t, episode = 0.0, 0
    velocity = measured(robot, obs)
    smooth = min(1.0, dt / SMOOTHING_S)
    with viewer:
        _follow(viewer, robot)
        overlay = Overlay(viewer)
        while viewer.is_running():
            wall = time.perf_counter() - start
            if seconds is not None and wall >= seconds:
                break
            with viewer.lock():
                changed = keyboard.apply()
                obs, _, terminated, truncated, _ = env.step(agent.act(obs))
                if terminated or truncated:
                    episode += 1
                    obs, _ = env.reset(seed=seed + episode, options=keyboard.reset_options())
                    start_episode(agent)
            sim_t += dt
            velocity += smooth * (measured(robot, obs) - velocity)
            labels, values = status(robot, keyboard, velocity, sim_t)
            overlay.text = (labels, values)
            if sim_t >= wall or wall - synced >= 0.25:  # behind real time: a frame each 0.25 s
                viewer.sync()
                synced = wall
            if changed or wall - printed >= 1.0:
                line = "  ".join(
                    f"{k} {v}" for k, v in zip(labels.split("\n"), values.split("\n"), strict=True)
                )
                print(f"agents.play: {line}", flush=True)  # fmt: skip
                printed = wall
            ahead = sim_t - (time.perf_counter() - start)
            if ahead > 0:  # real time at most
                time.sleep(ahead)
        overlay.close()
    env.close()


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="python -m agents.play", description=(__doc__ or "").split("\n")[0]
    )
    add_policy_arguments(parser, "play")
    parser.add_argument("--best", action="store_true", help="best_model/, not model/")
    parser.add_argument("--trust-pickle", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--seed", type=int, default=0, help="reset seed (default 0)")
    parser.add_argument("--command", metavar="VX,VY,WZ", help="the starting command (m/s, "
                        "m/s, rad/s; default 0,0,0: stand)")  # fmt: skip
    parser.add_argument("--seconds", type=float, metavar="T", help="close after T s of wall time")
    parser.add_argument("--ui", action="store_true", help="show the viewer's side panels")
    parser.add_argument("--torch-threads", type=integer_at_least(0), default=1,
                        help=argparse.SUPPRESS)  # fmt: skip
    args = parser.parse_args(argv)
    check_policy_arguments(parser, args)
    if args.seconds is not None and not args.seconds > 0:
        parser.error(f"--seconds must be > 0, got {args.seconds}")
    return args


def _command(text: str | None) -> np.ndarray | None:
    if text is None:
        return None
    try:
        values = np.array([float(v) for v in text.split(",")])
    except ValueError:
        values = np.zeros(0)
    if values.shape != (3,) or not np.isfinite(values).all():
        raise ConfigError(f"--command must be three finite numbers VX,VY,WZ, got {text!r}")
    return values


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    run = str(args.run_dir) if args.run_dir is not None else f"--open-loop {args.open_loop}"
    problem = display_problem()
    if problem is not None:
        print(f"agents.play: error: {HEADLESS.format(why=problem, run=run)}", file=sys.stderr)
        return 2
    try:
        from agents.evaluate import policy_of
        from agents.threads import set_torch_threads

        command = _command(args.command)
        agent, source = policy_of(args)
        set_torch_threads(args.torch_threads)
        print(f"agents.play: {source}; keys: arrows vx/vy, Page Up/Down yaw rate, Home stand, "
              "End next gait, Insert/Delete gait frequency (command prior)",
              flush=True)  # fmt: skip
        play(agent, command, args.seed, args.seconds, args.ui)
    except (ConfigError, OSError) as err:
        print(f"agents.play: error: {str(err).replace('RUN_DIR', run)}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
