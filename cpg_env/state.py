"""An env's whole dynamic state as named arrays, and back: what an exact resume saves.

:func:`get_state` walks a Gymnasium env from its outer wrapper to the robot and collects what
changes as it steps: the MuJoCo data, the random generator, the time limit's step count and
what cpg-env's own layers keep (the CPG, a task's command). :func:`set_state` puts that into a
fresh env built with the same id and keywords, which then continues bit for bit as the
original would have. The arrays are plain data (no pickle): numbers, booleans and, for
random generators, their state as JSON text.

cpg-env's classes take part through two methods, ``state_arrays() -> dict[str, ndarray]`` and
``load_state_arrays(arrays)``; any other wrapper that keeps state is refused by name.

Example:
    >>> import gymnasium as gym, numpy as np, cpg_env
    >>> from cpg_env.state import get_state, set_state
    >>> env = gym.make("cpg_env/Swimmer-v0")
    >>> _ = env.reset(seed=0)
    >>> for _ in range(5):
    ...     _ = env.step(np.zeros(env.action_space.shape, np.float32))
    >>> twin = gym.make("cpg_env/Swimmer-v0")
    >>> set_state(twin, get_state(env))
    >>> a = env.action_space.sample()
    >>> bool((env.step(a)[0] == twin.step(a)[0]).all())
    True
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium.envs.mujoco.mujoco_env import MujocoEnv
from gymnasium.wrappers import OrderEnforcing, PassiveEnvChecker, TimeLimit

__all__ = [
    "generator_from_text",
    "generator_text",
    "get_state",
    "mjdata_arrays",
    "load_mjdata_arrays",
    "set_state",
]

# Wrappers of gym.make whose state does not change what the env computes (the API checker
# is told on load that its checks are done).
_STATELESS: tuple[type, ...] = (PassiveEnvChecker,)
_BIT_GENERATORS = ("PCG64", "PCG64DXSM", "MT19937", "Philox", "SFC64")


# ---------------------------------------------------------------------------- generators
def generator_text(rng: np.random.Generator | None) -> np.ndarray:
    """A generator's state as JSON text in a 0-d array (``"null"`` for None)."""
    state = None if rng is None else rng.bit_generator.state
    return np.array(json.dumps(state))


def generator_from_text(text: Any) -> np.random.Generator | None:
    """The generator whose state :func:`generator_text` wrote."""
    state = json.loads(str(text))
    if state is None:
        return None
    name = state.get("bit_generator") if isinstance(state, dict) else None
    if name not in _BIT_GENERATORS:
        raise ValueError(f"generator state must name one of {_BIT_GENERATORS}, got {name!r}")
    bit_generator = getattr(np.random, name)()
    bit_generator.state = state
    return np.random.Generator(bit_generator)


# ---------------------------------------------------------------------------- MuJoCo data
_FIELDS: list[tuple[str, ...]] = []


def _array_fields(data: mujoco.MjData) -> tuple[str, ...]:
    """The names of MjData's array fields (the same for every model of a MuJoCo build)."""
    if not _FIELDS:
        names = (n for n in dir(data) if not n.startswith("_"))
        _FIELDS.append(tuple(n for n in names if isinstance(getattr(data, n), np.ndarray)))
    return _FIELDS[0]


def mjdata_arrays(data: mujoco.MjData) -> dict[str, np.ndarray]:
    """Copies of every array of ``data``, and its time.

    Beyond the integration state (``mj_getState``), the derived fields are kept too: an env
    may read one before its next step recomputes it (Gymnasium's Ant takes its position
    before a step from ``xpos``, which the last ``mj_step`` computed one physics step back).
    """
    arrays = {name: np.array(getattr(data, name)) for name in _array_fields(data)}
    arrays["time"] = np.array(data.time)
    return arrays


def load_mjdata_arrays(data: mujoco.MjData, arrays: Mapping[str, np.ndarray]) -> None:
    """Write :func:`mjdata_arrays` back. The arrays sized by the current contacts and
    constraints are written where their sizes agree; the next step recomputes them anyway."""
    data.time = float(arrays["time"])
    for name in _array_fields(data):
        target = getattr(data, name)
        value = arrays.get(name)
        if value is not None and value.shape == target.shape:
            target[...] = value


# ---------------------------------------------------------------------------- env stacks
def _layers(env: gym.Env) -> list[gym.Env]:
    """The layers from the outer wrapper down; a layer whose ``state_arrays`` hold the state of
    the envs below it (``holds_inner_state``: cpg_env.many_quadrupeds, whose inner env changes
    with the episode's robot) ends the walk."""
    layers = [env]
    while isinstance(layers[-1], gym.Wrapper) and not getattr(
        layers[-1], "holds_inner_state", False
    ):
        layers.append(layers[-1].env)
    return layers


def _layer_state(layer: gym.Env) -> dict[str, np.ndarray]:
    if isinstance(layer, TimeLimit):
        steps = layer._elapsed_steps  # noqa: SLF001  Gymnasium keeps no public counter
        return {"elapsed_steps": np.array(-1 if steps is None else steps)}
    if isinstance(layer, OrderEnforcing):
        return {"has_reset": np.array(layer.has_reset)}
    own: dict[str, np.ndarray] = {}
    if hasattr(layer, "state_arrays"):
        own = {f"own.{k}": v for k, v in layer.state_arrays().items()}
    if isinstance(layer, MujocoEnv):
        own.update({f"data.{k}": v for k, v in mjdata_arrays(layer.data).items()})
        own["np_random"] = generator_text(layer.np_random)
        return own
    if hasattr(layer, "state_arrays") or isinstance(layer, _STATELESS):
        return own
    raise TypeError(
        f"cannot save the state of {type(layer).__name__}: a layer of the env that keeps state "
        "must define state_arrays() and load_state_arrays()"
    )


def get_state(env: gym.Env) -> dict[str, np.ndarray]:
    """Every layer's state, keyed ``"<depth>.<Layer>.<name>"`` (depth 0: the outer wrapper).

    Raises:
        TypeError: a layer keeps state this module does not know how to save.
    """
    state: dict[str, np.ndarray] = {}
    for depth, layer in enumerate(_layers(env)):
        prefix = f"{depth}.{type(layer).__name__}."
        state.update({prefix + k: v for k, v in _layer_state(layer).items()})
    return state


def set_state(env: gym.Env, state: Mapping[str, np.ndarray]) -> None:
    """Put :func:`get_state`'s arrays into ``env``, built like the one they came from.

    Raises:
        ValueError: the arrays are of an env with other layers, or lack some.
    """
    layers = _layers(env)
    expected = set(get_state(env))
    if set(state) != expected:

        def layer_names(keys: Any) -> list[str]:
            return sorted({".".join(key.split(".")[:2]) for key in keys})

        raise ValueError(
            f"env state of the layers {layer_names(state)} with {len(state)} arrays; the env "
            f"has {layer_names(expected)} with {len(expected)}"
        )
    for depth, layer in enumerate(layers):
        prefix = f"{depth}.{type(layer).__name__}."
        mine = {k[len(prefix) :]: v for k, v in state.items() if k.startswith(prefix)}
        _load_layer(layer, mine)


def _load_layer(layer: gym.Env, arrays: Mapping[str, np.ndarray]) -> None:
    if isinstance(layer, TimeLimit):
        steps = int(arrays["elapsed_steps"])
        elapsed: Any = None if steps < 0 else steps  # Gymnasium annotates it as None
        layer._elapsed_steps = elapsed  # noqa: SLF001
        return
    if isinstance(layer, OrderEnforcing):
        layer._has_reset = bool(arrays["has_reset"])  # noqa: SLF001
        return
    if isinstance(layer, PassiveEnvChecker):
        # The API checks ran on the env the state came from; a second run would compare
        # this step's data with a reset that never happened here.
        layer.checked_reset = layer.checked_step = layer.checked_data_reuse = True
        return
    if hasattr(layer, "load_state_arrays"):
        layer.load_state_arrays({k[4:]: v for k, v in arrays.items() if k.startswith("own.")})
    if isinstance(layer, MujocoEnv):
        load_mjdata_arrays(
            layer.data, {k[5:]: v for k, v in arrays.items() if k.startswith("data.")}
        )
        layer._np_random = generator_from_text(arrays["np_random"])  # noqa: SLF001
