"""PPO with continuous actions on a CPG robot: one file in CleanRL's style, on Gymnasium 1.x.

    python examples/cleanrl_ppo.py [--env-id cpg_env:cpg_env/Swimmer-v0] [--total-timesteps N]
        [--num-envs 1] [--num-steps 2048] [--seed 1] [--torch-threads 1]   (--help lists all)

The algorithm of CleanRL's ``ppo_continuous_action.py`` (the same wrapper stack, network,
GAE and clipped losses, CleanRL's defaults), written for Gymnasium 1.x: ``TransformObservation``
is given its observation space, and the vector env resets a finished sub-env in the same step
(``AutoresetMode.SAME_STEP``), so the rollout reads as in CleanRL and a truncated episode's
last observation is at hand to bootstrap from. Prints one plain line per update. Any
registered id with Box actions works; the ``cpg_env:`` prefix makes ``gym.make`` import the
package. Runs on the CPU.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import random
import sys
import time
import typing
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch
import torch.nn as nn
import torch.optim as optim
from torch.distributions.normal import Normal


@dataclass(frozen=True)
class Args:
    env_id: str = "cpg_env:cpg_env/Swimmer-v0"
    """the id of the environment"""
    seed: int = 1
    """seed of the experiment (Python, NumPy, torch and the envs)"""
    torch_threads: int = 1
    """torch's CPU threads; 1 is fastest for networks this small on a shared machine, 0 keeps
    torch's default"""
    total_timesteps: int = 1_000_000
    """total timesteps of the experiment"""
    max_episode_steps: int | None = None
    """cut episodes at this many steps; None keeps the limit the id is registered with"""
    learning_rate: float = 3e-4
    """the learning rate of the optimizer"""
    num_envs: int = 1
    """the number of parallel environments"""
    num_steps: int = 2048
    """the number of steps to run in each environment per policy rollout"""
    anneal_lr: bool = True
    """anneal the learning rate linearly to 0 over the run"""
    gamma: float = 0.99
    """the discount factor gamma"""
    gae_lambda: float = 0.95
    """the lambda for the generalized advantage estimation"""
    num_minibatches: int = 32
    """the number of mini-batches"""
    update_epochs: int = 10
    """the number of epochs over each rollout"""
    norm_adv: bool = True
    """normalize the advantages per mini-batch"""
    clip_coef: float = 0.2
    """the surrogate clipping coefficient"""
    clip_vloss: bool = True
    """clip the value loss as in the PPO paper"""
    ent_coef: float = 0.0
    """coefficient of the entropy bonus"""
    vf_coef: float = 0.5
    """coefficient of the value loss"""
    max_grad_norm: float = 0.5
    """the maximum norm for the gradient clipping"""
    target_kl: float | None = None
    """stop an update's epochs early once the approximate KL exceeds this"""

    def __post_init__(self) -> None:
        self._sanity_checks()

    def _sanity_checks(self) -> None:
        for name in ("num_envs", "num_steps", "num_minibatches", "update_epochs"):
            if getattr(self, name) < 1:
                raise ValueError(f"--{name.replace('_', '-')} must be at least 1, got "
                                 f"{getattr(self, name)}")  # fmt: skip
        if self.batch_size % self.num_minibatches:
            raise ValueError(f"--num-minibatches must divide num_envs * num_steps = "
                             f"{self.batch_size}, got {self.num_minibatches}")  # fmt: skip
        if self.total_timesteps < self.batch_size:
            raise ValueError(f"--total-timesteps must be at least num_envs * num_steps = "
                             f"{self.batch_size}, got {self.total_timesteps}")  # fmt: skip

    @property
    def batch_size(self) -> int:
        return self.num_envs * self.num_steps

    @property
    def minibatch_size(self) -> int:
        return self.batch_size // self.num_minibatches

    @property
    def num_iterations(self) -> int:
        return self.total_timesteps // self.batch_size


def field_docs(cls: type) -> dict[str, str]:
    """The docstring under each field of a dataclass, as CleanRL writes them for tyro."""
    body = typing.cast(ast.ClassDef, ast.parse(inspect.getsource(cls)).body[0]).body
    return {
        node.target.id: " ".join(str(doc.value.value).split())
        for node, doc in zip(body, body[1:], strict=False)
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
        if isinstance(doc, ast.Expr) and isinstance(doc.value, ast.Constant)
    }


def parse_args(argv: Sequence[str] | None = None) -> Args:
    """Args from the command line: one flag per field, ``--no-X`` for the booleans."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    docs, hints = field_docs(Args), typing.get_type_hints(Args)
    for field in dataclasses.fields(Args):
        flag, kind = "--" + field.name.replace("_", "-"), hints[field.name]
        helptext = f"{docs[field.name]} (default: {field.default})"
        if kind is bool:
            parser.add_argument(flag, action=argparse.BooleanOptionalAction, help=helptext)
        else:  # int, float, str, or X | None
            kind = next(k for k in typing.get_args(kind) or (kind,) if k is not type(None))
            parser.add_argument(flag, type=kind, metavar=kind.__name__.upper(), help=helptext)
    given = {k: v for k, v in vars(parser.parse_args(argv)).items() if v is not None}
    try:
        return Args(**given)
    except ValueError as err:
        parser.error(str(err))


def make_env(env_id: str, gamma: float, max_episode_steps: int | None) -> Callable[[], gym.Env]:
    def thunk() -> gym.Env:
        env = gym.make(env_id, max_episode_steps=max_episode_steps)
        env = gym.wrappers.FlattenObservation(env)  # for Dict observation spaces
        env = gym.wrappers.RecordEpisodeStatistics(env)
        env = gym.wrappers.ClipAction(env)
        env = gym.wrappers.NormalizeObservation(env)
        env = gym.wrappers.TransformObservation(
            env, lambda obs: np.clip(obs, -10, 10), env.observation_space
        )
        env = gym.wrappers.NormalizeReward(env, gamma=gamma)
        return gym.wrappers.TransformReward(env, lambda r: float(np.clip(float(r), -10, 10)))

    return thunk


class SetupError(Exception):
    """The environment cannot be made, or is not one this PPO can train on."""


def make_envs(args: Args) -> gym.vector.SyncVectorEnv:
    """The vector env of ``args.num_envs`` wrapped copies, or a SetupError saying why not."""
    try:
        probe = gym.make(args.env_id)
    except (gym.error.Error, ImportError) as err:
        hint = ""
        if ":" not in args.env_id and "/" in args.env_id:
            hint = (
                f" (to import its package first, write {args.env_id.split('/')[0]}:{args.env_id})"
            )
        first_line = str(err).strip().splitlines()[0]
        raise SetupError(f"cannot make --env-id {args.env_id!r}: {first_line}{hint}") from err
    action_space = probe.action_space
    probe.close()
    if not isinstance(action_space, gym.spaces.Box):
        raise SetupError(f"--env-id {args.env_id!r} has {action_space} actions, expected "
                         "continuous (Box) ones")  # fmt: skip
    thunks = [make_env(args.env_id, args.gamma, args.max_episode_steps)] * args.num_envs
    return gym.vector.SyncVectorEnv(thunks, autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)


def layer_init(layer: nn.Linear, std: float = np.sqrt(2), bias_const: float = 0.0) -> nn.Linear:
    torch.nn.init.orthogonal_(layer.weight, std)
    torch.nn.init.constant_(layer.bias, bias_const)
    return layer


class Agent(nn.Module):
    """CleanRL's actor-critic: two tanh MLPs (64, 64), a state-independent log std."""

    def __init__(self, obs_dim: int, act_dim: int) -> None:
        super().__init__()
        self.critic = nn.Sequential(
            layer_init(nn.Linear(obs_dim, 64)),
            nn.Tanh(),
            layer_init(nn.Linear(64, 64)),
            nn.Tanh(),
            layer_init(nn.Linear(64, 1), std=1.0),
        )
        self.actor_mean = nn.Sequential(
            layer_init(nn.Linear(obs_dim, 64)),
            nn.Tanh(),
            layer_init(nn.Linear(64, 64)),
            nn.Tanh(),
            layer_init(nn.Linear(64, act_dim), std=0.01),
        )
        self.actor_logstd = nn.Parameter(torch.zeros(1, act_dim))

    def get_value(self, x: torch.Tensor) -> torch.Tensor:
        return self.critic(x)

    def get_action_and_value(
        self, x: torch.Tensor, action: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        action_mean = self.actor_mean(x)
        probs = Normal(action_mean, self.actor_logstd.expand_as(action_mean).exp())
        if action is None:
            action = probs.sample()
        return action, probs.log_prob(action).sum(1), probs.entropy().sum(1), self.critic(x)


@dataclass
class Rollout:
    """One rollout, ``(num_steps, num_envs, ...)``; ``dones[t]`` marks ``obs[t]`` as the first
    observation of an episode (CleanRL's convention). ``next_obs``/``next_done`` carry over."""

    obs: torch.Tensor
    actions: torch.Tensor
    logprobs: torch.Tensor
    rewards: torch.Tensor
    dones: torch.Tensor
    values: torch.Tensor
    next_obs: torch.Tensor
    next_done: torch.Tensor

    @classmethod
    def empty(cls, args: Args, envs: gym.vector.SyncVectorEnv, first_obs: np.ndarray) -> Rollout:
        steps = (args.num_steps, args.num_envs)
        obs_shape = typing.cast(tuple[int, ...], envs.single_observation_space.shape)
        act_shape = typing.cast(tuple[int, ...], envs.single_action_space.shape)
        return cls(
            obs=torch.zeros(steps + obs_shape),
            actions=torch.zeros(steps + act_shape),
            logprobs=torch.zeros(steps),
            rewards=torch.zeros(steps),
            dones=torch.zeros(steps),
            values=torch.zeros(steps),
            next_obs=torch.as_tensor(first_obs, dtype=torch.float32),
            next_done=torch.zeros(args.num_envs),
        )


def bootstrap_truncated(agent: Agent, infos: dict, truncated: np.ndarray) -> torch.Tensor:
    """V(final observation) where an episode was truncated and not terminated, 0 elsewhere: a
    time limit is not a terminal state, so its last reward is topped up with the value it cut."""
    cut = np.flatnonzero(truncated)
    values = torch.zeros(len(truncated))
    if len(cut):
        final_obs = torch.as_tensor(np.stack(infos["final_obs"][cut]), dtype=torch.float32)
        with torch.no_grad():
            values[cut] = agent.get_value(final_obs).flatten()
    return values


def collect(agent: Agent, envs: gym.vector.SyncVectorEnv, buf: Rollout, args: Args) -> list[float]:
    """Fill ``buf`` with ``args.num_steps`` steps of every env; the returns of episodes ended."""
    returns: list[float] = []
    for step in range(args.num_steps):
        buf.obs[step], buf.dones[step] = buf.next_obs, buf.next_done
        with torch.no_grad():
            action, logprob, _, value = agent.get_action_and_value(buf.next_obs)
        buf.actions[step], buf.logprobs[step], buf.values[step] = action, logprob, value.flatten()
        next_obs, reward, terminations, truncations, infos = envs.step(action.numpy())
        buf.rewards[step] = torch.as_tensor(reward, dtype=torch.float32)
        if "final_info" in infos:
            cut = truncations & ~terminations & infos["_final_obs"]
            buf.rewards[step] += args.gamma * bootstrap_truncated(agent, infos, cut)
            final = infos["final_info"]
            if "episode" in final:  # from RecordEpisodeStatistics
                returns += final["episode"]["r"][final["_episode"]].tolist()
        buf.next_obs = torch.as_tensor(next_obs, dtype=torch.float32)
        buf.next_done = torch.as_tensor(terminations | truncations, dtype=torch.float32)
    return returns


def advantages_and_returns(
    agent: Agent, buf: Rollout, args: Args
) -> tuple[torch.Tensor, torch.Tensor]:
    """Generalized advantage estimation over the rollout, bootstrapped from ``next_obs``."""
    with torch.no_grad():
        next_value = agent.get_value(buf.next_obs).reshape(1, -1)
    advantages = torch.zeros_like(buf.rewards)
    lastgaelam = torch.zeros(args.num_envs)
    for t in reversed(range(args.num_steps)):
        if t == args.num_steps - 1:
            nextnonterminal, nextvalues = 1.0 - buf.next_done, next_value
        else:
            nextnonterminal, nextvalues = 1.0 - buf.dones[t + 1], buf.values[t + 1]
        delta = buf.rewards[t] + args.gamma * nextvalues * nextnonterminal - buf.values[t]
        lastgaelam = delta + args.gamma * args.gae_lambda * nextnonterminal * lastgaelam
        advantages[t] = lastgaelam
    return advantages, advantages + buf.values


def ppo_loss(
    agent: Agent, mb: dict[str, torch.Tensor], args: Args
) -> tuple[torch.Tensor, dict[str, float]]:
    """The clipped surrogate, the (clipped) value loss and the entropy bonus on a mini-batch."""
    _, newlogprob, entropy, newvalue = agent.get_action_and_value(mb["obs"], mb["actions"])
    logratio = newlogprob - mb["logprobs"]
    ratio = logratio.exp()
    with torch.no_grad():
        approx_kl = ((ratio - 1) - logratio).mean().item()  # http://joschu.net/blog/kl-approx.html
        clipfrac = ((ratio - 1.0).abs() > args.clip_coef).float().mean().item()
    adv = mb["advantages"]
    if args.norm_adv:
        adv = (adv - adv.mean()) / (adv.std() + 1e-8)
    pg_loss = torch.max(
        -adv * ratio, -adv * torch.clamp(ratio, 1 - args.clip_coef, 1 + args.clip_coef)
    ).mean()
    newvalue = newvalue.view(-1)
    v_loss_unclipped = (newvalue - mb["returns"]) ** 2
    if args.clip_vloss:
        v_clipped = mb["values"] + torch.clamp(
            newvalue - mb["values"], -args.clip_coef, args.clip_coef
        )
        v_loss = 0.5 * torch.max(v_loss_unclipped, (v_clipped - mb["returns"]) ** 2).mean()
    else:
        v_loss = 0.5 * v_loss_unclipped.mean()
    entropy_loss = entropy.mean()
    loss = pg_loss - args.ent_coef * entropy_loss + v_loss * args.vf_coef
    stats = {
        "value_loss": v_loss.item(),
        "policy_loss": pg_loss.item(),
        "entropy": entropy_loss.item(),
        "approx_kl": approx_kl,
        "clipfrac": clipfrac,
    }
    return loss, stats


def update(agent: Agent, optimizer: optim.Optimizer, buf: Rollout, args: Args) -> dict[str, float]:
    """``args.update_epochs`` epochs of mini-batch PPO on the rollout; the last batch's stats."""
    advantages, returns = advantages_and_returns(agent, buf, args)
    obs_shape, act_shape = buf.obs.shape[2:], buf.actions.shape[2:]
    batch = {
        "obs": buf.obs.reshape((-1, *obs_shape)),
        "actions": buf.actions.reshape((-1, *act_shape)),
        "logprobs": buf.logprobs.reshape(-1),
        "advantages": advantages.reshape(-1),
        "returns": returns.reshape(-1),
        "values": buf.values.reshape(-1),
    }
    stats: dict[str, float] = {}
    for _ in range(args.update_epochs):
        order = torch.randperm(args.batch_size)
        for start in range(0, args.batch_size, args.minibatch_size):
            idx = order[start : start + args.minibatch_size]
            loss, stats = ppo_loss(agent, {k: v[idx] for k, v in batch.items()}, args)
            optimizer.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(agent.parameters(), args.max_grad_norm)
            optimizer.step()
        if args.target_kl is not None and stats["approx_kl"] > args.target_kl:
            break
    y_pred, y_true = batch["values"].numpy(), batch["returns"].numpy()
    var_y = np.var(y_true)
    stats["explained_variance"] = (
        float("nan") if var_y == 0 else 1 - np.var(y_true - y_pred) / var_y
    )
    return stats


def seed_everything(seed: int, torch_threads: int) -> None:
    random.seed(seed)
    np.random.seed(seed)  # noqa: NPY002  (for env code that still draws from the global RNG)
    torch.manual_seed(seed)
    if torch_threads > 0:
        torch.set_num_threads(torch_threads)


def train(args: Args) -> None:
    seed_everything(args.seed, args.torch_threads)
    envs = make_envs(args)
    obs_dim = int(np.prod(typing.cast(tuple[int, ...], envs.single_observation_space.shape)))
    act_dim = int(np.prod(typing.cast(tuple[int, ...], envs.single_action_space.shape)))
    agent = Agent(obs_dim, act_dim)
    optimizer = optim.Adam(agent.parameters(), lr=args.learning_rate, eps=1e-5)
    first_obs, _ = envs.reset(seed=args.seed)
    buf = Rollout.empty(args, envs, first_obs)
    start = time.time()
    for iteration in range(1, args.num_iterations + 1):
        if args.anneal_lr:
            frac = 1.0 - (iteration - 1.0) / args.num_iterations
            optimizer.param_groups[0]["lr"] = frac * args.learning_rate
        returns = collect(agent, envs, buf, args)
        stats = update(agent, optimizer, buf, args)
        global_step = iteration * args.batch_size
        ret = f"{np.mean(returns):.2f}" if returns else "-"
        print(f"update {iteration}/{args.num_iterations} global_step={global_step} "
              f"episodes={len(returns)} episodic_return={ret} "
              f"value_loss={stats['value_loss']:.4f} approx_kl={stats['approx_kl']:.4f} "
              f"explained_variance={stats['explained_variance']:.3f} "
              f"SPS={int(global_step / (time.time() - start))}", flush=True)  # fmt: skip
    envs.close()


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        train(args)
    except SetupError as err:
        print(f"cleanrl_ppo.py: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
