"""Robustness sweep: fall rate, return, tracking error and cost of transport of each arm under
each perturbation of :mod:`agents.perturb`, at the sizes of :data:`SWEEP`.

    python benchmarks/robustness.py [RUN_DIR ...] [--open-loop ENV_ID ...]
        [--zero-action ENV_ID ...] [--episodes 3] [--seed 10000] [--only NAME ...]
        [--with NAME=VALUE ...] [--out benchmarks/results/robustness]
        [--figure docs/robustness_go1.png] [--plot-only]

An arm is a trained run, the open-loop CPG of an id (its preset; ``cpg_env/Go1Foot-v0`` its
``GO1_FOOT_OPEN_LOOP`` trot), or the zero action of an id (the raw Go1 stands at home). Each
(arm, perturbation, value) is one ``agents.episodes.evaluate`` call (same episodes and seeds
for every point), written as ``<out>/<arm>__<name>=<value>.json``; the unperturbed point is
``<arm>__nominal.json`` and stands for every perturbation's nominal value. A point whose JSON
exists is read, not run again (delete it to rerun). The figure: fall rate against perturbation
size, one panel per perturbation, one line per arm labelled by its env id.

Noise and latency are skipped for open-loop and zero-action arms: they ignore the observation,
and their constant action makes a latency nothing but a few zero-action steps at the start.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

import cpg_env
from agents.config import EVAL_SEED, registry_id
from agents.episodes import evaluate
from agents.open_loop import OpenLoopAgent, open_loop_agent
from agents.perturb import PERTURBATIONS, Perturbation

ROOT = Path(__file__).resolve().parents[1]

# Sizes of each perturbation; the first is the nominal env, or None where the
# nominal is not one of the sizes (friction: the model's own, 0.8 at the Go1's feet).
SWEEP: dict[str, tuple[Any, ...]] = {
    "payload": (0.0, 0.25, 0.5, 1.0),  # fraction of the trunk's mass
    "friction": (None, 0.4, 0.6, 0.8, 1.0, 1.25),  # sliding coefficient
    "push_longitudinal": (0.0, 5.0, 10.0, 20.0),  # N s
    "push_lateral": (0.0, 5.0, 10.0, 20.0),  # N s
    "motor": (1.0, 0.8, 0.6),  # x nominal strength
    "latency": (0.0, 20.0, 40.0),  # ms
    "noise": (0.0, 0.05, 0.1, 0.2),  # std, observation units
    "terrain": ("flat", "rough"),
}
CONSTANT_ACTION_SKIPS = ("noise", "latency")
KEYS = (  # (JSON key, table header, format)
    ("fall_rate", "falls", ".2f"),
    ("mean_return", "return", ".1f"),
    ("mean_tracking_error_lin_vel", "v err (m/s)", ".3f"),
    ("mean_tracking_error_ang_vel", "yaw err (rad/s)", ".3f"),
    ("mean_cost_of_transport", "CoT", ".2f"),
    ("mean_length", "steps", ".0f"),
)


class Arm:
    """A policy to sweep: its name on disk, its label, whether it acts open loop, and its group
    (the runs of one env id, one line and one table row per point)."""

    def __init__(self, key: str, label: str, constant: bool, load: Any, group: str = "") -> None:
        self.key, self.label, self.constant, self._load = key, label, constant, load
        self.group = group or label

    def agent(self) -> Any:
        return self._load()


def _stem(env_id: str) -> str:
    return registry_id(env_id).split("/", 1)[-1]


def _zero_action(env_id: str) -> Any:
    import gymnasium as gym

    space = gym.make(env_id).action_space
    return OpenLoopAgent(env_id, {}, np.zeros(space.shape or (), dtype=np.float32))


def arms(args: argparse.Namespace) -> list[Arm]:
    out = []
    for run_dir in args.run_dirs:
        from agents.backends import load_agent
        from agents.rundir import load_run_config

        env_id = load_run_config(run_dir)["env_id"]
        group = trained_group(env_id, run_dir.name)
        out.append(Arm(f"run_{run_dir.name}", f"{_stem(env_id)} ({run_dir.name})", False,
                       lambda d=run_dir: load_agent(d), group))  # fmt: skip
    for env_id in args.open_loop:
        out.append(Arm(f"open_loop_{_stem(env_id)}", f"{_stem(env_id)} open loop", True,
                       lambda e=env_id: open_loop_agent(e)))  # fmt: skip
    for env_id in args.zero_action:
        out.append(Arm(f"zero_action_{_stem(env_id)}", f"{_stem(env_id)} zero action", True,
                       lambda e=env_id: _zero_action(e)))  # fmt: skip
    return out


def trained_group(env_id: str, run_name: str) -> str:
    """The line of a trained run: the seeds of one study arm (``go1_cpg_foot_steer__s3`` ->
    ``Go1Foot-v0 trained (go1_cpg_foot_steer)``), so that two arms on one id stay apart; a run
    not named by the study is grouped by its env id. Sweeps written before 2026-12-18 hold
    ``<id> trained`` (one arm per id then)."""
    arm, _, seed = run_name.rpartition("__s")
    if not arm or not seed.isdigit():
        return f"{_stem(env_id)} trained"
    return f"{_stem(env_id)} trained ({arm})"


def points(arm: Arm, only: list[str]) -> list[tuple[str, Perturbation | None]]:
    """``(file stem, perturbation)`` of each point of an arm; None is the nominal env."""
    out: list[tuple[str, Perturbation | None]] = [("nominal", None)]
    for name, sizes in SWEEP.items():
        if (only and name not in only) or (arm.constant and name in CONSTANT_ACTION_SKIPS):
            continue
        for value in sizes[1:]:
            p = Perturbation(name, value)
            out.append((p.label, p))
    return out


def run(args: argparse.Namespace) -> None:
    args.out.mkdir(parents=True, exist_ok=True)
    for arm in arms(args):
        agent = None
        for stem, p in points(arm, args.only):
            path = args.out / f"{arm.key}__{stem}.json"
            if path.is_file():
                continue
            if agent is None:
                agent = arm.agent()
            changes = tuple(args.fixed) + (() if p is None else (p,))
            result = evaluate(agent, args.episodes, args.seed, perturbations=changes)
            result["arm"] = {
                "key": arm.key, "label": arm.label, "open_loop": arm.constant, "group": arm.group,
            }  # fmt: skip
            path.write_text(json.dumps(result, indent=2))
            print(f"{arm.key:>28} {stem:>24}: " + row(result), flush=True)


def row(result: dict[str, Any]) -> str:
    return "  ".join(f"{h} {result.get(k, float('nan')):{f}}" for k, h, f in KEYS)


def load(out: Path) -> dict[str, dict[str, dict[str, Any]]]:
    """``{arm key: {file stem: result}}`` of every JSON under ``out``."""
    found: dict[str, dict[str, dict[str, Any]]] = {}
    for path in sorted(out.glob("*__*.json")):
        arm, stem = path.stem.rsplit("__", 1)  # run names hold "__" too (go1_raw__s1)
        found.setdefault(arm, {})[stem] = json.loads(path.read_text())
    return found


def groups(found: dict[str, dict[str, dict[str, Any]]]) -> dict[str, list[dict[str, Any]]]:
    """The arms' results by group (the seeds of one env id's trained runs), in file order."""
    out: dict[str, list[dict[str, Any]]] = {}
    for results in found.values():
        arm = next(iter(results.values()))["arm"]
        out.setdefault(arm.get("group", arm["label"]), []).append(results)
    return out


def mean_over(members: list[dict[str, Any]], key: str) -> float:
    """The mean of one number over the runs of a group (each run's own mean)."""
    return float(np.mean([m.get(key, float("nan")) for m in members]))


def curve(results: dict[str, dict[str, Any]], name: str) -> tuple[list[Any], list[float]]:
    """Sizes and fall rates of one perturbation, the nominal point first where it is a size."""
    sizes, falls = [], []
    for value in SWEEP[name]:
        if value is None:
            continue
        stem = "nominal" if value == SWEEP[name][0] else Perturbation(name, value).label
        if stem in results:
            sizes.append(value)
            falls.append(results[stem]["fall_rate"])
    return sizes, falls


def figure(found: dict[str, dict[str, dict[str, Any]]], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grouped = groups(found)
    names = [n for n in SWEEP if any(len(curve(r, n)[0]) > 1 for r in found.values())]
    cols = min(4, len(names))
    rows = -(-len(names) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.4 * cols, 2.9 * rows), dpi=110,
                             sharey=True, squeeze=False, layout="constrained")  # fmt: skip
    for ax, name in zip(axes.flat, names, strict=False):
        for k, (group, members) in enumerate(grouped.items()):
            curves = [curve(results, name) for results in members]
            sizes = curves[0][0]
            if any(c[0] != sizes for c in curves):
                raise ValueError(f"the runs of {group} were swept at different {name} sizes")
            falls = np.array([c[1] for c in curves])
            xs = list(range(len(sizes))) if name == "terrain" else sizes
            label = group if len(members) == 1 else f"{group} ({len(members)} runs)"
            # markers shrink arm by arm, so that lines on top of one another all show
            ax.plot(xs, falls.mean(axis=0), marker="os^vD"[k % 5], ms=9 - 2 * (k % 3),
                    lw=2.5 - 0.6 * (k % 3), color=f"C{k}", mfc="none" if k % 2 else f"C{k}",
                    label=label)  # fmt: skip
            if len(members) > 1:  # the runs' spread: lowest to highest
                ax.fill_between(xs, falls.min(axis=0), falls.max(axis=0), color=f"C{k}", alpha=0.15)
            if name == "friction" and all("nominal" in r for r in members):
                nominal = np.mean([r["nominal"]["fall_rate"] for r in members])
                ax.axhline(nominal, color=f"C{k}", lw=0.8, ls=":")
        if name == "terrain":
            ax.set_xticks([0, 1], list(SWEEP["terrain"]))
        spec = PERTURBATIONS[name]
        ax.set_xlabel(f"{name} ({spec.unit})", fontsize=9)
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(names) :]:
        ax.axis("off")
    for ax in axes[:, 0]:
        ax.set_ylabel("fall rate")
    axes.flat[0].legend(fontsize=8)
    first = next(iter(next(iter(found.values())).values()))
    n, seed = len(first["episodes"]), first["seed"]
    fig.suptitle(f"{title} ({n} episodes per point, seeds {seed} to {seed + n - 1})", fontsize=10)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def markdown(found: dict[str, dict[str, dict[str, Any]]]) -> str:
    """One table row per (group, point), each number the mean over the group's runs: what
    docs/robustness.md shows."""
    lines = ["| arm | runs | perturbation | " + " | ".join(h for _, h, _ in KEYS) + " |"]
    lines.append("|---" * (len(KEYS) + 3) + "|")
    order = ["nominal"] + [
        Perturbation(n, v).label for n, sizes in SWEEP.items() for v in sizes[1:]
    ]
    for group, members in groups(found).items():
        for stem in (s for s in order if all(s in r for r in members)):
            points = [r[stem] for r in members]
            cells = [f"{mean_over(points, k):{f}}" for k, _, f in KEYS]
            lines.append(f"| {group} | {len(members)} | {stem} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    parser.add_argument("run_dirs", nargs="*", type=Path, help="run directories of train.py")
    parser.add_argument(
        "--open-loop",
        nargs="*",
        default=[],
        metavar="ENV_ID",
        help="ids whose open-loop CPG preset is an arm",
    )
    parser.add_argument(
        "--zero-action",
        nargs="*",
        default=[],
        metavar="ENV_ID",
        help="ids whose zero action is an arm (the raw Go1 stands still)",
    )
    parser.add_argument("--episodes", type=int, default=3, help="episodes per point (default 3)")
    parser.add_argument(
        "--seed",
        type=int,
        default=EVAL_SEED,
        help="episode k of each point resets with seed S + k (default 10000)",
    )
    parser.add_argument(
        "--only",
        nargs="*",
        default=[],
        choices=sorted(SWEEP),
        metavar="NAME",
        help="sweep only these perturbations",
    )
    parser.add_argument(
        "--with",
        dest="fixed",
        action="append",
        default=[],
        type=_perturbation,
        metavar="NAME=VALUE",
        help="a perturbation applied at every point too (repeatable), e.g. forward_command=0.5",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=ROOT / "benchmarks/results/robustness",
        help="folder of the JSON, one per point",
    )
    parser.add_argument(
        "--figure",
        type=Path,
        default=ROOT / "docs/robustness_go1.png",
        help="PNG of fall rate against perturbation size",
    )
    parser.add_argument(
        "--title", default="Go1 open loop: fall rate by perturbation", help="the figure's title"
    )
    parser.add_argument(
        "--plot-only",
        action="store_true",
        help="draw the figure and print the table from the JSON there",
    )
    args = parser.parse_args()
    unknown = [e for e in (*args.open_loop, *args.zero_action) if e not in _known_ids()]
    if unknown:
        parser.error(f"unknown env id(s) {', '.join(unknown)}; known: {', '.join(_known_ids())}")
    if not args.plot_only:
        run(args)
    found = load(args.out)
    if not found:
        parser.error(f"no results under {args.out}")
    figure(found, args.figure, args.title)
    print(markdown(found))


def _perturbation(text: str) -> Perturbation:
    from agents.perturb import PerturbationError, parse_perturbation

    try:
        return parse_perturbation(text)
    except PerturbationError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def _known_ids() -> list[str]:
    return [*cpg_env.ENV_IDS, *cpg_env.RAW_ENV_IDS, *cpg_env.FOOT_SPACE_IDS]


if __name__ == "__main__":
    main()
