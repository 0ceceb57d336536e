"""One foot-space policy for several quadrupeds (after ManyQuadrupeds, Shafiee et al. 2023):
``cpg_env/QuadrupedsFoot-v0`` is the Go1's, Spot's and Barkour's foot-space CPG envs behind one
observation and action space, one robot per episode.

The foot-space action means the same on every robot (CPG-RL's amplitude ``mu`` in [1, 2],
frequency, step directions), and each robot's layer scales it to its own body through its step
length and body height (the robot modules' ``foot_kwargs``), as ManyQuadrupeds scales step
length and height per robot. The observation is the robots' shared layout (the task's 52
values, then the CPG's) followed by the robot's size, so that one policy can tell them apart.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

__all__ = ["ROBOTS", "ManyQuadrupedsFoot"]

FloatArray = NDArray[np.float64]

ROBOTS = ("Go1", "Spot", "Barkour")
# Seeds of the robots' envs on a seeded reset: seed + k * _STRIDE for the k-th robot.
_STRIDE = 1_000_003


class ManyQuadrupedsFoot(gym.Wrapper, gym.utils.EzPickle):
    """The foot-space CPG env of each of ``robots`` (:func:`cpg_env.robots.make_foot`, with
    ``**kwargs``), one of them per episode.

    Each reset draws the robot uniformly (from :attr:`robot_rng`, seeded by a seeded reset);
    ``reset(options={"robot": name})`` picks it (and passes the other options on). A seeded
    reset seeds every robot's env (``seed + k * 1000003`` for the k-th), so episodes repeat
    with the seed. Between resets this wrapper's ``env`` (and ``unwrapped``) is the episode's
    robot, so what reads the robot (``agents.evaluate``'s tracking, energy and video) reads it.

    Observation: the robots' shared observation (the velocity-command task's 52 values and the
    foot-space CPG's features), then ``robot_size``: the legs' length (thigh plus calf, m) and
    the layer's body height (m) of the episode's robot. ``info["robot"]``: its name. Action:
    the robots' shared foot-space action.

    Args:
        robots: names of robots with a foot-space CPG (:data:`cpg_env.robots.ROBOTS`), at least
            one; their observation and action spaces must agree.
        **kwargs: the foot-space ids' keywords, for every robot (``step_direction``,
            ``command_schedule``, ...).

    Example:
        >>> import gymnasium as gym, cpg_env
        >>> env = gym.make("cpg_env/QuadrupedsFoot-v0")
        >>> obs, info = env.reset(seed=0)
        >>> obs.shape, info["robot"] in ("Go1", "Spot", "Barkour")
        ((70,), True)
    """

    # A dict on the class: gymnasium.make checks a creator's metadata before building it, and a
    # Wrapper's own is a property (Gymnasium 1.2 refuses that).
    metadata: dict[str, Any] = {  # noqa: RUF012  Gymnasium's own attribute
        "render_modes": ["human", "rgb_array", "depth_array", "rgbd_tuple"],
        "render_fps": 50,
    }

    def __init__(self, robots: Sequence[str] = ROBOTS, **kwargs: Any) -> None:
        from cpg_env.robots import ROBOTS as REGISTRY
        from cpg_env.robots import make_foot

        gym.utils.EzPickle.__init__(self, robots, **kwargs)
        names = [robots] if isinstance(robots, str) else list(robots)
        with_foot = [r.name for r in REGISTRY.values() if r.foot_space]
        if not names or any(n not in with_foot for n in names) or len(set(names)) < len(names):
            raise ValueError(
                f"robots must name distinct robots with a foot-space CPG, {with_foot}, got "
                f"{robots!r}"
            )
        self.envs = {name: make_foot(name, **kwargs) for name in names}
        first = self.envs[names[0]]
        for name, env in self.envs.items():
            if env.observation_space.shape != first.observation_space.shape or (
                env.action_space != first.action_space
            ):
                raise ValueError(
                    f"robots must share spaces: {name} has observation "
                    f"{env.observation_space.shape} and action {env.action_space}, "
                    f"{names[0]} {first.observation_space.shape} and {first.action_space}"
                )
        super().__init__(first)
        self.robots = tuple(names)
        #: each robot's size features, (legs' length, body height), m
        self.sizes = {
            name: np.array(
                [float(env.legs.thigh[0] + env.legs.calf[0]), env.trajectory.body_height]
            )
            for name, env in self.envs.items()
        }
        base = first.observation_space
        assert isinstance(base, spaces.Box)
        self.observation_space = spaces.Box(
            np.concatenate([base.low, np.zeros(2)]),
            np.concatenate([base.high, np.full(2, np.inf)]),
            dtype=np.float64,
        )
        self.action_space = first.action_space
        self.observation_structure = {**first.observation_structure, "robot_size": 2}
        self.robot = names[0]
        #: the robot draws' own generator (a wrapper's np_random is its env's)
        self.robot_rng = np.random.default_rng()

    #: the state (cpg_env.state) of every robot's env is in :meth:`state_arrays`
    holds_inner_state = True

    def state_arrays(self) -> dict[str, np.ndarray]:
        """The episode's robot, the robot draws' generator and every robot's env state (its
        layers and MuJoCo data, cpg_env.state), keyed ``<robot>.<key>``."""
        from cpg_env.state import generator_text, get_state

        arrays = {"robot": np.array(self.robots.index(self.robot)),
                  "robot_rng": generator_text(self.robot_rng)}  # fmt: skip
        for name, env in self.envs.items():
            arrays.update({f"{name}.{k}": v for k, v in get_state(env).items()})
        return arrays

    def load_state_arrays(self, arrays: dict[str, Any]) -> None:
        from cpg_env.state import generator_from_text, set_state

        self.robot = self.robots[int(arrays["robot"])]
        self.env = self.envs[self.robot]
        rng = generator_from_text(arrays["robot_rng"])
        if rng is None:
            raise ValueError("many quadrupeds state: robot_rng must be a generator's state")
        self.robot_rng = rng
        for name, env in self.envs.items():
            prefix = f"{name}."
            set_state(env, {k[len(prefix) :]: v for k, v in arrays.items() if k.startswith(prefix)})

    def _observation(self, obs: np.ndarray) -> FloatArray:
        return np.concatenate([obs, self.sizes[self.robot]])

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[FloatArray, dict[str, Any]]:
        if seed is not None:
            self.robot_rng = np.random.default_rng(seed)
        options = dict(options or {})
        robot = options.pop("robot", None)
        drawn = self.robots[int(self.robot_rng.integers(len(self.robots)))]  # drawn all the same
        if robot is None:
            robot = drawn
        elif robot not in self.envs:
            raise ValueError(f"options['robot'] must be one of {list(self.robots)}, got {robot!r}")
        self.robot, self.env = robot, self.envs[robot]
        if seed is not None:  # every robot's stream seeded, so that any episode repeats
            for k, (name, env) in enumerate(self.envs.items()):
                if name != robot:
                    env.reset(seed=seed + k * _STRIDE)
            k = self.robots.index(robot)
            obs, info = self.env.reset(seed=seed + k * _STRIDE, options=options or None)
        else:
            obs, info = self.env.reset(options=options or None)
        info["robot"] = robot
        return self._observation(obs), info

    def step(self, action: Any) -> tuple[FloatArray, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["robot"] = self.robot
        return self._observation(obs), float(reward), terminated, truncated, info

    def close(self) -> None:
        for env in self.envs.values():
            env.close()
