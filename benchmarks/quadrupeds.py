"""Command following on Spot and Barkour: the foot-space CPG with learned step directions
(``cmd_steer``) against the joint-target twin around home (``cmd_raw``), both on MuJoCo
Playground's command schedule, each checkpoint evaluated on the command suite
(agents.commands); tables and a figure into docs/quadrupeds.md (between its
``quadrupeds`` markers).

    python -m benchmarks.quadrupeds [--out benchmarks/results] [--references]

The runs come from ``python -m benchmarks.learning --robots spot barkour --variants cmd_steer
cmd_raw --seeds 0 1 2 --checkpoints 100000 200000 500000 1000000``. Errors, falls and returns
are IQMs over seeds of each run's mean over the suite's 29 episodes, with 95 % stratified
bootstrap intervals (rliable); P(CPG better) is rliable's probability of improvement on the
planar error (lower is better). ``--references`` first evaluates, on the same suite, each
robot's foot-space open loop (its preset, whatever the command) and standing at home (the
twin at action 0), into ``<robot>_open_loop_suite.json`` and ``<robot>_stand_suite.json``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.go1_commands import LIN, YAW, _cell, _p_better, at, runs
from benchmarks.report import replace_block
from benchmarks.studies import RESULTS, writes_docs

__all__ = ["ARMS", "ROBOTS", "main"]

ROOT = Path(__file__).resolve().parents[1]
START, END = "<!-- quadrupeds:start -->", "<!-- quadrupeds:end -->"
ROBOTS = {"spot": "Spot", "barkour": "Barkour"}
ARMS = {"cmd_steer": "foot-space CPG", "cmd_raw": "joint targets"}
REFERENCES = {"foot-space open loop": "open_loop_suite", "standing at home": "stand_suite"}


def write_references(out: Path, robot: str) -> None:
    """Evaluate the open loop and standing on the command suite, into ``out``."""
    from agents.commands import SUITE_STEPS, command_suite
    from agents.config import EVAL_SEED
    from agents.episodes import evaluate
    from agents.open_loop import OpenLoopAgent, open_loop_agent

    name = ROBOTS[robot]
    agents = {
        "open_loop_suite": open_loop_agent(f"cpg_env/{name}Foot-v0"),
        "stand_suite": OpenLoopAgent(f"cpg_env/{name}Raw-v0", {}, np.zeros(12, np.float32)),
    }
    for file, agent in agents.items():
        result = evaluate(agent, seed=EVAL_SEED, suite=command_suite(), episode_steps=SUITE_STEPS)
        (out / f"{robot}_{file}.json").write_text(json.dumps(result, indent=2, default=float))


def references(out: Path, robot: str) -> dict[str, dict[str, Any]]:
    found = {}
    for label, file in REFERENCES.items():
        path = out / f"{robot}_{file}.json"
        if path.is_file():
            found[label] = json.loads(path.read_text())
    return found


def table(robot: str, found: dict[str, Any], refs: dict[str, dict[str, Any]]) -> str:
    steps = sorted({s for per_seed in found.values() for by in per_seed.values() for s in by})
    head = [f"{arm}: planar (m/s), yaw (rad/s), fallen, return" for arm in ARMS.values()]
    lines = [
        f"**{ROBOTS[robot]}**",
        "",
        "| steps | " + " | ".join(head) + " | P(CPG better), planar |",
        "| ---: | --- | --- | --- |",
    ]
    for step in steps:
        cells = []
        for variant in ARMS:
            records = at(found[variant], step)
            if not records:
                cells.append("")
                continue
            fallen = _cell(records, "fall_rate", 100, ".1f")
            cells.append(f"{_cell(records, LIN)}, {_cell(records, YAW)}, {fallen} %, "
                         f"{_cell(records, 'mean_return', fmt='.1f')}")  # fmt: skip
        cpg, raw = at(found["cmd_steer"], step), at(found["cmd_raw"], step)
        p = ""
        if len(cpg) > 1 and len(raw) > 1:
            point, lo, hi = _p_better(cpg, raw)
            p = f"{point:.2f} [{lo:.2f}, {hi:.2f}]"
        n = "/".join(str(len(at(found[v], step))) for v in ARMS)
        lines.append(f"| {step:,} (n={n}) | " + " | ".join(cells) + f" | {p} |")
    for label, ref in refs.items():
        value = f"{ref[LIN]:.3f}, {ref[YAW]:.3f}, {100 * ref['fall_rate']:.1f} %, " \
                f"{ref['mean_return']:.1f}"  # fmt: skip
        lines.append(f"| {label} | {value} | {value} | |")
    return "\n".join(lines)


def figure(all_found: dict[str, dict[str, Any]], all_refs: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from benchmarks.stats import iqm_ci

    fig, axes = plt.subplots(1, len(all_found), figsize=(5 * len(all_found), 3.6), squeeze=False)
    for ax, (robot, found) in zip(axes[0], all_found.items(), strict=True):
        for variant, label in ARMS.items():
            steps = sorted({s for by in found[variant].values() for s in by})
            rows = [iqm_ci(np.array([r[LIN] for r in at(found[variant], s)])) for s in steps]
            if not rows:
                continue
            point, lo, hi = (np.array(col) for col in zip(*rows, strict=True))
            ax.plot(steps, point, marker="o", label=label)
            ax.fill_between(steps, lo, hi, alpha=0.2)
        for (label, ref), style in zip(all_refs[robot].items(), ("--", ":"), strict=False):
            ax.axhline(ref[LIN], color="grey", linestyle=style, label=label)
        ax.set_xscale("log")
        ax.set_xlabel("env steps")
        ax.set_ylabel("planar velocity error (m/s), IQM")
        ax.set_title(f"{ROBOTS[robot]}: command suite")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out", type=Path, default=RESULTS, help="results folder (docs/quadrupeds.md is "
        "written from the committed one only; another gets report_quadrupeds.md)",
    )  # fmt: skip
    parser.add_argument(
        "--references", action="store_true",
        help="evaluate the open loop and standing on the suite first (a few minutes)",
    )  # fmt: skip
    args = parser.parse_args(argv)
    if args.references:
        for robot in ROBOTS:
            write_references(args.out, robot)
    all_found = {robot: runs(args.out, ARMS, robot) for robot in ROBOTS}
    all_refs = {robot: references(args.out, robot) for robot in ROBOTS}
    body = "\n\n".join(table(robot, all_found[robot], all_refs[robot]) for robot in ROBOTS)
    body += "\n\n![planar error against env steps](quadrupeds.png)"
    docs = writes_docs(args.out)
    figure(all_found, all_refs, (ROOT / "docs" if docs else args.out) / "quadrupeds.png")
    if docs:
        replace_block(ROOT / "docs" / "quadrupeds.md", START, END, body)
    else:
        (args.out / "report_quadrupeds.md").write_text(body + "\n")
    print(body)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
