"""Export a trained run for a robot: ``policy.onnx`` and ``deploy.json``.

    python -m agents.export RUN_DIR --out DIR [--best]

``policy.onnx`` is the deterministic actor with the run's observation normalisation folded in:
input ``observation`` (float64, ``[batch, observation size]``), output ``action`` (float32,
``[batch, action size]``, clipped to the action space, as SB3's ``predict`` and RLlib's env
runners do). The
graph is written from the weights (``Gemm`` and activation nodes), so what it computes is
plain to read. ``deploy.json`` is the env's deploy contract (:func:`cpg_env.contract.
deploy_contract`) plus the policy's file, hash and normalisation and the run's config and its
hash. :class:`cpg_env.deploy.Controller` runs the two on NumPy and onnxruntime alone.

Needs the ``deploy`` extra (``onnx``, ``onnxruntime``). Either backend's MLP exports: SB3's
PPO ``MlpPolicy``, the deterministic actors of SAC, TD3, TQC and CrossQ (``tanh`` output
unscaled into the bounds; CrossQ's batch renormalisation folded into the next Linear layer),
RLlib's default PPO module. Any other policy (a recurrent one, gSDE, another feature
extractor) is refused with one line and exit 2.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.errors import ConfigError
from agents.rundir import atomic_write, load_run_config

__all__ = ["Mlp", "export_run", "main", "mlp_of_agent", "onnx_model", "write_export"]

ACTIVATIONS = {"Tanh": "Tanh", "ReLU": "Relu", "ELU": "Elu", "Sigmoid": "Sigmoid"}


@dataclass(frozen=True)
class Mlp:
    """A deterministic actor as plain arrays:
    ``action = clip(offset + scale * f(norm(obs)), low, high)``.

    ``layers``: ``(W (out, in), b (out,), activation or None)`` in order; ``norm``: the
    observation normalisation ``clip((obs - mean) / divisor, -clip, clip)``, or None."""

    layers: tuple[tuple[np.ndarray, np.ndarray, str | None], ...]
    norm: dict[str, Any] | None
    low: np.ndarray
    high: np.ndarray
    scale: np.ndarray | float = 1.0
    offset: np.ndarray | float = 0.0


def _layers(modules: list[Any], rows: int | None = None) -> list[tuple[Any, Any, str | None]]:
    """Linear layers and their activations from torch leaf modules in order (a ConfigError
    naming any other module); ``rows``: keep the last layer's first ``rows`` outputs (the
    Gaussian's means of a head that also outputs its log-stds)."""
    import torch

    layers: list[tuple[Any, Any, str | None]] = []
    affine: tuple[np.ndarray, np.ndarray] | None = None  # a batch renorm's, for the next Linear
    for module in modules:
        if type(module).__name__ == "BatchRenorm1d":
            # as in evaluation (predict): x * a + c per feature, folded into the next Linear
            a, c = _renorm_affine(module)
            affine = (a, c) if affine is None else (affine[0] * a, affine[1] * a + c)
        elif isinstance(module, torch.nn.Linear):
            weight, bias = (p.detach().cpu().numpy().astype(np.float64)
                            for p in (module.weight, module.bias))  # fmt: skip
            if affine is not None:
                bias = bias + weight @ affine[1]
                weight = weight * affine[0][None, :]
                affine = None
            layers.append((weight.astype(np.float32), bias.astype(np.float32), None))
        elif type(module).__name__ in ACTIVATIONS and layers and layers[-1][2] is None:
            w, b, _ = layers[-1]
            layers[-1] = (w, b, ACTIVATIONS[type(module).__name__])
        else:
            raise ConfigError(
                f"only MLP policies export (Linear layers and {', '.join(ACTIVATIONS)}), got "
                f"the layer {module!r}"
            )
    if not layers:
        raise ConfigError("the policy has no Linear layer to export")
    if affine is not None:
        raise ConfigError("the policy ends in a batch normalisation: no Linear to fold it into")
    if rows is not None:
        w, b, activation = layers[-1]
        layers[-1] = (w[:rows], b[:rows], activation)
    return layers


def _renorm_affine(module: Any) -> tuple[np.ndarray, np.ndarray]:
    """sb3-contrib's BatchRenorm1d in evaluation mode as ``x * a + c`` (float64)."""
    mean, var = (
        t.detach().cpu().numpy().astype(np.float64) for t in (module.ra_mean, module.ra_var)
    )
    a = 1.0 / np.sqrt(var + float(module.eps))
    c = -mean * a
    if module.affine:
        scale, bias = (
            t.detach().cpu().numpy().astype(np.float64) for t in (module.scale, module.bias)
        )
        a, c = a * scale, c * scale + bias
    return a, c


def _off_policy_layers(agent: Any) -> list[tuple[Any, Any, str | None]]:
    """The deterministic actor of SAC, TQC, CrossQ (``tanh`` of the Gaussian's mean) or TD3
    (its ``mu`` network, ending in ``tanh``): outputs in [-1, 1]."""
    actor = agent.model.policy.actor
    algo = agent.config.get("algo", "ppo")
    if getattr(actor, "use_sde", False):
        raise ConfigError(f"only actors without gSDE export, got {algo} with use_sde: true")
    if hasattr(actor, "latent_pi"):  # SAC, TQC, CrossQ
        if type(actor.mu).__name__ != "Linear":
            raise ConfigError(f"only a Linear mean head exports, got {type(actor.mu).__name__}")
        layers = _layers([*actor.latent_pi, actor.mu])
        w, b, activation = layers[-1]
        if activation is not None:
            raise ConfigError(f"the actor's mean head has an activation of its own ({activation})")
        layers[-1] = (w, b, "Tanh")
        return layers
    layers = _layers(list(actor.mu))  # TD3: Linear, ReLU, ..., Linear, Tanh
    if layers[-1][2] != "Tanh":
        raise ConfigError("the TD3 actor does not end in tanh")
    return layers


def _sb3_mlp(agent: Any) -> Mlp:
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.common.torch_layers import FlattenExtractor

    policy = agent.model.policy
    space = agent.model.action_space
    low, high = np.asarray(space.low, dtype=np.float64), np.asarray(space.high, dtype=np.float64)
    if agent.config.get("algo", "ppo") in ("sac", "td3", "tqc", "crossq"):
        if not isinstance(policy.actor.features_extractor, FlattenExtractor):
            raise ConfigError(
                f"only MLP policies export, got the feature extractor "
                f"{type(policy.actor.features_extractor).__name__}"
            )
        # SB3 unscales the squashed action from [-1, 1] into the space's bounds
        return Mlp(tuple(_off_policy_layers(agent)), _normalisation(agent), low, high,
                   scale=(high - low) / 2.0, offset=(high + low) / 2.0)  # fmt: skip
    if not isinstance(policy, ActorCriticPolicy) or getattr(policy, "squash_output", False):
        raise ConfigError(
            f"only MLP actor-critic and off-policy actor policies export, got "
            f"{type(policy).__name__} (algo {agent.config.get('algo', 'ppo')})"
        )
    if hasattr(policy, "lstm_actor"):  # RecurrentPPO: its LSTM state is not an MLP's
        raise ConfigError(
            f"recurrent policies (an LSTM) do not export, got {type(policy).__name__} "
            f"(algo {agent.config.get('algo', 'ppo')})"
        )
    if not isinstance(policy.pi_features_extractor, FlattenExtractor):
        raise ConfigError(
            f"only MLP policies export, got the feature extractor "
            f"{type(policy.pi_features_extractor).__name__}"
        )
    layers = _layers([*policy.mlp_extractor.policy_net, policy.action_net])
    return Mlp(tuple(layers), _normalisation(agent), np.asarray(space.low), np.asarray(space.high))


def _normalisation(agent: Any) -> dict[str, Any] | None:
    """VecNormalize's observation normalisation as arrays, or None."""
    if agent.normalizer is None or not agent.normalizer.norm_obs:
        return None
    rms, eps = agent.normalizer.obs_rms, float(agent.normalizer.epsilon)
    return {"mean": np.asarray(rms.mean, dtype=np.float64),
            "divisor": np.sqrt(np.asarray(rms.var, dtype=np.float64) + eps),
            "clip": float(agent.normalizer.clip_obs)}  # fmt: skip


# RLlib's MeanStdFilter divides by std + this (ray.rllib.utils.numpy.SMALL_NUMBER)
RLLIB_SMALL_NUMBER = 1e-6


def _rllib_mlp(agent: Any) -> Mlp:
    """RLlib's default PPO module: its actor encoder (or the shared one), then the pi head,
    whose first half of outputs are the Gaussian's means; the MeanStdFilter; the action
    unsquashed from [-1, 1] into the space (``normalize_actions``) or clipped into it."""
    leaves = [
        (name, module) for name, module in agent.module.named_modules()
        if not list(module.children())
    ]  # fmt: skip
    actor = [m for n, m in leaves if n.startswith(("encoder.actor_encoder.", "encoder.encoder."))]
    head = [m for n, m in leaves if n.startswith("pi.")]
    if (
        not actor
        or not head
        or len(actor)
        + len(head)
        + sum(n.startswith(("vf.", "encoder.critic_encoder.")) for n, _ in leaves)
        != len(leaves)
    ):
        raise ConfigError(
            f"only RLlib's default MLP module exports, got {type(agent.module).__name__}"
        )
    space = agent.action_space
    size = int(np.prod(space.shape))
    layers = _layers([*actor, *head], rows=size)
    norm = None
    f = agent.filter
    if f is not None:
        stats = f.running_stats
        norm = {"mean": np.asarray(stats.mean, dtype=np.float64) if f.demean else np.zeros(size),
                "divisor": np.asarray(stats.std, dtype=np.float64) + RLLIB_SMALL_NUMBER
                if f.destd else np.ones(size), "clip": float(f.clip or np.inf)}  # fmt: skip
    low, high = np.asarray(space.low, dtype=np.float64), np.asarray(space.high, dtype=np.float64)
    if agent.normalize_actions:
        return Mlp(tuple(layers), norm, low, high, (high - low) / 2.0, low + (high - low) / 2.0)
    if agent.clip_actions:
        return Mlp(tuple(layers), norm, low, high)
    return Mlp(tuple(layers), norm, np.full(size, -np.inf), np.full(size, np.inf))


def mlp_of_agent(agent: Any) -> Mlp:
    """The :class:`Mlp` of a loaded agent of either backend
    (:func:`agents.backends.load_agent`); a ConfigError naming what is not an MLP."""
    if hasattr(agent, "module"):  # agents.rllib.agent.RLlibAgent
        return _rllib_mlp(agent)
    return _sb3_mlp(agent)


def onnx_model(mlp: Mlp, observation_size: int) -> Any:
    """The ONNX model of ``mlp``: normalisation in float64, the network in float32."""
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    nodes, inits = [], []

    def const(name: str, value: np.ndarray) -> str:
        inits.append(numpy_helper.from_array(value, name))
        return name

    x = "observation"
    if mlp.norm is not None:
        divisor = np.asarray(mlp.norm["divisor"], dtype=np.float64)
        nodes += [
            helper.make_node("Sub", [x, const("obs_mean", mlp.norm["mean"])], ["centred"]),
            helper.make_node("Div", ["centred", const("obs_divisor", divisor)], ["scaled"]),
            helper.make_node(
                "Clip",
                [
                    "scaled",
                    const("obs_low", np.array(-mlp.norm["clip"])),
                    const("obs_high", np.array(mlp.norm["clip"])),
                ],  # fmt: skip
                ["normalised"],
            ),
        ]
        x = "normalised"
    nodes.append(helper.make_node("Cast", [x], ["h0"], to=TensorProto.FLOAT))
    x = "h0"
    for i, (w, b, activation) in enumerate(mlp.layers):
        y = f"linear{i}"
        nodes.append(helper.make_node(
            "Gemm", [x, const(f"w{i}", w), const(f"b{i}", b)], [y], transB=1
        ))  # fmt: skip
        if activation is not None:
            nodes.append(helper.make_node(activation, [y], [f"h{i + 1}"]))
            y = f"h{i + 1}"
        x = y
    size = mlp.layers[-1][0].shape[0]
    if not (np.all(np.asarray(mlp.scale) == 1.0) and np.all(np.asarray(mlp.offset) == 0.0)):
        scale = np.broadcast_to(np.asarray(mlp.scale, dtype=np.float32), (size,)).copy()
        offset = np.broadcast_to(np.asarray(mlp.offset, dtype=np.float32), (size,)).copy()
        nodes += [
            helper.make_node("Mul", [x, const("act_scale", scale)], ["scaled_action"]),
            helper.make_node("Add", ["scaled_action", const("act_offset", offset)], ["shifted"]),
        ]
        x = "shifted"
    low, high = mlp.low.astype(np.float32), mlp.high.astype(np.float32)
    nodes.append(helper.make_node("Max", [x, const("act_low", low)], ["above_low"]))
    nodes.append(helper.make_node("Min", ["above_low", const("act_high", high)], ["action"]))
    graph = helper.make_graph(
        nodes,
        "cpg_env_policy",
        [helper.make_tensor_value_info("observation", TensorProto.DOUBLE,
                                       ["batch", observation_size])],
        [helper.make_tensor_value_info("action", TensorProto.FLOAT, ["batch", size])],
        inits,
    )  # fmt: skip
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8  # read by onnxruntime 1.16 and newer
    onnx.checker.check_model(model)
    return model


def config_hash(config: dict[str, Any]) -> str:
    """sha256 of a run's resolved config as canonical JSON."""
    return hashlib.sha256(json.dumps(config, sort_keys=True, default=str).encode()).hexdigest()


def export_run(run_dir: str | Path, out: str | Path, best: bool = False) -> dict[str, Any]:
    """Write ``policy.onnx`` and ``deploy.json`` of a run into ``out``; return the contract."""
    run_dir, out = Path(run_dir), Path(out)
    if not run_dir.is_dir():
        raise ConfigError(f"run directory not found: {run_dir}")
    config = load_run_config(run_dir)  # an RLlib run's refuses here without Ray installed
    import gymnasium as gym

    import cpg_env  # noqa: F401  registers the ids
    from agents.backends import load_agent
    from agents.config import registry_id

    agent = load_agent(run_dir, best=best)
    mlp = mlp_of_agent(agent)
    env = gym.make(registry_id(config["env_id"]), **config["env_kwargs"])
    run = {
        "config_sha256": config_hash(config),
        "env_id": config["env_id"],
        "env_kwargs": config["env_kwargs"],
        "backend": config.get("backend", "sb3"),
        "seed": config.get("seed"),
        "source": getattr(agent, "source", ""),
    }
    try:
        return write_export(env, mlp, out, run)
    finally:
        env.close()


def write_export(
    env: Any, mlp: Mlp, out: str | Path, run: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Write ``policy.onnx`` of ``mlp`` and ``deploy.json`` of ``env`` (a made env, the one the
    policy acts in) and ``run`` (what the policy was trained by) into ``out``; return the
    contract."""
    from cpg_env.contract import deploy_contract
    from cpg_env.deploy import CONTRACT_FILE, INPUT_NAME, OUTPUT_NAME, POLICY_FILE

    out = Path(out)
    try:
        contract = deploy_contract(env)
    except ValueError as err:  # what the contract cannot hold yet: one line, exit 2
        raise ConfigError(str(err)) from None
    size = contract["observation"]["size"]
    data = onnx_model(mlp, size).SerializeToString()
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(out / POLICY_FILE, data)
    contract["policy"] = {
        "file": POLICY_FILE,
        "sha256": hashlib.sha256(data).hexdigest(),
        "input": INPUT_NAME,
        "output": OUTPUT_NAME,
        "observation_normalization": None
        if mlp.norm is None
        else {"folded_in": True, **{k: np.asarray(v).tolist() for k, v in mlp.norm.items()}},
        "layers": [[int(w.shape[1]), int(w.shape[0]), act] for w, _, act in mlp.layers],
    }
    contract["run"] = run
    atomic_write(out / CONTRACT_FILE, json.dumps(contract, indent=1, default=str) + "\n")
    return contract


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="python -m agents.export",
        description="Write a trained run's policy.onnx and deploy.json (cpg_env.deploy runs them).",
    )
    parser.add_argument("run_dir", type=Path, help="the run directory (train.py's --run-dir)")
    parser.add_argument("--out", type=Path, required=True, help="folder to write into")
    parser.add_argument("--best", action="store_true", help="export best_model/ instead")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        contract = export_run(args.run_dir, args.out, args.best)
    except ImportError as err:
        print(f"agents.export: error: {err.name} is missing: pip install -e \".[deploy]\"",
              file=sys.stderr)  # fmt: skip
        return 2
    except (ConfigError, OSError) as err:
        print(f"agents.export: error: {err}", file=sys.stderr)
        return 2
    obs, act = contract["observation"]["size"], contract["action"]["size"]
    print(f"agents.export: wrote {args.out / 'policy.onnx'} ({obs} -> {act}) and "
          f"{args.out / 'deploy.json'} ({contract['layer']['kind']} layer, "
          f"{contract['env_id']})")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
