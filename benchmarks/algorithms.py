"""The algorithms compared on one robot: return against env steps and against compute, each
arm (CPG, raw) under PPO and the off-policy algorithms, from the learning study's results.

    python -m benchmarks.algorithms [--robot ant] [--cost docs/update_cost.json]

Reads ``benchmarks/results/<robot>_<arm>[_<algo>]_s<seed>.jsonl`` (the learning study's
files, ``python -m benchmarks.learning --variants cpg_crossq ...``; lines of the current
configs only) and writes ``docs/algorithms_<robot>.png`` and the generated block of
docs/algorithms.md: per variant and checkpoint, the seeds, the mean return and, with 3 seeds
or more, the IQM with its 95 % bootstrap interval.

The compute axis is env steps times each algorithm's cost per env step relative to PPO's, as
``benchmarks.update_cost`` measured them side by side in one process (``--cost``): training
times of runs made on other days, under other loads, would not compare.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from benchmarks.studies import RESULTS, ROOT, read_results, variant_sha

ALGOS = ("ppo", "crossq", "sac", "td3", "tqc")
BEGIN, END = "<!-- algorithms:begin -->", "<!-- algorithms:end -->"
COST_BEGIN, COST_END = "<!-- update-cost:begin -->", "<!-- update-cost:end -->"


def variant_name(arm: str, algo: str) -> str:
    return arm if algo == "ppo" else f"{arm}_{algo}"


def collect(robot: str, out: Path) -> dict[str, dict[int, list[float]]]:
    """``{variant: {checkpoint: [return per seed]}}`` of the current configs."""
    found: dict[str, dict[int, list[float]]] = {}
    for arm in ("cpg", "raw"):
        for algo in ALGOS:
            variant = variant_name(arm, algo)
            try:
                sha = variant_sha(robot, variant)
            except SystemExit:
                continue  # no such variant (TD3 and TQC on one arm only)
            for path in sorted(out.glob(f"{robot}_{variant}_s*.jsonl")):
                if not path.stem.rpartition("_s")[2].isdigit():
                    continue
                for record in read_results(path):
                    if record.get("config_sha") == sha and record.get("variant") == variant:
                        found.setdefault(variant, {}).setdefault(record["checkpoint"], []).append(
                            float(record["mean_return"])
                        )
    return found


def summary(scores: list[float]) -> str:
    if len(scores) >= 3:
        from benchmarks.stats import iqm_ci

        point, lo, hi = iqm_ci(np.array(scores))
        return f"{point:.0f} [{lo:.0f}, {hi:.0f}]"
    if len(scores) == 1:
        return f"{scores[0]:.0f}"
    return f"{np.mean(scores):.0f} ({', '.join(f'{s:.0f}' for s in scores)})"


def relative_costs(path: Path | None, robot: str) -> dict[str, float]:
    """Cost per env step relative to PPO's, by algorithm, from update_cost's JSON."""
    if path is None or not path.is_file():
        return {}
    rows = json.loads(path.read_text())["rows"]
    costs: dict[str, float] = {}
    for row in rows:
        name = row["config"]
        if ":" in name or not name.startswith(f"{robot}_"):
            continue
        algo = name.split("_")[-1] if name.count("_") >= 2 else "ppo"
        costs.setdefault(algo, row["relative"])
    return costs


def write(robot: str, out: Path, cost_file: Path | None) -> str:
    found = collect(robot, out)
    costs = relative_costs(cost_file, robot)
    checkpoints = sorted({c for v in found.values() for c in v})
    lines = [
        "| variant | algorithm | cost per env step (x PPO) | "
        + " | ".join(f"{c // 1000}k" for c in checkpoints) + " |",
        "|---|---|---|" + "---|" * len(checkpoints),
    ]  # fmt: skip
    for variant, by_step in found.items():
        algo = variant.split("_", 1)[1] if "_" in variant else "ppo"
        cost = costs.get(algo)
        cells = []
        for c in checkpoints:
            scores = by_step.get(c, [])
            seeds = f"{len(scores)} seed" + ("s" if len(scores) > 1 else "")
            cells.append(f"{summary(scores)} ({seeds})" if scores else "")
        cost_text = "" if cost is None else f"{cost:.1f}"
        lines.append(f"| {variant} | {algo} | {cost_text} | " + " | ".join(cells) + " |")
    _plot(robot, found, costs)
    return "\n".join(lines)


def _plot(robot: str, found: dict[str, dict[int, list[float]]], costs: dict[str, float]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    colours = {"ppo": "C0", "crossq": "C1", "sac": "C2", "td3": "C3", "tqc": "C4"}
    for variant, by_step in sorted(found.items()):
        arm, _, algo = variant.partition("_")
        algo = algo or "ppo"
        steps = np.array(sorted(by_step))
        means = np.array([np.mean(by_step[s]) for s in steps])
        style = "-" if arm == "cpg" else "--"
        marker = {"marker": "o"} if arm == "cpg" else {"marker": "s", "markerfacecolor": "none"}
        label = f"{arm} {algo}"
        axes[0].plot(steps / 1e3, means, style, color=colours[algo], label=label, **marker)
        for s in steps:
            axes[0].scatter([s / 1e3] * len(by_step[s]), by_step[s], s=8, color=colours[algo],
                            alpha=0.4)  # fmt: skip
        if algo in costs:
            axes[1].plot(steps * costs[algo] / 1e6, means, style, color=colours[algo],
                         label=label, **marker)  # fmt: skip
    axes[0].set_xlabel("env steps (thousands)")
    axes[0].set_ylabel("return (fresh evaluation, 10 episodes)")
    axes[1].set_xlabel("compute: env steps x cost per step relative to PPO (millions)")
    for ax in axes:
        ax.set_xscale("log")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{robot}: CPG (solid, filled) and raw (dashed, open) arms, PPO and off-policy "
                 "algorithms (lines: mean over seeds; dots: seeds)")  # fmt: skip
    fig.tight_layout()
    fig.savefig(ROOT / "docs" / f"algorithms_{robot}.png", dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    parser.add_argument("--robot", default="ant", help="robot key (default ant)")
    parser.add_argument("--cost", type=Path, default=ROOT / "docs" / "update_cost.json",
                        help="benchmarks.update_cost's JSON (the compute axis)")  # fmt: skip
    parser.add_argument("--out", type=Path, default=RESULTS, help="the results folder")
    args = parser.parse_args()
    table = write(args.robot, args.out, args.cost)
    doc = ROOT / "docs" / "algorithms.md"
    text = doc.read_text() if doc.is_file() else f"{BEGIN}\n{END}\n"
    text = replace_block(text, BEGIN, END, table)
    if args.cost.is_file():
        cost = cost_table(json.loads(args.cost.read_text()))
        text = replace_block(text, COST_BEGIN, COST_END, cost)
        print(cost, end="\n\n")
    doc.write_text(text)
    print(table)


def replace_block(text: str, begin: str, end: str, body: str) -> str:
    head, found, rest = text.partition(begin)
    if not found:
        return text
    _, _, tail = rest.partition(end)
    return f"{head}{begin}\n{body}\n{end}{tail}"


def cost_table(data: dict) -> str:
    """benchmarks.update_cost's rows as a table (ratios only: they were measured together)."""
    rows = data["rows"]
    reference = rows[0]["config"]
    env_alone = data["env_alone_s"] / rows[0]["seconds_per_env_step"]
    lines = [
        f"| config | gradient steps per env step | time per env step (x {reference}) |",
        "|---|---|---|",
        f"| env alone (random actions, no policy) | 0 | {env_alone:.2f} |",
    ]
    for row in rows:
        grads = "PPO: 10 epochs per rollout" if row["gradient_steps_per_s"] is None else "1"
        lines.append(f"| `{row['config']}` | {grads} | {row['relative']:.1f} |")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
